// Behaviour of dynamics.hpp: the exact zero-order-hold step of eq. (1), M x'' + (B + kd) x' = f.
#include <cmath>
#include <limits>

#include "check.hpp"
#include "ringleader/dynamics.hpp"

using namespace ringleader;

namespace {

// Closed-form solution of M x'' + c x' = f (constant f) from (x0, v0) after time t, in long double.
struct Exact {
  long double x, v;
};
Exact exact(long double M, long double c, long double x0, long double v0, long double f,
            long double t) {
  if (c == 0.0L) return {x0 + v0 * t + f * t * t / (2 * M), v0 + f * t / M};
  const long double a = c / M;
  const long double e = std::exp(-a * t);
  const long double vt = f / c;
  return {x0 + vt * t + (v0 - vt) * (1 - e) / a, vt + (v0 - vt) * e};
}

template <class S>
S rel(S a, long double b) {
  const long double d = std::fabs(static_cast<long double>(a) - b);
  const long double s = std::fabs(b) > 1.0L ? std::fabs(b) : 1.0L;
  return static_cast<S>(d / s);
}

template <class S>
void closed_form() {
  const S tol = std::is_same<S, double>::value ? S(1e-12) : S(2e-6);
  const BodyModel<S> m{S(2), S(1), S(9)};  // a = 5
  const S hs[] = {S(1e-3), S(0.01), S(0.1), S(0.5), S(1), S(3)};
  for (S h : hs) {
    ZohStep<S> z;
    CHECK(z.set(m, h));
    BodyState<S> s;
    s.p = Vec2<S>(S(1), S(-2));
    s.v = Vec2<S>(S(0.5), S(3));
    const Vec2<S> f(S(7), S(-4));
    z.apply(s, f);
    const Exact ex = exact(2, 10, 1, 0.5L, 7, h), ey = exact(2, 10, -2, 3, -4, h);
    CHECK(rel(s.p.x(), ex.x) < tol);
    CHECK(rel(s.v.x(), ex.v) < tol);
    CHECK(rel(s.p.y(), ey.x) < tol);
    CHECK(rel(s.v.y(), ey.v) < tol);
    // Constant f: n steps of h are exact at n h, too (no accumulation beyond rounding).
    BodyState<S> s2;
    s2.v = Vec2<S>(S(-1), S(0));
    const int n = 20;
    for (int k = 0; k < n; ++k) z.apply(s2, f);
    const Exact e2 = exact(2, 10, 0, -1, 7, static_cast<long double>(h) * n);
    CHECK(rel(s2.p.x(), e2.x) < S(50) * tol);
    CHECK(rel(s2.v.x(), e2.v) < S(50) * tol);
  }
}

template <class S>
void terminal_velocity() {
  const BodyModel<S> m{S(1), S(1), S(9)};
  ZohStep<S> z;
  CHECK(z.set(m, S(0.1)));
  BodyState<S> s;
  s.v = Vec2<S>(S(-3), S(2));
  const Vec2<S> f(S(8), S(-5));
  for (int k = 0; k < 1000; ++k) z.apply(s, f);
  const S tol = std::is_same<S, double>::value ? S(1e-13) : S(1e-6);
  CHECK_NEAR(s.v.x(), S(8) / S(10), tol);
  CHECK_NEAR(s.v.y(), S(-5) / S(10), tol);
}

// The series branch (a h < 1e-4) and the expm1 branch must agree at the switch point: both are
// compared with the exact coefficients.
template <class S>
void series_branch_matches_exp_branch() {
  const bool dbl = std::is_same<S, double>::value;
  const S h = S(1e-3);
  for (int side = -1; side <= 1; side += 2) {
    // c / M * h = 1e-4 (1 +- 1e-3): just below (series) / just above (exp branch).
    const long double ah = 1e-4L * (1 + side * 1e-3L);
    const BodyModel<S> m{S(1), static_cast<S>(ah / 1e-3L), S(0)};
    ZohStep<S> z;
    CHECK(z.set(m, h));
    const long double c = static_cast<long double>(m.damping), hl = static_cast<long double>(h);
    const long double a = c;  // M = 1
    const long double ahl = a * hl;
    const long double om = -std::expm1(-ahl);
    const long double ev = 1 - om, xv = om / a, vf = om / c;
    // h - (1 - e^{-ah})/a by series, to avoid the cancellation in the reference itself.
    const long double xf = hl * hl / 2 * (1 - ahl / 3 + ahl * ahl / 12 - ahl * ahl * ahl / 60);
    const S tol = dbl ? S(1e-11) : S(1e-5);
    CHECK(rel(z.ev, ev) < tol);
    CHECK(std::fabs(static_cast<long double>(z.xv) - xv) / xv < tol);
    CHECK(std::fabs(static_cast<long double>(z.vf) - vf) / vf < tol);
    // xf: relative accuracy of the force's position increment (h^2 / 2M scale).
    const long double exf = std::fabs(static_cast<long double>(z.xf) - xf) / xf;
    CHECK(exf < tol);
    if (!(exf < tol))
      std::printf("  [%s] side %d: xf relative error %.3Lg (series/exp switch at ah = 1e-4)\n",
                  dbl ? "double" : "float", side, exf);
  }
}

// Accuracy of all four coefficients for a h from 1e-8 to 50, including either side of any branch
// switch (1e-4, 1e-2, 1): float and double within a few hundred ulp of the exact values.
template <class S>
void coefficients_accurate_for_all_damping() {
  const bool dbl = std::is_same<S, double>::value;
  const S tol = dbl ? S(1e-13) : S(2e-6);
  const long double zs[] = {1e-8L, 1e-6L, 0.99e-4L, 1.01e-4L, 1e-3L, 0.99e-2L, 1.01e-2L, 0.1L,
                            0.5L, 0.999L, 1.001L, 2, 5, 20, 50};
  for (long double zz : zs) {
    const S h = S(0.01);
    const BodyModel<S> m{S(2), static_cast<S>(zz * 2 / 0.01L), S(0)};
    ZohStep<S> z;
    CHECK(z.set(m, h));
    const long double M = 2, c = static_cast<long double>(m.damping), hl = static_cast<long double>(h);
    const long double a = c / M, ah = a * hl;
    const long double om = -std::expm1(-ah);
    long double phi2 = 0;  // (e^{-z} - 1 + z) / z^2
    if (ah < 0.5L) {
      for (int n = 30; n >= 0; --n) {
        long double f = 1;
        for (int i = 2; i <= n + 2; ++i) f *= i;
        phi2 = 1 / f - ah * phi2;
      }
    } else {
      phi2 = (std::expm1(-ah) + ah) / (ah * ah);
    }
    const long double ev = std::exp(-ah), xv = om / a, vf = om / c, xf = hl * hl * phi2 / M;
    const long double e[4] = {std::fabs(z.ev - ev) / ev, std::fabs(z.xv - xv) / xv,
                              std::fabs(z.vf - vf) / vf, std::fabs(z.xf - xf) / xf};
    for (int i = 0; i < 4; ++i) {
      CHECK(e[i] < tol);
      if (!(e[i] < tol))
        std::printf("  [%s] a h = %.4Lg: coefficient %d relative error %.3Lg\n",
                    dbl ? "double" : "float", ah, i, e[i]);
    }
  }
}

template <class S>
void zero_damping() {
  const BodyModel<S> m{S(2), S(0), S(0)};
  ZohStep<S> z;
  const S h = S(0.25);
  CHECK(z.set(m, h));
  BodyState<S> s;
  s.p = Vec2<S>(S(1), S(2));
  s.v = Vec2<S>(S(3), S(-1));
  const Vec2<S> f(S(4), S(8));
  z.apply(s, f);
  const S tol = std::is_same<S, double>::value ? S(1e-14) : S(1e-6);
  CHECK_NEAR(s.p.x(), 1 + 3 * 0.25 + 4 * 0.0625 / 4, tol);
  CHECK_NEAR(s.p.y(), 2 - 0.25 + 8 * 0.0625 / 4, tol);
  CHECK_NEAR(s.v.x(), 3 + 4 * 0.25 / 2, tol);
  CHECK_NEAR(s.v.y(), -1 + 8 * 0.25 / 2, tol);
}

template <class S>
void invalid_model_rejected() {
  ZohStep<S> z;
  CHECK(z.set(BodyModel<S>{S(1), S(1), S(9)}, S(0.01)));
  const ZohStep<S> before = z;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  CHECK(!z.set(BodyModel<S>{S(0), S(1), S(9)}, S(0.01)));
  CHECK(!z.set(BodyModel<S>{S(-1), S(1), S(9)}, S(0.01)));
  CHECK(!z.set(BodyModel<S>{nan, S(1), S(9)}, S(0.01)));
  CHECK(!z.set(BodyModel<S>{S(1), S(-1), S(9)}, S(0.01)));
  CHECK(!z.set(BodyModel<S>{S(1), S(1), S(-9)}, S(0.01)));
  CHECK(!z.set(BodyModel<S>{S(1), S(1), S(9)}, S(0)));
  CHECK(!z.set(BodyModel<S>{S(1), S(1), S(9)}, S(-0.01)));
  CHECK(!z.set(BodyModel<S>{S(1), S(1), S(9)}, nan));
  CHECK(z.ev == before.ev && z.vf == before.vf && z.xv == before.xv && z.xf == before.xf);
  // A default ZohStep is the identity on position/velocity (ev = 1, the rest 0).
  ZohStep<S> d;
  BodyState<S> s;
  s.p = Vec2<S>(S(1), S(2));
  s.v = Vec2<S>(S(3), S(4));
  d.apply(s, Vec2<S>(S(5), S(6)));
  CHECK(s.p == Vec2<S>(S(1), S(2)) && s.v == Vec2<S>(S(3), S(4)));
}

template <class S>
void run() {
  closed_form<S>();
  terminal_velocity<S>();
  series_branch_matches_exp_branch<S>();
  coefficients_accurate_for_all_damping<S>();
  zero_damping<S>();
  invalid_model_rejected<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
