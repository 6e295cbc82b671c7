// ringleader: the minimum-area ellipse of a rectangle, Lemma 2 and eq. (11)-(15) of
// Rezaee & Abdollahi (2014).
#pragma once

#include <cmath>

#include "ringleader/types.hpp"

namespace ringleader {

/// An axis-aligned rectangular obstacle with vertices (xo +- v1, yo +- v2), and its ellipse
///   A^2 (x - xo)^2 + B^2 (y - yo)^2 = 1,  A^2 = 1 / (2 v1^2),  B^2 = 1 / (2 v2^2)   (Lemma 2)
/// the least-area ellipse through the four corners.
template <class S>
struct Obstacle {
  Vec2<S> center{Vec2<S>::Zero()};
  Vec2<S> half{Vec2<S>::Ones()};  ///< (v1, v2) > 0
  S A2{S(0.5)}, B2{S(0.5)};       ///< A^2, B^2 of eq. (11)
  S ba{1}, ab{1};                 ///< B/A and A/B, the field's axis ratios in eq. (16)-(19)

  /// Build from the rectangle (Lemma 2). Returns false if a half size is not > 0.
  bool set(const Vec2<S>& c, const Vec2<S>& h) {
    using std::sqrt;
    if (!(h.x() > S(0)) || !(h.y() > S(0))) return false;
    center = c;
    half = h;
    A2 = S(1) / (S(2) * h.x() * h.x());
    B2 = S(1) / (S(2) * h.y() * h.y());
    ab = h.y() / h.x();  // A/B = sqrt(A^2/B^2) = v2/v1
    ba = h.x() / h.y();
    return true;
  }

  static Obstacle from_rectangle(const Vec2<S>& c, const Vec2<S>& h) {
    Obstacle o;
    o.set(c, h);
    return o;
  }

  /// Level of the ellipse family through p: A^2 dx^2 + B^2 dy^2 (1 on the minimum ellipse).
  S level(const Vec2<S>& p) const {
    const Vec2<S> d = p - center;
    return A2 * d.x() * d.x() + B2 * d.y() * d.y();
  }

  /// r_k = sqrt(A^2 dx^2 + B^2 dy^2 - 1), section IV-A; 0 on or inside the minimum ellipse.
  S radius(const Vec2<S>& p) const {
    using std::sqrt;
    const S l = level(p) - S(1);
    return l > S(0) ? sqrt(l) : S(0);
  }

  /// Euclidean distance from p to the rectangle (0 inside or on it).
  S clearance(const Vec2<S>& p) const {
    using std::abs;
    using std::sqrt;
    const S dx = abs(p.x() - center.x()) - half.x();
    const S dy = abs(p.y() - center.y()) - half.y();
    const S ox = dx > S(0) ? dx : S(0);
    const S oy = dy > S(0) ? dy : S(0);
    return sqrt(ox * ox + oy * oy);
  }
};

}  // namespace ringleader
