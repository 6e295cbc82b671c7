// Behaviour of polygon.hpp (and the general ellipse of ellipse.hpp): the validation of convex
// polygons, and their minimum-area enclosing ellipse against oracles of its own:
// - a rectangle: Lemma 2's ellipse (A^2 = 1 / (2 v1^2), B^2 = 1 / (2 v2^2)), to 1e-9;
// - a triangle: its Steiner circumellipse (centre the centroid, through the vertices, area
//   4 pi / (3 sqrt 3) times the triangle's);
// - irregular polygons: the least-area ellipse through 3, 4 or 5 of the vertices that contains
//   them all (in two dimensions the minimum ellipse is determined by at most 5 support points:
//   3 -> Steiner, 4 -> a one-parameter pencil of conics searched numerically, 5 -> the conic),
//   area within 1e-6 (relative) of the least found, every vertex inside.
// The rotated ellipse's field is tangent to its level sets and turns with it.
#include <Eigen/LU>
#include <cmath>
#include <algorithm>
#include <random>
#include <type_traits>
#include <vector>

#include "check.hpp"
#include "ringleader/obstacle_field.hpp"
#include "ringleader/polygon.hpp"

using namespace ringleader;

namespace {

constexpr double kPi = 3.14159265358979323846;

// --- the brute-force oracle (double, std::vector: test code) --------------------------------

struct Conic {  // x^T A x + b . x + f
  Eigen::Matrix2d A;
  Eigen::Vector2d b;
  double f;
};

// The ellipse of a conic, if it is one: E (level 1 on it) and centre; area or -1.
double conic_ellipse(const Conic& q, Eigen::Matrix2d& E, Eigen::Vector2d& c) {
  Eigen::Matrix2d A = q.A;
  Eigen::Vector2d b = q.b;
  double f = q.f;
  if (A.determinant() <= 0) return -1;
  if (A(0, 0) < 0) {
    A = -A;
    b = -b;
    f = -f;
  }
  c = -A.inverse() * b / 2;
  const double k = f + b.dot(c) / 2;  // Q(c) = c^T A c + b.c + f = f + b.c/2
  if (!(k < 0)) return -1;
  E = A / (-k);
  return kPi / std::sqrt(E.determinant());
}

Eigen::Vector3d line_through(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return Eigen::Vector3d(p.y() - q.y(), q.x() - p.x(), p.x() * q.y() - q.x() * p.y());
}
Conic line_pair(const Eigen::Vector3d& l, const Eigen::Vector3d& m) {  // (l.x)(m.x)
  Conic c;
  c.A << l.x() * m.x(), (l.x() * m.y() + l.y() * m.x()) / 2, (l.x() * m.y() + l.y() * m.x()) / 2,
      l.y() * m.y();
  c.b << l.x() * m.z() + l.z() * m.x(), l.y() * m.z() + l.z() * m.y();
  c.f = l.z() * m.z();
  return c;
}

bool encloses(const Eigen::Matrix2d& E, const Eigen::Vector2d& c,
              const std::vector<Eigen::Vector2d>& pts) {
  for (const auto& p : pts)
    if ((p - c).dot(E * (p - c)) > 1 + 1e-9) return false;
  return true;
}

double least_area_brute(const std::vector<Eigen::Vector2d>& pts) {
  const int n = static_cast<int>(pts.size());
  double best = 1e300;
  auto consider = [&](const Eigen::Matrix2d& E, const Eigen::Vector2d& c, double area) {
    if (area > 0 && area < best && encloses(E, c, pts)) best = area;
  };
  // 3 points: Steiner circumellipse.
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      for (int k = j + 1; k < n; ++k) {
        const Eigen::Vector2d g = (pts[i] + pts[j] + pts[k]) / 3;
        Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
        for (int t : {i, j, k}) C += (pts[t] - g) * (pts[t] - g).transpose() / 3;
        if (std::fabs(C.determinant()) < 1e-14) continue;
        const Eigen::Matrix2d E = C.inverse() / 2;
        consider(E, g, kPi / std::sqrt(E.determinant()));
      }
  // 4 points: the pencil C1 + t C2 of the two line pairs through them; scan t then refine.
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      for (int k = j + 1; k < n; ++k)
        for (int l = k + 1; l < n; ++l) {
          const int o[3][4] = {{i, j, k, l}, {i, k, j, l}, {i, l, j, k}};
          const Conic c1 = line_pair(line_through(pts[o[0][0]], pts[o[0][1]]),
                                     line_through(pts[o[0][2]], pts[o[0][3]]));
          const Conic c2 = line_pair(line_through(pts[o[1][0]], pts[o[1][1]]),
                                     line_through(pts[o[1][2]], pts[o[1][3]]));
          auto area_at = [&](double s) {  // s in (-pi/2, pi/2): t = tan s covers the pencil
            Conic q;
            const double a = std::cos(s), b = std::sin(s);
            q.A = a * c1.A + b * c2.A;
            q.b = a * c1.b + b * c2.b;
            q.f = a * c1.f + b * c2.f;
            Eigen::Matrix2d E;
            Eigen::Vector2d c;
            const double ar = conic_ellipse(q, E, c);
            return ar > 0 ? ar : 1e300;
          };
          const int N = 4000;
          int bi = -1;
          double ba = 1e300;
          for (int m = 0; m < N; ++m) {
            const double s = -kPi / 2 + kPi * (m + 0.5) / N;
            const double ar = area_at(s);
            if (ar < ba) {
              ba = ar;
              bi = m;
            }
          }
          if (bi < 0) continue;
          double lo = -kPi / 2 + kPi * (bi - 1.0) / N, hi = -kPi / 2 + kPi * (bi + 2.0) / N;
          const double gr = (std::sqrt(5.0) - 1) / 2;
          for (int it = 0; it < 200; ++it) {
            const double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
            if (area_at(x1) < area_at(x2)) hi = x2;
            else lo = x1;
          }
          const double s = (lo + hi) / 2;
          Conic q;
          q.A = std::cos(s) * c1.A + std::sin(s) * c2.A;
          q.b = std::cos(s) * c1.b + std::sin(s) * c2.b;
          q.f = std::cos(s) * c1.f + std::sin(s) * c2.f;
          Eigen::Matrix2d E;
          Eigen::Vector2d c;
          const double ar = conic_ellipse(q, E, c);
          if (ar > 0) consider(E * (1 - 1e-12), c, ar);
        }
  // 5 points: the conic through them (the null vector of a 5 x 6 system).
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      for (int k = j + 1; k < n; ++k)
        for (int l = k + 1; l < n; ++l)
          for (int m = l + 1; m < n; ++m) {
            Eigen::Matrix<double, 5, 6> Mx;
            int r = 0;
            for (int t : {i, j, k, l, m}) {
              const double x = pts[t].x(), y = pts[t].y();
              Mx.row(r++) << x * x, x * y, y * y, x, y, 1;
            }
            // null vector by cofactors: solve with the last coefficient set to 1
            const Eigen::Matrix<double, 5, 5> A5 = Mx.leftCols<5>();
            if (std::fabs(A5.determinant()) < 1e-14) continue;
            const Eigen::Matrix<double, 5, 1> sol = A5.inverse() * (-Mx.col(5));
            Conic q;
            q.A << sol(0), sol(1) / 2, sol(1) / 2, sol(2);
            q.b << sol(3), sol(4);
            q.f = 1;
            Eigen::Matrix2d E;
            Eigen::Vector2d c;
            const double ar = conic_ellipse(q, E, c);
            if (ar > 0) consider(E * (1 - 1e-12), c, ar);
          }
  return best;
}

// --- the tests ------------------------------------------------------------------------------

template <class S>
std::vector<Vec2<S>> rect(S cx, S cy, S v1, S v2, bool ccw) {
  std::vector<Vec2<S>> r = {Vec2<S>(cx - v1, cy - v2), Vec2<S>(cx + v1, cy - v2),
                            Vec2<S>(cx + v1, cy + v2), Vec2<S>(cx - v1, cy + v2)};
  if (!ccw) std::swap(r[1], r[3]);
  return r;
}

template <class S>
void rectangle_is_lemma2() {
  const bool dbl = std::is_same<S, double>::value;
  const S sizes[][4] = {{S(20), S(0), S(3), S(2)}, {S(-5), S(7), S(0.5), S(4)},
                        {S(1e3), S(-1e3), S(40), S(0.2)}};
  for (const auto& z : sizes)
    for (const bool ccw : {true, false}) {
      const auto r = rect(z[0], z[1], z[2], z[3], ccw);
      ConvexPolygon<S, 8> p;
      CHECK(p.set(r.data(), 4) == PolygonCheck::kOk);
      const EllipseFit f = p.min_area_ellipse();
      CHECK(f.converged);
      CHECK(f.iterations == 0);  // uniform weights are the optimum at once (symmetry)
      // (the half sizes of the corners as S holds them: in float 1000 +- 0.2 is not exact)
      const double h1 = (double(r[2].x()) - double(r[0].x())) / 2;
      const double h2 = (double(r[2].y()) - double(r[0].y())) / 2;
      const double A2 = 1 / (2.0 * h1 * h1);
      const double B2 = 1 / (2.0 * h2 * h2);
      // In double: Lemma 2 to 1e-9 (relative); the E matrix itself even closer.
      CHECK_NEAR(f.E(0, 0) / A2, 1, 1e-9);
      CHECK_NEAR(f.E(1, 1) / B2, 1, 1e-9);
      CHECK_NEAR(f.E(0, 1) / std::sqrt(A2 * B2), 0, 1e-9);
      const Obstacle<S> o = p.obstacle();
      const Obstacle<S> lemma(Vec2<S>(z[0], z[1]), Vec2<S>(S(h1), S(h2)));
      CHECK(o.valid());
      CHECK(!o.rotated());  // axis-aligned: the rectangle's code path
      CHECK_NEAR(o.a2() / lemma.a2(), 1, dbl ? 1e-9 : 1e-5);
      CHECK_NEAR(o.b2() / lemma.b2(), 1, dbl ? 1e-9 : 1e-5);
      CHECK_NEAR(o.center().x(), z[0], dbl ? 1e-9 * (1 + std::fabs(double(z[0]))) : 1e-3);
      CHECK_NEAR(o.center().y(), z[1], dbl ? 1e-9 * (1 + std::fabs(double(z[1]))) : 1e-3);
      // The same field, radius and level as Lemma 2's ellipse at a few points.
      for (int k = 0; k < 8; ++k) {
        const Vec2<S> q = lemma.center() + S(3) * Vec2<S>(z[2] * S(std::cos(k)), z[3] * S(std::sin(k)));
        CHECK_NEAR(o.radius(q), lemma.radius(q), dbl ? 1e-9 : 2e-4);
        const Vec2<S> d1 = rotational_direction(o, q, Rotation::kClockwise);
        const Vec2<S> d2 = rotational_direction(lemma, q, Rotation::kClockwise);
        CHECK_NEAR((d1 - d2).norm(), 0, dbl ? 1e-9 : 1e-5);
      }
    }
}

template <class S>
void triangle_is_steiner() {
  const Vec2<S> tri[][3] = {{Vec2<S>(S(0), S(0)), Vec2<S>(S(4), S(0)), Vec2<S>(S(1), S(3))},
                            {Vec2<S>(S(-2), S(5)), Vec2<S>(S(-1), S(-4)), Vec2<S>(S(6), S(1))},
                            {Vec2<S>(S(0), S(0)), Vec2<S>(S(10), S(0.5)), Vec2<S>(S(5), S(1))}};
  for (const auto& t : tri) {
    ConvexPolygon<S, 4> p;
    CHECK(p.set(t, 3) == PolygonCheck::kOk);
    const EllipseFit f = p.min_area_ellipse();
    CHECK(f.converged);
    const Eigen::Vector2d a = t[0].template cast<double>(), b = t[1].template cast<double>(),
                          c = t[2].template cast<double>();
    const Eigen::Vector2d g = (a + b + c) / 3;
    const double tri_area = std::fabs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()) / 2;
    CHECK_NEAR((f.c - g).norm(), 0, 1e-9 * (1 + g.norm()));
    CHECK_NEAR(f.area() / (4 * kPi / (3 * std::sqrt(3.0)) * tri_area), 1, 1e-9);
    for (const auto& v : {a, b, c}) CHECK_NEAR((v - f.c).dot(f.E * (v - f.c)), 1, 1e-9);
  }
}

template <class S>
void irregular_against_brute_force() {
  std::mt19937 rng(std::is_same<S, double>::value ? 3 : 5);
  std::uniform_real_distribution<double> U(0, 1);
  int tested = 0;
  for (int trial = 0; trial < 16 && tested < 10; ++trial) {
    // A random convex polygon: points on an ellipse at sorted random angles, stretched,
    // turned and moved; 5 or 6 vertices (a hexagon in half the trials).
    const int n = trial % 2 == 0 ? 6 : 5;
    std::vector<double> ang(static_cast<std::size_t>(n));
    for (auto& x : ang) x = 2 * kPi * U(rng);
    std::sort(ang.begin(), ang.end());
    const double ax = 1 + 3 * U(rng), ay = 0.5 + U(rng), rot = kPi * U(rng);
    std::vector<Vec2<S>> v;
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i < n; ++i) {
      const double r = 0.9 + 0.1 * U(rng);  // not all on one ellipse
      const double x0 = ax * r * std::cos(ang[static_cast<std::size_t>(i)]),
                   y0 = ay * r * std::sin(ang[static_cast<std::size_t>(i)]);
      const Eigen::Vector2d q(7 + std::cos(rot) * x0 - std::sin(rot) * y0,
                              -3 + std::sin(rot) * x0 + std::cos(rot) * y0);
      v.emplace_back(S(q.x()), S(q.y()));
    }
    if (ConvexPolygon<S, 8>::check(v.data(), n) != PolygonCheck::kOk) continue;  // not convex
    for (const auto& q : v) pts.push_back(q.template cast<double>());
    ConvexPolygon<S, 8> p;
    CHECK(p.set(v.data(), n) == PolygonCheck::kOk);
    const EllipseFit f = p.min_area_ellipse();
    CHECK(f.converged);
    for (const auto& q : pts) CHECK((q - f.c).dot(f.E * (q - f.c)) <= 1 + 1e-12);
    const double least = least_area_brute(pts);
    CHECK(least < 1e300);
    CHECK_NEAR(f.area() / least, 1, 1e-6);
    CHECK(f.area() >= least * (1 - 1e-9));  // (nothing beats the least, to the search's precision)
    // The obstacle in S: every vertex on or inside its ellipse (radius 0).
    const Obstacle<S> o = p.obstacle();
    CHECK(o.valid());
    for (const auto& q : v) CHECK(o.level(q) <= S(1) + S(std::is_same<S, double>::value ? 1e-9 : 1e-4));
    ++tested;
  }
  std::printf("%d random convex polygons against the brute force\n", tested);
  CHECK(tested >= 8);
}

template <class S>
void validation() {
  using P = ConvexPolygon<S, 6>;
  const Vec2<S> sq[] = {Vec2<S>(S(0), S(0)), Vec2<S>(S(1), S(0)), Vec2<S>(S(1), S(1)),
                        Vec2<S>(S(0), S(1))};
  CHECK(P::check(sq, 4) == PolygonCheck::kOk);
  const Vec2<S> sq_cw[] = {sq[0], sq[3], sq[2], sq[1]};
  CHECK(P::check(sq_cw, 4) == PolygonCheck::kOk);  // either orientation
  CHECK(P::check(sq, 2) == PolygonCheck::kTooFew);
  CHECK(P::check(nullptr, 4) == PolygonCheck::kTooFew);
  const Vec2<S> seven[] = {sq[0], sq[1], sq[2], sq[3], sq[0], sq[1], sq[2]};
  CHECK(P::check(seven, 7) == PolygonCheck::kTooMany);
  const Vec2<S> nan[] = {sq[0], Vec2<S>(S(NAN), S(0)), sq[2]};
  CHECK(P::check(nan, 3) == PolygonCheck::kNonFinite);
  const Vec2<S> rep[] = {sq[0], sq[1], sq[1], sq[2]};
  CHECK(P::check(rep, 4) == PolygonCheck::kDegenerate);
  const Vec2<S> col[] = {sq[0], Vec2<S>(S(0.5), S(0)), sq[1], sq[2]};
  CHECK(P::check(col, 4) == PolygonCheck::kDegenerate);
  const Vec2<S> line[] = {sq[0], Vec2<S>(S(1), S(1)), Vec2<S>(S(2), S(2))};
  CHECK(P::check(line, 3) == PolygonCheck::kDegenerate);
  const Vec2<S> dart[] = {sq[0], Vec2<S>(S(2), S(0)), Vec2<S>(S(0.5), S(0.5)), Vec2<S>(S(0), S(2))};
  CHECK(P::check(dart, 4) == PolygonCheck::kNotConvex);
  Vec2<S> star[5];  // a pentagram: turns one way, winds twice
  for (int i = 0; i < 5; ++i)
    star[i] = Vec2<S>(S(std::cos(4 * kPi * i / 5)), S(std::sin(4 * kPi * i / 5)));
  CHECK(P::check(star, 5) == PolygonCheck::kNotConvex);
  // A refused set() changes nothing.
  P p;
  CHECK(p.set(sq, 4) == PolygonCheck::kOk);
  CHECK(p.set(dart, 4) == PolygonCheck::kNotConvex);
  CHECK(p.size() == 4 && p.vertex(1) == sq[1]);
  Obstacle<S> o;
  CHECK((polygon_obstacle<S, 6>(dart, 4, o)) == PolygonCheck::kNotConvex);
  // Clearance and containment of the polygon.
  CHECK(p.contains(Vec2<S>(S(0.5), S(0.5))));
  CHECK(!p.contains(Vec2<S>(S(1.5), S(0.5))));
  CHECK_NEAR(p.clearance(Vec2<S>(S(1.5), S(0.5))), 0.5, 1e-6);
  CHECK_NEAR(p.clearance(Vec2<S>(S(2), S(2))), std::sqrt(2.0), 1e-6);
  CHECK(p.clearance(Vec2<S>(S(0.2), S(0.9))) == S(0));
}

template <class S>
void rotated_field() {
  const bool dbl = std::is_same<S, double>::value;
  // A rectangle turned by phi: its ellipse is Lemma 2's turned by phi, and so is the field.
  const double phi = 0.6;
  const double c = std::cos(phi), s = std::sin(phi);
  const auto r = rect(S(0), S(0), S(3), S(1), true);
  std::vector<Vec2<S>> t;
  for (const auto& q : r)
    t.emplace_back(S(5 + c * double(q.x()) - s * double(q.y())),
                   S(2 + s * double(q.x()) + c * double(q.y())));
  ConvexPolygon<S, 8> p;
  CHECK(p.set(t.data(), 4) == PolygonCheck::kOk);
  const Obstacle<S> o = p.obstacle();
  const Obstacle<S> lemma(Vec2<S>(S(0), S(0)), Vec2<S>(S(3), S(1)));
  CHECK(o.rotated());
  for (int k = 0; k < 12; ++k) {
    const Vec2<S> q0(S(5 * std::cos(0.5 * k)), S(2.5 * std::sin(0.5 * k)));
    const Vec2<S> q(S(5 + c * double(q0.x()) - s * double(q0.y())),
                    S(2 + s * double(q0.x()) + c * double(q0.y())));
    CHECK_NEAR(o.level(q), lemma.level(q0), dbl ? 1e-9 : 1e-4);
    for (const Rotation rot : {Rotation::kClockwise, Rotation::kCounterClockwise}) {
      const Vec2<S> d0 = rotational_direction(lemma, q0, rot);
      const Vec2<S> d = rotational_direction(o, q, rot);
      CHECK_NEAR(d.x(), c * double(d0.x()) - s * double(d0.y()), dbl ? 1e-9 : 1e-4);
      CHECK_NEAR(d.y(), s * double(d0.x()) + c * double(d0.y()), dbl ? 1e-9 : 1e-4);
      // tangent to the level set: gradient E d . field = 0
      const Vec2<S> g = o.from_frame([&] {
        const Vec2<S> f = o.to_frame(q - o.center());
        return Vec2<S>(o.a2() * f.x(), o.b2() * f.y());
      }());
      CHECK_NEAR(g.normalized().dot(d), 0, dbl ? 1e-12 : 1e-5);
    }
    // clearance to the ellipse: against the nearest of 100000 boundary points
    if (o.level(q) > S(1)) {
      double best = 1e300;
      const double ea = 1 / std::sqrt(double(o.a2())), eb = 1 / std::sqrt(double(o.b2()));
      for (int m = 0; m < 100000; ++m) {
        const double a = 2 * kPi * m / 100000;
        const Vec2<S> w = o.center() + o.from_frame(Vec2<S>(S(ea * std::cos(a)), S(eb * std::sin(a))));
        best = std::fmin(best, double((w - q).norm()));
      }
      CHECK_NEAR(o.clearance(q), best, dbl ? 1e-6 : 1e-3);
    }
  }
  // An invalid ellipse is refused.
  Obstacle<S> bad = Obstacle<S>::from_ellipse(Vec2<S>(S(0), S(0)), S(-1), S(1), S(0));
  CHECK(!bad.valid());
  Obstacle<S> good;
  CHECK(!good.set_ellipse(Vec2<S>(S(0), S(0)), S(1), S(NAN), S(0)));
  CHECK(good.valid() && good.rectangle());
}

}  // namespace

int main() {
  rectangle_is_lemma2<float>();
  rectangle_is_lemma2<double>();
  triangle_is_steiner<float>();
  triangle_is_steiner<double>();
  irregular_against_brute_force<float>();
  irregular_against_brute_force<double>();
  validation<float>();
  validation<double>();
  rotated_field<float>();
  rotated_field<double>();
  TEST_MAIN_END();
}
