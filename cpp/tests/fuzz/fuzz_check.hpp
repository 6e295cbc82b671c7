// ringleader fuzz harnesses (docs/fuzzing.md): what they share. FUZZ_CHECK aborts with the failed
// condition (libFuzzer then saves the input as a crash artifact); Script reads a fuzz input as a
// sequence of little-endian operands, front to back, and reads zeros once the input is used up
// (done() tells the harness to stop), so a hand-written seed (tests/fuzz/make_corpus.py) and a
// mutated one mean the same thing.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "ringleader/wire.hpp"

#define FUZZ_CHECK(cond)                                                                 \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

namespace rl_fuzz {

class Script {
 public:
  Script(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  bool done() const { return i_ >= n_; }
  std::size_t left() const { return n_ - i_; }
  std::uint8_t u8() { return i_ < n_ ? p_[i_++] : 0; }
  std::int8_t i8() { return static_cast<std::int8_t>(u8()); }
  std::uint16_t u16() {
    const std::uint16_t lo = u8();
    return static_cast<std::uint16_t>(lo | (u8() << 8));
  }
  std::uint32_t u32() {
    const std::uint32_t lo = u16();
    return lo | (static_cast<std::uint32_t>(u16()) << 16);
  }
  double f64() {  // any bit pattern: NaN, Inf, subnormals, 1e308
    unsigned char b[8];
    for (unsigned char& c : b) c = u8();
    return ringleader::wire::detail::getf(b);
  }
  /// Up to n bytes copied to out (fewer if the input ends); returns how many.
  std::size_t bytes(unsigned char* out, std::size_t n) {
    const std::size_t k = n < left() ? n : left();
    if (k > 0) std::memcpy(out, p_ + i_, k);
    i_ += k;
    return k;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t i_ = 0;
};

/// A state message described by 16 script bytes (+ 8 for a raw field), the same layout as
/// make_corpus.py's msg(): id u8 (mod 9: 0 is invalid), incarnation u8 and seq u8 (255: 2^32-1,
/// a forged "newest"), status u8 (raw: > 3 is malformed), stamp i8 (now + 0.1 s x), x y vx vy lx
/// ly lvx lvy i8 (x 0.25), q u8 (x 0.1), r_min u8 (x 0.1; 255: +inf), raw u8 (mod 16: < 12 puts the
/// next 8 bytes into field raw, wire order t x y vx vy q r_min lx ly lvx lvy wall).
inline ringleader::wire::StateMsg read_msg(Script& s, double now) {
  ringleader::wire::StateMsg m;
  m.id = static_cast<std::uint16_t>(s.u8() % 9);
  const std::uint8_t inc = s.u8(), seq = s.u8();
  m.incarnation = inc == 255 ? 0xFFFFFFFFu : inc;
  m.seq = seq == 255 ? 0xFFFFFFFFu : seq;
  m.status = s.u8();
  m.t = now + 0.1 * s.i8();
  double* lin[] = {&m.x, &m.y, &m.vx, &m.vy, &m.lx, &m.ly, &m.lvx, &m.lvy};
  for (double* f : lin) *f = 0.25 * s.i8();
  m.q = 0.1 * s.u8();
  const std::uint8_t r = s.u8();
  m.r_min = r == 255 ? std::numeric_limits<double>::infinity() : 0.1 * r;
  m.wall = 1.7e9 + now;
  const int raw = s.u8() % 16;
  if (raw < 12) {
    double* f[] = {&m.t, &m.x, &m.y, &m.vx, &m.vy, &m.q, &m.r_min, &m.lx, &m.ly, &m.lvx, &m.lvy,
                   &m.wall};
    *f[raw] = s.f64();
  }
  return m;
}

/// Every field a receiver may use is finite (r_min: +inf allowed, never NaN) and in range.
inline bool plausible(const ringleader::wire::StateMsg& m) {
  const double f[] = {m.t, m.x, m.y, m.vx, m.vy, m.q, m.lx, m.ly, m.lvx, m.lvy, m.wall};
  for (double v : f)
    if (!std::isfinite(v)) return false;
  return !std::isnan(m.r_min) && m.r_min >= 0.0 && m.q >= 0.0 && m.id != 0 &&
         m.status <= ringleader::wire::kJoining && std::isfinite(m.theta) &&
         std::isfinite(m.lookahead) && (m.version == ringleader::wire::kVersion ||
                                        (m.version == ringleader::wire::kVersion2 &&
                                         m.lookahead > 0.0));
}

}  // namespace rl_fuzz
