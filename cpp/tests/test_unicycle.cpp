// Behaviour of unicycle.hpp: the exact arc integrator against the closed form for constant
// (v, omega), the straight-line limit, the look-ahead map (U2) and its inverse, the Jacobian (U3)
// against a finite difference and its inverse (U4), direction-preserving saturation, the
// reference model's command, and the parameter checks. Float and double.
#include <cmath>
#include <cstring>
#include <type_traits>

#include "check.hpp"
#include "ringleader/unicycle.hpp"

using namespace ringleader;

namespace {

template <class S>
void arc_closed_form() {
  const bool dbl = std::is_same<S, double>::value;
  const double tol = dbl ? 1e-11 : 2e-4;
  const double cases[][3] = {{1.0, 0.5, 0.3}, {0.7, -2.0, -1.0}, {-0.4, 1.3, 2.9}, {2.0, 1e-9, 0.1}};
  for (const auto& c : cases) {
    const double v = c[0], w = c[1], th0 = c[2];
    UnicycleState<S> s;
    s.x = S(1);
    s.y = S(-2);
    s.theta = S(th0);
    s.v = S(v);
    s.omega = S(w);
    // 1000 steps of 0.005 (T = 5).
    for (int i = 0; i < 1000; ++i) integrate_exact(s, S(0.005));
    const double T = 5.0;
    double x, y;
    if (std::fabs(w) > 1e-6) {
      x = 1 + v / w * (std::sin(th0 + w * T) - std::sin(th0));
      y = -2 - v / w * (std::cos(th0 + w * T) - std::cos(th0));
    } else {  // second order in w is below 1e-8 here
      x = 1 + v * T * std::cos(th0 + w * T / 2);
      y = -2 + v * T * std::sin(th0 + w * T / 2);
    }
    CHECK_NEAR(s.x, x, tol * 10);
    CHECK_NEAR(s.y, y, tol * 10);
    CHECK_NEAR(std::cos(double(s.theta)), std::cos(th0 + w * T), tol);
    CHECK_NEAR(std::sin(double(s.theta)), std::sin(th0 + w * T), tol);
    CHECK(s.theta >= S(-3.1415927) && s.theta <= S(3.1415927));
    // One step of T lands at the same place: exact for constant (v, omega), not a small-step
    // approximation.
    UnicycleState<S> one;
    one.x = S(1);
    one.y = S(-2);
    one.theta = S(th0);
    one.v = S(v);
    one.omega = S(w);
    integrate_exact(one, S(T));
    CHECK_NEAR(one.x, s.x, tol * 10);
    CHECK_NEAR(one.y, s.y, tol * 10);
  }
}

template <class S>
void straight_line_limit() {
  // omega = 0 exactly: a straight line, exactly; tiny omega: finite and continuous with it.
  UnicycleState<S> s;
  s.theta = S(0.6);
  s.v = S(2);
  integrate_exact(s, S(1.5));
  CHECK_NEAR(s.x, 3.0 * std::cos(double(S(0.6))), 1e-6);
  CHECK_NEAR(s.y, 3.0 * std::sin(double(S(0.6))), 1e-6);
  CHECK(s.theta == S(0.6));
  for (const double w : {1e-30, 1e-12, -1e-7, 1e-3}) {
    UnicycleState<S> t;
    t.theta = S(0.6);
    t.v = S(2);
    t.omega = S(w);
    integrate_exact(t, S(1.5));
    CHECK(std::isfinite(t.x) && std::isfinite(t.y));
    CHECK_NEAR(t.x, s.x, 4e-3);
    CHECK_NEAR(t.y, s.y, 4e-3);
  }
  // sinc: continuous across the series/closed-form switch, 1 at 0.
  CHECK(sinc(S(0)) == S(1));
  CHECK_NEAR(sinc(S(0.0099999)), std::sin(0.0099999) / 0.0099999, 1e-7);
  CHECK_NEAR(sinc(S(0.0100001)), std::sin(0.0100001) / 0.0100001, 1e-7);
}

template <class S>
void lookahead_map() {
  const bool dbl = std::is_same<S, double>::value;
  const S l = S(0.15);
  for (int k = 0; k < 16; ++k) {
    const S th = S(-3.1 + 0.41 * k);
    const Vec2<S> p = lookahead_point(S(2), S(-1), th, l);
    CHECK_NEAR((p - Vec2<S>(S(2), S(-1))).norm(), l, 1e-6);
    const Vec2<S> back = axle_centre(p, th, l);
    CHECK_NEAR(back.x(), 2, dbl ? 1e-14 : 1e-6);
    CHECK_NEAR(back.y(), -1, dbl ? 1e-14 : 1e-6);
    // (U3) against a finite difference of (U2) along the exact motion (double only: float's
    // difference quotient is too coarse to say anything).
    if (dbl) {
      UnicycleState<S> s;
      s.x = S(2);
      s.y = S(-1);
      s.theta = th;
      s.v = S(0.8);
      s.omega = S(-1.7);
      const S h = S(1e-6);
      UnicycleState<S> a = s, b = s;
      b.v = a.v = s.v;
      integrate_exact(b, h);
      a.v = -s.v;
      a.omega = -s.omega;
      integrate_exact(a, h);  // backwards
      const Vec2<S> d = (lookahead_point(b.x, b.y, b.theta, l) - lookahead_point(a.x, a.y, a.theta, l)) /
                        (S(2) * h);
      const Vec2<S> j = lookahead_velocity(th, s.v, s.omega, l);
      CHECK_NEAR(d.x(), j.x(), 1e-8);
      CHECK_NEAR(d.y(), j.y(), 1e-8);
    }
    // (U4) inverts (U3).
    const Vec2<S> u = command_for_velocity(th, lookahead_velocity(th, S(0.3), S(2.5), l), l);
    CHECK_NEAR(u.x(), 0.3, dbl ? 1e-14 : 1e-5);
    CHECK_NEAR(u.y(), 2.5, dbl ? 1e-13 : 1e-4);
    const Vec2<S> w(S(-0.4), S(0.9));
    const Vec2<S> w2 = lookahead_velocity(th, command_for_velocity(th, w, l).x(),
                                          command_for_velocity(th, w, l).y(), l);
    CHECK_NEAR(w2.x(), w.x(), dbl ? 1e-14 : 1e-6);
    CHECK_NEAR(w2.y(), w.y(), dbl ? 1e-14 : 1e-6);
  }
}

template <class S>
void saturation_keeps_direction() {
  UnicycleParams<S> u;
  u.lookahead = S(0.1);
  u.max_speed = S(0.5);
  u.max_turn_rate = S(2);
  u.wheel_base = S(0.2);
  u.max_wheel_speed = S(0.55);
  const S th = S(0.7);
  const Vec2<S> wants[] = {Vec2<S>(S(3), S(0.1)), Vec2<S>(S(-0.1), S(1)), Vec2<S>(S(0.2), S(-0.3)),
                           Vec2<S>(S(-4), S(-4))};
  for (const Vec2<S>& w : wants) {
    Status st = kOk;
    const Vec2<S> raw = command_for_velocity(th, w, u.lookahead);
    const Vec2<S> c = saturate_command(raw, u, st);
    CHECK(std::fabs(double(c.x())) <= double(u.max_speed) * (1 + 1e-6));
    CHECK(std::fabs(double(c.y())) <= double(u.max_turn_rate) * (1 + 1e-6));
    CHECK(std::fabs(double(c.x() + c.y() * S(0.1))) <= 0.55 * (1 + 1e-6));
    CHECK(std::fabs(double(c.x() - c.y() * S(0.1))) <= 0.55 * (1 + 1e-6));
    const Vec2<S> got = lookahead_velocity(th, c.x(), c.y(), u.lookahead);
    // Same direction as wanted (parallel, same sense), never longer.
    CHECK_NEAR(got.x() * w.y() - got.y() * w.x(), 0, 1e-5 * double(w.norm() * got.norm()) + 1e-9);
    CHECK(got.dot(w) > S(0));
    CHECK(got.norm() <= w.norm() * S(1.000001));
    const bool within = command_scale(raw.x(), raw.y(), u) == S(1);
    CHECK(((st & kSaturated) != 0) == !within);
    if (within) CHECK(c == raw);
  }
  // A small command passes unchanged, bit for bit.
  Status st = kOk;
  const Vec2<S> small(S(0.1), S(0.3));
  CHECK(saturate_command(small, u, st) == small);
  CHECK(st == kOk);
  // Non-finite: stop, flagged.
  CHECK(saturate_command(Vec2<S>(S(NAN), S(0)), u, st) == Vec2<S>::Zero());
  CHECK((st & kNonFiniteOutput) != 0);
}

template <class S>
void reference_model() {
  // Unsaturated, the look-ahead point is commanded at the ZOH velocity of eq. (1) at the end of
  // the step: exactly what the paper's point mass would have.
  BodyModel<S> m;
  ZohStep<S> z;
  CHECK(z.set(m, S(0.001)));
  UnicycleParams<S> u;
  UnicycleState<S> s;
  s.theta = S(1.1);
  s.v = S(0.4);
  s.omega = S(-0.5);
  const Vec2<S> f(S(3), S(-2));
  Status st = kOk;
  const Vec2<S> c = reference_command(s, u, z, f, st);
  CHECK(st == kOk);
  BodyState<S> point = lookahead_body(s, u.lookahead);
  z.apply(point, f);
  const Vec2<S> w = lookahead_velocity(s.theta, c.x(), c.y(), u.lookahead);
  CHECK_NEAR(w.x(), point.v.x(), 1e-5);
  CHECK_NEAR(w.y(), point.v.y(), 1e-5);
}

template <class S>
void parameters() {
  UnicycleParams<S> u;
  CHECK(invalid_parameter(u) == nullptr);
  const char* rule = nullptr;
  u.lookahead = S(0);
  CHECK(std::strcmp(invalid_parameter(u, &rule), "lookahead") == 0);
  CHECK(rule != nullptr);
  u = UnicycleParams<S>{};
  u.max_speed = S(-1);
  CHECK(std::strcmp(invalid_parameter(u), "max_speed") == 0);
  u = UnicycleParams<S>{};
  u.max_turn_rate = S(NAN);
  CHECK(std::strcmp(invalid_parameter(u), "max_turn_rate") == 0);
  u = UnicycleParams<S>{};
  u.wheel_base = S(-0.1);
  CHECK(std::strcmp(invalid_parameter(u), "wheel_base") == 0);
  u = UnicycleParams<S>{};
  u.max_wheel_speed = S(0);
  CHECK(std::strcmp(invalid_parameter(u), "max_wheel_speed") == 0);
  u = UnicycleParams<S>{};
  u.max_speed = S(INFINITY);  // +inf: no limit
  CHECK(invalid_parameter(u) == nullptr);
}

}  // namespace

int main() {
  arc_closed_form<float>();
  arc_closed_form<double>();
  straight_line_limit<float>();
  straight_line_limit<double>();
  lookahead_map<float>();
  lookahead_map<double>();
  saturation_keeps_direction<float>();
  saturation_keeps_direction<double>();
  reference_model<float>();
  reference_model<double>();
  parameters<float>();
  parameters<double>();
  TEST_MAIN_END();
}
