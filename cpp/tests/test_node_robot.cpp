// The robot node (node.hpp) with the body and safety parameters (RobotParams): two robots that
// know each other only through their encoded state messages, one tick (20 sub-steps) old, driven
// head-on by their own force programs, keep min_separation apart with the filter and collide
// without it; a unicycle node moves within its limits, says its look-ahead point, and its axle
// centre follows its heading; bad parameters are refused. Float and double.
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
  unsigned char ma[wire::kStateSize], mb[wire::kStateSize];
  double least = 1e300;
  for (int k = 0; k < ticks; ++k) {
    const double now = k * kPeriod;
    all |= a.tick(now, true, 0.0, ma);
    all |= b.tick(now, true, 0.0, mb);
    CHECK(b.receive(ma, sizeof ma, 1, now + 1e-4) == wire::Verdict::kAccepted);
    CHECK(a.receive(mb, sizeof mb, 2, now + 1e-4) == wire::Verdict::kAccepted);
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
  unsigned char out[wire::kStateSize];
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
  bad_robot_parameters_are_refused<float>();
  bad_robot_parameters_are_refused<double>();
  TEST_MAIN_END();
}
