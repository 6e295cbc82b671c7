// ringleader: the wire format of the decentralized runtime, state messages v1 and v2 and relay
// batches v1 and v2 (docs/protocol.md, "State message v1", "State message v2" and "Relays").
// v2 = v1's 112 bytes with version 2, then the sender's heading theta and look-ahead distance
// (a unicycle: x, y, vx, vy are its look-ahead point's, docs/design.md); a point mass says v1. The same bytes the Python codec
// (python/ringleader/transport/codec.py) writes and reads, so a firmware robot written against
// this header speaks to the Python robots, and a Python robot can decode a whole relay batch in
// one call. Little-endian on the wire whatever the host; no heap, no exceptions, never reads
// past the length it is given.
//
// Not the control law: nothing here depends on the rest of the core.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace ringleader {
namespace wire {

constexpr std::size_t kStateSize = 112;   ///< bytes of one state message v1
constexpr std::uint8_t kVersion = 1;
constexpr std::size_t kStateSizeV2 = 128;  ///< bytes of one state message v2 (+ theta, lookahead)
constexpr std::uint8_t kVersion2 = 2;
constexpr std::size_t kMaxStateSize = kStateSizeV2;  ///< room for a message of any version
constexpr std::size_t kBatchHeader = 6;   ///< "RB", version u8, reserved u8, count u16
constexpr std::size_t kBatchRecord = 2 + kStateSize;  ///< batch v1: sender id u16 + state message
constexpr std::size_t kBatchRecordHeaderV2 = 4;  ///< batch v2: sender id u16, size u16, message
constexpr int kBatchMax = 1024;           ///< records in one batch, at most

/// Sender status (byte 3).
enum : std::uint8_t { kActive = 0, kFrozen = 1, kLeaving = 2, kJoining = 3 };

/// Why a message was not used (0: it was). decode() gives kTruncated..kSpoofed, PeerTable
/// kReplayed..kForeign, the robot node (node.hpp) kImplausible and kFuture. Names are the
/// statistics' counter names (reject_name()).
enum class Verdict : std::uint8_t {
  kAccepted = 0,
  kTruncated,  ///< shorter than its version's size (112, or 128 for v2)
  kOversized,  ///< longer than its version's size
  kMalformed,  ///< bad magic/version/status/flags, id 0, q < 0 or r_min < 0
  kNonfinite,  ///< NaN/Inf in a float field (r_min = +inf allowed: no obstacle)
  kSpoofed,    ///< the payload's id is not the id its key names
  kReplayed,   ///< older incarnation, or same incarnation and seq <= the last accepted
  kSelf,       ///< carries the receiver's own id
  kDead,       ///< said before its sender's liveliness token went away (in flight then)
  kCapacity,   ///< the receiver's peer table is full of live peers
  kForeign,    ///< an id above the mission's largest (PeerTable::reset's max_id)
  kImplausible,  ///< outside the receiver's plausibility bounds (workspace, speed, charge)
  kFuture,     ///< stamped further ahead of the receiver's clock than its tolerance
  kCount
};

inline const char* reject_name(Verdict v) {
  switch (v) {
    case Verdict::kAccepted: return "accepted";
    case Verdict::kTruncated: return "truncated";
    case Verdict::kOversized: return "oversized";
    case Verdict::kMalformed: return "malformed";
    case Verdict::kNonfinite: return "nonfinite";
    case Verdict::kSpoofed: return "spoofed";
    case Verdict::kReplayed: return "replayed";
    case Verdict::kSelf: return "self";
    case Verdict::kDead: return "dead";
    case Verdict::kCapacity: return "capacity";
    case Verdict::kForeign: return "foreign";
    case Verdict::kImplausible: return "implausible";
    case Verdict::kFuture: return "future";
    default: return "?";
  }
}

/// One decoded state message (docs/protocol.md has the byte table). Times are mission seconds on
/// the sender's clock; positions, velocities, charge and radii are nondimensional, as in the paper.
struct StateMsg {
  std::uint8_t status = kActive;
  std::uint16_t id = 0;
  std::uint32_t incarnation = 0;
  std::uint32_t seq = 0;
  double t = 0, x = 0, y = 0, vx = 0, vy = 0;
  double q = 0;       ///< charge, eq. (6)
  double r_min = std::numeric_limits<double>::infinity();  ///< least r_k, eq. (16); +inf: none
  double lx = 0, ly = 0, lvx = 0, lvy = 0;  ///< the sender's copy of the virtual leader
  double wall = 0;    ///< sender's wall clock at send (latency statistics only)
  std::uint8_t version = kVersion;  ///< 1, or 2 with the two fields below
  double theta = 0;      ///< v2: heading (rad), finite
  double lookahead = 0;  ///< v2: distance of (x, y) ahead of the axle, > 0
};

/// The size of a message of this version (v2: kStateSizeV2, else kStateSize).
inline std::size_t state_size(std::uint8_t version) {
  return version == kVersion2 ? kStateSizeV2 : kStateSize;
}

namespace detail {
inline std::uint16_t get16(const unsigned char* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline double getf(const unsigned char* p) {
  std::uint64_t u = 0;
  for (int i = 7; i >= 0; --i) u = (u << 8) | p[i];
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
inline void put16(unsigned char* p, std::uint16_t v) {
  p[0] = static_cast<unsigned char>(v & 0xFFu);
  p[1] = static_cast<unsigned char>(v >> 8);
}
inline void put32(unsigned char* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>((v >> (8 * i)) & 0xFFu);
}
inline void putf(unsigned char* p, double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<unsigned char>((u >> (8 * i)) & 0xFFu);
}
}  // namespace detail

/// Validate and decode one state message of n bytes. key_id: the robot id named by the key it
/// arrived on (-1 skips the spoof check; 0 for a key naming no robot, always kSpoofed). Checks in
/// the Python codec's order: size, header, spoof, finiteness, value ranges. `out` is written only
/// when the result is kAccepted.
inline Verdict decode(const unsigned char* p, std::size_t n, int key_id, StateMsg& out) {
  using namespace detail;
  // The size its version byte calls for (v2: 128; anything else: v1's 112, so a message of an
  // unknown version of that size is kMalformed below).
  const bool v2 = p != nullptr && n >= 3 && p[2] == kVersion2;
  const std::size_t want = v2 ? kStateSizeV2 : kStateSize;
  if (n != want) return n < want ? Verdict::kTruncated : Verdict::kOversized;
  if (p == nullptr) return Verdict::kMalformed;
  const std::uint8_t status = p[3];
  const std::uint16_t id = get16(p + 4);
  if (p[0] != 'R' || p[1] != 'L' || (p[2] != kVersion && p[2] != kVersion2) ||
      status > kJoining || get16(p + 6) != 0 || id == 0)
    return Verdict::kMalformed;
  if (key_id >= 0 && static_cast<int>(id) != key_id) return Verdict::kSpoofed;
  StateMsg m;
  m.status = status;
  m.id = id;
  m.incarnation = get32(p + 8);
  m.seq = get32(p + 12);
  double* f[] = {&m.t, &m.x, &m.y, &m.vx, &m.vy, &m.q, &m.r_min, &m.lx, &m.ly, &m.lvx, &m.lvy,
                 &m.wall};
  for (int i = 0; i < 12; ++i) *f[i] = getf(p + 16 + 8 * i);
  for (int i = 0; i < 12; ++i) {
    const double v = *f[i];
    if (i == 6) {  // r_min: +inf allowed (no obstacle)
      if (std::isnan(v) || v == -std::numeric_limits<double>::infinity())
        return Verdict::kNonfinite;
    } else if (!std::isfinite(v)) {
      return Verdict::kNonfinite;
    }
  }
  if (v2) {
    m.version = kVersion2;
    m.theta = getf(p + 112);
    m.lookahead = getf(p + 120);
    if (!std::isfinite(m.theta) || !std::isfinite(m.lookahead)) return Verdict::kNonfinite;
    if (!(m.lookahead > 0.0)) return Verdict::kMalformed;
  }
  if (m.q < 0.0 || m.r_min < 0.0) return Verdict::kMalformed;
  out = m;
  return Verdict::kAccepted;
}

/// Encode one state message into out[0..state_size(m.version)) (v1: 112 bytes, v2: 128) and
/// return that size. The sender is trusted to pass finite values (a receiver rejects anything
/// else).
inline std::size_t encode(const StateMsg& m, unsigned char* out) {
  using namespace detail;
  const bool v2 = m.version == kVersion2;
  out[0] = 'R';
  out[1] = 'L';
  out[2] = v2 ? kVersion2 : kVersion;
  out[3] = m.status;
  put16(out + 4, m.id);
  put16(out + 6, 0);
  put32(out + 8, m.incarnation);
  put32(out + 12, m.seq);
  const double f[] = {m.t, m.x, m.y, m.vx, m.vy, m.q, m.r_min, m.lx, m.ly, m.lvx, m.lvy, m.wall};
  for (int i = 0; i < 12; ++i) putf(out + 16 + 8 * i, f[i]);
  if (!v2) return kStateSize;
  putf(out + 112, m.theta);
  putf(out + 120, m.lookahead);
  return kStateSizeV2;
}

/// The number of records of a relay batch of n bytes, or -1 if the batch itself is malformed
/// (bad header, more than kBatchMax records, size not matching its count; v2: a record's size
/// not 112 or 128, or the records not ending exactly at n).
/// Batch v1: records of (sender u16, 112-byte message). Batch v2 (a relay sends it when some
/// record is not 112 bytes): records of (sender u16, size u16, message of that size).
inline int batch_count(const unsigned char* p, std::size_t n) {
  if (p == nullptr || n < kBatchHeader) return -1;
  if (p[0] != 'R' || p[1] != 'B' || (p[2] != 1 && p[2] != 2) || p[3] != 0) return -1;
  const int count = detail::get16(p + 4);
  if (count > kBatchMax) return -1;
  if (p[2] == 1) {
    if (n != kBatchHeader + static_cast<std::size_t>(count) * kBatchRecord) return -1;
    return count;
  }
  std::size_t off = kBatchHeader;
  for (int i = 0; i < count; ++i) {
    if (n - off < kBatchRecordHeaderV2) return -1;
    const std::size_t size = detail::get16(p + off + 2);
    if (size != kStateSize && size != kStateSizeV2) return -1;
    off += kBatchRecordHeaderV2;
    if (n - off < size) return -1;
    off += size;
  }
  return off == n ? count : -1;
}

/// Walks the records of a batch whose batch_count() was >= 0, in order: next() gives the
/// sender id the relay received each under (the key's id), a pointer to its state message and
/// that message's size.
class BatchReader {
 public:
  explicit BatchReader(const unsigned char* p) : p_(p), v2_(p[2] == 2) {}
  const unsigned char* next(int& sender, std::size_t& size) {
    const unsigned char* r = p_ + off_;
    sender = detail::get16(r);
    if (!v2_) {
      size = kStateSize;
      off_ += kBatchRecord;
      return r + 2;
    }
    size = detail::get16(r + 2);
    off_ += kBatchRecordHeaderV2 + size;
    return r + kBatchRecordHeaderV2;
  }

 private:
  const unsigned char* p_;
  bool v2_;
  std::size_t off_ = kBatchHeader;
};

/// Record i of a batch v1 whose batch_count() was >= i + 1: the sender id the relay received it
/// under (the key's id), and a pointer to its 112-byte state message (any version: BatchReader).
inline const unsigned char* batch_record(const unsigned char* p, int i, int& sender) {
  const unsigned char* r = p + kBatchHeader + static_cast<std::size_t>(i) * kBatchRecord;
  sender = detail::get16(r);
  return r + 2;
}

}  // namespace wire
}  // namespace ringleader
