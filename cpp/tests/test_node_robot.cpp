// The robot node (node.hpp) with the body and safety parameters (RobotParams): two robots that
// know each other only through their encoded state messages, one tick (20 sub-steps) old, driven
// head-on by their own force programs, keep min_separation apart with the filter and collide
// without it; a unicycle node moves within its limits, says its look-ahead point, and its axle
// centre follows its heading; two unicycle nodes exactly head-on pass each other (the deadlock
// tie-break, each to its right); bad parameters are refused. Float and double.
#include <cmath>
#include <cstdio>

#include "check.hpp"
#include "ringleader/node.hpp"

using namespace ringleader;

namespace {

constexpr double kPeriod = 0.02;

template <class S>
using TestNode = Node<S, 8, 2, 64>;

template <class S>
NodeParams<S> params(int id, double fx, double fy) {
  NodeParams<S> p;
  p.id = id;
  p.controller.mode = DesiredMode::kOwnForce;
  p.controller.own_force.fx = Program<S>::constant(S(fx));
  p.controller.own_force.fy = Program<S>::constant(S(fy));
  p.controller.q = S(0);
  p.controller.max_force = S(100);
  p.model = BodyModel<S>{S(1), S(1), S(1)};
  p.has_leader = false;
  p.dt = S(0.001);
  p.period = kPeriod;
  p.max_id = 10;
  return p;
}

// Run two nodes, exchanging their messages each tick; the least distance of their controlled
// points at the ticks, and the OR of their flags.
template <class S>
double run_pair(TestNode<S>& a, TestNode<S>& b, int ticks, Status& all) {
  unsigned char ma[wire::kMaxStateSize], mb[wire::kMaxStateSize];
  double least = 1e300;
  for (int k = 0; k < ticks; ++k) {
    const double now = k * kPeriod;
    all |= a.tick(now, true, 0.0, ma);
    all |= b.tick(now, true, 0.0, mb);
    CHECK(b.receive(ma, a.message_size(), 1, now + 1e-4) == wire::Verdict::kAccepted);
    CHECK(a.receive(mb, b.message_size(), 2, now + 1e-4) == wire::Verdict::kAccepted);
    least = std::fmin(least, double((a.state().p - b.state().p).norm()));
  }
  return least;
}

template <class S>
void point_nodes_keep_their_distance() {
  for (const double d : {0.0, 0.5}) {
    NodeParams<S> pa = params<S>(1, 8, 0), pb = params<S>(2, -8, 0);
    pa.robot.safety.min_separation = pb.robot.safety.min_separation = S(d);
    TestNode<S> a, b;
    CHECK(a.configure(pa) == kOk);
    CHECK(b.configure(pb) == kOk);
    BodyState<S> sa, sb, lead;
    sa.p = Vec2<S>(S(-2), S(0));
    sb.p = Vec2<S>(S(2), S(0.01));
    a.start(sa, lead, false);
    b.start(sb, lead, false);
    Status all = kOk;
    const double least = run_pair(a, b, 300, all);
    std::printf("point nodes, min_separation %.1f: least distance at the ticks %.5f\n", d, least);
    if (d > 0) {
      CHECK(least >= d * (1 - 1e-2));  // (held knowledge: the peer a tick old, carried forward)
      CHECK((all & kSafetyActive) != 0);
    } else {
      CHECK(least < 0.1);
      CHECK((all & (kSafetyActive | kSafetyInfeasible)) == 0);
    }
  }
}

template <class S>
void unicycle_node_moves_within_its_limits() {
  NodeParams<S> p = params<S>(1, 5, 0);
  p.robot.model = RobotModel::kUnicycle;
  p.robot.unicycle.lookahead = S(0.2);
  p.robot.unicycle.max_speed = S(0.5);
  p.robot.unicycle.max_turn_rate = S(2);
  p.robot.unicycle.wheel_base = S(0.16);
  p.robot.unicycle.max_wheel_speed = S(0.6);
  TestNode<S> n;
  CHECK(n.configure(p) == kOk);
  BodyState<S> lead;
  n.start(Vec2<S>(S(1), S(2)), S(1.5707963), lead, false);  // facing +y, pulled toward +x
  // At the start: at rest, the look-ahead point l ahead of the axle along the heading.
  CHECK_NEAR(n.state().p.x(), 1, 1e-5);
  CHECK_NEAR(n.state().p.y(), 2.2, 1e-5);
  CHECK(n.state().v == Vec2<S>::Zero());
  unsigned char out[wire::kMaxStateSize];
  Status all = kOk;
  double x_prev = 1;
  for (int k = 0; k < 400; ++k) {
    all |= n.tick(k * kPeriod, true, 0.0, out);
    const UnicycleState<S> u = n.loop().unicycle_state();
    CHECK(std::fabs(double(u.v)) <= 0.5 * (1 + 1e-5));
    CHECK(std::fabs(double(u.omega)) <= 2 * (1 + 1e-5));
    CHECK(std::fabs(double(u.v + u.omega * S(0.08))) <= 0.6 * (1 + 1e-5));
    const Vec2<S> la = lookahead_point(u.x, u.y, u.theta, S(0.2));
    CHECK_NEAR(la.x(), n.state().p.x(), 1e-5);
    CHECK_NEAR(la.y(), n.state().p.y(), 1e-5);
    wire::StateMsg m;
    CHECK(wire::decode(out, sizeof out, 1, m) == wire::Verdict::kAccepted);
    x_prev = double(u.x);
  }
  // Its message is v2: the look-ahead point, and the heading and look-ahead distance from which
  // an observer recovers the axle centre (docs/protocol.md, "State message v2").
  {
    CHECK(n.message_size() == wire::kStateSizeV2);
    n.tick(400 * kPeriod, false, 0.0, out);  // (no advance: the message says the state now)
    wire::StateMsg m;
    CHECK(wire::decode(out, wire::kStateSizeV2, 1, m) == wire::Verdict::kAccepted);
    CHECK(m.version == wire::kVersion2 && out[2] == 2);
    const UnicycleState<S> now = n.loop().unicycle_state();
    CHECK_NEAR(m.theta, double(now.theta), 1e-12);
    CHECK_NEAR(m.lookahead, 0.2, 1e-6);
    CHECK_NEAR(m.x - m.lookahead * std::cos(m.theta), double(now.x), 1e-5);
    CHECK_NEAR(m.y - m.lookahead * std::sin(m.theta), double(now.y), 1e-5);
    CHECK(wire::decode(out, wire::kStateSize, 1, m) == wire::Verdict::kTruncated);
    // state_version 1: the same robot says v1 (its peers' fields, for a 112-byte transport)
    NodeParams<S> p1 = n.params();
    p1.state_version = 1;
    TestNode<S> one;
    CHECK(one.configure(p1) == kOk);
    one.start(Vec2<S>(S(1), S(2)), S(1.5707963), lead, false);
    CHECK(one.message_size() == wire::kStateSize);
    unsigned char o1[wire::kMaxStateSize];
    one.tick(0.0, false, 0.0, o1);
    CHECK(wire::decode(o1, wire::kStateSize, 1, m) == wire::Verdict::kAccepted && m.version == 1);
    CHECK_NEAR(m.y, 2.2, 1e-5);  // still the look-ahead point
    p1.state_version = 2;
    CHECK(one.configure(p1) == kInvalidArgument);
  }
  // It turned to +x and drove there at its top speed.
  const UnicycleState<S> u = n.loop().unicycle_state();
  CHECK(std::cos(double(u.theta)) > 0.99);
  CHECK(x_prev > 3.5);
  CHECK_NEAR(u.v, 0.5, 1e-3);
  CHECK((all & kSaturated) != 0);
  // Frozen: stands still.
  n.set_frozen(true);
  CHECK(n.loop().unicycle_state().v == S(0) && n.loop().unicycle_state().omega == S(0));
  const S x = n.loop().unicycle_state().x;
  n.tick(400 * kPeriod, true, 0.0, out);
  CHECK(n.loop().unicycle_state().x == x);
  // reset() goes back to the start pose.
  n.reset();
  CHECK_NEAR(n.loop().unicycle_state().x, 1, 1e-6);
  CHECK_NEAR(n.loop().unicycle_state().theta, 1.5707963, 1e-6);
}

template <class S>
void unicycle_nodes_keep_their_distance() {
  NodeParams<S> pa = params<S>(1, 5, 0), pb = params<S>(2, -5, 0);
  for (NodeParams<S>* p : {&pa, &pb}) {
    p->robot.model = RobotModel::kUnicycle;
    p->robot.unicycle.lookahead = S(0.1);
    p->robot.unicycle.max_speed = S(1);
    p->robot.unicycle.max_turn_rate = S(4);
    p->robot.safety.min_separation = S(0.5);
  }
  TestNode<S> a, b;
  CHECK(a.configure(pa) == kOk);
  CHECK(b.configure(pb) == kOk);
  BodyState<S> lead;
  a.start(Vec2<S>(S(-2), S(0)), S(0), lead, false);
  b.start(Vec2<S>(S(2), S(0.02)), S(3.1415926), lead, false);
  Status all = kOk;
  const double least = run_pair(a, b, 400, all);
  std::printf("unicycle nodes: least look-ahead distance at the ticks %.5f\n", least);
  CHECK(least >= 0.5 * (1 - 1e-2));
  CHECK((all & kSafetyActive) != 0);
}

// Two unicycle nodes exactly head-on (one line, facing each other), each pushed at the other for
// good by its constant own force, knowing the other only through its messages a tick old: the
// barriers alone would hold them min_separation apart for good (the deadlock: test_safety shows
// it without the tie-break); with the tie-break each veers to its right and they pass each other
// within 8 s, the separation kept at every tick.
template <class S>
void unicycle_nodes_pass_head_on() {
  NodeParams<S> pa = params<S>(1, 5, 0), pb = params<S>(2, -5, 0);
  for (NodeParams<S>* p : {&pa, &pb}) {
    p->robot.model = RobotModel::kUnicycle;
    p->robot.unicycle.lookahead = S(0.2);
    p->robot.unicycle.max_speed = S(1);
    p->robot.unicycle.max_turn_rate = S(6);
    p->robot.safety.min_separation = S(0.5);
  }
  TestNode<S> a, b;
  CHECK(a.configure(pa) == kOk);
  CHECK(b.configure(pb) == kOk);
  BodyState<S> lead;
  a.start(Vec2<S>(S(-2), S(0)), S(0), lead, false);
  b.start(Vec2<S>(S(2), S(0)), S(3.14159265358979323846), lead, false);
  Status all = kOk;
  const double least = run_pair(a, b, 400, all);
  const Vec2<S> ea = a.state().p, eb = b.state().p;
  std::printf("unicycle nodes head-on: least look-ahead distance at the ticks %.5f; after 8 s at "
              "(%.2f, %.2f) and (%.2f, %.2f)\n", least, double(ea.x()), double(ea.y()),
              double(eb.x()), double(eb.y()));
  CHECK(least >= 0.5 * (1 - 1e-2));
  CHECK((all & kSafetyActive) != 0);
  CHECK(ea.x() > eb.x() + S(1));  // they passed: each is beyond the other's side
  CHECK(ea.y() < S(0) && eb.y() > S(0));  // each on its own right (a heading +x, b heading -x)
}

template <class S>
void bad_robot_parameters_are_refused() {
  NodeParams<S> p = params<S>(1, 0, 0);
  CHECK(validate(p) == kOk);
  CHECK(!p.robot.safety.enabled());  // off by default: the paper's robot
  p.robot.unicycle.lookahead = S(0);
  CHECK(validate(p) == kInvalidArgument);
  p = params<S>(1, 0, 0);
  p.robot.safety.min_separation = S(-0.1);
  CHECK(validate(p) == kInvalidArgument);
  p = params<S>(1, 0, 0);
  p.robot.model = static_cast<RobotModel>(7);
  CHECK(validate(p) == kInvalidArgument);
  const char* rule = nullptr;
  CHECK(invalid_parameter(p.robot, &rule) != nullptr && rule != nullptr);
  TestNode<S> n;
  CHECK(n.configure(p) == kInvalidArgument);
}

}  // namespace

int main() {
  point_nodes_keep_their_distance<float>();
  point_nodes_keep_their_distance<double>();
  unicycle_node_moves_within_its_limits<float>();
  unicycle_node_moves_within_its_limits<double>();
  unicycle_nodes_keep_their_distance<float>();
  unicycle_nodes_keep_their_distance<double>();
  unicycle_nodes_pass_head_on<float>();
  unicycle_nodes_pass_head_on<double>();
  bad_robot_parameters_are_refused<float>();
  bad_robot_parameters_are_refused<double>();
  TEST_MAIN_END();
}
