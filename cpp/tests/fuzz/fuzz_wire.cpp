// Fuzz target: the wire decoders of cpp/include/ringleader/wire.hpp (docs/fuzzing.md).
//
// The input is a received payload, any bytes. Checked on every input (abort = a finding):
//   - decode() gives the verdict docs/protocol.md's byte table and check order give (an
//     independent reading of the spec below, not a copy of the code), writes its output only when
//     it accepts, and an accepted message re-encodes to the same 112 (v1) or 128 (v2) bytes and
//     is finite and in range; the spoof check accepts exactly the payload's own id;
//   - batch_count() accepts exactly the batches the format allows (v1 and v2), and the
//     BatchReader never points
//     past the n bytes (AddressSanitizer would report the read: libFuzzer hands the input in a heap
//     block of exactly n bytes); each record decodes under its sender id like a direct message.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "ringleader/wire.hpp"

namespace {

using ringleader::wire::StateMsg;
using ringleader::wire::Verdict;
namespace wire = ringleader::wire;

// The spec, read from docs/protocol.md: size (128 if the version byte says 2, else 112), header
// (magic, version 1 or 2, status <= 3, flags 0, id != 0), spoof, finiteness (r_min may be +inf;
// v2: theta and lookahead), ranges (q >= 0, r_min >= 0; v2: lookahead > 0).
double f64_at(const unsigned char* p) {
  std::uint64_t u = 0;
  for (int b = 0; b < 8; ++b) u |= static_cast<std::uint64_t>(p[b]) << (8 * b);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}

Verdict spec_verdict(const unsigned char* p, std::size_t n, int key_id) {
  const std::size_t size = (n >= 3 && p[2] == 2) ? 128 : 112;
  if (n < size) return Verdict::kTruncated;
  if (n > size) return Verdict::kOversized;
  const unsigned id = p[4] | (p[5] << 8);
  if (p[0] != 0x52 || p[1] != 0x4C || (p[2] != 1 && p[2] != 2) || p[3] > 3 || p[6] != 0 ||
      p[7] != 0 || id == 0)
    return Verdict::kMalformed;
  if (key_id >= 0 && static_cast<unsigned>(key_id) != id) return Verdict::kSpoofed;
  double f[12];
  for (int i = 0; i < 12; ++i) {
    std::uint64_t u = 0;
    for (int b = 0; b < 8; ++b) u |= static_cast<std::uint64_t>(p[16 + 8 * i + b]) << (8 * b);
    std::memcpy(&f[i], &u, 8);
  }
  for (int i = 0; i < 12; ++i) {
    const bool ok = i == 6 ? (f[i] == f[i] && f[i] > -HUGE_VAL) : std::isfinite(f[i]);
    if (!ok) return Verdict::kNonfinite;
  }
  if (size == 128) {
    const double theta = f64_at(p + 112), look = f64_at(p + 120);
    if (!std::isfinite(theta) || !std::isfinite(look)) return Verdict::kNonfinite;
    if (!(look > 0.0)) return Verdict::kMalformed;
  }
  if (f[5] < 0.0 || f[6] < 0.0) return Verdict::kMalformed;
  return Verdict::kAccepted;
}

StateMsg sentinel() {
  StateMsg s;
  s.id = 0xBEEF;
  s.seq = 0xDEADBEEF;
  s.x = -12345.0;
  return s;
}

bool is_sentinel(const StateMsg& m) {
  return m.id == 0xBEEF && m.seq == 0xDEADBEEF && m.x == -12345.0;
}

// One payload of n bytes received on the key of robot key_id.
void check_message(const unsigned char* p, std::size_t n, int key_id) {
  StateMsg m = sentinel();
  const Verdict v = wire::decode(p, n, key_id, m);
  FUZZ_CHECK(v == spec_verdict(p, n, key_id));
  if (v != Verdict::kAccepted) {
    FUZZ_CHECK(is_sentinel(m));  // `out` is written only when accepted
    return;
  }
  FUZZ_CHECK(rl_fuzz::plausible(m));
  FUZZ_CHECK(key_id < 0 || m.id == key_id);
  unsigned char back[wire::kMaxStateSize];
  FUZZ_CHECK(wire::encode(m, back) == n);
  FUZZ_CHECK(std::memcmp(back, p, n) == 0);  // the same bytes back
  StateMsg other;
  FUZZ_CHECK(wire::decode(p, n, m.id, other) == Verdict::kAccepted);
  FUZZ_CHECK(wire::decode(p, n, m.id == 65535 ? 1 : m.id + 1, other) == Verdict::kSpoofed);
  FUZZ_CHECK(wire::decode(p, n, 0, other) == Verdict::kSpoofed);  // a key naming no robot
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) {  // no payload at all (a null pointer): refused, nothing read
    StateMsg m = sentinel();
    FUZZ_CHECK(wire::decode(nullptr, wire::kStateSize, -1, m) == Verdict::kMalformed);
    FUZZ_CHECK(is_sentinel(m));
    FUZZ_CHECK(wire::batch_count(nullptr, wire::kBatchHeader) == -1);
  }
  // As a direct message, with no key check; and its first 112 bytes, so that batch-sized
  // inputs exercise the message checks too.
  check_message(data, size, -1);
  if (size > wire::kStateSize) check_message(data, wire::kStateSize, -1);
  if (size > wire::kStateSizeV2) check_message(data, wire::kStateSizeV2, -1);

  // As a relay batch: v1 records of 2 + 112 bytes; v2 records of (u16 sender, u16 size 112 or
  // 128, message) ending exactly at the end.
  const int count = wire::batch_count(data, size);
  const bool header_ok = size >= wire::kBatchHeader && data[0] == 0x52 && data[1] == 0x42 &&
                         (data[2] == 1 || data[2] == 2) && data[3] == 0;
  const std::size_t spec_count = header_ok ? static_cast<std::size_t>(data[4] | (data[5] << 8)) : 0;
  bool spec_ok = header_ok && spec_count <= 1024;
  if (spec_ok && data[2] == 1) {
    spec_ok = size == 6 + 114 * spec_count;
  } else if (spec_ok) {
    std::size_t off = 6;
    for (std::size_t i = 0; i < spec_count && spec_ok; ++i) {
      if (off + 4 > size) { spec_ok = false; break; }
      const std::size_t len = static_cast<std::size_t>(data[off + 2] | (data[off + 3] << 8));
      spec_ok = (len == 112 || len == 128) && off + 4 + len <= size;
      off += 4 + len;
    }
    spec_ok = spec_ok && off == size;
  }
  FUZZ_CHECK(count == (spec_ok ? static_cast<int>(spec_count) : -1));
  if (count > 0) {
    wire::BatchReader reader(data);
    for (int i = 0; i < count; ++i) {
      int sender = -1;
      std::size_t len = 0;
      const unsigned char* rec = reader.next(sender, len);
      FUZZ_CHECK(rec >= data + wire::kBatchHeader + 2);
      FUZZ_CHECK(rec + len <= data + size);
      FUZZ_CHECK(sender >= 0 && sender <= 65535);
      check_message(rec, len, sender);
    }
  }
  return 0;
}
