// ringleader: convex polygon obstacles. A polygon is validated once (convex, either orientation,
// no repeated or collinear vertices) and replaced, for the rotational field of eq. (16)-(21), by
// its minimum-area enclosing ellipse, in the place Lemma 2's rectangle ellipse has for a
// rectangle (ellipse.hpp): computed once at configuration, never in the control step.
//
// Minimum-area enclosing ellipse (MVEE): Khachiyan's algorithm with the away steps of Todd and
// Yildirim (2007), on the lifted points q_i = (x_i, y_i, 1), in double whatever S is:
//   weights u on the simplex, X(u) = sum u_i q_i q_i^T, M_i = q_i^T X^-1 q_i (sum u_i M_i = 3);
//   optimal iff M_i <= 3 for all i, with equality where u_i > 0 (the dual of the MVEE problem);
//   each step moves weight toward the point of largest M (or away from the weighted point of
//   least M) by the exact line search lambda = (M - 3) / (3 (M - 1)).
// Stopped when max M <= (1 + tol) 3 and min_{u_i > 0} M_i >= (1 - tol) 3, tol = 1e-12 (or after
// kMaxIterations = 20000 steps: then the result still encloses every vertex, only its area may be
// above the least). Then c = sum u_i p_i, E = (sum u_i (p_i - c)(p_i - c)^T)^-1 / 2, and E is
// scaled so that the farthest vertex lies on the ellipse: every vertex is inside (to rounding),
// and the area is within about tol of the least.
// Uniform weights are the exact optimum for a centrally symmetric polygon (a rectangle: Lemma 2's
// ellipse at once) and for a triangle (its Steiner circumellipse), both affine images of regular
// polygons, whose optimum is uniform by symmetry.
//
// No heap (MaxVertices is a template parameter), no exceptions; status codes (PolygonCheck).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ringleader/ellipse.hpp"
#include "ringleader/types.hpp"

namespace ringleader {

/// Why a polygon was refused (kOk: it was not).
enum class PolygonCheck : std::uint8_t {
  kOk = 0,
  kTooFew,      ///< fewer than 3 vertices
  kTooMany,     ///< more than MaxVertices
  kNonFinite,   ///< a vertex with NaN/Inf
  kDegenerate,  ///< two consecutive vertices the same, three collinear, or zero area
  kNotConvex,   ///< turns both ways, or winds more than once (a star)
};

inline const char* polygon_check_name(PolygonCheck c) {
  switch (c) {
    case PolygonCheck::kOk: return "ok";
    case PolygonCheck::kTooFew: return "fewer than 3 vertices";
    case PolygonCheck::kTooMany: return "more vertices than the capacity";
    case PolygonCheck::kNonFinite: return "a vertex is not finite";
    case PolygonCheck::kDegenerate: return "repeated or collinear vertices, or zero area";
    case PolygonCheck::kNotConvex: return "not convex";
    default: return "?";
  }
}

/// An ellipse (p - c)^T E (p - c) <= 1, E symmetric positive definite (double).
struct EllipseFit {
  Eigen::Vector2d c{Eigen::Vector2d::Zero()};
  Eigen::Matrix2d E{Eigen::Matrix2d::Identity()};
  int iterations = 0;
  bool converged = false;
  double area() const { return 3.14159265358979323846 / std::sqrt(E.determinant()); }
};

/// A convex polygon of at most MaxVertices vertices, in either orientation.
template <class S, int MaxVertices = 16>
class ConvexPolygon {
 public:
  static constexpr int kMaxVertices = MaxVertices;
  static constexpr int kMaxIterations = 20000;
  static constexpr double kTolerance = 1e-12;

  /// Validate and keep the vertices v[0..n) (in order around the polygon). On a refusal
  /// nothing changes.
  PolygonCheck set(const Vec2<S>* v, int n) {
    const PolygonCheck c = check(v, n);
    if (c != PolygonCheck::kOk) return c;
    for (int i = 0; i < n; ++i) v_[static_cast<std::size_t>(i)] = v[i];
    n_ = n;
    return PolygonCheck::kOk;
  }

  /// The checks of set() alone.
  static PolygonCheck check(const Vec2<S>* v, int n) {
    if (v == nullptr || n < 3) return PolygonCheck::kTooFew;
    if (n > MaxVertices) return PolygonCheck::kTooMany;
    for (int i = 0; i < n; ++i)
      if (!std::isfinite(v[i].x()) || !std::isfinite(v[i].y())) return PolygonCheck::kNonFinite;
    // Each turn (edge i-1 -> i against edge i -> i+1) in double: collinear if the cross product
    // is below 1e-12 of the edges' lengths' product; all turns one sign; total turning +-2 pi.
    int sign = 0;
    double turning = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d a = v[(i + n - 1) % n].template cast<double>();
      const Eigen::Vector2d b = v[i].template cast<double>();
      const Eigen::Vector2d c = v[(i + 1) % n].template cast<double>();
      const Eigen::Vector2d e1 = b - a, e2 = c - b;
      const double l1 = e1.norm(), l2 = e2.norm();
      if (!(l1 > 0) || !(l2 > 0)) return PolygonCheck::kDegenerate;
      const double cr = e1.x() * e2.y() - e1.y() * e2.x();
      if (!(std::fabs(cr) > 1e-12 * l1 * l2)) return PolygonCheck::kDegenerate;
      const int s = cr > 0 ? 1 : -1;
      if (sign == 0) sign = s;
      else if (s != sign) return PolygonCheck::kNotConvex;
      turning += std::atan2(cr, e1.dot(e2));
    }
    if (std::fabs(std::fabs(turning) - 2 * 3.14159265358979323846) > 1e-6)
      return PolygonCheck::kNotConvex;
    return PolygonCheck::kOk;
  }

  int size() const { return n_; }
  const Vec2<S>& vertex(int i) const { return v_[static_cast<std::size_t>(i)]; }

  /// Whether p is inside or on the polygon.
  bool contains(const Vec2<S>& p) const { return signed_clearance(p) <= S(0); }

  /// Euclidean distance from p to the polygon (0 inside or on it).
  S clearance(const Vec2<S>& p) const {
    const S d = signed_clearance(p);
    return d > S(0) ? d : S(0);
  }

  /// The minimum-area enclosing ellipse (see the header comment), in double.
  EllipseFit min_area_ellipse() const { return mvee(v_.data(), n_); }

  /// The obstacle of the rotational field: this polygon's minimum-area ellipse (ellipse.hpp's
  /// from_ellipse, its axes' turn from the eigenvectors of E; an E with |E12| below 1e-14 of its
  /// diagonal is taken as axis-aligned, so a rectangle takes the unrotated code path).
  Obstacle<S> obstacle() const { return obstacle_of(min_area_ellipse()); }

  /// The obstacle of an ellipse fit.
  static Obstacle<S> obstacle_of(const EllipseFit& f) {
    const double e11 = f.E(0, 0), e22 = f.E(1, 1), e12 = 0.5 * (f.E(0, 1) + f.E(1, 0));
    double angle = 0, a2 = e11, b2 = e22;
    if (std::fabs(e12) > 1e-14 * std::sqrt(e11 * e22)) {
      angle = 0.5 * std::atan2(2 * e12, e11 - e22);
      const double c = std::cos(angle), s = std::sin(angle);
      a2 = c * c * e11 + 2 * c * s * e12 + s * s * e22;  // u1^T E u1, u1 = (c, s)
      b2 = s * s * e11 - 2 * c * s * e12 + c * c * e22;  // u2^T E u2, u2 = (-s, c)
    }
    return Obstacle<S>::from_ellipse(Vec2<S>(static_cast<S>(f.c.x()), static_cast<S>(f.c.y())),
                                     static_cast<S>(a2), static_cast<S>(b2),
                                     static_cast<S>(angle));
  }

  /// Khachiyan / Todd-Yildirim on n points (n >= 3, not all collinear), in double.
  static EllipseFit mvee(const Vec2<S>* v, int n) {
    EllipseFit fit;
    if (n < 3 || n > MaxVertices) return fit;
    // Centre and scale first (conditioning; the ellipse is mapped back at the end).
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i = 0; i < n; ++i) mean += v[i].template cast<double>();
    mean /= n;
    double scale = 0;
    for (int i = 0; i < n; ++i)
      scale = std::fmax(scale, (v[i].template cast<double>() - mean).cwiseAbs().maxCoeff());
    if (!(scale > 0)) return fit;
    std::array<Eigen::Vector3d, static_cast<std::size_t>(MaxVertices)> q;
    std::array<double, static_cast<std::size_t>(MaxVertices)> u, M;
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Eigen::Vector2d p = (v[i].template cast<double>() - mean) / scale;
      q[k] = Eigen::Vector3d(p.x(), p.y(), 1.0);
      u[k] = 1.0 / n;
    }
    const double d1 = 3.0;  // d + 1
    int it = 0;
    for (; it < kMaxIterations; ++it) {
      Eigen::Matrix3d X = Eigen::Matrix3d::Zero();
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        X += u[k] * q[k] * q[k].transpose();
      }
      const Eigen::Matrix3d Xi = X.inverse();
      int jmax = 0, jmin = -1;
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        M[k] = q[k].dot(Xi * q[k]);
        if (M[k] > M[static_cast<std::size_t>(jmax)]) jmax = i;
        if (u[k] > 0 && (jmin < 0 || M[k] < M[static_cast<std::size_t>(jmin)])) jmin = i;
      }
      const double mx = M[static_cast<std::size_t>(jmax)], mn = M[static_cast<std::size_t>(jmin)];
      if (mx <= (1 + kTolerance) * d1 && mn >= (1 - kTolerance) * d1) {
        fit.converged = true;
        break;
      }
      int j;
      double lam;
      if (mx - d1 >= d1 - mn) {  // toward the farthest point
        j = jmax;
        lam = (mx - d1) / (d1 * (mx - 1));
      } else {  // away from the weighted point of least M (a drop step at most)
        j = jmin;
        const double uj = u[static_cast<std::size_t>(j)];
        lam = (mn - d1) / (d1 * (mn - 1));
        if (uj >= 1) break;  // (all weight on one point cannot happen for >= 3 points)
        const double floor = -uj / (1 - uj);
        if (lam < floor) lam = floor;
      }
      for (int i = 0; i < n; ++i) u[static_cast<std::size_t>(i)] *= (1 - lam);
      u[static_cast<std::size_t>(j)] += lam;
      if (u[static_cast<std::size_t>(j)] < 0) u[static_cast<std::size_t>(j)] = 0;
    }
    fit.iterations = it;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int i = 0; i < n; ++i) c += u[static_cast<std::size_t>(i)] * q[static_cast<std::size_t>(i)].template head<2>();
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d d = q[static_cast<std::size_t>(i)].template head<2>() - c;
      C += u[static_cast<std::size_t>(i)] * d * d.transpose();
    }
    Eigen::Matrix2d E = C.inverse() / 2.0;
    double far = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d d = q[static_cast<std::size_t>(i)].template head<2>() - c;
      far = std::fmax(far, d.dot(E * d));
    }
    E /= far;  // the farthest vertex on the ellipse, every other inside
    fit.c = mean + scale * c;
    fit.E = E / (scale * scale);
    return fit;
  }

 private:
  /// Largest signed distance to the edges' lines (> 0 outside: then the distance to the
  /// polygon is the distance to the nearest point of the boundary).
  S signed_clearance(const Vec2<S>& p) const {
    using std::sqrt;
    // orientation
    double area2 = 0;
    for (int i = 0; i < n_; ++i) {
      const Vec2<S>& a = v_[static_cast<std::size_t>(i)];
      const Vec2<S>& b = v_[static_cast<std::size_t>((i + 1) % n_)];
      area2 += double(a.x()) * double(b.y()) - double(b.x()) * double(a.y());
    }
    const S orient = area2 > 0 ? S(1) : S(-1);
    bool outside = false;
    S best_in = -std::numeric_limits<S>::infinity();
    S best_out = std::numeric_limits<S>::infinity();
    for (int i = 0; i < n_; ++i) {
      const Vec2<S>& a = v_[static_cast<std::size_t>(i)];
      const Vec2<S>& b = v_[static_cast<std::size_t>((i + 1) % n_)];
      const Vec2<S> e = b - a, d = p - a;
      const S len = sqrt(e.squaredNorm());
      const S side = -orient * (e.x() * d.y() - e.y() * d.x()) / len;  // > 0: outside this edge
      if (side > S(0)) outside = true;
      if (side > best_in) best_in = side;
      S t = e.dot(d) / e.squaredNorm();
      t = t < S(0) ? S(0) : (t > S(1) ? S(1) : t);
      const S dist = sqrt((d - t * e).squaredNorm());
      if (dist < best_out) best_out = dist;
    }
    return outside ? best_out : best_in;
  }

  std::array<Vec2<S>, static_cast<std::size_t>(MaxVertices)> v_{};
  int n_{0};
};

/// The obstacle of a convex polygon (its minimum-area ellipse), or the check that refused it.
template <class S, int MaxVertices = 16>
inline PolygonCheck polygon_obstacle(const Vec2<S>* v, int n, Obstacle<S>& out) {
  ConvexPolygon<S, MaxVertices> p;
  const PolygonCheck c = p.set(v, n);
  if (c == PolygonCheck::kOk) out = p.obstacle();
  return c;
}

}  // namespace ringleader
