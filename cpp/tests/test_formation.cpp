// Behaviour of formation.hpp: circle pull (5), charge push (6), saturation (paper-notes 7),
// Lemma 1.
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

// charges.hpp: the one sum of eq. (6). One robot against a set (skipping its own entry, or an
// entry that is not where the robot is: a held copy of itself) is the pair-by-pair sum over
// the others; the all-pairs sum (the AVX-512 kernel where this build targets it) equals the
// one-robot sum for each; min_d2 is the least distance to the others.
template <class S>
void charge_sums_one_and_all() {
  const double tol = is_double<S>() ? 1e-12 : 2e-5;
  const S kr = S(0.7), md = S(1e-3);
  constexpr int n = 21;
  S x[n], y[n], q[n], fx[n], fy[n];
  int id[n];
  unsigned seed = 7u;
  auto rnd = [&seed]() {
    seed = seed * 1664525u + 1013904223u;
    return S((seed >> 8) & 0xffff) / S(65536);
  };
  for (int i = 0; i < n; ++i) {
    x[i] = S(10) * rnd();
    y[i] = S(10) * rnd();
    q[i] = S(1) + S(4) * rnd();
    id[i] = 100 - 3 * i;
  }
  Charges<S> c;
  c.x = x;
  c.y = y;
  c.q = q;
  c.id = id;
  c.n = n;
  Status sa = kOk;
  const S m2all = charge_push_all(c, kr, md, fx, fy, sa);
  CHECK(sa == kOk);
  S least = std::numeric_limits<S>::infinity();
  for (int k = 0; k < n; ++k) {
    const Vec2<S> pk(x[k], y[k]);
    Vec2<S> want = Vec2<S>::Zero();
    S want_m2 = std::numeric_limits<S>::infinity();
    Status st = kOk;
    for (int i = 0; i < n; ++i) {
      if (i == k) continue;
      want += charge_push(pk, q[k], Vec2<S>(x[i], y[i]), q[i], kr, md, st);
      want_m2 = std::fmin(want_m2, (pk - Vec2<S>(x[i], y[i])).squaredNorm());
    }
    S m2 = S(-1);
    const Vec2<S> got = charge_push_sum(pk, q[k], id[k], c, k, kr, md, m2, st);
    CHECK_NEAR((got - want).norm(), 0, tol * double(want.norm()));
    CHECK_NEAR(m2, want_m2, tol * double(want_m2));
    CHECK_NEAR((Vec2<S>(fx[k], fy[k]) - want).norm(), 0, tol * double(want.norm()));
    least = std::fmin(least, want_m2);
    // Its entry somewhere else (a held copy of itself): still left out.
    const S keep_x = x[k];
    x[k] = keep_x + S(0.5);
    const Vec2<S> held = charge_push_sum(pk, q[k], id[k], c, k, kr, md, m2, st);
    x[k] = keep_x;
    CHECK_NEAR((held - want).norm(), 0, tol * double(want.norm()));
    CHECK(st == kOk);
  }
  CHECK_NEAR(m2all, least, tol * double(least));
  // No others: nothing, and min_d2 = +inf.
  c.n = 1;
  S m2 = S(0);
  Status st = kOk;
  CHECK(charge_push_sum(Vec2<S>(x[0], y[0]), q[0], id[0], c, 0, kr, md, m2, st) ==
        Vec2<S>::Zero());
  CHECK(std::isinf(m2) && st == kOk);
}

// The coincident rule: two robots at one point push each other apart along +-x by id, at the
// floored magnitude kr q_k q_i / md^2; without ids the softened push alone (zero there). Both
// report kCoincident, in the one-robot and the all-pairs sums alike.
template <class S>
void coincident_rule_by_id() {
  const S kr = S(2), md = S(0.01);
  S x[3] = {S(1), S(1), S(5)}, y[3] = {S(2), S(2), S(2)}, q[3] = {S(3), S(5), S(1)};
  int id[3] = {7, 3, 9};
  Charges<S> c;
  c.x = x;
  c.y = y;
  c.q = q;
  c.id = id;
  c.n = 3;
  const S mag = kr * S(3) * S(5) / (md * md);  // 3e5
  Status st = kOk;
  S m2;
  const Vec2<S> f0 = charge_push_sum(Vec2<S>(x[0], y[0]), q[0], id[0], c, 0, kr, md, m2, st);
  Status s1 = kOk;
  const Vec2<S> far = charge_push(Vec2<S>(x[0], y[0]), q[0], Vec2<S>(x[2], y[2]), q[2], kr, md, s1);
  CHECK((st & kCoincident) != 0 && m2 == S(0));
  CHECK_NEAR(f0.x(), double(mag + far.x()), 1e-6 * double(mag));  // id 7 > 3: toward +x
  CHECK_NEAR(f0.y(), 0, 1e-9);
  S fx[3], fy[3];
  Status sa = kOk;
  charge_push_all(c, kr, md, fx, fy, sa);
  CHECK((sa & kCoincident) != 0);
  CHECK_NEAR(fx[0], double(f0.x()), 1e-6 * double(mag));
  CHECK_NEAR(fx[1], double(-mag) + double(charge_push(Vec2<S>(x[1], y[1]), q[1], Vec2<S>(x[2], y[2]),
                                                      q[2], kr, md, s1).x()),
             1e-6 * double(mag));  // id 3 < 7: toward -x
  // Without ids: no rule, the softened push of the coincident pair is zero.
  c.id = nullptr;
  st = kOk;
  const Vec2<S> g = charge_push_sum(Vec2<S>(x[0], y[0]), q[0], 0, c, 0, kr, md, m2, st);
  CHECK((st & kCoincident) != 0);
  CHECK_NEAR((g - far).norm(), 0, 1e-5 * double(far.norm()));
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
  charge_sums_one_and_all<S>();
  coincident_rule_by_id<S>();
  saturation<S>();
  lemma1<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
