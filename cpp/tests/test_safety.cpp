// Behaviour of safety.hpp: crafted head-on and crossing pairs (point robots and unicycles) stay at
// least min_separation apart when each filters its own command (decentralized, half each);
// robots that already touch are pushed apart; a robot driven at an obstacle stays outside the
// inflated ellipse; the filtered command is the nearest admissible one (against the closed-form
// projection on the one binding row); an empty program brakes and says so; the filter off, or not
// binding, returns the nominal command bit for bit. Float and double.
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
  parameters<float>();
  parameters<double>();
  TEST_MAIN_END();
}
