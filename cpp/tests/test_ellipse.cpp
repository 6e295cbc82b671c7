// Behaviour of ellipse.hpp: Lemma 2 (the least-area ellipse through a rectangle's corners),
// the ellipse radius r_k of section IV-A, the clearance to the rectangle, and that no way of
// building an Obstacle leaves its derived A^2, B^2, B/A, A/B out of step with the rectangle.
#include <cmath>
#include <limits>
#include <type_traits>

#include "check.hpp"
#include "ringleader/ellipse.hpp"
#include "ringleader/obstacle_field.hpp"

using namespace ringleader;

namespace {

// Not an aggregate: braces can only reach the constructor, never the fields one by one.
static_assert(!std::is_aggregate<Obstacle<float>>::value, "Obstacle<float> is an aggregate");
static_assert(!std::is_aggregate<Obstacle<double>>::value, "Obstacle<double> is an aggregate");

template <class S>
bool same(const Obstacle<S>& a, const Obstacle<S>& b) {
  return a.center() == b.center() && a.half() == b.half() && a.a2() == b.a2() &&
         a.b2() == b.b2() && a.a_over_b() == b.a_over_b() && a.b_over_a() == b.b_over_a() &&
         a.valid() == b.valid();
}

// The derived values follow Lemma 2 from the rectangle the obstacle reports.
template <class S>
void check_consistent(const Obstacle<S>& o) {
  const S v1 = o.half().x(), v2 = o.half().y();
  CHECK(o.a2() == S(1) / (S(2) * v1 * v1));
  CHECK(o.b2() == S(1) / (S(2) * v2 * v2));
  CHECK(o.a_over_b() == v2 / v1);
  CHECK(o.b_over_a() == v1 / v2);
}

template <class S>
void lemma2() {
  const bool dbl = std::is_same<S, double>::value;
  const S tol = dbl ? S(1e-14) : S(1e-6);
  const S halves[][2] = {{S(3), S(2)}, {S(4), S(3)}, {S(2), S(1.5)}, {S(0.5), S(7)}};
  for (const auto& hv : halves) {
    const S v1 = hv[0], v2 = hv[1];
    Obstacle<S> o;
    CHECK(o.set(Vec2<S>(S(20), S(-5)), Vec2<S>(v1, v2)));
    CHECK_NEAR(o.a2(), 1.0 / (2.0 * v1 * v1), tol);
    CHECK_NEAR(o.b2(), 1.0 / (2.0 * v2 * v2), tol);
    CHECK_NEAR(o.b_over_a(), std::sqrt(o.b2() / o.a2()), tol * 10);
    CHECK_NEAR(o.a_over_b(), std::sqrt(o.a2() / o.b2()), tol * 10);
    // Through all four corners.
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) {
        const Vec2<S> corner = o.center() + Vec2<S>(S(sx) * v1, S(sy) * v2);
        CHECK_NEAR(o.level(corner), 1, dbl ? 1e-13 : 1e-5);
        CHECK(o.radius(corner) < (dbl ? S(1e-6) : S(3e-3)));
      }
    // Least area: among the ellipses A'^2 v1^2 + B'^2 v2^2 = 1 (through the corners) the area
    // pi / (A' B') is least at the Lemma's A.
    const double lemma_area = 2 * M_PI * double(v1) * double(v2);  // pi / (A B), exact
    const double area_of_o = M_PI / std::sqrt(double(o.a2()) * double(o.b2()));
    CHECK_NEAR(area_of_o, lemma_area, (dbl ? 1e-13 : 1e-6) * lemma_area);
    double best = std::numeric_limits<double>::infinity(), best_a2 = 0;
    const int n = 2000;
    for (int k = 1; k < n; ++k) {
      const double a2 = (double(k) / n) / (double(v1) * v1);  // A'^2 in (0, 1/v1^2)
      const double b2 = (1 - a2 * v1 * v1) / (double(v2) * v2);
      const double area = M_PI / std::sqrt(a2 * b2);
      CHECK(area >= lemma_area * (1 - 1e-12));
      if (area < best) {
        best = area;
        best_a2 = a2;
      }
    }
    CHECK_NEAR(best_a2, double(o.a2()), 1.0 / (n * double(v1) * v1));
  }
}

template <class S>
void radius_and_clearance() {
  const S tol = std::is_same<S, double>::value ? S(1e-14) : S(1e-6);
  Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(20), S(20)), Vec2<S>(S(3), S(2)));
  // A^2 = 1/18, B^2 = 1/8.
  CHECK(o.radius(o.center()) == S(0));
  CHECK(o.radius(Vec2<S>(S(21), S(20.5))) == S(0));
  CHECK(o.radius(Vec2<S>(S(26), S(20))) == S(1));  // level 2
  CHECK_NEAR(o.radius(Vec2<S>(S(20), S(28))), std::sqrt(7.0), tol * 10);  // level 8
  CHECK_NEAR(o.radius(Vec2<S>(S(14), S(16))), std::sqrt(3.0), tol * 10);  // level 4
  for (int k = 0; k < 50; ++k) {
    const S th = S(k) * S(0.13);
    const S l = S(1) + S(k) * S(0.37);
    // A point on level l: dx = sqrt(l / A2) cos, dy = sqrt(l / B2) sin.
    const Vec2<S> p = o.center() + Vec2<S>(std::sqrt(l / o.a2()) * std::cos(th),
                                           std::sqrt(l / o.b2()) * std::sin(th));
    CHECK_NEAR(o.level(p), l, tol * 100 * l);
    if (k > 0) CHECK_NEAR(o.radius(p), std::sqrt(double(l) - 1), tol * 1000);
  }
  // Clearance to the rectangle [17, 23] x [18, 22].
  CHECK(o.clearance(o.center()) == S(0));
  CHECK(o.clearance(Vec2<S>(S(22.9), S(18.1))) == S(0));
  CHECK(o.clearance(Vec2<S>(S(23), S(20))) == S(0));     // on an edge
  CHECK(o.clearance(Vec2<S>(S(23), S(22))) == S(0));     // on a corner
  CHECK(o.clearance(Vec2<S>(S(25), S(20))) == S(2));     // off the right edge
  CHECK(o.clearance(Vec2<S>(S(20), S(17))) == S(1));     // below the bottom edge
  CHECK(o.clearance(Vec2<S>(S(14), S(21))) == S(3));     // off the left edge
  CHECK_NEAR(o.clearance(Vec2<S>(S(25), S(25))), std::sqrt(13.0), tol * 10);  // corner (23,22)
  CHECK_NEAR(o.clearance(Vec2<S>(S(13), S(15))), 5, tol * 10);               // corner (17,18)
}

template <class S>
void set_rejects_bad_half_sizes() {
  Obstacle<S> o;
  CHECK(o.set(Vec2<S>(S(1), S(2)), Vec2<S>(S(3), S(4))));
  const Obstacle<S> before = o;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(0), S(1))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(1), S(0))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(-1), S(1))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(1), S(-2))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(nan, S(1))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(1), nan)));
  const S inf = std::numeric_limits<S>::infinity();
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(inf, S(1))));
  // A centre that is not finite (the callers used to check it themselves).
  CHECK(!o.set(Vec2<S>(nan, S(9)), Vec2<S>(S(1), S(1))));
  CHECK(!o.set(Vec2<S>(S(9), -inf), Vec2<S>(S(1), S(1))));
  // Half sizes whose A^2 or B^2 would overflow to inf or underflow to 0.
  const S tiny = std::numeric_limits<S>::min(), huge = std::numeric_limits<S>::max();
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(tiny, S(1))));
  CHECK(!o.set(Vec2<S>(S(9), S(9)), Vec2<S>(S(1), huge)));
  CHECK(same(o, before));
  CHECK(o.valid());
}

// The old aggregate let `Obstacle<S>{c, h}` set the centre and half sizes and keep the default
// A^2 = B^2 = 1/2, so it computed another ellipse (and another force) than set(). Now braces call
// the constructor: same obstacle, same r_k, same field as from_rectangle().
template <class S>
void braces_build_the_same_obstacle_as_from_rectangle() {
  const Vec2<S> c(S(0), S(0)), h(S(2), S(1));
  const Obstacle<S> ref = Obstacle<S>::from_rectangle(c, h);
  const Obstacle<S> braces{Vec2<S>(S(0), S(0)), Vec2<S>(S(2), S(1))};
  const Obstacle<S> nested{{S(0), S(0)}, {S(2), S(1)}};
  const Obstacle<S> list[2] = {{c, h}, {Vec2<S>(S(5), S(-1)), Vec2<S>(S(0.5), S(3))}};
  CHECK(ref.valid());
  check_consistent(ref);
  CHECK(same(braces, ref));
  CHECK(same(nested, ref));
  CHECK(same(list[0], ref));
  CHECK(same(list[1], Obstacle<S>::from_rectangle(Vec2<S>(S(5), S(-1)), Vec2<S>(S(0.5), S(3)))));
  // Lemma 2 at (4, 0): A^2 = 1/8, level 2, r = 1 (the old braces form gave level 8, r = sqrt 7).
  CHECK(braces.radius(Vec2<S>(S(4), S(0))) == S(1));
  CHECK(nested.radius(Vec2<S>(S(4), S(0))) == S(1));
  for (int k = 0; k < 24; ++k) {
    const S th = S(k) * S(0.27);
    const Vec2<S> p(S(3.5) * std::cos(th), S(2.5) * std::sin(th));
    CHECK(braces.radius(p) == ref.radius(p));
    CHECK(nested.radius(p) == ref.radius(p));
    CHECK(list[0].radius(p) == ref.radius(p));
    for (Rotation rot : {Rotation::kClockwise, Rotation::kCounterClockwise}) {
      CHECK(rotational_direction(braces, p, rot) == rotational_direction(ref, p, rot));
      CHECK(rotational_direction(nested, p, rot) == rotational_direction(ref, p, rot));
    }
  }
}

template <class S>
void default_and_invalid_are_consistent_obstacles() {
  // The default: the unit square's ellipse at the origin, valid and consistent.
  const Obstacle<S> d;
  CHECK(d.valid());
  CHECK(d.center() == Vec2<S>::Zero());
  CHECK(d.half() == Vec2<S>::Ones());
  check_consistent(d);
  CHECK(same(d, Obstacle<S>::from_rectangle(Vec2<S>::Zero(), Vec2<S>::Ones())));
  // An invalid rectangle in the constructor: the default geometry, and valid() says so.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const Vec2<S> bad_halves[] = {Vec2<S>(S(0), S(1)), Vec2<S>(S(2), S(-1)), Vec2<S>(nan, S(1)),
                                Vec2<S>(std::numeric_limits<S>::infinity(), S(1))};
  for (const Vec2<S>& h : bad_halves) {
    const Obstacle<S> o(Vec2<S>(S(7), S(7)), h);
    CHECK(!o.valid());
    CHECK(o.center() == d.center() && o.half() == d.half() && o.a2() == d.a2() &&
          o.b2() == d.b2() && o.a_over_b() == d.a_over_b() && o.b_over_a() == d.b_over_a());
    CHECK(std::isfinite(o.radius(Vec2<S>(S(7), S(9)))));
    CHECK(!Obstacle<S>::from_rectangle(Vec2<S>(S(7), S(7)), h).valid());
  }
  const Obstacle<S> nan_centre(Vec2<S>(nan, S(0)), Vec2<S>(S(1), S(1)));
  CHECK(!nan_centre.valid());
  CHECK(nan_centre.center() == Vec2<S>::Zero());
  // A later successful set() makes it the rectangle asked for, and valid.
  Obstacle<S> o(Vec2<S>(S(7), S(7)), Vec2<S>(S(0), S(1)));
  CHECK(o.set(Vec2<S>(S(7), S(7)), Vec2<S>(S(3), S(1))));
  CHECK(o.valid());
  CHECK(same(o, Obstacle<S>(Vec2<S>(S(7), S(7)), Vec2<S>(S(3), S(1)))));
  check_consistent(o);
}

template <class S>
void run() {
  lemma2<S>();
  radius_and_clearance<S>();
  set_rejects_bad_half_sizes<S>();
  braces_build_the_same_obstacle_as_from_rectangle<S>();
  default_and_invalid_are_consistent_obstacles<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
