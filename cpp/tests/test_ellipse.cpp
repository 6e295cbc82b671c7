// Behaviour of ellipse.hpp: Lemma 2 (the least-area ellipse through a rectangle's corners),
// the ellipse radius r_k of section IV-A, and the clearance to the rectangle.
#include <cmath>
#include <limits>
#include <type_traits>

#include "check.hpp"
#include "ringleader/ellipse.hpp"

using namespace ringleader;

namespace {

template <class S>
void lemma2() {
  const bool dbl = std::is_same<S, double>::value;
  const S tol = dbl ? S(1e-14) : S(1e-6);
  const S halves[][2] = {{S(3), S(2)}, {S(4), S(3)}, {S(2), S(1.5)}, {S(0.5), S(7)}};
  for (const auto& hv : halves) {
    const S v1 = hv[0], v2 = hv[1];
    Obstacle<S> o;
    CHECK(o.set(Vec2<S>(S(20), S(-5)), Vec2<S>(v1, v2)));
    CHECK_NEAR(o.A2, 1.0 / (2.0 * v1 * v1), tol);
    CHECK_NEAR(o.B2, 1.0 / (2.0 * v2 * v2), tol);
    CHECK_NEAR(o.ba, std::sqrt(o.B2 / o.A2), tol * 10);
    CHECK_NEAR(o.ab, std::sqrt(o.A2 / o.B2), tol * 10);
    // Through all four corners.
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) {
        const Vec2<S> corner = o.center + Vec2<S>(S(sx) * v1, S(sy) * v2);
        CHECK_NEAR(o.level(corner), 1, dbl ? 1e-13 : 1e-5);
        CHECK(o.radius(corner) < (dbl ? S(1e-6) : S(3e-3)));
      }
    // Least area: among the ellipses A'^2 v1^2 + B'^2 v2^2 = 1 (through the corners) the area
    // pi / (A' B') is least at the Lemma's A.
    const double lemma_area = 2 * M_PI * double(v1) * double(v2);  // pi / (A B), exact
    const double area_of_o = M_PI / std::sqrt(double(o.A2) * double(o.B2));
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
    CHECK_NEAR(best_a2, double(o.A2), 1.0 / (n * double(v1) * v1));
  }
}

template <class S>
void radius_and_clearance() {
  const S tol = std::is_same<S, double>::value ? S(1e-14) : S(1e-6);
  Obstacle<S> o = Obstacle<S>::from_rectangle(Vec2<S>(S(20), S(20)), Vec2<S>(S(3), S(2)));
  // A^2 = 1/18, B^2 = 1/8.
  CHECK(o.radius(o.center) == S(0));
  CHECK(o.radius(Vec2<S>(S(21), S(20.5))) == S(0));
  CHECK(o.radius(Vec2<S>(S(26), S(20))) == S(1));  // level 2
  CHECK_NEAR(o.radius(Vec2<S>(S(20), S(28))), std::sqrt(7.0), tol * 10);  // level 8
  CHECK_NEAR(o.radius(Vec2<S>(S(14), S(16))), std::sqrt(3.0), tol * 10);  // level 4
  for (int k = 0; k < 50; ++k) {
    const S th = S(k) * S(0.13);
    const S l = S(1) + S(k) * S(0.37);
    // A point on level l: dx = sqrt(l / A2) cos, dy = sqrt(l / B2) sin.
    const Vec2<S> p = o.center + Vec2<S>(std::sqrt(l / o.A2) * std::cos(th),
                                         std::sqrt(l / o.B2) * std::sin(th));
    CHECK_NEAR(o.level(p), l, tol * 100 * l);
    if (k > 0) CHECK_NEAR(o.radius(p), std::sqrt(double(l) - 1), tol * 1000);
  }
  // Clearance to the rectangle [17, 23] x [18, 22].
  CHECK(o.clearance(o.center) == S(0));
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
  CHECK(o.center == before.center && o.half == before.half && o.A2 == before.A2 &&
        o.B2 == before.B2 && o.ab == before.ab && o.ba == before.ba);
}

template <class S>
void run() {
  lemma2<S>();
  radius_and_clearance<S>();
  set_rejects_bad_half_sizes<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
