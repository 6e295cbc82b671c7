// Behaviour of obstacle_field.hpp: Lemma 3 (rotational field tangent to the ellipses), the
// direction rule (paper-notes 1-4), the traditional field (paper-notes 8) and the avoidance
// force (21).
#include <cmath>
#include <limits>
#include <type_traits>

#include "check.hpp"
#include "ringleader/obstacle_field.hpp"

using namespace ringleader;

namespace {

template <class S>
bool is_double() {
  return std::is_same<S, double>::value;
}

template <class S>
void lemma3_tangent_unit_clockwise() {
  const S tol = is_double<S>() ? S(1e-13) : S(1e-5);
  const Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(20), S(20)), Vec2<S>(S(3), S(2)));
  int n = 0;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) {
      if (i == 0 && j == 0) continue;
      const Vec2<S> p = o.center() + Vec2<S>(S(i) * S(0.7), S(j) * S(0.45));
      const Vec2<S> d = p - o.center();
      const Vec2<S> grad(o.a2() * d.x(), o.b2() * d.y());
      const Vec2<S> cw = rotational_direction(o, p, Rotation::kClockwise);
      const Vec2<S> ccw = rotational_direction(o, p, Rotation::kCounterClockwise);
      CHECK_NEAR(cw.dot(grad) / grad.norm(), 0, tol);
      CHECK_NEAR(cw.norm(), 1, tol);
      CHECK(ccw == Vec2<S>(-cw));
      // Clockwise: the field turns the radius vector clockwise (cross(d, f) < 0).
      CHECK(d.x() * cw.y() - d.y() * cw.x() < S(0));
      ++n;
    }
  CHECK(n == 440);
  // Left of the centre, clockwise points +y; above it, +x; right, -y; below, -x.
  CHECK(rotational_direction(o, Vec2<S>(S(15), S(20)), Rotation::kClockwise) == Vec2<S>(S(0), S(1)));
  CHECK(rotational_direction(o, Vec2<S>(S(20), S(25)), Rotation::kClockwise) == Vec2<S>(S(1), S(0)));
  CHECK(rotational_direction(o, Vec2<S>(S(25), S(20)), Rotation::kClockwise) == Vec2<S>(S(0), S(-1)));
  CHECK(rotational_direction(o, Vec2<S>(S(20), S(15)), Rotation::kClockwise) == Vec2<S>(S(-1), S(0)));
  CHECK(rotational_direction(o, Vec2<S>(S(15), S(20)), Rotation::kCounterClockwise) ==
        Vec2<S>(S(0), S(-1)));
  // At the centre: zero, not NaN.
  const Vec2<S> z = rotational_direction(o, o.center(), Rotation::kClockwise);
  CHECK(z == Vec2<S>::Zero());
}

// Following the field (16) keeps the ellipse level constant (RK4 around a full loop).
template <class S>
void field_keeps_level() {
  const bool dbl = is_double<S>();
  const Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(-3), S(4)), Vec2<S>(S(4), S(1.5)));
  const Rotation rots[] = {Rotation::kClockwise, Rotation::kCounterClockwise};
  for (Rotation rot : rots) {
    Vec2<S> p = o.center() + Vec2<S>(S(5), S(1));
    const S l0 = o.level(p);
    const S h = S(0.01);
    const auto f = [&](const Vec2<S>& x) { return rotational_direction(o, x, rot); };
    S max_dev = 0;
    for (int k = 0; k < 4000; ++k) {  // path length 40 > one loop (~ 30)
      const Vec2<S> k1 = f(p), k2 = f(p + h / 2 * k1), k3 = f(p + h / 2 * k2), k4 = f(p + h * k3);
      p += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      max_dev = std::max(max_dev, std::fabs(o.level(p) - l0) / l0);
    }
    CHECK(max_dev < (dbl ? S(1e-9) : S(1e-4)));
  }
}

template <class S>
void direction_rule() {
  using R = Rotation;
  const Vec2<S> c(S(10), S(0)), o(S(0), S(0));
  // Obstacle on the robot's right (heading a little left of the bearing): clockwise.
  CHECK(choose_rotation(o, Vec2<S>(S(1), S(0.1)), c) == R::kClockwise);
  // Obstacle on its left: counterclockwise.
  CHECK(choose_rotation(o, Vec2<S>(S(1), S(-0.1)), c) == R::kCounterClockwise);
  // Same from other quadrants: the rule only depends on the side.
  CHECK(choose_rotation(Vec2<S>(S(20), S(5)), Vec2<S>(S(-0.2), S(-1)), Vec2<S>(S(20), S(0))) ==
        R::kCounterClockwise);  // heading south, turned west: obstacle (south) on its left
  // Heading straight at the centre (tie): clockwise.
  CHECK(choose_rotation(o, Vec2<S>(S(3), S(0)), c) == R::kClockwise);
  // Example 2: head-on robot at (14,14) moving along (8,8) to the centre (20,20).
  const Vec2<S> c2(S(20), S(20));
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(S(8), S(8)), c2) == R::kClockwise);
  // Example 2's other robot at (14,12): the obstacle is on its left.
  CHECK(choose_rotation(Vec2<S>(S(14), S(12)), Vec2<S>(S(8), S(8)), c2) == R::kCounterClockwise);
  // Float wobble on the head-on robot must not flip it: 1-ulp changes of heading and position,
  // and a heading rotated by a few eps either way.
  const S inf = std::numeric_limits<S>::infinity();
  const S e8u = std::nextafter(S(8), inf), e8d = std::nextafter(S(8), S(0));
  const S e14u = std::nextafter(S(14), inf), e14d = std::nextafter(S(14), S(0));
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(S(8), e8u), c2) == R::kClockwise);
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(S(8), e8d), c2) == R::kClockwise);
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(e8u, S(8)), c2) == R::kClockwise);
  CHECK(choose_rotation(Vec2<S>(e14u, S(14)), Vec2<S>(S(8), S(8)), c2) == R::kClockwise);
  CHECK(choose_rotation(Vec2<S>(S(14), e14d), Vec2<S>(S(8), S(8)), c2) == R::kClockwise);
  const S eps = std::numeric_limits<S>::epsilon();
  for (int k = -4; k <= 4; ++k) {
    const S a = S(k) * eps;
    const Vec2<S> h(S(8) * std::cos(a) - S(8) * std::sin(a), S(8) * std::sin(a) + S(8) * std::cos(a));
    CHECK(choose_rotation(Vec2<S>(S(14), S(14)), h, c2) == R::kClockwise);
    // The same head-on geometry computed from a noisy position: (14,14) + 1e-? wobble
    const Vec2<S> p(S(14) + S(k) * S(14) * eps, S(14));
    CHECK(choose_rotation(p, Vec2<S>(S(8), S(8)), c2) == R::kClockwise);
  }
  // A genuine (small but real) offset is still resolved: 1e-3 rad either way.
  const S a = S(1e-3);
  const Vec2<S> hl(std::cos(a) - std::sin(a), std::sin(a) + std::cos(a));  // (1,1) turned left
  const Vec2<S> hr(std::cos(a) + std::sin(a), -std::sin(a) + std::cos(a));  // turned right
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), hl, c2) == R::kClockwise);         // obstacle right
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), hr, c2) == R::kCounterClockwise);  // obstacle left
  // Zero heading, heading straight away: clockwise.
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(Vec2<S>::Zero()), c2) == R::kClockwise);
  CHECK(choose_rotation(Vec2<S>(S(14), S(14)), Vec2<S>(S(-8), S(-8)), c2) == R::kClockwise);
  // At the centre itself: clockwise (no NaN path).
  CHECK(choose_rotation(c2, Vec2<S>(S(1), S(2)), c2) == R::kClockwise);
}

template <class S>
void traditional_field() {
  const S tol = is_double<S>() ? S(1e-14) : S(1e-6);
  const Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(20), S(20)), Vec2<S>(S(3), S(2)));
  const Vec2<S> d = traditional_direction(o, Vec2<S>(S(23), S(24)));
  CHECK_NEAR(d.x(), 0.6, tol);
  CHECK_NEAR(d.y(), 0.8, tol);
  for (int k = 0; k < 12; ++k) {
    const Vec2<S> u(std::cos(S(k) * S(0.5)), std::sin(S(k) * S(0.5)));
    const Vec2<S> t = traditional_direction(o, Vec2<S>(o.center() + S(4) * u));
    CHECK_NEAR(t.dot(u), 1, tol * 10);
  }
  CHECK(traditional_direction(o, o.center()) == Vec2<S>::Zero());
}

template <class S>
void avoidance_force_21() {
  const S tol = is_double<S>() ? S(1e-13) : S(1e-5);
  const Vec2<S> fd(S(8), S(6));  // |f_des| = 10
  const Vec2<S> dir(S(0), S(1));
  const S ra = S(1), floor = S(1e-2);
  Status st = kOk;
  // Outside r_a: f_des, bit for bit.
  CHECK(avoidance_force(fd, dir, S(1.5), ra, floor, st) == fd);
  CHECK(avoidance_force(fd, dir, S(1) + S(1e-3), ra, floor, st) == fd);
  // At r_a: the term vanishes.
  Vec2<S> f = avoidance_force(fd, dir, ra, ra, floor, st);
  CHECK_NEAR(f.x(), 8, tol);
  CHECK_NEAR(f.y(), 6, tol);
  // r = 0.5: gain (1/0.25)(2 - 1) = 4, term 10 * 4 = 40 along dir.
  f = avoidance_force(fd, dir, S(0.5), ra, floor, st);
  CHECK_NEAR(f.x(), 8, tol);
  CHECK_NEAR(f.y(), 46, tol * 50);
  CHECK(st == kOk);
  // Gain grows as r shrinks.
  S prev = 0;
  for (int k = 20; k >= 1; --k) {
    const S g = field_gain(S(k) / S(20), ra, floor, st);
    CHECK(g >= prev);
    prev = g;
  }
  CHECK(st == kOk);
  // r = 0 (on/inside the ellipse): floored, finite, kInsideEllipse.
  f = avoidance_force(fd, dir, S(0), ra, floor, st);
  CHECK(std::isfinite(f.x()) && std::isfinite(f.y()));
  CHECK((st & kInsideEllipse) != 0);
  CHECK_NEAR(f.y(), 6 + 10 * (1e4 * (100 - 1)), 1e-6 * 1e7);
  st = kOk;
  field_gain(floor, ra, floor, st);  // exactly at the floor counts as inside
  CHECK((st & kInsideEllipse) != 0);
}

// paper-notes 8: the traditional field cancels a head-on desired force (a local minimum); the
// rotational one never does.
template <class S>
void local_minimum() {
  const bool dbl = is_double<S>();
  const Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(20), S(20)), Vec2<S>(S(3), S(2)));
  const S ra = S(1), floor = S(1e-2);
  const Vec2<S> fd(S(8), S(8));
  const Vec2<S> u = fd.normalized();  // from the robot toward the centre
  // Point on the head-on line (14,14) -> (20,20) at ellipse radius r.
  const auto point_at = [&](double r) {
    const double s = std::sqrt(2 * (1 + r * r) / (double(o.a2()) + double(o.b2())));
    return Vec2<S>(o.center() - S(s) * u);
  };
  // gain(r*) = 1 by bisection on (floor, ra).
  double lo = 0.05, hi = 1.0;
  for (int k = 0; k < 200; ++k) {
    const double m = (lo + hi) / 2;
    const double g = (1 / (m * m)) * (1 / m - 1);
    (g > 1 ? lo : hi) = m;
  }
  const Vec2<S> pm = point_at(lo);
  Status st = kOk;
  const S r = o.radius(pm);
  CHECK_NEAR(r, lo, dbl ? 1e-12 : 1e-4);
  const Vec2<S> ft = avoidance_force(fd, traditional_direction(o, pm), r, ra, floor, st);
  CHECK(ft.norm() < (dbl ? S(1e-9) : S(1e-3)) * fd.norm());
  // The traditional field on either side of r*: pushes back (r < r*) or lets through (r > r*),
  // always along the line.
  const Vec2<S> fin = avoidance_force(fd, traditional_direction(o, point_at(lo * 0.9)),
                                      o.radius(point_at(lo * 0.9)), ra, floor, st);
  CHECK(fin.dot(u) < S(0));
  const Vec2<S> fout = avoidance_force(fd, traditional_direction(o, point_at(lo * 1.1)),
                                       o.radius(point_at(lo * 1.1)), ra, floor, st);
  CHECK(fout.dot(u) > S(0));
  // The rotational field: |f| >= |f_des . n| > 0 (the field is tangent, f_des is not).
  S least = std::numeric_limits<S>::infinity();
  for (int k = 1; k <= 1000; ++k) {
    const double rr = double(k) / 1000;
    const Vec2<S> p = point_at(rr);
    const Rotation rot = choose_rotation(p, fd, o.center());
    CHECK(rot == Rotation::kClockwise);
    const Vec2<S> fr = avoidance_force(fd, rotational_direction(o, p, rot), o.radius(p), ra,
                                       floor, st);
    least = std::min(least, fr.norm());
  }
  CHECK(least > S(0.5) * fd.norm());
}

template <class S>
void run() {
  lemma3_tangent_unit_clockwise<S>();
  field_keeps_level<S>();
  direction_rule<S>();
  traditional_field<S>();
  avoidance_force_21<S>();
  local_minimum<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
