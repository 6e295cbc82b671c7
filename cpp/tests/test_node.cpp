// The robot node (node.hpp): what one robot does between the bytes it receives and the force it
// applies, checked against values computed by hand in this file, for float and double.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "check.hpp"
#include "ringleader/node.hpp"

using namespace ringleader;

namespace {

constexpr double kPeriod = 0.02;

template <class S>
NodeParams<S> params(int id) {
  NodeParams<S> p;
  p.id = id;
  p.incarnation = 1;
  p.controller.formation.alpha = S(2);
  p.controller.formation.kr = S(1);
  p.controller.ks = S(1);
  p.controller.q = S(1);
  p.controller.max_force = S(50);
  p.model = BodyModel<S>{S(1), S(1), S(1)};
  p.has_leader = true;
  p.leader.program.fx = Program<S>::constant(S(0));
  p.leader.program.fy = Program<S>::constant(S(0));
  p.dt = S(0.001);
  p.period = kPeriod;
  p.silent_timeout = 0.5;
  p.consensus = 0.5;
  p.bounds.extent = 100;
  p.bounds.max_speed = 10;
  p.bounds.max_charge = 10;
  p.bounds.stamp_tolerance = 0.1;
  p.bounds.leader_tolerance = 1.0;
  p.max_id = 100;
  return p;
}

wire::StateMsg msg(int id, std::uint32_t inc, std::uint32_t seq, double t, double x, double y) {
  wire::StateMsg m;
  m.id = static_cast<std::uint16_t>(id);
  m.incarnation = inc;
  m.seq = seq;
  m.t = t;
  m.x = x;
  m.y = y;
  m.q = 1;
  return m;
}

template <class N>
wire::Verdict send(N& node, const wire::StateMsg& m, double now) {
  unsigned char b[wire::kStateSize];
  wire::encode(m, b);
  return node.receive(b, sizeof b, m.id, now);
}

template <class N>
wire::StateMsg tick(N& node, double now, bool advance = true) {
  unsigned char out[wire::kStateSize];
  node.tick(now, advance, 0.0, out);
  wire::StateMsg m;
  const wire::Verdict v = wire::decode(out, sizeof out, -1, m);
  CHECK(v == wire::Verdict::kAccepted);
  return m;
}

template <class S>
using TestNode = Node<S, 16, 2, 64>;

// A peer's message may influence within bounds, nothing else.
template <class S>
void plausibility_bounds_reject_and_count() {
  TestNode<S> n;
  CHECK(n.configure(params<S>(1)) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  CHECK(send(n, msg(2, 1, 1, 0.0, 1, 1), 0.0) == wire::Verdict::kAccepted);
  CHECK(send(n, msg(3, 1, 1, 0.0, 1e6, 0), 0.0) == wire::Verdict::kImplausible);  // workspace
  auto fast = msg(4, 1, 1, 0.0, 0, 1);
  fast.vx = 11;  // |v| > max_speed
  CHECK(send(n, fast, 0.0) == wire::Verdict::kImplausible);
  auto lead = msg(5, 1, 1, 0.0, 0, 1);
  lead.lx = 1e300;  // the leader copy that crashed every robot of issue 9
  CHECK(send(n, lead, 0.0) == wire::Verdict::kImplausible);
  auto charge = msg(6, 1, 1, 0.0, 0, 1);
  charge.q = 1e6;
  CHECK(send(n, charge, 0.0) == wire::Verdict::kImplausible);
  CHECK(send(n, msg(7, 1, 1, 0.2, 0, 1), 0.0) == wire::Verdict::kFuture);  // 0.2 > 0.1 ahead
  CHECK(send(n, msg(7, 1, 1, 0.05, 0, 1), 0.0) == wire::Verdict::kAccepted);  // within
  CHECK(send(n, msg(101, 1, 1, 0.0, 0, 1), 0.0) == wire::Verdict::kForeign);  // id > max_id
  CHECK(n.table().verdicts(wire::Verdict::kImplausible) == 4);
  CHECK(n.table().verdicts(wire::Verdict::kFuture) == 1);
  CHECK(n.table().verdicts(wire::Verdict::kForeign) == 1);
  CHECK(n.table().live_count() == 2);
  unsigned char out[wire::kStateSize];
  const Status st = n.tick(0.0, true, 0.0, out);
  CHECK((st & kPeerRejected) != 0);
  CHECK((n.tick(kPeriod, true, 0.0, out) & kPeerRejected) == 0);  // nothing new rejected
  CHECK(std::isfinite(double(n.force().x())) && std::isfinite(double(n.force().y())));
}

// The median rule: ours counted as zero, a copy beyond leader_tolerance left out.
template <class S>
void agreement_moves_by_the_gain_times_the_median() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(1);
  p.leader.fixed = false;
  CHECK(n.configure(p) == kOk);
  BodyState<S> l0{Vec2<S>(S(0), S(0)), Vec2<S>::Zero()};
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, l0, false);
  tick(n, 0.0, false);  // our copy at tick 0 recorded: (0, 0, 0, 0)
  // Three peers' copies stamped at tick 0: x differences 0.3, 0.1, 0.9 (0.9: within 1.0);
  // a fourth at 5.0 (beyond the tolerance: left out).
  const double dx[4] = {0.3, 0.1, 0.9, 5.0};
  for (int k = 0; k < 4; ++k) {
    auto m = msg(2 + k, 1, 1, 0.0, 2.0 * std::cos(k + 1.0), 2.0 * std::sin(k + 1.0));
    m.lx = dx[k];
    CHECK(send(n, m, 0.001) == wire::Verdict::kAccepted);
  }
  // Our copy has not moved (no advance, zero programme); the tick at t = 0 again compares.
  const wire::StateMsg said = tick(n, 0.0, false);
  // median of {0 (ours), 0.3, 0.1, 0.9} = (0.1 + 0.3) / 2 = 0.2; times the gain 0.5: 0.1.
  CHECK_NEAR(said.lx, 0.1, 1e-6);
  CHECK_NEAR(said.ly, 0.0, 1e-12);
  CHECK(n.stats().leader_outliers == 1);
  CHECK(n.stats().leader_updates == 1);
}

// A minority of peers that always claim our copy + 0.9 (within tolerance) cannot drag the copy.
template <class S>
void a_minority_cannot_drag_the_leader() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(1);
  CHECK(n.configure(p) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  std::uint32_t seq = 0;
  for (int k = 0; k < 500; ++k) {  // 10 s of mission time
    const double t = k * kPeriod;
    ++seq;
    const double lx = double(n.leader().p.x());
    for (int id = 2; id <= 4; ++id) {  // honest: the same copy as ours (the same computation)
      auto m = msg(id, 1, seq, t, 2.0 * std::cos(id), 2.0 * std::sin(id));
      m.lx = lx;
      send(n, m, t);
    }
    auto bad = msg(9, 1, seq, t, 0, -2);  // hostile: ours + 0.9, every tick
    bad.lx = lx + 0.9;
    send(n, bad, t);
    tick(n, t);
  }
  // Without the median rule (the old mean of {0, 0, 0, 0, 0.9} x 0.5 = 0.09 per tick) the copy
  // would have moved 45 units; with it, not at all.
  CHECK_NEAR(n.leader().p.x(), 0.0, 1e-9);
}

// Identity: a forged newer incarnation deafens receivers only while it goes on and for at most
// silent_timeout after (docs/protocol.md, "Identity").
template <class S>
void a_forged_incarnation_loses_its_claim_when_it_falls_silent() {
  TestNode<S> n;
  CHECK(n.configure(params<S>(1)) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  std::uint32_t seq = 0;
  double t = 0;
  for (; t < 1.0; t += kPeriod) CHECK(send(n, msg(3, 7, ++seq, t, 1, 1), t) == wire::Verdict::kAccepted);
  // The forger: robot 3, incarnation 0xFFFFFFFF, for 1 s; the real robot goes on meanwhile and
  // is not heard (its incarnation is older).
  std::uint32_t fseq = 0;
  for (; t < 2.0; t += kPeriod) {
    CHECK(send(n, msg(3, 0xFFFFFFFFu, ++fseq, t, -1, -1), t) == wire::Verdict::kAccepted);
    CHECK(send(n, msg(3, 7, ++seq, t, 1, 1), t) == wire::Verdict::kReplayed);
  }
  // It stops; the real robot's messages are taken again within silent_timeout (0.5 s).
  double back = -1;
  for (; t < 3.0; t += kPeriod) {
    const wire::Verdict v = send(n, msg(3, 7, ++seq, t, 1, 1), t);
    if (v == wire::Verdict::kAccepted && back < 0) back = t;
  }
  CHECK(back > 2.0 && back <= 2.0 + 0.5 + 2 * kPeriod);
  CHECK(n.table().takeovers() == 1);
  CHECK(n.table().peer(3)->state.incarnation == 7u);
  // An old recording replayed after a silence is still a replay (its stamps are old).
  CHECK(send(n, msg(3, 7, 1, 0.5, 1, 1), 4.0) == wire::Verdict::kReplayed);
}

// Joining: hold still, say 'joining', adopt the median of the copies heard (carried forward).
template <class S>
void a_joining_robot_adopts_the_median_copy_and_holds_still_until_then() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(5);
  CHECK(n.configure(p) == kOk);
  const BodyState<S> self{Vec2<S>(S(3), S(0)), Vec2<S>::Zero()};
  n.start(self, BodyState<S>{}, true);
  wire::StateMsg said = tick(n, 1.0);
  CHECK(said.status == wire::kJoining);
  CHECK(n.awaiting_leader());
  CHECK(n.state().p.x() == self.p.x() && n.state().p.y() == self.p.y());  // held still
  // Copies stamped at 1.0 with velocity (1, 0): at 1.02 carried to x + 0.02.
  const double lx[3] = {10.0, 10.5, 30.0};
  for (int k = 0; k < 3; ++k) {
    auto m = msg(1 + k, 1, 1, 1.0, 2.0 * std::cos(k), 2.0 * std::sin(k));
    m.lx = lx[k];
    m.lvx = 1.0;
    CHECK(send(n, m, 1.01) == wire::Verdict::kAccepted);
  }
  said = tick(n, 1.02);
  CHECK(!n.awaiting_leader());
  CHECK(said.status == wire::kActive);
  CHECK_NEAR(said.lx, 10.5 + 0.02, 1e-5);  // the median, not the mean 16.83
  CHECK_NEAR(said.lvx, 1.0, 1e-6);
  // A peer whose stamp is old (1000 s ago, copy moving at 5: carried 5000 units) or absurd is
  // left out of the adoption (found by fuzz_node): the median of the rest.
  TestNode<S> j2;
  CHECK(j2.configure(p) == kOk);
  j2.start(self, BodyState<S>{}, true);
  tick(j2, 1000.0);
  auto old_stamp = msg(2, 1, 1, 0.0, 0, 2);
  old_stamp.lx = 10.0;
  old_stamp.lvx = 5.0;
  CHECK(send(j2, old_stamp, 1000.0) == wire::Verdict::kAccepted);  // (its state is plausible)
  auto ok = msg(3, 1, 1, 1000.0, 0, -2);
  ok.lx = 12.0;
  CHECK(send(j2, ok, 1000.0) == wire::Verdict::kAccepted);
  said = tick(j2, 1000.02);
  CHECK(!j2.awaiting_leader());
  CHECK_NEAR(said.lx, 12.0, 1e-5);
  // Nobody to hear: after silent_timeout it keeps its own copy and moves.
  TestNode<S> alone;
  CHECK(alone.configure(p) == kOk);
  alone.start(self, BodyState<S>{}, true);
  tick(alone, 0.0);
  tick(alone, 0.4);
  CHECK(alone.awaiting_leader());
  tick(alone, 0.6);
  CHECK(!alone.awaiting_leader());
}

// Leaving: a peer that says 'leaving' is forgotten at once; our own 'leaving' is said.
template <class S>
void leaving_peers_are_forgotten_and_we_can_leave() {
  TestNode<S> n;
  CHECK(n.configure(params<S>(1)) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  CHECK(send(n, msg(2, 1, 1, 0.0, 0, 2), 0.0) == wire::Verdict::kAccepted);
  CHECK(n.table().live_count() == 1);
  auto bye = msg(2, 1, 2, 0.0, 0, 2);
  bye.status = wire::kLeaving;
  CHECK(send(n, bye, 0.0) == wire::Verdict::kAccepted);
  CHECK(n.table().live_count() == 0);
  CHECK(n.table().forget_events() == 1);
  CHECK(n.table().forget_event(0).id == 2 && n.table().forget_event(0).why == Forgotten::kLeaving);
  n.leave();
  CHECK(tick(n, 0.02).status == wire::kLeaving);
}

// The IV-B feedback: with one neighbour held at a known place and the robot inside an
// obstacle's active region, the leader copy's first sub-step is the ZOH step of
//   f_v = f_des + kp (1 - exp(-tau r_m)) (p_mean - p_v),
// with p_mean the mean of the robot (fresh) and the neighbour (held), r_m the least r_k.
template <class S>
void the_leader_feedback_uses_the_team_as_the_robot_knows_it() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(1);
  p.leader.kp = S(2);
  p.controller.avoidance.tau = S(4);
  p.controller.avoidance.ra = S(1);
  p.period = 0.001;  // one sub-step per tick
  CHECK(n.configure(p) == kOk);
  const Obstacle<S> ob = Obstacle<S>::from_rectangle(Vec2<S>(S(3), S(0)), Vec2<S>(S(0.5), S(0.5)));
  CHECK(n.set_obstacles(&ob, 1) == kOk);
  const BodyState<S> self{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()};
  n.start(self, BodyState<S>{}, false);
  // The neighbour (active) at (0, 2) with r_min 0.9; our own r_k at (2, 0):
  // A^2 = B^2 = 1 / (2 * 0.25) = 2, so r_k = sqrt(2 * 1 - 1) = 1 <= ra (inside the region).
  auto m = msg(2, 1, 1, 0.0, 0, 2);
  m.r_min = 0.9;
  CHECK(send(n, m, 0.0) == wire::Verdict::kAccepted);
  tick(n, 0.0);
  const double r_m = 0.9;
  const double gain = 2.0 * (1.0 - std::exp(-4.0 * r_m));
  const double fx = gain * ((2.0 + 0.0) / 2.0 - 0.0), fy = gain * ((0.0 + 2.0) / 2.0 - 0.0);
  // ZOH of M v' + B v = f - kd v from rest over h (M = B = kd = 1): v = f (1 - e^{-2h}) / 2,
  // x = f (h - (1 - e^{-2h}) / 2) / 2.
  const double h = 0.001, e = std::exp(-2.0 * h);
  CHECK_NEAR(n.leader().v.x(), fx * (1 - e) / 2, 1e-6);
  CHECK_NEAR(n.leader().v.y(), fy * (1 - e) / 2, 1e-6);
  CHECK_NEAR(n.leader().p.x(), fx * (h - (1 - e) / 2) / 2, 1e-9);
  // A frozen neighbour is not in the mean (only we are): the x pull doubles, y vanishes.
  TestNode<S> f;
  CHECK(f.configure(p) == kOk);
  CHECK(f.set_obstacles(&ob, 1) == kOk);
  f.start(self, BodyState<S>{}, false);
  m.status = wire::kFrozen;
  CHECK(send(f, m, 0.0) == wire::Verdict::kAccepted);
  tick(f, 0.0);
  const double gain1 = 2.0 * (1.0 - std::exp(-4.0 * 1.0));  // r_m = ours, 1
  CHECK_NEAR(f.leader().v.x(), gain1 * 2.0 * (1 - e) / 2, 1e-6);
  CHECK_NEAR(f.leader().v.y(), 0.0, 1e-9);
  // An own-force peer (listed as outside the formation) is left out as well.
  TestNode<S> o;
  NodeParams<S> po = p;
  po.outside[0] = 2;
  po.n_outside = 1;
  CHECK(o.configure(po) == kOk);
  CHECK(o.set_obstacles(&ob, 1) == kOk);
  o.start(self, BodyState<S>{}, false);
  m.status = wire::kActive;
  CHECK(send(o, m, 0.0) == wire::Verdict::kAccepted);
  tick(o, 0.0);
  CHECK_NEAR(o.leader().v.y(), 0.0, 1e-9);
}

// Garbage never reaches the force; memory is fixed; every message said decodes.
template <class S>
void garbage_and_floods_leave_the_force_finite() {
  TestNode<S> n;
  CHECK(n.configure(params<S>(1)) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  unsigned char b[wire::kStateSize + 8];
  std::uint32_t x = 12345;
  for (int k = 0; k < 20000; ++k) {
    for (auto& c : b) {
      x = x * 1664525u + 1013904223u;
      c = static_cast<unsigned char>(x >> 24);
    }
    if (k % 2) {  // valid header, random body: often decodes, must be bounded
      b[0] = 'R';
      b[1] = 'L';
      b[2] = 1;
      b[3] = 0;
      b[6] = b[7] = 0;
      b[4] = static_cast<unsigned char>(1 + k % 200);
      b[5] = 0;
    }
    n.receive(b, k % 3 ? wire::kStateSize : (k % 7), b[4], k * 1e-4);
    if (k % 50 == 0) {
      const wire::StateMsg said = tick(n, k * 1e-4);
      CHECK(std::isfinite(said.x) && std::isfinite(said.lx));
      CHECK(std::isfinite(double(n.force().x())) && std::isfinite(double(n.force().y())));
      CHECK(double(n.force().norm()) <= 50.0 * (1 + 1e-6));
    }
  }
  CHECK(n.table().live_count() <= 16);
}

// max_peers: a flood of distinct ids fills at most that many slots and evicts no live peer.
template <class S>
void a_flood_of_ids_is_capped_by_max_peers() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(1);
  p.max_peers = 4;
  CHECK(n.configure(p) == kOk);
  n.start(BodyState<S>{Vec2<S>(S(2), S(0)), Vec2<S>::Zero()}, BodyState<S>{}, false);
  int accepted = 0, capacity = 0;
  for (int id = 2; id <= 100; ++id) {
    const wire::Verdict v = send(n, msg(id, 1, 1, 0.0, 0.1 * id, 1), 0.0);
    accepted += v == wire::Verdict::kAccepted;
    capacity += v == wire::Verdict::kCapacity;
  }
  CHECK(accepted == 4);
  CHECK(capacity == 95);
  CHECK(n.table().live_count() == 4);
  CHECK(n.table().peer(2) != nullptr && n.table().peer(2)->live);  // the first four stay
}

template <class S>
void configure_rejects_bad_parameters_and_changes_nothing() {
  TestNode<S> n;
  NodeParams<S> p = params<S>(1);
  CHECK(n.configure(p) == kOk);
  NodeParams<S> bad = p;
  bad.id = 0;
  CHECK(n.configure(bad) == kInvalidArgument);
  bad = p;
  bad.silent_timeout = std::numeric_limits<double>::infinity();
  CHECK(n.configure(bad) == kInvalidArgument);
  bad = p;
  bad.bounds.extent = std::numeric_limits<double>::quiet_NaN();
  CHECK(n.configure(bad) == kInvalidArgument);
  bad = p;
  bad.consensus = 2;
  CHECK(n.configure(bad) == kInvalidArgument);
  bad = p;
  bad.controller.formation.alpha = S(-1);
  CHECK(n.configure(bad) == kInvalidArgument);
  CHECK(n.params().id == 1);
}

template <class S>
void run() {
  plausibility_bounds_reject_and_count<S>();
  agreement_moves_by_the_gain_times_the_median<S>();
  a_minority_cannot_drag_the_leader<S>();
  a_forged_incarnation_loses_its_claim_when_it_falls_silent<S>();
  a_joining_robot_adopts_the_median_copy_and_holds_still_until_then<S>();
  leaving_peers_are_forgotten_and_we_can_leave<S>();
  the_leader_feedback_uses_the_team_as_the_robot_knows_it<S>();
  garbage_and_floods_leave_the_force_finite<S>();
  a_flood_of_ids_is_capped_by_max_peers<S>();
  configure_rejects_bad_parameters_and_changes_nothing<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
