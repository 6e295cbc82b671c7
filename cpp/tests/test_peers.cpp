// wire.hpp, peers.hpp, agreement.hpp: the state message v1, what a robot knows of the others, and
// the agreement among leader copies. Behaviour a robot relies on: a message survives the wire
// bit for bit; garbage, NaN, spoofed ids and replays are refused and counted; a restart replaces
// the old incarnation; a forgotten peer's in-flight messages do not bring a ghost back; a relay
// batch is taken in whole, own records and a second relay's copies skipped; identical leader
// copies disagree by exactly zero.
#include <cstring>
#include <limits>

#include "check.hpp"
#include "ringleader/agreement.hpp"
#include "ringleader/peers.hpp"
#include "ringleader/wire.hpp"

using namespace ringleader;
using wire::StateMsg;
using wire::Verdict;

namespace {

StateMsg msg(int id, unsigned inc, unsigned seq, double t, double x = 1.0) {
  StateMsg m;
  m.id = static_cast<std::uint16_t>(id);
  m.incarnation = inc;
  m.seq = seq;
  m.t = t;
  m.x = x;
  m.y = -2.0;
  m.q = 10.0;
  m.lx = 0.5;
  return m;
}

struct Buf {
  unsigned char b[wire::kStateSize];
};
Buf enc(const StateMsg& m) {
  Buf b;
  wire::encode(m, b.b);
  return b;
}

void a_message_survives_the_wire_bit_for_bit() {
  StateMsg m = msg(7, 3, 41, 1.25, -3.5);
  m.status = wire::kFrozen;
  m.vx = 1e-300;
  m.wall = 1.7e9;
  Buf b = enc(m);
  CHECK(b.b[0] == 'R' && b.b[1] == 'L' && b.b[2] == 1 && b.b[3] == wire::kFrozen);
  CHECK(b.b[4] == 7 && b.b[5] == 0);  // little-endian id
  StateMsg out;
  CHECK(wire::decode(b.b, sizeof b.b, 7, out) == Verdict::kAccepted);
  CHECK(out.id == 7 && out.incarnation == 3 && out.seq == 41 && out.status == wire::kFrozen);
  CHECK(out.t == 1.25 && out.x == -3.5 && out.vx == 1e-300 && out.wall == 1.7e9);
  CHECK(out.r_min == std::numeric_limits<double>::infinity());  // +inf: no obstacle, allowed
}

void garbage_nan_and_spoofed_ids_are_refused() {
  Buf b = enc(msg(2, 1, 1, 0.0));
  StateMsg out;
  CHECK(wire::decode(b.b, 50, 2, out) == Verdict::kTruncated);
  unsigned char big[200] = {};
  std::memcpy(big, b.b, sizeof b.b);
  CHECK(wire::decode(big, sizeof big, 2, out) == Verdict::kOversized);
  CHECK(wire::decode(b.b, sizeof b.b, 3, out) == Verdict::kSpoofed);
  CHECK(wire::decode(b.b, sizeof b.b, -1, out) == Verdict::kAccepted);  // no key check
  Buf bad = b;
  bad.b[0] = 'X';
  CHECK(wire::decode(bad.b, sizeof bad.b, 2, out) == Verdict::kMalformed);
  bad = b;
  bad.b[3] = 9;  // status
  CHECK(wire::decode(bad.b, sizeof bad.b, 2, out) == Verdict::kMalformed);
  StateMsg n = msg(2, 1, 1, 0.0);
  n.y = std::numeric_limits<double>::quiet_NaN();
  Buf nb = enc(n);
  CHECK(wire::decode(nb.b, sizeof nb.b, 2, out) == Verdict::kNonfinite);
  n = msg(2, 1, 1, 0.0);
  n.q = -1.0;
  nb = enc(n);
  CHECK(wire::decode(nb.b, sizeof nb.b, 2, out) == Verdict::kMalformed);
  CHECK(wire::decode(nullptr, wire::kStateSize, 2, out) == Verdict::kMalformed);
}

void duplicates_and_older_messages_are_never_used_twice_or_backwards() {
  PeerTable<8> t(1, 1.0);
  CHECK(t.accept(msg(2, 1, 5, 0.0, 5.0), 0.0) == Verdict::kAccepted);
  CHECK(t.accept(msg(2, 1, 5, 0.0, 9.0), 0.01) == Verdict::kReplayed);
  CHECK(t.accept(msg(2, 1, 3, 0.0, 3.0), 0.02) == Verdict::kReplayed);
  CHECK(t.peer(2)->state.x == 5.0 && t.peer(2)->received == 0.0);
  CHECK(t.accept(msg(1, 1, 1, 0.0), 0.0) == Verdict::kSelf);
  CHECK(t.verdicts(Verdict::kReplayed) == 2 && t.verdicts(Verdict::kSelf) == 1);
  // a restart (newer incarnation) replaces the peer, even with a lower seq
  CHECK(t.accept(msg(2, 2, 1, 0.1, 7.0), 0.1) == Verdict::kAccepted);
  CHECK(t.peer(2)->state.x == 7.0 && t.peer(2)->restarts == 1);
  CHECK(t.accept(msg(2, 1, 99, 0.1), 0.1) == Verdict::kReplayed);  // the old process, late
}

void a_forgotten_peer_in_flight_messages_bring_no_ghost_back() {
  PeerTable<8> t(1, 1.0);
  t.accept(msg(3, 1, 1, 1.0), 1.0);
  CHECK(t.mark_dead(3, 2.0) && t.live_count() == 0);
  CHECK(t.accept(msg(3, 1, 2, 1.98), 2.05) == Verdict::kDead);  // said before the notice
  CHECK(t.live_count() == 0);
  CHECK(t.accept(msg(3, 1, 3, 2.5), 2.5) == Verdict::kAccepted);  // said after: it is back
  CHECK(t.live_count() == 1);
  t.mark_dead(3, 3.0);
  t.mark_alive(3);  // a new token lifts the rule
  CHECK(t.accept(msg(3, 1, 4, 2.9), 3.1) == Verdict::kAccepted);
}

void silent_peers_expire_and_leaving_ones_go_at_once() {
  PeerTable<8> t(1, 1.0);
  t.accept(msg(2, 1, 1, 0.0), 0.0);
  t.accept(msg(3, 1, 1, 0.0), 0.5);
  StateMsg bye = msg(4, 1, 1, 0.0);
  t.accept(bye, 0.5);
  bye.seq = 2;
  bye.status = wire::kLeaving;
  CHECK(t.accept(bye, 0.6) == Verdict::kAccepted);
  CHECK(t.live_count() == 2 && t.forgotten(Forgotten::kLeaving) == 1);
  int fresh = t.for_each_fresh(1.2, [](const PeerTable<8>::Peer&) {});
  CHECK(fresh == 1);  // 2 is silent for more than 1 s at 1.2
  int out[8];
  CHECK(t.expire(1.2, out, 8) == 1 && out[0] == 2 && t.live_count() == 1);
}

void a_peer_leaving_ahead_of_our_clock_is_forgotten_when_we_get_there() {
  PeerTable<8> t(1, 1.0);
  t.accept(msg(2, 1, 1, 13.9), 13.9);
  StateMsg bye = msg(2, 1, 2, 14.0);  // it finished its mission; we are 3 ticks behind
  bye.status = wire::kLeaving;
  CHECK(t.accept(bye, 13.94) == Verdict::kAccepted);
  CHECK(t.mark_dead(2, 13.94) == false);  // its token went too: expected, not yet
  CHECK(t.for_each_fresh(13.96, [](const PeerTable<8>::Peer& p) { CHECK(p.state.status == wire::kActive); }) == 1);
  int out[8];
  CHECK(t.expire(13.98, out, 8) == 0 && t.live_count() == 1);
  CHECK(t.expire(14.0, out, 8) == 0 && t.live_count() == 0);  // forgotten as leaving, not silent
  CHECK(t.forgotten(Forgotten::kLeaving) == 1 && t.forgotten(Forgotten::kExpired) == 0);
  CHECK(t.accept(bye, 14.1) == Verdict::kReplayed);  // a late copy brings no ghost back
}

void a_full_table_reuses_the_longest_forgotten_slot_never_a_live_one() {
  PeerTable<2> t(1, 1.0);
  t.accept(msg(2, 1, 1, 0.0), 0.0);
  t.accept(msg(3, 1, 1, 0.0), 0.1);
  CHECK(t.accept(msg(4, 1, 1, 0.0), 0.2) == Verdict::kCapacity);
  t.forget(2);
  CHECK(t.accept(msg(4, 1, 1, 0.0), 0.3) == Verdict::kAccepted);
  CHECK(t.peer(2) == nullptr && t.peer(3) != nullptr && t.peer(4) != nullptr);
  // ids stay in order for the tick's view
  int last = 0;
  bool sorted = true;
  t.for_each_fresh(0.3, [&](const PeerTable<2>::Peer& p) {
    sorted = sorted && p.id > last;
    last = p.id;
  });
  CHECK(sorted);
}

void a_relay_batch_is_taken_in_whole_without_own_records_or_second_copies() {
  unsigned char batch[wire::kBatchHeader + 3 * wire::kBatchRecord];
  batch[0] = 'R';
  batch[1] = 'B';
  batch[2] = 1;
  batch[3] = 0;
  wire::detail::put16(batch + 4, 3);
  const int ids[3] = {1, 2, 5};
  for (int i = 0; i < 3; ++i) {
    unsigned char* r = batch + wire::kBatchHeader + static_cast<std::size_t>(i) * wire::kBatchRecord;
    wire::detail::put16(r, static_cast<std::uint16_t>(ids[i]));
    wire::encode(msg(ids[i], 1, 1, 0.0), r + 2);
  }
  PeerTable<8> t(1, 1.0);
  t.begin_ingest();
  CHECK(t.ingest_batch(batch, sizeof batch, 0.02) == 3);
  CHECK(t.ingest_batch(batch, sizeof batch, 0.02) == 3);  // the second relay's copy
  CHECK(t.live_count() == 2 && t.verdicts(Verdict::kSelf) == 0);
  CHECK(t.relay_duplicates() == 2 && t.verdicts(Verdict::kReplayed) == 0);
  CHECK(t.peer(2)->batch_arrived == 1 && t.peer(5)->batch_arrived == 1);
  t.begin_ingest();  // next tick: the same records again are replays
  t.ingest_batch(batch, sizeof batch, 0.04);
  CHECK(t.verdicts(Verdict::kReplayed) == 2);
  CHECK(t.ingest_batch(batch, sizeof batch - 1, 0.04) == -1 && t.bad_batches() == 1);
  batch[wire::kBatchHeader + 2 + 20] ^= 0xFF;  // corrupt record 0's payload (skipped: own id)
  batch[wire::kBatchHeader + wire::kBatchRecord + 2] = 'Z';  // record 1 (id 2): bad magic
  t.begin_ingest();
  CHECK(t.ingest_batch(batch, sizeof batch, 0.06) == 3);
  CHECK(t.verdicts(Verdict::kMalformed) == 1);
}

void identical_leader_copies_disagree_by_exactly_zero() {
  PeerTable<8> t(1, 1.0);
  LeaderHistory<16> h;
  h.reset(10);
  const double period = 0.02;
  const double ours[4] = {0.5, 0.0, 0.0, 0.0};
  h.record(4, ours);  // our copy at tick 4 (t = 0.08)
  t.accept(msg(2, 1, 1, 0.08), 0.09);  // its copy at tick 4: lx = 0.5, like ours
  double d[4];
  const double lead_now[4] = {0.7, 0.0, 0.0, 0.0};
  CHECK(leader_disagreement(t, 0.1, period, h, lead_now, d) == 1);
  CHECK(d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0 && d[3] == 0.0);
  StateMsg m = msg(3, 1, 1, 0.08);
  m.lx = 0.6;
  t.accept(m, 0.09);
  CHECK(leader_disagreement(t, 0.1, period, h, lead_now, d) == 2);
  CHECK_NEAR(d[0], 0.1, 1e-15);
  // a copy older than the history: carried forward along its velocity, compared with ours now
  StateMsg old = msg(4, 1, 1, -10.0);
  old.lx = 0.2;
  old.lvx = 0.05;
  t.accept(old, 0.09);
  CHECK(leader_disagreement(t, 0.1, period, h, lead_now, d) == 3);
  CHECK_NEAR(d[0], 0.1 + (0.2 + 0.05 * 10.1) - 0.7, 1e-12);
  // frozen and joining peers' copies are left out
  StateMsg fr = msg(5, 1, 1, 0.08);
  fr.status = wire::kJoining;
  fr.lx = 100.0;
  t.accept(fr, 0.09);
  CHECK(leader_disagreement(t, 0.1, period, h, lead_now, d) == 3);
}

void only_peers_behind_but_keeping_up_count_as_lagging() {
  PeerTable<8> t(1, 1.0);
  const double P = 0.02;
  t.accept(msg(2, 1, 1, 10 * P), 10 * P);  // at our tick 10: one tick behind at tick 11
  t.accept(msg(3, 1, 1, 7 * P), 7 * P);    // four ticks behind at tick 11
  t.accept(msg(4, 1, 1, 2 * P), 2 * P);    // nine behind: hung or gone, not waited for
  t.accept(msg(5, 1, 1, 12 * P), 11 * P);  // stamped ahead of us: not behind
  const double max_age = 2.5 * P, window = 5.5 * P;
  CHECK(t.lagging(11 * P, max_age, window) == 1);  // robot 3 only
  t.accept(msg(3, 1, 2, 9 * P), 11 * P);   // its next state comes: two ticks behind, in bounds
  CHECK(t.lagging(11 * P, max_age, window) == 0);
  CHECK(t.lagging(13 * P, max_age, window) == 2);  // two ticks later: robots 2 and 3
  CHECK(t.mark_dead(3, 13 * P) && t.lagging(13 * P, max_age, window) == 1);  // a dead one: no
}

void the_last_verdict_is_the_last_message_s_accepted_or_not() {
  PeerTable<8> t(1, 1.0);
  Buf b = enc(msg(2, 1, 1, 0.0));
  CHECK(t.offer(b.b, sizeof b.b, 2, 0.0) == Verdict::kAccepted && t.last_verdict() == Verdict::kAccepted);
  CHECK(t.offer(b.b, sizeof b.b, 2, 0.0) == Verdict::kReplayed && t.last_verdict() == Verdict::kReplayed);
  b = enc(msg(2, 1, 2, 0.0));
  CHECK(t.offer(b.b, sizeof b.b, 2, 0.0) == Verdict::kAccepted);
  CHECK(t.last_verdict() == Verdict::kAccepted);  // not the replay before it
  CHECK(t.accept(msg(2, 1, 2, 0.0), 0.0) == Verdict::kReplayed && t.last_verdict() == Verdict::kReplayed);
  CHECK(t.accept(msg(3, 1, 1, 0.0), 0.0) == Verdict::kAccepted && t.last_verdict() == Verdict::kAccepted);
}

}  // namespace

int main() {
  a_message_survives_the_wire_bit_for_bit();
  garbage_nan_and_spoofed_ids_are_refused();
  duplicates_and_older_messages_are_never_used_twice_or_backwards();
  a_forgotten_peer_in_flight_messages_bring_no_ghost_back();
  silent_peers_expire_and_leaving_ones_go_at_once();
  a_peer_leaving_ahead_of_our_clock_is_forgotten_when_we_get_there();
  a_full_table_reuses_the_longest_forgotten_slot_never_a_live_one();
  a_relay_batch_is_taken_in_whole_without_own_records_or_second_copies();
  identical_leader_copies_disagree_by_exactly_zero();
  only_peers_behind_but_keeping_up_count_as_lagging();
  the_last_verdict_is_the_last_message_s_accepted_or_not();
  TEST_MAIN_END();
}
