// Behaviour of safety.hpp: crafted head-on and crossing pairs (point robots and unicycles) stay at
// least min_separation apart when each filters its own command (decentralized, half each);
// robots that already touch are pushed apart; a robot driven at an obstacle stays outside the
// inflated ellipse; the filtered command is the nearest admissible one (against the closed-form
// projection on the one binding row); an empty program brakes and says so; the filter off, or not
// binding, returns the nominal command bit for bit; the deadlock tie-break (S6-S7) against its
// closed form, and crafted deadlocks (head-on unicycles, a unicycle pushed at an obstacle its
// slot is behind) that stall without it and get past with it, the barriers kept. Float and double.
#include <cmath>
#include <cstring>
#include <type_traits>

#include "check.hpp"
#include "ringleader/polygon.hpp"
#include "ringleader/safety.hpp"

using namespace ringleader;

namespace {

constexpr int kRows = 32;

template <class S>
struct PointSim {
  BodyModel<S> model{};
  ZohStep<S> zoh{};
  SafetyParams<S> sp{};
  S max_force{0};
  S dt{S(1e-3)};
  PointSim() { zoh.set(model, dt); }
};

// Nominal: a spring to the goal, saturated.
template <class S>
Vec2<S> nominal(const BodyState<S>& b, const Vec2<S>& goal, S max_force) {
  Status st = kOk;
  return saturate(Vec2<S>(S(20) * (goal - b.p)), max_force, st);
}

// Two point robots, each filtering its own command from the other's exact state (share 1/2).
template <class S>
double run_pair(const PointSim<S>& sim, BodyState<S> a, BodyState<S> b, const Vec2<S>& ga,
                const Vec2<S>& gb, int steps, Status& all) {
  Qp2<S, kRows> qp;
  double least = 1e300;
  for (int k = 0; k < steps; ++k) {
    SafetyPeer<S> pa{a.p, a.v, S(0.5)}, pb{b.p, b.v, S(0.5)};
    Vec2<S> fa, fb;
    all |= filter_point(sim.sp, sim.model, sim.zoh, sim.max_force, a, &pb, 1,
                        static_cast<const Obstacle<S>*>(nullptr), 0, nominal(a, ga, sim.max_force),
                        fa, qp);
    all |= filter_point(sim.sp, sim.model, sim.zoh, sim.max_force, b, &pa, 1,
                        static_cast<const Obstacle<S>*>(nullptr), 0, nominal(b, gb, sim.max_force),
                        fb, qp);
    sim.zoh.apply(a, fa);
    sim.zoh.apply(b, fb);
    least = std::fmin(least, double((a.p - b.p).norm()));
  }
  return least;
}

template <class S>
void point_pairs() {
  PointSim<S> sim;
  sim.sp.min_separation = S(0.5);
  sim.sp.gain = S(4);
  sim.max_force = S(200);
  // Head-on: each wants the other's start (they would pass through each other; a tiny offset
  // lets them slide past).
  {
    BodyState<S> a, b;
    a.p = Vec2<S>(S(-2), S(0));
    b.p = Vec2<S>(S(2), S(1e-3));
    Status all = kOk;
    const double least = run_pair(sim, a, b, b.p, a.p, 6000, all);
    std::printf("head-on point pair: least distance %.6f (d = 0.5)\n", least);
    CHECK(least >= 0.5 * (1 - 1e-3));
    CHECK((all & kSafetyActive) != 0);
    // Without the filter they meet.
    PointSim<S> off = sim;
    off.sp.min_separation = S(0);
    Status none = kOk;
    CHECK(run_pair(off, a, b, b.p, a.p, 6000, none) < 0.1);
    CHECK((none & (kSafetyActive | kSafetyInfeasible)) == 0);
  }
  // Crossing at right angles, both aimed at the same crossing point and beyond.
  {
    BodyState<S> a, b;
    a.p = Vec2<S>(S(-3), S(0));
    b.p = Vec2<S>(S(0), S(-3));
    Status all = kOk;
    const double least = run_pair(sim, a, b, Vec2<S>(S(3), S(0)), Vec2<S>(S(0), S(3)), 6000, all);
    std::printf("crossing point pair: least distance %.6f\n", least);
    CHECK(least >= 0.5 * (1 - 1e-3));
    CHECK((all & kSafetyActive) != 0);
  }
  // Already touching (0.1 apart, d = 0.5), at rest, nominal zero: pushed apart, h rising.
  {
    BodyState<S> a, b;
    a.p = Vec2<S>(S(0), S(0));
    b.p = Vec2<S>(S(0.1), S(0));
    Qp2<S, kRows> qp;
    double prev = 0.1;
    bool rising = true;
    for (int k = 0; k < 3000; ++k) {
      SafetyPeer<S> pa{a.p, a.v, S(0.5)}, pb{b.p, b.v, S(0.5)};
      Vec2<S> fa, fb;
      const Status s1 = filter_point(sim.sp, sim.model, sim.zoh, sim.max_force, a, &pb, 1,
                                     static_cast<const Obstacle<S>*>(nullptr), 0,
                                     Vec2<S>::Zero().eval(), fa, qp);
      filter_point(sim.sp, sim.model, sim.zoh, sim.max_force, b, &pa, 1,
                   static_cast<const Obstacle<S>*>(nullptr), 0, Vec2<S>::Zero().eval(), fb, qp);
      if (k == 0) CHECK((s1 & kSafetyActive) != 0);
      CHECK(detail::finite2(fa) && detail::finite2(fb));
      sim.zoh.apply(a, fa);
      sim.zoh.apply(b, fb);
      const double dist = double((a.p - b.p).norm());
      if (dist < prev - 1e-9 && dist < 0.5) rising = false;
      prev = dist;
    }
    CHECK(rising);
    CHECK(prev >= 0.5 * (1 - 1e-3));
  }
}

template <class S>
void nearest_admissible() {
  // One binding row: the filtered force is the projection of the nominal onto it (closed form).
  PointSim<S> sim;
  sim.sp.min_separation = S(1);
  BodyState<S> self;
  self.p = Vec2<S>(S(0), S(0));
  self.v = Vec2<S>(S(2), S(0.5));
  SafetyPeer<S> peer{Vec2<S>(S(1.5), S(0.2)), Vec2<S>(S(-1), S(0)), S(0.5)};
  const Vec2<S> f_nom(S(30), S(-10));
  Qp2<S, kRows> qp;
  Vec2<S> f;
  const Status st = filter_point(sim.sp, sim.model, sim.zoh, S(0), self, &peer, 1,
                                 static_cast<const Obstacle<S>*>(nullptr), 0, f_nom, f, qp);
  CHECK((st & kSafetyActive) != 0);
  // (S4) by hand, in double.
  const double M = 1, damp = 10, g = 4, k1 = 2 * g, k0 = g * g;
  const Eigen::Vector2d dp(-1.5, -0.2), dv(3, 0.5), v(2, 0.5);
  const double h = dp.squaredNorm() - 1, hd = 2 * dp.dot(dv);
  const double c = 2 * dv.squaredNorm() + k1 * hd + k0 * h;
  const Eigen::Vector2d a = 2 / M * dp;
  const double b = 2 / M * damp * dp.dot(v) - 0.5 * c;
  const Eigen::Vector2d fn(30, -10);
  CHECK(a.dot(fn) < b);  // the nominal violates it
  const Eigen::Vector2d proj = fn + (b - a.dot(fn)) / a.squaredNorm() * a;
  const double tol = std::is_same<S, double>::value ? 1e-9 : 1e-3;
  CHECK_NEAR(f.x(), proj.x(), tol * (1 + proj.norm()));
  CHECK_NEAR(f.y(), proj.y(), tol * (1 + proj.norm()));
  // Not binding: the nominal bit for bit, kOk; off: the same.
  const Vec2<S> away(S(-30), S(0));
  CHECK(filter_point(sim.sp, sim.model, sim.zoh, S(0), self, &peer, 1,
                     static_cast<const Obstacle<S>*>(nullptr), 0, away, f, qp) == kOk);
  CHECK(f == away);
  SafetyParams<S> off;
  CHECK(!off.enabled());
  CHECK(filter_point(off, sim.model, sim.zoh, S(0), self, &peer, 1,
                     static_cast<const Obstacle<S>*>(nullptr), 0, f_nom, f, qp) == kOk);
  CHECK(f == f_nom);
}

template <class S>
void infeasible_brakes() {
  // Between two standing robots (share 1) closer than d ahead and behind: no force moves it away
  // from both; the robot brakes (the force against its velocity, at the limit) and says so.
  PointSim<S> sim;
  sim.sp.min_separation = S(1);
  BodyState<S> self;
  self.p = Vec2<S>(S(0), S(0));
  self.v = Vec2<S>(S(1), S(0));
  const SafetyPeer<S> still[2] = {{Vec2<S>(S(0.3), S(0)), Vec2<S>::Zero(), S(1)},
                                  {Vec2<S>(S(-0.3), S(0)), Vec2<S>::Zero(), S(1)}};
  Qp2<S, kRows> qp;
  Vec2<S> f;
  const Status st = filter_point(sim.sp, sim.model, sim.zoh, S(5), self, still, 2,
                                 static_cast<const Obstacle<S>*>(nullptr), 0,
                                 Vec2<S>(S(5), S(0)), f, qp);
  CHECK((st & kSafetyInfeasible) != 0);
  CHECK((st & kSafetyActive) == 0);
  CHECK(f.x() < S(0) && std::fabs(double(f.y())) < 1e-6);
  CHECK_NEAR(f.norm(), 5, 1e-4);
  // A unicycle between two standing robots closer than d ahead and behind: no (v, omega)
  // moves it away from both: stop.
  SafetyParams<S> sp;
  sp.min_separation = S(1);
  UnicycleParams<S> up;
  const SafetyPeer<S> two[2] = {{Vec2<S>(S(0.3), S(0)), Vec2<S>::Zero(), S(1)},
                                {Vec2<S>(S(-0.3), S(0)), Vec2<S>::Zero(), S(1)}};
  Vec2<S> u;
  const Status su = filter_unicycle(sp, up, S(0), Vec2<S>::Zero().eval(), two, 2,
                                    static_cast<const Obstacle<S>*>(nullptr), 0,
                                    Vec2<S>(S(1), S(0)), u, qp);
  CHECK((su & kSafetyInfeasible) != 0);
  CHECK(u == Vec2<S>::Zero());
}

template <class S>
void unicycle_pairs() {
  SafetyParams<S> sp;
  sp.min_separation = S(0.5);
  sp.gain = S(4);
  UnicycleParams<S> up;
  up.lookahead = S(0.1);
  up.max_speed = S(1);
  up.max_turn_rate = S(4);
  up.wheel_base = S(0.16);
  up.max_wheel_speed = S(1.1);
  const S dt = S(1e-3);
  struct Case {
    double ax, ay, ath, gx, gy;
    double bx, by, bth, hx, hy;
  };
  const Case cases[] = {{-2, 0, 0, 2, 0, 2, 0.01, 3.14159, -2, 0.01},   // head-on
                        {-2, 0, 0, 2, 0, 0, -2, 1.5708, 0, 2}};         // crossing
  for (const Case& cs : cases) {
    UnicycleState<S> a, b;
    a.x = S(cs.ax);
    a.y = S(cs.ay);
    a.theta = S(cs.ath);
    b.x = S(cs.bx);
    b.y = S(cs.by);
    b.theta = S(cs.bth);
    const Vec2<S> ga(S(cs.gx), S(cs.gy)), gb(S(cs.hx), S(cs.hy));
    Qp2<S, kRows> qp;
    double least = 1e300;
    Status all = kOk;
    for (int k = 0; k < 8000; ++k) {
      const BodyState<S> la = lookahead_body(a, up.lookahead), lb = lookahead_body(b, up.lookahead);
      const SafetyPeer<S> pa{la.p, la.v, S(0.5)}, pb{lb.p, lb.v, S(0.5)};
      Status st = kOk;
      const Vec2<S> na = saturate_command(command_for_velocity(a.theta, Vec2<S>(S(2) * (ga - la.p)), up.lookahead), up, st);
      const Vec2<S> nb = saturate_command(command_for_velocity(b.theta, Vec2<S>(S(2) * (gb - lb.p)), up.lookahead), up, st);
      Vec2<S> ua, ub;
      all |= filter_unicycle(sp, up, a.theta, la.p, &pb, 1, static_cast<const Obstacle<S>*>(nullptr), 0, na, ua, qp);
      all |= filter_unicycle(sp, up, b.theta, lb.p, &pa, 1, static_cast<const Obstacle<S>*>(nullptr), 0, nb, ub, qp);
      // The filtered command is within the limits.
      CHECK(command_scale(ua.x(), ua.y(), up) >= S(1) - S(1e-4));
      a.v = ua.x();
      a.omega = ua.y();
      b.v = ub.x();
      b.omega = ub.y();
      integrate_exact(a, dt);
      integrate_exact(b, dt);
      least = std::fmin(least, double((lookahead_point(a.x, a.y, a.theta, up.lookahead) -
                                       lookahead_point(b.x, b.y, b.theta, up.lookahead)).norm()));
    }
    std::printf("unicycle pair: least look-ahead distance %.6f (d = 0.5)\n", least);
    CHECK(least >= 0.5 * (1 - 1e-3));
    CHECK((all & kSafetyActive) != 0);
  }
}

template <class S>
void obstacle_margin() {
  // A point robot pulled straight through a rectangle stays outside its ellipse grown by the
  // margin, so at least the margin away from the rectangle.
  PointSim<S> sim;
  sim.sp.obstacle_margin = S(0.3);
  CHECK(sim.sp.enabled());
  const Obstacle<S> box(Vec2<S>(S(5), S(0.2)), Vec2<S>(S(1), S(0.5)));
  Vec2<S> hexv[6];
  for (int i = 0; i < 6; ++i)
    hexv[i] = Vec2<S>(S(5 + 1.2 * std::cos(1.0472 * i)), S(0.2 + 0.8 * std::sin(1.0472 * i)));
  ConvexPolygon<S, 6> hex;
  CHECK(hex.set(hexv, 6) == PolygonCheck::kOk);
  const Obstacle<S> obstacles[2] = {box, hex.obstacle()};
  for (int which = 0; which < 2; ++which) {
    BodyState<S> a;
    a.p = Vec2<S>(S(0), S(0));
    Qp2<S, kRows> qp;
    double least = 1e300;
    for (int k = 0; k < 8000; ++k) {
      Vec2<S> f;
      filter_point(sim.sp, sim.model, sim.zoh, S(0), a, static_cast<const SafetyPeer<S>*>(nullptr), 0,
                   &obstacles[which], 1, nominal(a, Vec2<S>(S(10), S(0)), S(0)), f, qp);
      sim.zoh.apply(a, f);
      least = std::fmin(least, which == 0 ? double(box.clearance(a.p)) : double(hex.clearance(a.p)));
    }
    std::printf("obstacle %d: least clearance %.6f (margin 0.3)\n", which, least);
    CHECK(least >= 0.3 * (1 - 1e-3));
    CHECK(a.p.x() > S(6));  // and it got past (sliding along the barrier)
  }
}

// --- the deadlock tie-break (safety.hpp, S6-S7) ----------------------------------------------

template <class S>
UnicycleParams<S> deadlock_unicycle() {
  UnicycleParams<S> up;
  up.lookahead = S(0.2);
  up.max_speed = S(1);
  up.max_turn_rate = S(6);
  return up;
}

// The nominal of a robot whose formation slot is `goal`: a spring to the slot (the formation
// term of eq. 5 for one robot and a standing leader), through (U4), within the limits.
template <class S>
Vec2<S> slot_command(const UnicycleState<S>& u, const UnicycleParams<S>& up, const Vec2<S>& goal) {
  Status st = kOk;
  const Vec2<S> p = lookahead_point(u.x, u.y, u.theta, up.lookahead);
  return saturate_command(command_for_velocity(u.theta, Vec2<S>(S(2) * (goal - p)), up.lookahead),
                          up, st);
}

template <class S>
void tie_break_closed_form() {
  // A unicycle at the origin heading +x, a standing robot exactly d ahead, the nominal straight
  // at it: the nearest admissible command is zero (the deadlock). With the tie-break (S7, w = 1):
  // the nominal turned onto the tangent J n, n = (-1, 0) the row's normal: z = |z_nom| (0, -1),
  // i.e. v = 0 and omega = -|z_nom| / l: the look-ahead point moves to the right (-y), as the
  // convention says (keep right); the row still holds (its slack 0).
  SafetyParams<S> sp;
  sp.min_separation = S(0.5);
  const UnicycleParams<S> up = deadlock_unicycle<S>();
  const SafetyPeer<S> ahead{Vec2<S>(S(0.5), S(0)), Vec2<S>::Zero(), S(1)};
  const Vec2<S> u_nom(S(0.8), S(0));
  Qp2<S, kRows> qp;
  Vec2<S> u;
  const auto none = static_cast<const Obstacle<S>*>(nullptr);
  CHECK((filter_unicycle(sp, up, S(0), Vec2<S>::Zero().eval(), &ahead, 1, none, 0, u_nom, u, qp,
                         S(0), false) & kSafetyActive) != 0);
  CHECK(std::fabs(double(u.x())) < 1e-6 && std::fabs(double(u.y())) < 1e-6);
  CHECK((filter_unicycle(sp, up, S(0), Vec2<S>::Zero().eval(), &ahead, 1, none, 0, u_nom, u,
                         qp) & kSafetyActive) != 0);
  CHECK_NEAR(u.x(), 0, 1e-5);
  CHECK_NEAR(u.y(), -0.8 / 0.2, 1e-4);
  // The same seen by the robot ahead (heading -x, the first one now d ahead of it): it too turns
  // to its own right (+y in the world), so the two pass each other instead of mirroring.
  const SafetyPeer<S> back{Vec2<S>(S(0), S(0)), Vec2<S>::Zero(), S(1)};
  const S pi = S(3.14159265358979323846);
  CHECK((filter_unicycle(sp, up, pi, Vec2<S>(S(0.5), S(0)), &back, 1, none, 0, u_nom, u, qp) &
         kSafetyActive) != 0);
  const Vec2<S> w = lookahead_velocity(pi, u.x(), u.y(), up.lookahead);
  CHECK(w.y() > S(0.79) && std::fabs(double(w.x())) < 1e-4);
  // Nominal partly along the boundary (progress >= pi_0): no tie-break, the plain projection.
  const Vec2<S> oblique(S(0.8), S(0.8) / up.lookahead);  // z_nom = (0.8, 0.8)
  Vec2<S> plain;
  filter_unicycle(sp, up, S(0), Vec2<S>::Zero().eval(), &ahead, 1, none, 0, oblique, plain, qp,
                  S(0), false);
  filter_unicycle(sp, up, S(0), Vec2<S>::Zero().eval(), &ahead, 1, none, 0, oblique, u, qp);
  CHECK(u == plain);
  CHECK_NEAR(u.x(), 0, 1e-5);
  CHECK_NEAR(u.y(), 0.8 / 0.2, 1e-4);
}

// Two unicycles head-on, each toward the other's start, exactly symmetric (on one line, facing
// each other): without the tie-break they stop d apart (until rounding lets them slip); with it
// both get past and reach their goals within 7 s, d apart at every step. Returns the step both
// were within 0.05 of their goals (-1: not in `steps`).
template <class S>
int head_on(bool tie_break, int steps, double& least) {
  SafetyParams<S> sp;
  sp.min_separation = S(0.5);
  const UnicycleParams<S> up = deadlock_unicycle<S>();
  const S dt = S(1e-3);
  UnicycleState<S> a, b;
  a.x = S(-2);
  b.x = S(2);
  b.theta = S(3.14159265358979323846);
  const Vec2<S> ga = lookahead_point(b.x, b.y, b.theta, up.lookahead),
                gb = lookahead_point(a.x, a.y, a.theta, up.lookahead);
  Qp2<S, kRows> qp;
  least = 1e300;
  const auto none = static_cast<const Obstacle<S>*>(nullptr);
  for (int k = 0; k < steps; ++k) {
    const BodyState<S> la = lookahead_body(a, up.lookahead), lb = lookahead_body(b, up.lookahead);
    if ((la.p - ga).norm() < S(0.05) && (lb.p - gb).norm() < S(0.05)) return k;
    const SafetyPeer<S> pa{la.p, la.v, S(0.5)}, pb{lb.p, lb.v, S(0.5)};
    Vec2<S> ua, ub;
    filter_unicycle(sp, up, a.theta, la.p, &pb, 1, none, 0, slot_command(a, up, ga), ua, qp, S(0),
                    tie_break);
    filter_unicycle(sp, up, b.theta, lb.p, &pa, 1, none, 0, slot_command(b, up, gb), ub, qp, S(0),
                    tie_break);
    CHECK(command_scale(ua.x(), ua.y(), up) >= S(1) - S(1e-4));
    a.v = ua.x();
    a.omega = ua.y();
    b.v = ub.x();
    b.omega = ub.y();
    integrate_exact(a, dt);
    integrate_exact(b, dt);
    least = std::fmin(least, double((lookahead_point(a.x, a.y, a.theta, up.lookahead) -
                                     lookahead_point(b.x, b.y, b.theta, up.lookahead)).norm()));
  }
  return -1;
}

// A unicycle whose formation slot is straight behind an obstacle (a rectangle, then a hexagon),
// its nominal pushing it into the middle of the inflated ellipse: without the tie-break it
// stops at the margin for good; with it, it slides round (counterclockwise) and reaches the slot
// within 20 s, the margin kept at every step. Returns the step it reached the slot (-1: never).
template <class S>
int behind_obstacle(bool tie_break, const Obstacle<S>& ob, int steps, double& least) {
  SafetyParams<S> sp;
  sp.min_separation = S(0.5);
  sp.obstacle_margin = S(0.3);
  const UnicycleParams<S> up = deadlock_unicycle<S>();
  const S dt = S(1e-3);
  UnicycleState<S> a;
  a.x = S(-1);
  const Vec2<S> goal(S(8), S(0));
  Qp2<S, kRows> qp;
  least = 1e300;
  for (int k = 0; k < steps; ++k) {
    const Vec2<S> p = lookahead_point(a.x, a.y, a.theta, up.lookahead);
    if ((p - goal).norm() < S(0.05)) return k;
    Vec2<S> u;
    filter_unicycle(sp, up, a.theta, p, static_cast<const SafetyPeer<S>*>(nullptr), 0, &ob, 1,
                    slot_command(a, up, goal), u, qp, S(0), tie_break);
    a.v = u.x();
    a.omega = u.y();
    integrate_exact(a, dt);
    // The inflated ellipse's level (S2) of the look-ahead point: >= 0 outside.
    const Vec2<S> q = lookahead_point(a.x, a.y, a.theta, up.lookahead), d = q - ob.center();
    least = std::fmin(least, double(d.dot(inflated_gradient(ob, d, sp.obstacle_margin)) - S(1)));
  }
  return -1;
}

template <class S>
void deadlock() {
  const double tol = 1e-4;  // of the level (S2): sampled at dt = 1e-3, not continuous
  double least = 0;
  // Head-on.
  // (Without it, only rounding breaks the symmetry - b's heading pi is not exact: they slip
  // past after 10 s in float, 16 s in double. With it: 4.8 s.)
  const int k0 = head_on<S>(false, 7000, least);
  std::printf("head-on unicycles, no tie-break: least distance %.6f, at the goals after %d "
              "steps (-1: not in 7000)\n", least, k0);
  CHECK(k0 < 0);
  CHECK(least >= 0.5 * (1 - 1e-3));
  const int k = head_on<S>(true, 7000, least);
  std::printf("head-on unicycles, tie-break: both at their goals after %d steps, least "
              "distance %.6f\n", k, least);
  CHECK(k > 0 && k < 7000);
  CHECK(least >= 0.5 * (1 - 1e-3));
  // Behind an obstacle: a rectangle and a hexagon, both centred on the line to the slot.
  Vec2<S> hexv[6];
  for (int i = 0; i < 6; ++i)
    hexv[i] = Vec2<S>(S(3.5 + 1.5 * std::cos(1.0471975511965976 * i)),
                      S(1.5 * std::sin(1.0471975511965976 * i)));
  ConvexPolygon<S, 6> hex;
  CHECK(hex.set(hexv, 6) == PolygonCheck::kOk);
  const Obstacle<S> obstacles[2] = {Obstacle<S>(Vec2<S>(S(3.5), S(0)), Vec2<S>(S(1), S(1.5))),
                                    hex.obstacle()};
  for (const Obstacle<S>& ob : obstacles) {
    CHECK(behind_obstacle<S>(false, ob, 30000, least) < 0);
    CHECK(least >= -tol);
    const int kb = behind_obstacle<S>(true, ob, 30000, least);
    std::printf("unicycle behind an obstacle, tie-break: at its slot after %d steps, least "
                "level %.3g\n", kb, least);
    CHECK(kb > 0 && kb <= 20000);
    CHECK(least >= -tol);
  }
}

template <class S>
void parameters() {
  SafetyParams<S> s;
  CHECK(invalid_parameter(s) == nullptr);
  s.min_separation = S(-1);
  CHECK(std::strcmp(invalid_parameter(s), "min_separation") == 0);
  s = SafetyParams<S>{};
  s.obstacle_margin = S(NAN);
  CHECK(std::strcmp(invalid_parameter(s), "obstacle_margin") == 0);
  s = SafetyParams<S>{};
  s.gain = S(0);
  CHECK(std::strcmp(invalid_parameter(s), "gain") == 0);
}

}  // namespace

int main() {
  point_pairs<float>();
  point_pairs<double>();
  nearest_admissible<float>();
  nearest_admissible<double>();
  infeasible_brakes<float>();
  infeasible_brakes<double>();
  unicycle_pairs<float>();
  unicycle_pairs<double>();
  obstacle_margin<float>();
  obstacle_margin<double>();
  tie_break_closed_form<float>();
  tie_break_closed_form<double>();
  deadlock<float>();
  deadlock<double>();
  parameters<float>();
  parameters<double>();
  TEST_MAIN_END();
}
