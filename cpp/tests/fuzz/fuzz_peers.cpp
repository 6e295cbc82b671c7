// Fuzz target: one robot's peer table, cpp/include/ringleader/peers.hpp (docs/fuzzing.md).
//
// The input is a script (fuzz_check.hpp's Script; tests/fuzz/make_corpus.py writes seeds):
//   header: self id u8 (mod 9), silent timeout u8 (0.1 s x (b + 1); 255: -1 s, invalid),
//           max id u8 (0: 65535; 255: 0, invalid; else b mod 9 + 1), max peers u8 (mod 6:
//           0 is the capacity, 5 is more than the capacity, invalid)
//   then ops, opcode u8 mod 12:
//     0 offer          a message (read_msg) on key u8 (< 128: its own id; else b mod 10 - 1)
//     1 offer raw      key u8 as above, n u8, then n payload bytes
//     2 batch          count u8 (mod 8), corrupt u8 (1: drop the last byte, 2: bad magic),
//                      then count x (sender u8 mod 10, message)
//     3 batch raw      n u16, then n bytes
//     4 begin_ingest   5 mark_dead id u8    6 mark_alive id u8    7 forget id u8
//     8 expire         max_out u8 (mod 6; 5: no output array)
//     9 advance        the receiver's clock by 0.05 s x u8
//    10 lagging        max_age u8 (0.05 s x), window u8 (0.1 s x)
//    11 reset          self id u8, silent timeout u8, max id u8, max peers u8 (as the header)
// Ids are small (0..8, 0 invalid) on a 4-slot table so that the table fills, evicts and refuses.
// After every op: live_count() <= max_peers() <= capacity; for_each_fresh() yields finite, in-range states of
// live peers in increasing id order, never the receiver's own; for_each_known_ever() is sorted;
// each offer is counted exactly once; an accepted message is newer than the slot's watermark or
// a takeover of a stream silent for more than silent_timeout by a recent message (counted), a
// replayed one is neither; ids above max_id are kForeign and never take a slot; expire() forgets
// exactly what it reports and leaves every live peer fresh; each forgetting is logged once.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "ringleader/peers.hpp"
#include "ringleader/wire.hpp"

// -DRL_FUZZ_TRACE: print each op and verdict to stderr (to read what a saved input does).
#ifdef RL_FUZZ_TRACE
#define TRACE(...) std::fprintf(stderr, __VA_ARGS__)
#else
#define TRACE(...) ((void)0)
#endif

namespace {

namespace wire = ringleader::wire;
using rl_fuzz::Script;
using wire::StateMsg;
using wire::Verdict;
constexpr int kCap = 4;
using Table = ringleader::PeerTable<kCap>;

std::uint64_t total_verdicts(const Table& t) {
  std::uint64_t n = t.accepted();
  for (int v = 1; v < static_cast<int>(Verdict::kCount); ++v)
    n += t.verdicts(static_cast<Verdict>(v));
  return n;
}

bool newer(std::uint32_t inc, std::uint32_t seq, const StateMsg& old) {
  return inc > old.incarnation || (inc == old.incarnation && seq > old.seq);
}

int fresh_count(const Table& t, double now) {
  int n = 0, last = -1;
  const int got = t.for_each_fresh(now, [&](const Table::Peer& p) {
    FUZZ_CHECK(p.live && p.has_state);
    FUZZ_CHECK(static_cast<int>(p.id) > last);  // id order, no duplicates
    last = p.id;
    FUZZ_CHECK(p.id != 0 && p.id != t.self_id());
    FUZZ_CHECK(p.state.id == p.id);
    FUZZ_CHECK(rl_fuzz::plausible(p.state));
    FUZZ_CHECK(t.peer(p.id) == &p);
    ++n;
  });
  FUZZ_CHECK(got == n);
  return n;
}

void check_invariants(const Table& t, double now) {
  const int live = t.live_count();
  FUZZ_CHECK(live >= 0 && live <= t.max_peers() && t.max_peers() <= kCap);
  FUZZ_CHECK(fresh_count(t, now) <= live);
  int last = -1, known = 0;
  t.for_each_known_ever([&](const Table::Peer& p) {
    FUZZ_CHECK(static_cast<int>(p.id) > last);
    last = p.id;
    FUZZ_CHECK(!p.live || p.has_state);
    ++known;
  });
  FUZZ_CHECK(known <= t.max_peers());
  t.for_each_known_ever([&](const Table::Peer& p) { FUZZ_CHECK(p.id <= t.max_id()); });
  // The forgettings log: the newest kept ones are in order of time, within the clock so far.
  const std::uint64_t events = t.forget_events();
  const int kept = events < static_cast<std::uint64_t>(Table::kForgetLog)
                       ? static_cast<int>(events) : Table::kForgetLog;
  for (int i = 0; i < kept; ++i) {
    const ringleader::ForgetEvent& e = t.forget_event(i);
    FUZZ_CHECK(e.t <= now && e.id != 0 && e.why < ringleader::Forgotten::kCount);
    FUZZ_CHECK(i == 0 || t.forget_event(i - 1).t <= e.t);
  }
}

int key_from(std::uint8_t k, int id) { return k < 128 ? id : k % 10 - 1; }

double timeout_from(std::uint8_t b) { return b == 255 ? -1.0 : 0.1 * (b + 1); }
int max_id_from(std::uint8_t b) { return b == 0 ? 65535 : (b == 255 ? 0 : b % 9 + 1); }

// reset() with a script's self id, timeout and max id bytes: an invalid timeout or max id is
// refused (1 s, 65535 used).
void reset(Table& t, Script& s) {
  const int self = s.u8() % 9;
  const double timeout = timeout_from(s.u8());
  const int max_id = max_id_from(s.u8());
  const int max_peers = s.u8() % 6;
  FUZZ_CHECK(t.reset(self, timeout, max_id, max_peers) ==
             (timeout > 0.0 && max_id >= 1 && max_peers <= kCap));
  FUZZ_CHECK(t.self_id() == self && t.silent_timeout() == (timeout > 0.0 ? timeout : 1.0));
  FUZZ_CHECK(t.max_id() == (max_id >= 1 ? max_id : 65535));
  FUZZ_CHECK(t.max_peers() == (max_peers >= 1 && max_peers <= kCap ? max_peers : kCap));
  FUZZ_CHECK(t.live_count() == 0 && total_verdicts(t) == 0 && t.forget_events() == 0);
}

// Offer one payload and check the verdict against the slot's watermark before it.
void offer(Table& t, const unsigned char* p, std::size_t n, int key, double now) {
  StateMsg m;
  const Verdict dv = wire::decode(p, n, key, m);
  const Table::Peer* before = dv == Verdict::kAccepted ? t.peer(m.id) : nullptr;
  const bool had = before != nullptr && before->has_state;
  const StateMsg old = had ? before->state : StateMsg();
  const double old_received = had ? before->received : 0.0;
  const std::uint64_t counted = total_verdicts(t), takeovers = t.takeovers();
  const Verdict v = t.offer(p, n, key, now);
  TRACE("t=%.2f offer n=%zu key=%d id=%d inc=%u seq=%u: %s\n", now, n, key,
        dv == Verdict::kAccepted ? m.id : -1, m.incarnation, m.seq, wire::reject_name(v));
  FUZZ_CHECK(total_verdicts(t) == counted + 1);  // counted once
  FUZZ_CHECK(t.last_verdict() == v);
  if (dv != Verdict::kAccepted) {
    FUZZ_CHECK(v == dv);  // the decoder's verdict, unchanged
    return;
  }
  FUZZ_CHECK(v != Verdict::kTruncated && v != Verdict::kOversized && v != Verdict::kMalformed &&
             v != Verdict::kNonfinite && v != Verdict::kSpoofed);
  if (v == Verdict::kSelf) FUZZ_CHECK(m.id == t.self_id());
  FUZZ_CHECK((v == Verdict::kForeign) == (m.id > t.max_id()));
  if (v == Verdict::kForeign) FUZZ_CHECK(t.peer(m.id) == nullptr);
  // The stream it would replace fell silent and this message is recent: a takeover.
  const bool silent = now - old_received > t.silent_timeout() && m.t >= now - t.silent_timeout();
  const bool took_over = t.takeovers() == takeovers + 1;
  FUZZ_CHECK(took_over || t.takeovers() == takeovers);
  if (had && v == Verdict::kAccepted)
    FUZZ_CHECK(newer(m.incarnation, m.seq, old) ? !took_over : (took_over && silent));
  if (had && v == Verdict::kReplayed) FUZZ_CHECK(!newer(m.incarnation, m.seq, old) && !silent);
  if (v != Verdict::kAccepted) FUZZ_CHECK(!took_over);
  if (v == Verdict::kAccepted) {
    const Table::Peer* p2 = t.peer(m.id);
    FUZZ_CHECK(p2 != nullptr && p2->has_state && p2->received == now);
    FUZZ_CHECK(p2->state.seq == m.seq && p2->state.incarnation == m.incarnation);
    if (m.status != wire::kLeaving) FUZZ_CHECK(p2->live);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rl_fuzz::Script s(data, size);
  Table t;
  reset(t, s);
  double now = 0.0;
  unsigned char buf[wire::kBatchHeader + 8 * wire::kBatchRecord + 256];
  for (int step = 0; step < 4096 && !s.done(); ++step) {
    switch (s.u8() % 12) {
      case 0: {
        const StateMsg m = rl_fuzz::read_msg(s, now);
        const int key = key_from(s.u8(), m.id);
        wire::encode(m, buf);
        offer(t, buf, wire::kStateSize, key, now);
        break;
      }
      case 1: {
        const int key = key_from(s.u8(), -1);
        const std::size_t n = s.bytes(buf, s.u8());
        offer(t, buf, n, key, now);
        break;
      }
      case 2: {
        const int count = s.u8() % 8;
        const int corrupt = s.u8() % 3;
        buf[0] = 'R';
        buf[1] = 'B';
        buf[2] = 1;
        buf[3] = 0;
        wire::detail::put16(buf + 4, static_cast<std::uint16_t>(count));
        std::size_t n = wire::kBatchHeader;
        for (int i = 0; i < count; ++i) {
          wire::detail::put16(buf + n, static_cast<std::uint16_t>(s.u8() % 10));
          wire::encode(rl_fuzz::read_msg(s, now), buf + n + 2);
          n += wire::kBatchRecord;
        }
        if (corrupt == 1) --n;
        if (corrupt == 2) buf[0] = 'X';
        const std::uint64_t counted = total_verdicts(t), bad = t.bad_batches();
        const int got = t.ingest_batch(buf, n, now);
        TRACE("t=%.2f batch of %d (corrupt %d): %d, accepted %llu\n", now, count, corrupt, got,
              static_cast<unsigned long long>(t.accepted()));
        FUZZ_CHECK(got == (corrupt ? -1 : count));
        FUZZ_CHECK(t.bad_batches() == bad + (got < 0 ? 1 : 0));
        FUZZ_CHECK(total_verdicts(t) >= counted &&
                   total_verdicts(t) <= counted + static_cast<std::uint64_t>(count));
        break;
      }
      case 3: {
        const std::size_t want = s.u16() % sizeof buf;
        const std::size_t n = s.bytes(buf, want);
        const std::uint64_t counted = total_verdicts(t);
        const int got = t.ingest_batch(buf, n, now);
        TRACE("t=%.2f raw batch n=%zu: %d, accepted %llu\n", now, n, got,
              static_cast<unsigned long long>(t.accepted()));
        FUZZ_CHECK(got == wire::batch_count(buf, n));
        FUZZ_CHECK(total_verdicts(t) <= counted + static_cast<std::uint64_t>(got < 0 ? 0 : got));
        break;
      }
      case 4:
        t.begin_ingest();
        break;
      case 5: {
        const int id = s.u8() % 9;
        const std::uint64_t events = t.forget_events();
        const bool was = t.mark_dead(id, now);
        if (was) FUZZ_CHECK(!t.peer(id)->live);
        FUZZ_CHECK(t.forget_events() == events + (was ? 1 : 0));
        break;
      }
      case 6:
        t.mark_alive(s.u8() % 9);
        break;
      case 7: {
        const int id = s.u8() % 9;
        const Table::Peer* p = t.peer(id);
        const bool was = p != nullptr && p->live;
        const std::uint64_t events = t.forget_events();
        FUZZ_CHECK(t.forget(id, ringleader::Forgotten::kLiveliness, now) == was);
        FUZZ_CHECK(p == nullptr || !p->live);
        FUZZ_CHECK(t.forget_events() == events + (was ? 1 : 0));
        if (was) {
          const int last = static_cast<int>(
              (t.forget_events() < Table::kForgetLog ? t.forget_events() : Table::kForgetLog) - 1);
          FUZZ_CHECK(t.forget_event(last).id == id && t.forget_event(last).t == now);
        }
        break;
      }
      case 8: {
        const int max_out = s.u8() % 6;
        int out[kCap + 1];
        for (int& o : out) o = -7;
        const int live = t.live_count();
        const std::uint64_t events = t.forget_events();
        const int n = t.expire(now, max_out == 5 ? nullptr : out, max_out);
        FUZZ_CHECK(n >= 0 && n <= live);
        // n silent ones, and those whose announced leaving time came
        FUZZ_CHECK(t.forget_events() == events + static_cast<std::uint64_t>(live - t.live_count()));
        FUZZ_CHECK(live - t.live_count() >= n);
        const int written = max_out == 5 ? 0 : (n < max_out ? n : max_out);
        for (int i = 0; i < written; ++i) {
          FUZZ_CHECK(i == 0 || out[i] > out[i - 1]);
          const Table::Peer* p = t.peer(out[i]);
          FUZZ_CHECK(p != nullptr && !p->live);
        }
        for (int i = written; i <= kCap; ++i) FUZZ_CHECK(out[i] == -7);  // no write past max_out
        FUZZ_CHECK(fresh_count(t, now) == t.live_count());  // what is left is fresh
        break;
      }
      case 9:
        now += 0.05 * s.u8();
        break;
      case 10: {
        const double max_age = 0.05 * s.u8(), window = 0.1 * s.u8();
        const int lag = t.lagging(now, max_age, window);
        FUZZ_CHECK(lag >= 0 && lag <= fresh_count(t, now));
        break;
      }
      default:
        reset(t, s);
        break;
    }
    check_invariants(t, now);
    TRACE("  live %d fresh %d\n", t.live_count(), fresh_count(t, now));
  }
  return 0;
}
