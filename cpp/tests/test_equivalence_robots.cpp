// Equivalence of the two runtimes for robots as teams have them (issue 13; docs/design.md,
// "Unicycle robots and the safety filter", "Where it runs"): N robot nodes (node.hpp) exchanging
// their encoded state messages (v1 for point masses, v2 for unicycles) over an ideal in-memory
// bus, period = dt, against the centralized stepper with held knowledge, in Scenario 3 with
//   - point masses and the safety filter (min_separation 0.5),
//   - unicycles (look-ahead 0.2, speed <= 4, turn rate <= 6) with the filter and a margin 0.3,
//   - unicycles past a hexagon (a convex polygon obstacle: its minimum-area ellipse).
// Each robot's filter sees its peers' states said at the last tick but one, carried forward along
// their velocity, in both runtimes; so the stepper and the nodes run one model and must agree to
// rounding. The stepper with fresh knowledge is checked to differ, so the tolerance says
// something; the filter is checked to have acted and kept its pairs apart.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "check.hpp"
#include "ringleader/node.hpp"
#include "ringleader/stepper.hpp"

using namespace ringleader;

namespace {

using S = double;
constexpr S kDt = 1e-3;
using RobotNode = Node<S, 8, 4>;

struct World {
  const char* name;
  ControllerParams<S> robot;
  LeaderParams<S> leader;
  RobotParams<S> body;
  std::vector<Vec2<S>> start;
  std::vector<S> heading;
  std::vector<Vec2<S>> polygon;  // empty: Scenario 3's rectangle
};

World scenario3(const char* name) {
  World w;
  w.name = name;
  w.robot.formation.alpha = 3;
  w.robot.formation.kr = 10;
  w.robot.ks = 100;
  w.robot.q = 10;
  w.robot.max_force = 20;
  w.robot.avoidance.ra = 1;
  w.robot.avoidance.tau = 4;
  w.leader.program.fx = Program<S>::constant(8);
  w.leader.program.fy = Program<S>::constant(8);
  w.leader.kp = 10;
  w.start = {Vec2<S>(5, 5), Vec2<S>(2, 4), Vec2<S>(4, 4), Vec2<S>(5, 1)};
  w.heading = {0.8, 0.0, -1.0, 2.0};
  return w;
}

std::vector<Obstacle<S>> obstacles(const World& w) {
  if (w.polygon.empty()) return {Obstacle<S>::from_rectangle(Vec2<S>(25, 25), Vec2<S>(4, 3))};
  ConvexPolygon<S> p;
  CHECK(p.set(w.polygon.data(), static_cast<int>(w.polygon.size())) == PolygonCheck::kOk);
  return {p.obstacle()};
}

struct Outcome {
  std::vector<BodyState<S>> robot;
  double min_pair = 1e9;
  Status flags = kOk;
};

double least_pair(const std::vector<BodyState<S>>& s) {
  double m = 1e9;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) m = std::min(m, double((s[i].p - s[j].p).norm()));
  return m;
}

Outcome run_nodes(const World& w, long long ticks) {
  const std::size_t n = w.start.size();
  std::vector<RobotNode> nodes(n);
  const std::vector<Obstacle<S>> obs = obstacles(w);
  BodyState<S> lead0;
  lead0.p = Vec2<S>(4, 5);
  for (std::size_t i = 0; i < n; ++i) {
    NodeParams<S> p;
    p.id = static_cast<int>(i) + 1;
    p.controller = w.robot;
    p.leader = w.leader;
    p.dt = kDt;
    p.period = kDt;
    p.consensus = 0.0;  // (the stepper has no agreement between the copies: docs/design.md)
    p.robot = w.body;
    CHECK(nodes[i].configure(p) == kOk);
    CHECK(nodes[i].set_obstacles(obs.data(), static_cast<int>(obs.size())) == kOk);
    nodes[i].start(w.start[i], w.heading[i], lead0, false);
  }
  const std::size_t size = nodes[0].message_size();
  CHECK(size == (w.body.model == RobotModel::kUnicycle ? wire::kStateSizeV2 : wire::kStateSize));
  std::vector<unsigned char> bus(n * wire::kMaxStateSize);
  Outcome out;
  for (long long k = 0; k < ticks; ++k) {
    const double now = static_cast<double>(k) * kDt;
    std::vector<BodyState<S>> s;
    for (std::size_t i = 0; i < n; ++i) {
      s.push_back(nodes[i].state());
      out.flags |= nodes[i].tick(now, true, 0.0, bus.data() + i * wire::kMaxStateSize);
    }
    out.min_pair = std::min(out.min_pair, least_pair(s));
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i)
        if (i != j)
          CHECK(nodes[i].receive(bus.data() + j * wire::kMaxStateSize, size,
                                 static_cast<int>(j) + 1, now) == wire::Verdict::kAccepted);
  }
  for (auto& node : nodes) out.robot.push_back(node.state());
  return out;
}

Outcome run_stepper(const World& w, long long steps, int held) {
  Stepper<S, 4> st;
  WorldParams<S> p;
  p.robot = w.robot;
  p.leader = w.leader;
  CHECK(st.configure(p) == kOk);
  CHECK(st.set_dt(kDt) == kOk);
  CHECK(st.configure_robot(w.body) == kOk);
  BodyState<S> lead0;
  lead0.p = Vec2<S>(4, 5);
  st.set_leader_state(lead0);
  if (w.polygon.empty()) {
    CHECK(st.add_obstacle(Vec2<S>(25, 25), Vec2<S>(4, 3)) == kOk);
  } else {
    CHECK(st.add_polygon(w.polygon.data(), static_cast<int>(w.polygon.size())) ==
          PolygonCheck::kOk);
  }
  for (std::size_t i = 0; i < w.start.size(); ++i)
    CHECK(st.add_robot(static_cast<int>(i) + 1, w.start[i], Vec2<S>::Zero(), w.robot.q,
                       w.robot.ks, DesiredMode::kFormation, ForceProgram<S>{}, w.heading[i]) ==
          kOk);
  CHECK(st.set_held_knowledge(held) == kOk);
  Outcome out;
  for (long long k = 0; k < steps; ++k) out.flags |= st.step();
  for (int i = 0; i < st.size(); ++i) out.robot.push_back(st.state(i));
  out.min_pair = st.min_pair_distance();
  CHECK(st.safety_active_steps() > 0);
  return out;
}

double gap(const Outcome& a, const Outcome& b) {
  double g = 0;
  for (std::size_t i = 0; i < a.robot.size(); ++i)
    g = std::max({g, double((a.robot[i].p - b.robot[i].p).norm()),
                  double((a.robot[i].v - b.robot[i].v).norm())});
  return g;
}

void holds(const World& w, double seconds, double tol) {
  const long long steps = std::llround(seconds / kDt);
  const Outcome nodes = run_nodes(w, steps);
  const Outcome held = run_stepper(w, steps, 1);
  const Outcome fresh = run_stepper(w, steps, 0);
  std::printf("%-34s t = %4.1f: |nodes - stepper held| = %.3g, |nodes - stepper fresh| = %.3g; "
              "least pair nodes %.4f, stepper %.4f\n",
              w.name, seconds, gap(nodes, held), gap(nodes, fresh), nodes.min_pair,
              held.min_pair);
  CHECK(gap(nodes, held) <= tol);
  CHECK(gap(nodes, fresh) > 10 * tol);
  CHECK(nodes.flags & kSafetyActive);
  CHECK((nodes.flags & (kNonFiniteInput | kNonFiniteOutput | kPeerRejected)) == 0);
  const double d = w.body.safety.min_separation;
  CHECK(nodes.min_pair >= d - 2e-3 && held.min_pair >= d - 2e-3);
  for (std::size_t i = 0; i < w.start.size(); ++i)  // they moved
    CHECK((nodes.robot[i].p - w.start[i]).norm() > 5.0);
}

}  // namespace

int main() {
  World a = scenario3("point masses + filter");
  a.body.safety.min_separation = 0.5;
  a.heading.assign(4, 0.0);
  holds(a, 40.0, 1e-6);

  World b = scenario3("unicycles + filter + margin");
  b.body.model = RobotModel::kUnicycle;
  b.body.unicycle.lookahead = 0.2;
  b.body.unicycle.max_speed = 4;
  b.body.unicycle.max_turn_rate = 6;
  b.body.safety.min_separation = 0.5;
  b.body.safety.obstacle_margin = 0.3;
  holds(b, 40.0, 1e-6);

  World c = b;
  c.name = "unicycles past a hexagon";
  for (int k = 0; k < 6; ++k)
    c.polygon.push_back(Vec2<S>(25 + 3.5 * std::cos(k * 3.14159265358979323846 / 3),
                                25 + 3.5 * std::sin(k * 3.14159265358979323846 / 3)));
  holds(c, 40.0, 1e-6);
  TEST_MAIN_END();
}
