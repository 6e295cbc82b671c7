// Behaviour of stepper.hpp: the centralized N-robot world. The closed form of
// docs/paper-notes.md ("A closed form"), robot removal/freezing, bookkeeping, coincident robots,
// the safety filter's per-robot counters.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <vector>

#include "check.hpp"
#include "ringleader/onboard.hpp"
#include "ringleader/stepper.hpp"

using namespace ringleader;

namespace {

template <class S>
bool is_double() {
  return std::is_same<S, double>::value;
}

constexpr double kPi = 3.14159265358979323846;

// Gains (from the brief): M = 1, B = 1, kd = 9, alpha = 3, ks = 100, kr = 0.15, q = 10.
constexpr double kAlpha = 3, kKs = 100, kKr = 0.15, kQ = 10;

// R of ks R (R^2 - alpha^2) = kr q^2 / (4 R^2) sum_{j=1}^{N-1} 1 / sin(pi j / N), by bisection.
double closed_form_radius(int n) {
  double sum = 0;
  for (int j = 1; j < n; ++j) sum += 1 / std::sin(kPi * j / n);
  const auto g = [&](double r) {
    return kKs * r * (r * r - kAlpha * kAlpha) - kKr * kQ * kQ / (4 * r * r) * sum;
  };
  double lo = kAlpha, hi = 2 * kAlpha;
  while (g(hi) < 0) hi *= 2;
  for (int k = 0; k < 200; ++k) {
    const double m = 0.5 * (lo + hi);
    (g(m) < 0 ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

template <class S>
WorldParams<S> fixed_centre_params() {
  WorldParams<S> p;
  p.model = BodyModel<S>{S(1), S(1), S(9)};
  p.robot.formation.alpha = S(kAlpha);
  p.robot.formation.kr = S(kKr);
  p.has_leader = true;
  p.leader.fixed = true;
  return p;
}

// Deterministic perturbation in [-1, 1].
double wobble(int i) { return std::sin(1.7 * i + 0.3); }

template <class S>
void add_polygon(Stepper<S>& w, int n, int first_id) {
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n + 0.03 * (2 * kPi / n) * wobble(i);
    CHECK(w.add_robot(first_id + i, Vec2<S>(S(kAlpha * std::cos(a)), S(kAlpha * std::sin(a))),
                      Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  }
}

template <class S>
S max_speed(const Stepper<S>& w) {
  S m = 0;
  for (int i = 0; i < w.size(); ++i) m = std::max(m, w.state(i).v.norm());
  return m;
}

// Run to rest: until max speed < 1e-12 (double), or until it stops falling (float settles on a
// rounding-noise floor of ~1e-5), checked every 1000 steps; or the step cap.
template <class S>
long run_to_rest(Stepper<S>& w, long cap) {
  const S tol = S(1e-12);
  long k = 0;
  S prev = std::numeric_limits<S>::infinity();
  while (k < cap) {
    for (int j = 0; j < 1000; ++j) {
      w.step();
      ++k;
      if (is_double<S>() && j % 50 == 49 && max_speed(w) < tol) return k;
    }
    const S m = max_speed(w);
    if (m < tol || (!is_double<S>() && m >= S(0.999) * prev)) break;
    prev = m;
  }
  return k;
}

// Every robot at radius R about the origin; sides (sorted by angle) 2 R sin(pi / N).
template <class S>
void check_polygon(const Stepper<S>& w, double R, const char* what) {
  const int n = w.size();
  CHECK(n >= 2);  // else the loops below check nothing
  const double rtol = is_double<S>() ? 1e-6 : 1e-4;
  const Vec2<S> c = w.leader_state().p;
  std::vector<double> ang;
  double worst_r = 0, worst_side = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2<S> d = w.state(i).p - c;
    worst_r = std::max(worst_r, std::fabs(double(d.norm()) - R) / R);
    ang.push_back(std::atan2(double(d.y()), double(d.x())));
  }
  std::vector<int> idx(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return ang[std::size_t(a)] < ang[std::size_t(b)]; });
  const double side = 2 * R * std::sin(kPi / n);
  for (int k = 0; k < n; ++k) {
    const int a = idx[std::size_t(k)], b = idx[std::size_t((k + 1) % n)];
    const double s = double((w.state(a).p - w.state(b).p).norm());
    worst_side = std::max(worst_side, std::fabs(s - side) / side);
  }
  CHECK(worst_r < rtol);
  CHECK(worst_side < rtol);
  if (!(worst_r < rtol) || !(worst_side < rtol))
    std::printf("  [%s] %s N=%d: R=%.12g worst radius err %.3g, side err %.3g\n",
                is_double<S>() ? "double" : "float", what, n, R, worst_r, worst_side);
}

template <class S>
void closed_form_polygons() {
  const auto t0 = std::chrono::steady_clock::now();
  long total_steps = 0;
  for (int n = 2; n <= 30; ++n) {
    Stepper<S> w;
    CHECK(w.configure(fixed_centre_params<S>()) == kOk);
    CHECK(w.set_dt(S(0.005)) == kOk);
    w.set_leader_state(BodyState<S>{});
    add_polygon(w, n, 1);
    total_steps += run_to_rest(w, 400000);
    if (is_double<S>()) CHECK(max_speed(w) < S(1e-12));
    check_polygon(w, closed_form_radius(n), "closed form");
    CHECK(w.leader_state().p == Vec2<S>::Zero());  // fixed centre stays put
  }
  // The closed form itself: R slightly above alpha, Example 1's square R ~ 3.08 with ks = 1.
  CHECK(closed_form_radius(2) > kAlpha && closed_form_radius(30) > closed_form_radius(2));
  std::printf("  [%s] closed form N=2..30: %ld steps, %.2f s\n", is_double<S>() ? "double" : "float",
              total_steps,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

template <class S>
void remove_and_freeze() {
  // remove_robot: a 5-gon re-forms as a 4-gon.
  {
    Stepper<S> w;
    CHECK(w.configure(fixed_centre_params<S>()) == kOk);
    CHECK(w.set_dt(S(0.005)) == kOk);
    add_polygon(w, 5, 1);
    run_to_rest(w, 400000);
    check_polygon(w, closed_form_radius(5), "5-gon");
    CHECK(w.remove_robot(3) == kOk);
    CHECK(w.size() == 4 && w.index_of(3) < 0 && w.index_of(4) == 2);
    CHECK(w.remove_robot(3) == kInvalidArgument);
    run_to_rest(w, 400000);
    check_polygon(w, closed_form_radius(4), "after remove");
  }
  // freeze_robot: stays put with zero velocity, and still repels.
  {
    Stepper<S> w;
    CHECK(w.configure(fixed_centre_params<S>()) == kOk);
    CHECK(w.set_dt(S(0.005)) == kOk);
    add_polygon(w, 4, 1);
    for (int k = 0; k < 100; ++k) w.step();
    const int i = w.index_of(2);
    CHECK(w.freeze_robot(2) == kOk);
    CHECK(w.freeze_robot(99) == kInvalidArgument);
    CHECK(w.status(i) == RobotStatus::kFrozen);
    const Vec2<S> p2 = w.state(i).p;
    CHECK(w.state(i).v == Vec2<S>::Zero());
    for (int k = 0; k < 2000; ++k) {
      w.step();
      CHECK(w.state(i).p == p2);
      CHECK(w.state(i).v == Vec2<S>::Zero());
    }
    // Still repels: the others settle differently from a world where robot 2 was removed.
    Stepper<S> w2;
    CHECK(w2.configure(fixed_centre_params<S>()) == kOk);
    CHECK(w2.set_dt(S(0.005)) == kOk);
    add_polygon(w2, 4, 1);
    for (int k = 0; k < 100; ++k) w2.step();
    CHECK(w2.remove_robot(2) == kOk);
    for (int k = 0; k < 2000; ++k) w2.step();
    run_to_rest(w, 400000);
    run_to_rest(w2, 400000);
    CHECK(w.state(i).p == p2);
    double diff = 0;
    for (int id = 1; id <= 4; ++id)
      if (id != 2) diff = std::max(diff, double((w.state(w.index_of(id)).p - w2.state(w2.index_of(id)).p).norm()));
    CHECK(diff > 0.5);
    // And, including the frozen one, nobody sits closer to it than a square's side would allow.
    double dmin = 1e9;
    for (int j = 0; j < w.size(); ++j)
      if (j != i) dmin = std::min(dmin, double((w.state(j).p - p2).norm()));
    CHECK(dmin > 3.5);
  }
  // Still repels, checked exactly: two robots, one frozen, the other's force = (6) + (5).
  {
    Stepper<S> w;
    CHECK(w.configure(fixed_centre_params<S>()) == kOk);
    CHECK(w.add_robot(1, Vec2<S>(S(2), S(1)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
    CHECK(w.add_robot(2, Vec2<S>(S(3), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
    CHECK(w.freeze_robot(2) == kOk);
    const Vec2<S> p1 = w.state(0).p;
    w.step();
    Status st = kOk;
    const Vec2<S> e = charge_push(p1, S(kQ), Vec2<S>(S(3), S(0)), S(kQ), S(kKr), w.params().robot.formation.min_distance, st) +
                      circle_pull(p1, Vec2<S>(Vec2<S>::Zero()), S(kAlpha), S(kKs), st);
    const S tol = is_double<S>() ? S(1e-12) : S(1e-4);
    CHECK((w.force(0) - e).norm() <= tol * e.norm());
  }
}

bool named(const char* got, const char* want) {
  return got != nullptr && std::strcmp(got, want) == 0;
}

template <class S>
void bookkeeping() {
  Stepper<S> w;
  WorldParams<S> p = fixed_centre_params<S>();
  CHECK(w.configure(p) == kOk);
  CHECK(w.set_dt(S(0.01)) == kOk);
  CHECK(w.set_dt(S(0)) == kInvalidArgument && w.dt() == S(0.01));
  CHECK(w.set_dt(S(-1)) == kInvalidArgument && w.dt() == S(0.01));
  WorldParams<S> bad = p;
  bad.model.mass = S(0);
  CHECK(w.configure(bad) == kInvalidArgument);
  bad = p;
  bad.robot.formation.alpha = S(-1);
  CHECK(w.configure(bad) == kInvalidArgument);
  CHECK(w.params().robot.formation.alpha == S(kAlpha));
  // The one validation names the world's field (the same rules as the controller's own).
  CHECK(invalid_parameter(p) == nullptr);
  CHECK(named(invalid_parameter(bad), "robot.formation.alpha"));
  bad = p;
  bad.model.damping = std::numeric_limits<S>::quiet_NaN();
  CHECK(named(invalid_parameter(bad), "model.damping"));
  CHECK(w.configure(bad) == kInvalidArgument);
  bad = p;
  bad.robot.avoidance.ra = S(0);
  CHECK(named(invalid_parameter(bad), "robot.avoidance.ra"));
  CHECK(w.configure(bad) == kInvalidArgument);
  bad = p;
  bad.robot.max_force = std::numeric_limits<S>::infinity();
  CHECK(named(invalid_parameter(bad), "robot.max_force"));
  CHECK(w.configure(bad) == kInvalidArgument);
  bad = p;
  bad.leader.kp = S(-1);
  CHECK(named(invalid_parameter(bad), "leader.kp"));
  CHECK(w.configure(bad) == kInvalidArgument);
  CHECK(w.params().leader.kp == p.leader.kp);
  // Robots: duplicate id, id < 1, bad q / ks / state rejected.
  CHECK(w.add_robot(1, Vec2<S>(S(10), S(0)), Vec2<S>::Zero(), S(kQ), S(1)) == kOk);  // ks = 1
  CHECK(w.add_robot(1, Vec2<S>(S(1), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kInvalidArgument);
  CHECK(w.add_robot(0, Vec2<S>(S(1), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kInvalidArgument);
  CHECK(w.add_robot(5, Vec2<S>(S(1), S(0)), Vec2<S>::Zero(), S(-1), S(kKs)) == kInvalidArgument);
  CHECK(w.add_robot(5, Vec2<S>(S(1), S(0)), Vec2<S>::Zero(), S(kQ), S(-1)) == kInvalidArgument);
  CHECK(w.add_robot(5, Vec2<S>(std::numeric_limits<S>::quiet_NaN(), S(0)), Vec2<S>::Zero(), S(kQ),
                    S(kKs)) == kInvalidArgument);
  CHECK(w.size() == 1);
  CHECK(w.add_robot(2, Vec2<S>(S(-10), S(0.5)), Vec2<S>::Zero(), S(kQ), S(1)) == kOk);
  CHECK(w.add_obstacle(Vec2<S>(S(12), S(0)), Vec2<S>(S(1), S(1))) == kOk);
  CHECK(w.add_obstacle(Vec2<S>(S(0), S(0)), Vec2<S>(S(0), S(1))) == kInvalidArgument);
  CHECK(w.num_obstacles() == 1);
  // time() = steps * dt, exactly (no accumulated sum).
  std::vector<S> d, c;  // pair distance and clearance of every state 0..k
  const auto record = [&]() {
    d.push_back((w.state(0).p - w.state(1).p).norm());
    c.push_back(std::min(w.obstacle(0).clearance(w.state(0).p), w.obstacle(0).clearance(w.state(1).p)));
  };
  record();
  const int steps = 30;  // still moving at the end
  for (int k = 1; k <= steps; ++k) {
    w.step();
    record();
    CHECK(w.time() == S(k) * S(0.01));
    CHECK(w.steps() == k);
  }
  // Robots fall inward from |x| = 10: the pair distance falls, robot 1 leaves the obstacle.
  // min_pair_distance / min_clearance: the least over all states the world has been in (0..k).
  const S dmin = *std::min_element(d.begin(), d.end());
  const S cmin = *std::min_element(c.begin(), c.end());
  const S tol = is_double<S>() ? S(1e-12) : S(1e-5);
  CHECK_NEAR(w.min_pair_distance(), dmin, tol * dmin);
  CHECK_NEAR(w.min_clearance(0), cmin, tol * (cmin + 1));
  // Both figures describe the same states: the lag of either is at most one step.
  const S dmin_pre = *std::min_element(d.begin(), d.end() - 1);
  const S cmin_post = *std::min_element(c.begin() + 1, c.end());
  if (!(std::fabs(w.min_pair_distance() - dmin) <= tol * dmin))
    std::printf("  [%s] min_pair_distance %.9g: states 0..k %.9g, states 0..k-1 %.9g\n",
                is_double<S>() ? "double" : "float", double(w.min_pair_distance()), double(dmin),
                double(dmin_pre));
  if (!(std::fabs(w.min_clearance(0) - cmin) <= tol * (cmin + 1)))
    std::printf("  [%s] min_clearance %.9g: states 0..k %.9g, states 1..k %.9g\n",
                is_double<S>() ? "double" : "float", double(w.min_clearance(0)), double(cmin),
                double(cmin_post));
  w.set_steps(0);
  CHECK(w.time() == S(0));
}

// Two robots at the same point: separated deterministically by id (larger id toward +x), never
// NaN, and the world stays usable.
template <class S>
void coincident_robots() {
  for (int order = 0; order < 2; ++order)
    for (int md_case = 0; md_case < 2; ++md_case) {
      Stepper<S> w;
      WorldParams<S> p = fixed_centre_params<S>();
      p.robot.formation.kr = S(0.15);
      if (md_case == 1) p.robot.formation.min_distance = S(0.1);
      CHECK(w.configure(p) == kOk);
      CHECK(w.set_dt(S(0.001)) == kOk);
      const int ids[2] = {order == 0 ? 1 : 2, order == 0 ? 2 : 1};
      for (int id : ids) CHECK(w.add_robot(id, Vec2<S>(S(1), S(0.5)), Vec2<S>::Zero(), S(kQ), S(1)) == kOk);
      w.step();
      const Vec2<S> hi = w.state(w.index_of(2)).p, lo = w.state(w.index_of(1)).p;
      CHECK(hi.x() > lo.x());
      CHECK(w.coincident_steps() == 1);
      bool finite = true;
      S far = 0;
      for (int k = 0; k < 5000; ++k) {
        w.step();
        for (int i = 0; i < 2; ++i) {
          const BodyState<S> s = w.state(i);
          finite = finite && std::isfinite(s.p.x()) && std::isfinite(s.p.y()) &&
                   std::isfinite(s.v.x()) && std::isfinite(s.v.y());
          far = std::max(far, s.p.norm());
        }
      }
      CHECK(finite);
      // The law is singular at r = 0 and the floor keeps it finite: at min_distance = 0.1 the
      // push is mild and the robots stay in the world; at the default 1e-3 the inverse-square
      // push at the floor throws them far (documented; saturation is what keeps it physical,
      // see the three-robot case below), but never to non-finite values.
      const S bound = md_case == 1 ? S(10) : S(1000);
      CHECK(far < bound);
      CHECK(w.nonfinite_steps() == 0);
      if (!(far < bound) || w.nonfinite_steps() != 0)
        std::printf("  [%s] min_distance %g: coincident robots flung to |p| = %g, "
                    "%lld non-finite steps\n", is_double<S>() ? "double" : "float",
                    double(p.robot.formation.min_distance), double(far), w.nonfinite_steps());
      // Deterministic: the same world gives the same result, whatever the insertion order.
      if (order == 1) continue;
      Stepper<S> w2;
      CHECK(w2.configure(p) == kOk);
      CHECK(w2.set_dt(S(0.001)) == kOk);
      CHECK(w2.add_robot(2, Vec2<S>(S(1), S(0.5)), Vec2<S>::Zero(), S(kQ), S(1)) == kOk);
      CHECK(w2.add_robot(1, Vec2<S>(S(1), S(0.5)), Vec2<S>::Zero(), S(kQ), S(1)) == kOk);
      for (int k = 0; k < 5001; ++k) w2.step();
      CHECK(w2.state(w2.index_of(1)).p == w.state(w.index_of(1)).p);
      CHECK(w2.state(w2.index_of(2)).p == w.state(w.index_of(2)).p);
    }
  // Three at one point, with saturation (Scenario 1's |f| <= 20): all finite, spread out.
  Stepper<S> w;
  WorldParams<S> p = fixed_centre_params<S>();
  p.robot.max_force = S(20);
  CHECK(w.configure(p) == kOk);
  for (int id = 1; id <= 3; ++id) CHECK(w.add_robot(id, Vec2<S>(S(0), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  Status all = kOk;
  for (int k = 0; k < 20000; ++k) all |= w.step();
  for (int i = 0; i < 3; ++i) {
    const BodyState<S> s = w.state(i);
    CHECK(std::isfinite(s.p.x()) && std::isfinite(s.p.y()) && std::isfinite(s.v.x()) &&
          std::isfinite(s.v.y()));
  }
  CHECK((all & kNonFiniteOutput) == 0);
  CHECK(w.min_pair_distance() == S(0));
  CHECK(w.coincident_steps() >= 1);
}

// Held knowledge (set_held_knowledge): what each robot knows, step by step, against charge_push
// (6) of the states the others said at the previous control tick (period 2 steps: ticks at
// steps 0, 2, 4, 6, 8), its own state fresh; a robot added, a robot removed.
template <class S>
void held_knowledge() {
  const double tol = is_double<S>() ? 1e-12 : 1e-5;
  Stepper<S> w;
  CHECK(w.configure(fixed_centre_params<S>()) == kOk);
  CHECK(w.set_dt(S(0.01)) == kOk);
  CHECK(w.add_robot(1, Vec2<S>(S(4), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  CHECK(w.add_robot(2, Vec2<S>(S(0), S(4)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  CHECK(w.set_held_knowledge(-1) == kInvalidArgument);
  CHECK(w.set_held_knowledge(2) == kOk && w.held_knowledge() == 2);
  const S md = w.params().robot.formation.min_distance;
  auto push = [&](const Vec2<S>& on, const Vec2<S>& from) {
    Status st = kOk;
    return Vec2<S>(charge_push(on, S(kQ), from, S(kQ), S(kKr), md, st));
  };
  auto near = [&](const Vec2<S>& got, const Vec2<S>& want) {
    return want.norm() > S(0) && double((got - want).norm()) <= tol * double(want.norm());
  };
  const Vec2<S> zero = Vec2<S>::Zero();
  Vec2<S> a[9], b[9], c[9];  // robots 1, 2, 3 at step s (before it)
  for (int k = 0; k < 9; ++k) {
    if (k == 3) CHECK(w.add_robot(3, Vec2<S>(S(-4), S(0)), Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
    if (k == 7) CHECK(w.remove_robot(2) == kOk);
    a[k] = w.state(w.index_of(1)).p;
    if (k < 7) b[k] = w.state(w.index_of(2)).p;
    if (k >= 3) c[k] = w.state(w.index_of(3)).p;
    w.step();
    const Vec2<S> r1 = w.repulsion(w.index_of(1));
    if (k <= 1) {  // the first period: nobody is known yet
      CHECK(r1 == zero && w.repulsion(1) == zero);
    } else if (k <= 5) {  // 1 and 2 know each other as said at the last tick but one
      const int said = k <= 3 ? 0 : 2;
      CHECK(near(r1, push(a[k], b[said])));
      CHECK(near(w.repulsion(1), push(b[k], a[said])));
      // Robot 3, added at step 3 (said from the tick of step 4), knows nobody until the tick
      // after its first (step 6), as a node that starts then; nobody knows it before either.
      if (k >= 3) CHECK(w.repulsion(2) == zero);
    } else if (k == 6) {  // everybody as said at step 4
      CHECK(near(r1, Vec2<S>(push(a[6], b[4]) + push(a[6], c[4]))));
      CHECK(near(w.repulsion(2), Vec2<S>(push(c[6], a[4]) + push(c[6], b[4]))));
    } else if (k == 7) {  // robot 2 removed before step 7: held until the next tick
      CHECK(near(r1, Vec2<S>(push(a[7], b[4]) + push(a[7], c[4]))));
      CHECK(near(w.repulsion(w.index_of(3)), Vec2<S>(push(c[7], a[4]) + push(c[7], b[4]))));
    } else {  // step 8, a tick: what was said at step 6, robot 2 forgotten
      CHECK(near(r1, push(a[8], c[6])));
      CHECK(near(w.repulsion(w.index_of(3)), push(c[8], a[6])));
    }
  }
  // The same world with fresh knowledge pushes with the current states.
  Stepper<S> f = w;
  CHECK(f.set_held_knowledge(0) == kOk && f.held_knowledge() == 0);
  const Vec2<S> p0 = f.state(0).p, p1 = f.state(1).p;
  f.step();
  CHECK(near(f.repulsion(0), push(p0, p1)));
}

// The coincident-robot rule is the same in a robot's own loop (Onboard) given its neighbours'
// ids and its own, as in the stepper: robot 2 on top of robot 1 gets the stepper's force; without
// ids, the softened push alone (no +-x push).
template <class S>
void onboard_coincident_rule_with_ids() {
  Stepper<S> w;
  WorldParams<S> p = fixed_centre_params<S>();
  p.robot.formation.min_distance = S(0.1);
  CHECK(w.configure(p) == kOk);
  CHECK(w.set_dt(S(0.001)) == kOk);
  const Vec2<S> at(S(1), S(0.5));
  CHECK(w.add_robot(1, at, Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  CHECK(w.add_robot(2, at, Vec2<S>::Zero(), S(kQ), S(kKs)) == kOk);
  CHECK((w.step() & kCoincident) != 0);
  ControllerParams<S> cp = p.robot;
  cp.q = S(kQ);
  cp.ks = S(kKs);
  for (int with_ids = 0; with_ids < 2; ++with_ids) {
    Onboard<S, 4, 4> o;
    LeaderParams<S> lp = p.leader;
    CHECK(o.configure(cp, p.model, lp, true, S(0.001)) == kOk);
    o.set_state(BodyState<S>{at, Vec2<S>::Zero()});
    o.set_leader(w.leader_state());
    const Neighbour<S> nb{at, S(kQ)};
    const std::uint16_t id1 = 1;
    o.set_id(2);
    CHECK(o.set_neighbours(&nb, nullptr, nullptr, 1, with_ids ? &id1 : nullptr) == kOk);
    CHECK((o.advance(1, S(0)) & kCoincident) != 0);
    const Vec2<S> f = o.controller().force(), want = w.force(w.index_of(2));
    if (with_ids) {
      CHECK_NEAR((f - want).norm(), 0, 1e-6 * double(want.norm()));
      CHECK(want.x() > S(1000));  // kr q^2 / md^2 = 0.15 * 100 / 0.01 = 1500 toward +x
    } else {
      CHECK(std::fabs(double(f.x() - want.x())) > 1000.0);
    }
  }
}

template <class S>
typename Stepper<S>::SafetyCount count_of(const Stepper<S>& w, int id) {
  for (int k = 0; k < w.num_safety_counts(); ++k)
    if (w.safety_count(k).id == id) return w.safety_count(k);
  return typename Stepper<S>::SafetyCount{-1, -1, -1};
}

// The safety counters are robot-steps (docs/metrics.md): two robots driven head-on by their own
// constant forces (q = 0: no charge to keep them apart) with min_separation 0.5 both have their
// filter bind, at the same steps (the pair is mirror-symmetric), so the total is twice the
// number of steps at which step() says kSafetyActive; a third robot far away never binds
// (count 0); the records sum to the totals; a removed robot's record stays and goes on counting
// when its id comes back; reset_stats() zeroes them. A robot closing faster than max_force can
// stop it finds no admissible command: infeasible robot-steps, exclusive of the active ones.
template <class S>
void safety_counts_per_robot() {
  WorldParams<S> p = fixed_centre_params<S>();
  RobotParams<S> rp;
  rp.safety.min_separation = S(0.5);
  const auto push = [](double fx) {
    ForceProgram<S> f;
    f.fx = Program<S>::constant(S(fx));
    return f;
  };
  const DesiredMode own = DesiredMode::kOwnForce;
  Stepper<S> w;
  CHECK(w.configure(p) == kOk);
  CHECK(w.set_dt(S(0.01)) == kOk);
  CHECK(w.configure_robot(rp) == kOk);
  w.set_leader_state(BodyState<S>{});
  CHECK(w.add_robot(1, Vec2<S>(S(-2), S(0)), Vec2<S>::Zero(), S(0), S(0), own, push(5)) == kOk);
  CHECK(w.add_robot(2, Vec2<S>(S(2), S(0)), Vec2<S>::Zero(), S(0), S(0), own, push(-5)) == kOk);
  CHECK(w.add_robot(3, Vec2<S>(S(0), S(50)), Vec2<S>::Zero(), S(0), S(0), own, push(0)) == kOk);
  const int steps = 400;  // 4 time units: they meet after ~1.3 and are held 0.5 apart
  long long any = 0;
  for (int k = 0; k < steps; ++k)
    if (w.step() & kSafetyActive) ++any;
  CHECK(w.min_pair_distance() >= S(0.5) - S(1e-3));
  CHECK(w.num_safety_counts() == 3);
  const auto count = [&w](int id) { return count_of(w, id); };
  const long long a1 = count(1).active, a2 = count(2).active;
  CHECK(any > 100 && any < steps);
  CHECK(a1 > 100 && a2 > 100);
  CHECK(a1 <= any && a2 <= any && a1 + a2 > any);
  CHECK(std::llabs(a1 - a2) <= 2);
  CHECK(count(3).active == 0 && count(3).infeasible == 0);
  CHECK(w.safety_active_steps() == a1 + a2);
  CHECK(w.safety_infeasible_steps() == 0 && count(1).infeasible == 0);
  // A kill keeps the record; the same id added again goes on counting in it.
  CHECK(w.remove_robot(2) == kOk);
  CHECK(w.num_safety_counts() == 3 && count(2).active == a2);
  w.step();
  CHECK(count(1).active == a1 && w.safety_active_steps() == a1 + a2);  // nobody near robot 1
  CHECK(w.add_robot(2, Vec2<S>(S(0.2), S(0)), Vec2<S>::Zero(), S(0), S(0), own, push(-5)) ==
        kOk);
  w.step();
  CHECK(w.num_safety_counts() == 3 && count(2).active == a2 + 1 && count(1).active == a1 + 1);
  w.reset_stats();
  CHECK(w.safety_active_steps() == 0 && count(1).active == 0 && count(2).active == 0);

  // Infeasible: closing at speed 10 from 1 apart with |f| <= 1, nothing can stop them in time.
  WorldParams<S> q = p;
  q.robot.max_force = S(1);
  Stepper<S> v;
  CHECK(v.configure(q) == kOk);
  CHECK(v.set_dt(S(0.01)) == kOk);
  CHECK(v.configure_robot(rp) == kOk);
  v.set_leader_state(BodyState<S>{});
  CHECK(v.add_robot(1, Vec2<S>(S(-0.5), S(0)), Vec2<S>(S(5), S(0)), S(0), S(0), own, push(0)) ==
        kOk);
  CHECK(v.add_robot(2, Vec2<S>(S(0.5), S(0)), Vec2<S>(S(-5), S(0)), S(0), S(0), own, push(0)) ==
        kOk);
  long long inf_any = 0;
  for (int k = 0; k < 100; ++k)
    if (v.step() & kSafetyInfeasible) ++inf_any;
  CHECK(inf_any > 0);
  CHECK(count_of(v, 1).infeasible > 0 && count_of(v, 2).infeasible > 0);
  CHECK(v.safety_infeasible_steps() == count_of(v, 1).infeasible + count_of(v, 2).infeasible);
  CHECK(count_of(v, 1).active + count_of(v, 1).infeasible <= 100);
  CHECK(v.safety_active_steps() + v.safety_infeasible_steps() <= 2 * 100);
}

template <class S>
void run() {
  safety_counts_per_robot<S>();
  onboard_coincident_rule_with_ids<S>();
  held_knowledge<S>();
  closed_form_polygons<S>();
  remove_and_freeze<S>();
  bookkeeping<S>();
  coincident_robots<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
