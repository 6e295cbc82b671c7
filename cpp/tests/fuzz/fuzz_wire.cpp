// Fuzz target: the wire decoders of cpp/include/ringleader/wire.hpp (docs/fuzzing.md).
//
// The input is a received payload, any bytes. Checked on every input (abort = a finding):
//   - decode() gives the verdict docs/protocol.md's byte table and check order give (an
//     independent reading of the spec below, not a copy of the code), writes its output only when
//     it accepts, and an accepted message re-encodes to the same 112 bytes and is finite and in
//     range; the spoof check accepts exactly the payload's own id;
//   - batch_count() accepts exactly the batches the format allows, and batch_record() never points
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

// The spec, read from docs/protocol.md: size, header (magic, version, status <= 3, flags 0,
// id != 0), spoof, finiteness (r_min may be +inf), ranges (q >= 0, r_min >= 0).
Verdict spec_verdict(const unsigned char* p, std::size_t n, int key_id) {
  if (n < 112) return Verdict::kTruncated;
  if (n > 112) return Verdict::kOversized;
  const unsigned id = p[4] | (p[5] << 8);
  if (p[0] != 0x52 || p[1] != 0x4C || p[2] != 1 || p[3] > 3 || p[6] != 0 || p[7] != 0 || id == 0)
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
  unsigned char back[wire::kStateSize];
  wire::encode(m, back);
  FUZZ_CHECK(std::memcmp(back, p, wire::kStateSize) == 0);  // the same bytes back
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

  // As a relay batch.
  const int count = wire::batch_count(data, size);
  const bool header_ok = size >= wire::kBatchHeader && data[0] == 0x52 && data[1] == 0x42 &&
                         data[2] == 1 && data[3] == 0;
  const std::size_t spec_count = header_ok ? static_cast<std::size_t>(data[4] | (data[5] << 8)) : 0;
  const bool spec_ok = header_ok && spec_count <= 1024 && size == 6 + 114 * spec_count;
  FUZZ_CHECK(count == (spec_ok ? static_cast<int>(spec_count) : -1));
  for (int i = 0; i < count; ++i) {
    int sender = -1;
    const unsigned char* rec = wire::batch_record(data, i, sender);
    FUZZ_CHECK(rec >= data + wire::kBatchHeader + 2);
    FUZZ_CHECK(rec + wire::kStateSize <= data + size);
    FUZZ_CHECK(sender >= 0 && sender <= 65535);
    check_message(rec, wire::kStateSize, sender);
  }
  return 0;
}
