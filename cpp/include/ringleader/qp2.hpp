// ringleader: the nearest point to u0 in a polygon of half-planes, exactly:
//
//   min |u - u0|^2   s.t.   a_i . u >= b_i,  i = 0..m-1,   u in R^2
//
// solved by the dual active-set method of Goldfarb & Idnani (1983) specialised to the identity
// Hessian and two variables: start at the unconstrained minimum u0, add the most violated
// constraint, take the primal/dual step that keeps the multipliers >= 0 (dropping a constraint
// whose multiplier reaches 0), until every constraint holds. The dual objective rises strictly at
// each step, so no active set repeats and it ends after finitely many steps (in two variables at
// most two constraints are active at once); when a violated constraint can be neither reached
// nor made room for, the polygon is empty (kInfeasible). Fixed capacity, no heap, no exceptions.
// Used by the safety filter (safety.hpp).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ringleader/types.hpp"

namespace ringleader {

enum class QpResult : std::uint8_t {
  kOptimal = 0,     ///< u is the nearest admissible point
  kInfeasible = 1,  ///< no point satisfies every constraint (u = u0)
  kIterations = 2,  ///< the step bound ran out (rounding at a degenerate vertex); u = u0
};

/// A two-variable least-distance program with room for MaxRows constraints.
template <class S, int MaxRows>
class Qp2 {
 public:
  static constexpr int kMaxRows = MaxRows;

  int rows() const { return m_; }

  /// Add a . u >= b (a is normalised here: the solution does not change, the tolerances are
  /// then in the units of u). A zero row is kept only as 0 >= b: an empty set if b > 0, else
  /// dropped. Returns false when full (the row is not added) or a or b is not finite.
  bool add(const Vec2<S>& a, S b) {
    using std::sqrt;
    if (!std::isfinite(a.x()) || !std::isfinite(a.y()) || !std::isfinite(b)) return false;
    const S n = sqrt(a.squaredNorm());
    if (!(n > S(0))) {
      if (b > S(0)) empty_ = true;
      return true;
    }
    if (m_ >= MaxRows) return false;
    const auto u = static_cast<std::size_t>(m_);
    ax_[u] = a.x() / n;
    ay_[u] = a.y() / n;
    b_[u] = b / n;
    ++m_;
    return true;
  }
  /// Remove every row.
  void reset() {
    m_ = 0;
    empty_ = false;
  }

  /// a_i . u - b_i for row i.
  S slack(int i, const Vec2<S>& u) const {
    const auto k = static_cast<std::size_t>(i);
    return ax_[k] * u.x() + ay_[k] * u.y() - b_[k];
  }
  Vec2<S> normal(int i) const {
    const auto k = static_cast<std::size_t>(i);
    return Vec2<S>(ax_[k], ay_[k]);
  }
  S bound(int i) const { return b_[static_cast<std::size_t>(i)]; }

  /// The feasibility tolerance at u (rows are unit normals): 64 eps (1 + |b| + |u|).
  S tolerance(int i, const Vec2<S>& u) const {
    using std::abs;
    using std::sqrt;
    return S(64) * Eigen::NumTraits<S>::epsilon() *
           (S(1) + abs(b_[static_cast<std::size_t>(i)]) + sqrt(u.squaredNorm()));
  }

  /// Solve from u0; u is the solution (u0 when not kOptimal). active[0..n_active) (if given)
  /// the rows active at the solution, with their multipliers in lambda (if given).
  QpResult solve(const Vec2<S>& u0, Vec2<S>& u, int* active = nullptr, int* n_active = nullptr,
                 S* lambda = nullptr) const {
    u = u0;
    if (n_active) *n_active = 0;
    if (empty_) return QpResult::kInfeasible;
    Vec2<S> x = u0;
    int act[2] = {-1, -1};
    S lam[2] = {S(0), S(0)};
    int na = 0;
    const S inf = std::numeric_limits<S>::infinity();
    const S eps = Eigen::NumTraits<S>::epsilon();
    const int max_steps = 4 * m_ + 8;
    int steps = 0;
    for (;;) {
      // The most violated row not active.
      int p = -1;
      S worst = S(0);
      const S tol0 = S(64) * eps * (S(1) + std::sqrt(x.squaredNorm()));  // tolerance(i, x) - |b_i|
      for (int i = 0; i < m_; ++i) {
        if (i == act[0] || i == act[1]) continue;
        const S s = slack(i, x);
        if (s < -(tol0 + S(64) * eps * std::abs(b_[static_cast<std::size_t>(i)])) && s < worst) {
          worst = s;
          p = i;
        }
      }
      if (p < 0) break;  // every row holds: x is optimal (the multipliers are >= 0)
      const Vec2<S> np = normal(p);
      S lam_p = S(0);
      for (;;) {
        if (++steps > max_steps) return QpResult::kIterations;
        // Primal direction z (np projected onto the null space of the active normals) and dual
        // direction r (np in the active normals' coordinates).
        Vec2<S> z = np;
        S r[2] = {S(0), S(0)};
        if (na == 1) {
          const Vec2<S> n0 = normal(act[0]);
          r[0] = n0.dot(np);  // |n0| = 1
          z = np - r[0] * n0;
        } else if (na == 2) {
          const Vec2<S> n0 = normal(act[0]), n1 = normal(act[1]);
          const S det = n0.x() * n1.y() - n0.y() * n1.x();
          r[0] = (np.x() * n1.y() - np.y() * n1.x()) / det;
          r[1] = (n0.x() * np.y() - n0.y() * np.x()) / det;
          z.setZero();
        }
        const S z2 = z.squaredNorm();
        const bool has_z = z2 > S(16) * eps * eps;  // |np| = 1: z is np's part off the normals
        // Partial (dual) step: the largest t keeping lam - t r >= 0.
        S t1 = inf;
        int drop = -1;
        for (int k = 0; k < na; ++k) {
          if (r[k] > S(0)) {
            const S t = lam[k] / r[k];
            if (t < t1) {
              t1 = t;
              drop = k;
            }
          }
        }
        // Full step: the t that makes row p hold with equality.
        const S t2 = has_z ? -slack(p, x) / z2 : inf;
        if (t1 == inf && t2 == inf) return QpResult::kInfeasible;
        const S t = t2 <= t1 ? t2 : t1;
        if (has_z) x += t * z;
        for (int k = 0; k < na; ++k) lam[k] -= t * r[k];
        lam_p += t;
        if (t2 <= t1) {  // row p joins the active set
          act[na] = p;
          lam[na] = lam_p;
          ++na;
          // x and the multipliers afresh from the active set (x - u0 = sum lam_k n_k, rows
          // active with equality), rather than the sum of the steps: at a vertex of two nearly
          // parallel rows far from u0 the steps' rounding would show (float).
          if (na == 1) {
            lam[0] = -slack(act[0], u0);
            x = u0 + lam[0] * normal(act[0]);
          } else {
            const Vec2<S> n0 = normal(act[0]), n1 = normal(act[1]);
            const S det = n0.x() * n1.y() - n0.y() * n1.x();
            const S b0 = bound(act[0]), b1 = bound(act[1]);
            x = Vec2<S>((b0 * n1.y() - b1 * n0.y()) / det, (n0.x() * b1 - n1.x() * b0) / det);
            const Vec2<S> d = x - u0;  // = lam0 n0 + lam1 n1
            const S l0 = (d.x() * n1.y() - d.y() * n1.x()) / det;
            const S l1 = (n0.x() * d.y() - n0.y() * d.x()) / det;
            lam[0] = l0 > S(0) ? l0 : S(0);
            lam[1] = l1 > S(0) ? l1 : S(0);
          }
          break;
        }
        // Row act[drop] leaves; try row p again.
        if (drop == 0) {
          act[0] = act[1];
          lam[0] = lam[1];
        }
        act[1] = -1;
        lam[1] = S(0);
        --na;
      }
    }
    u = x;
    if (n_active) *n_active = na;
    for (int k = 0; k < na; ++k) {
      if (active) active[k] = act[k];
      if (lambda) lambda[k] = lam[k];
    }
    return QpResult::kOptimal;
  }

 private:
  std::array<S, static_cast<std::size_t>(MaxRows)> ax_{}, ay_{}, b_{};
  int m_{0};
  bool empty_{false};
};

}  // namespace ringleader
