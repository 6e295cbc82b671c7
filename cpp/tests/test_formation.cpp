// Behaviour of formation.hpp: circle pull (5), charge push (6), saturation (NOTES 7), Lemma 1.
#include <cmath>
#include <limits>
#include <type_traits>

#include "check.hpp"
#include "ringleader/formation.hpp"

using namespace ringleader;

namespace {

template <class S>
bool is_double() {
  return std::is_same<S, double>::value;
}

template <class S>
void circle_pull_sign_and_magnitude() {
  const S tol = is_double<S>() ? S(1e-12) : S(1e-4);
  const Vec2<S> c(S(1), S(2));
  const S alpha = S(3), ks = S(2);
  const S angles[] = {S(0), S(0.7), S(2), S(-2.5)};
  for (S th : angles) {
    const Vec2<S> u(std::cos(th), std::sin(th));
    Status st = kOk;
    // Outside (distance 5): pulls in, magnitude ks 5 (25 - 9) = 160.
    Vec2<S> f = circle_pull(Vec2<S>(c + S(5) * u), c, alpha, ks, st);
    CHECK(f.dot(u) < S(0));
    CHECK_NEAR(f.norm(), 160, tol * 160);
    CHECK_NEAR(std::fabs(f.x() * u.y() - f.y() * u.x()), 0, tol * 160);  // radial
    // Inside (distance 1): pushes out, magnitude 2 * 1 * 8 = 16.
    f = circle_pull(Vec2<S>(c + u), c, alpha, ks, st);
    CHECK(f.dot(u) > S(0));
    CHECK_NEAR(f.norm(), 16, tol * 16);
    // On the circle: (nearly) zero.
    f = circle_pull(Vec2<S>(c + alpha * u), c, alpha, ks, st);
    CHECK(f.norm() < S(100) * tol);
    CHECK(st == kOk);
  }
  Status st = kOk;
  // Exactly representable points on the circle: exactly zero.
  CHECK(circle_pull(Vec2<S>(S(4), S(2)), c, alpha, ks, st) == Vec2<S>::Zero());
  CHECK(circle_pull(Vec2<S>(S(1), S(-1)), c, alpha, ks, st) == Vec2<S>::Zero());
  CHECK(st == kOk);
  // At the centre: zero and kAtCentre.
  const Vec2<S> f = circle_pull(c, c, alpha, ks, st);
  CHECK(f == Vec2<S>::Zero());
  CHECK((st & kAtCentre) != 0);
}

template <class S>
void charge_push_inverse_square() {
  const S tol = is_double<S>() ? S(1e-13) : S(1e-6);
  const S kr = S(0.15), qk = S(10), qi = S(4), md = S(1e-6);
  Status st = kOk;
  const Vec2<S> pk(S(1), S(1)), pi(S(4), S(5));  // r = 5
  const Vec2<S> f = charge_push(pk, qk, pi, qi, kr, md, st);
  CHECK_NEAR(f.norm(), 0.15 * 10 * 4 / 25.0, tol);
  const Vec2<S> u = (pk - pi) / S(5);
  CHECK_NEAR(f.dot(u), f.norm(), tol);  // along (pk - pi): away from i
  // Inverse square: twice as far, a quarter of the push.
  const Vec2<S> f2 = charge_push(Vec2<S>(pi + S(10) * u), qk, pi, qi, kr, md, st);
  CHECK_NEAR(f2.norm(), f.norm() / S(4), tol);
  // Newton's third law.
  const Vec2<S> g = charge_push(pi, qi, pk, qk, kr, md, st);
  CHECK_NEAR(g.x(), -f.x(), tol);
  CHECK_NEAR(g.y(), -f.y(), tol);
  CHECK(st == kOk);
  // Zero charge: nothing.
  CHECK(charge_push(pk, S(0), pi, qi, kr, md, st) == Vec2<S>::Zero());
  // Softening: closer than min_distance stays finite, flags kCoincident, and never exceeds the
  // push at min_distance.
  const S cap = kr * qk * qi / (md * md);
  const S gaps[] = {S(1e-7), S(1e-9), S(1e-20), S(0)};
  for (S gap : gaps) {
    Status s2 = kOk;
    const Vec2<S> h = charge_push(Vec2<S>(pi + Vec2<S>(gap, S(0))), qk, pi, qi, kr, md, s2);
    CHECK(std::isfinite(h.x()) && std::isfinite(h.y()));
    CHECK((s2 & kCoincident) != 0);
    CHECK(h.norm() <= cap * S(1.0001));
    CHECK(h.x() >= S(0) && h.y() == S(0));
  }
  // Just outside min_distance: not flagged.
  Status s3 = kOk;
  charge_push(Vec2<S>(pi + Vec2<S>(S(2e-6), S(0))), qk, pi, qi, kr, md, s3);
  CHECK(s3 == kOk);
}

template <class S>
void saturation() {
  const S tol = is_double<S>() ? S(1e-13) : S(1e-5);
  Status st = kOk;
  Vec2<S> f = saturate(Vec2<S>(S(30), S(40)), S(10), st);
  CHECK_NEAR(f.x(), 6, tol);
  CHECK_NEAR(f.y(), 8, tol);
  CHECK_NEAR(f.norm(), 10, tol);
  CHECK((st & kSaturated) != 0);
  st = kOk;
  f = saturate(Vec2<S>(S(-3), S(4)), S(10), st);
  CHECK(f == Vec2<S>(S(-3), S(4)));
  CHECK(st == kOk);
  f = saturate(Vec2<S>(S(300), S(-400)), S(0), st);
  CHECK(f == Vec2<S>(S(300), S(-400)));
  f = saturate(Vec2<S>(S(300), S(-400)), S(-5), st);
  CHECK(f == Vec2<S>(S(300), S(-400)));
  CHECK(st == kOk);
  // Exactly at the limit: unchanged.
  f = saturate(Vec2<S>(S(6), S(8)), S(10), st);
  CHECK(f == Vec2<S>(S(6), S(8)));
  CHECK(st == kOk);
}

// Lemma 1: the first-order system (2), xdot = -(x - xc)(r^2 - alpha^2), converges to the circle
// r = alpha from any start but the centre, along a ray (theta constant).
template <class S>
void lemma1() {
  const bool dbl = is_double<S>();
  const Vec2<S> c(S(-1), S(0.5));
  const S alpha = S(3);
  const S r0s[] = {S(0.2), S(1), S(2.9), S(3.1), S(4), S(5)};
  const S th0s[] = {S(0.3), S(2.2), S(-1.4)};
  for (S r0 : r0s)
    for (S th0 : th0s) {
      Vec2<S> x = c + r0 * Vec2<S>(std::cos(th0), std::sin(th0));
      const S th_start = std::atan2(x.y() - c.y(), x.x() - c.x());
      const S h = S(1e-3);
      for (int k = 0; k < 6000; ++k) {
        Status st = kOk;
        x += h * circle_pull(x, c, alpha, S(1), st);
      }
      const Vec2<S> d = x - c;
      CHECK_NEAR(d.norm(), 3, dbl ? 1e-9 : 1e-5);
      CHECK_NEAR(std::atan2(d.y(), d.x()), th_start, dbl ? 1e-12 : 1e-4);
    }
}

template <class S>
void run() {
  circle_pull_sign_and_magnitude<S>();
  charge_push_inverse_square<S>();
  saturation<S>();
  lemma1<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
