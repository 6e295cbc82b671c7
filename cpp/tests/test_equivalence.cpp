// Equivalence of the two runtimes (issue 9, item 5; docs/design.md, "Held knowledge"): N robot
// nodes (node.hpp), each with its own dynamics, controller and leader copy, exchanging their
// encoded 112-byte state messages through an in-memory bus with no impairment and control
// period = dt, against the centralized stepper with held knowledge (Stepper::set_held_knowledge):
// there each robot's charge push and IV-B team view use the others' states of the previous
// control tick and its own fresh one, as a node over an ideal network does (a state said at tick
// k is heard before tick k + 1). Without that option the stepper differs by ~1e-3, which is
// checked too, so that the tolerances below say something.
//
// Worlds: the paper's Scenarios 1, 2 (a robot frozen at t = 10) and 3 (an obstacle, leader
// feedback kp = 10), scenarios/paper/scenario{1,2,3}.toml; Scenario 3 with a fifth robot driven
// by its own force (Example 2; the nodes list it in NodeParams::outside); and Scenario 3 again
// with a control period of 5 dt. Double precision.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "check.hpp"
#include "ringleader/node.hpp"
#include "ringleader/stepper.hpp"

using namespace ringleader;

namespace {

using S = double;
constexpr int kMaxPeers = 8;
using RobotNode = Node<S, kMaxPeers, 4>;
constexpr S kDt = 1e-3;

struct Robot {
  int id;
  Vec2<S> p;
  bool own = false;  // its own desired force (8, 8), Example 2
};

struct World {
  const char* name;
  ControllerParams<S> robot;  // ks, q, gains; mode / own force per robot below
  LeaderParams<S> leader;
  BodyState<S> leader0;
  std::vector<Robot> robots;
  std::vector<std::pair<Vec2<S>, Vec2<S>>> obstacles;  // centre, half size
  long long freeze_step = -1;                          // robot 4 freezes (Scenario 2)
  int freeze_id = 4;
  long long kill_step = -1;                            // robot kill_id's process dies
  int kill_id = 2;
};

ForceProgram<S> constant_force(S fx, S fy) {
  ForceProgram<S> f;
  f.fx = Program<S>::constant(fx);
  f.fy = Program<S>::constant(fy);
  return f;
}

// scenarios/paper/scenario1.toml: M = 1, B = 1, kd = 9, ks = 100, kr = 10, alpha = 3, q = 10,
// |f| <= 20; leader at (4, 5) with f_v = (8, 8 sin(x_v / 4)).
World scenario1() {
  World w;
  w.name = "scenario 1";
  w.robot.formation.alpha = 3;
  w.robot.formation.kr = 10;
  w.robot.ks = 100;
  w.robot.q = 10;
  w.robot.max_force = 20;
  const std::int32_t ops[6] = {0, 1, 0, 5, 8, 4};  // 8 * sin(x / 4)
  const S args[6] = {8, 0, 4, 0, 0, 0};
  w.leader.program.fx = Program<S>::constant(8);
  CHECK(w.leader.program.fy.assign(ops, args, 6));
  w.leader0.p = Vec2<S>(4, 5);
  w.robots = {{1, Vec2<S>(5, 5)}, {2, Vec2<S>(2, 4)}, {3, Vec2<S>(4, 4)}, {4, Vec2<S>(5, 1)}};
  return w;
}

// scenarios/paper/scenario2.toml: Scenario 1, robot 4 frozen at t = 10.
World scenario2() {
  World w = scenario1();
  w.name = "scenario 2";
  w.freeze_step = 10000;
  return w;
}

// scenarios/paper/scenario3.toml: Scenario 1's robots and gains, f_v = (8, 8), an obstacle at
// (25, 25) with half sizes (4, 3), r_a = 1, tau = 4, kp = 10, rotational field.
World scenario3() {
  World w = scenario1();
  w.name = "scenario 3";
  w.leader.program = constant_force(8, 8);
  w.leader.kp = 10;
  w.robot.avoidance.ra = 1;
  w.robot.avoidance.tau = 4;
  w.obstacles = {{Vec2<S>(25, 25), Vec2<S>(4, 3)}};
  return w;
}

// Scenario 3 and a fifth robot with its own force (8, 8) from (0, 3): it repels the others, is
// left out of the IV-B team (docs/design.md, "Own-force robots"), and meets the obstacle itself.
World own_force_robot() {
  World w = scenario3();
  w.name = "scenario 3 + own-force robot";
  w.robots.push_back({5, Vec2<S>(0, 3), true});
  return w;
}

// Scenario 3 and robot 2 killed at t = 24, at the obstacle: its liveliness token goes, its
// peers forget it (at their next tick; the stepper: remove_robot), the IV-B team shrinks.
World killed_at_the_obstacle() {
  World w = scenario3();
  w.name = "scenario 3, robot 2 killed";
  w.kill_step = 24000;
  return w;
}

ControllerParams<S> params_of(const World& w, const Robot& r) {
  ControllerParams<S> c = w.robot;
  if (r.own) {
    c.mode = DesiredMode::kOwnForce;
    c.own_force = constant_force(8, 8);
  }
  return c;
}

struct Outcome {
  std::vector<BodyState<S>> robot, leader;  // in World::robots order
};

// N nodes over an ideal in-memory bus: at tick k (t = k dt x period) every node ticks, saying its
// state at t; every message is then received by every other node at t (heard before tick k + 1).
Outcome run_nodes(const World& w, long long ticks, int period_steps, double consensus) {
  const std::size_t n = w.robots.size();
  std::vector<RobotNode> nodes(n);
  std::vector<Obstacle<S>> obs;
  for (const auto& o : w.obstacles) obs.push_back(Obstacle<S>::from_rectangle(o.first, o.second));
  for (std::size_t i = 0; i < n; ++i) {
    NodeParams<S> p;
    p.id = w.robots[i].id;
    p.controller = params_of(w, w.robots[i]);
    p.leader = w.leader;
    p.has_leader = true;
    p.dt = kDt;
    p.period = kDt * period_steps;
    p.silent_timeout = 1.0;
    p.consensus = consensus;
    for (const Robot& r : w.robots)
      if (r.own) p.outside[static_cast<std::size_t>(p.n_outside++)] = static_cast<std::uint16_t>(r.id);
    CHECK(nodes[i].configure(p) == kOk);
    CHECK(nodes[i].set_obstacles(obs.data(), static_cast<int>(obs.size())) == kOk);
    nodes[i].start(BodyState<S>{w.robots[i].p, Vec2<S>::Zero()}, w.leader0, false);
  }
  std::vector<unsigned char> bus(n * wire::kStateSize);
  Status all = kOk;
  for (long long k = 0; k < ticks; ++k) {
    const double now = static_cast<double>(k * period_steps) * kDt;
    // The kill at step kill_step: the process is gone from the first tick at or after it (its
    // peers see its token go then and forget it; until then they hold what it said last).
    const bool dead = w.kill_step >= 0 && k * period_steps >= w.kill_step;
    const bool kill = dead && (k - 1) * period_steps < w.kill_step;
    for (std::size_t i = 0; i < n; ++i) {
      if (w.freeze_step >= 0 && k * period_steps == w.freeze_step && w.robots[i].id == w.freeze_id)
        nodes[i].set_frozen(true);
      if (kill) nodes[i].presence(w.kill_id, false, now);
      if (dead && w.robots[i].id == w.kill_id) continue;  // it ticks no more
      all |= nodes[i].tick(now, true, 0.0, bus.data() + i * wire::kStateSize);
    }
    for (std::size_t j = 0; j < n; ++j) {
      if (dead && w.robots[j].id == w.kill_id) continue;
      for (std::size_t i = 0; i < n; ++i)
        if (i != j)
          CHECK(nodes[i].receive(bus.data() + j * wire::kStateSize, wire::kStateSize,
                                 w.robots[j].id, now) == wire::Verdict::kAccepted);
    }
  }
  CHECK((all & (kPeerRejected | kNonFiniteInput | kNonFiniteOutput)) == 0);
  Outcome out;
  for (std::size_t i = 0; i < n; ++i) {
    if (w.robots[i].id == w.kill_id && w.kill_step >= 0) continue;
    out.robot.push_back(nodes[i].state());
    out.leader.push_back(nodes[i].leader());
  }
  return out;
}

// The centralized stepper, with held knowledge of period period_steps (0: fresh).
Outcome run_stepper(const World& w, long long steps, int period_steps) {
  Stepper<S, 4> st;
  WorldParams<S> p;
  p.robot = w.robot;
  p.leader = w.leader;
  CHECK(st.configure(p) == kOk);
  CHECK(st.set_dt(kDt) == kOk);
  st.set_leader_state(w.leader0);
  for (const auto& o : w.obstacles) CHECK(st.add_obstacle(o.first, o.second) == kOk);
  for (const Robot& r : w.robots) {
    const ControllerParams<S> c = params_of(w, r);
    CHECK(st.add_robot(r.id, r.p, Vec2<S>::Zero(), c.q, c.ks, c.mode, c.own_force) == kOk);
  }
  CHECK(st.set_held_knowledge(period_steps) == kOk);
  for (long long k = 0; k < steps; ++k) {
    if (k == w.freeze_step) CHECK(st.freeze_robot(w.freeze_id) == kOk);
    if (k == w.kill_step) CHECK(st.remove_robot(w.kill_id) == kOk);
    st.step();
  }
  Outcome out;
  for (int i = 0; i < st.size(); ++i) {
    out.robot.push_back(st.state(i));
    out.leader.push_back(st.leader_copy(i));
  }
  return out;
}

struct Gap {
  double robot = 0, leader = 0;
};

Gap gap(const Outcome& a, const Outcome& b) {
  Gap g;
  for (std::size_t i = 0; i < a.robot.size(); ++i) {
    g.robot = std::max({g.robot, double((a.robot[i].p - b.robot[i].p).norm()),
                        double((a.robot[i].v - b.robot[i].v).norm())});
    g.leader = std::max({g.leader, double((a.leader[i].p - b.leader[i].p).norm()),
                         double((a.leader[i].v - b.leader[i].v).norm())});
  }
  return g;
}

// The nodes equal the stepper with held knowledge to tol (positions, velocities and every leader
// copy) at t = seconds; the stepper with fresh knowledge is at least 10 tol away.
void holds(const World& w, double seconds, int period_steps, double consensus, double tol) {
  const long long steps = std::llround(seconds / kDt);
  const Outcome nodes = run_nodes(w, steps / period_steps, period_steps, consensus);
  const Gap held = gap(nodes, run_stepper(w, steps, period_steps));
  const Gap fresh = gap(nodes, run_stepper(w, steps, 0));
  std::printf("%-30s t = %5.1f, period %d dt, consensus %.1f: |nodes - stepper held| = %.3g "
              "(leader copies %.3g), |nodes - stepper fresh| = %.3g; tolerance %g\n",
              w.name, seconds, period_steps, consensus, held.robot, held.leader, fresh.robot, tol);
  CHECK(held.robot <= tol);
  CHECK(held.leader <= tol);
  CHECK(fresh.robot > 10 * tol);
  // The robots moved (a world standing still would make every runtime equal).
  CHECK(!nodes.robot.empty());
  for (std::size_t i = 0, k = 0; i < w.robots.size(); ++i)
    if (!(w.robots[i].id == w.kill_id && w.kill_step >= 0))
      CHECK((nodes.robot[k++].p - w.robots[i].p).norm() > 1.0);
}

}  // namespace

int main() {
  holds(scenario1(), 50.0, 1, 0.1, 1e-6);
  holds(scenario2(), 50.0, 1, 0.1, 1e-6);
  // Leader feedback near the obstacle: each node's copy uses its own team view, so the copies
  // differ (by ~1e-3); the stepper keeps a copy per robot, integrated the same way, but has no
  // agreement between them: equal with the agreement off (consensus 0). (With consensus 0.1 the
  // nodes' agreement moves their copies: 1.8e-2 apart at t = 40; docs/design.md.)
  holds(scenario3(), 40.0, 1, 0.0, 1e-4);
  holds(own_force_robot(), 40.0, 1, 0.0, 1e-4);
  holds(killed_at_the_obstacle(), 40.0, 1, 0.0, 1e-4);
  World k5 = killed_at_the_obstacle();
  k5.kill_step = 24002;  // between two control ticks of period 5 dt
  holds(k5, 40.0, 5, 0.0, 1e-4);
  holds(scenario3(), 40.0, 5, 0.0, 1e-4);
  TEST_MAIN_END();
}
