// ringleader: the minimum-area ellipse of a rectangle, Lemma 2 and eq. (11)-(15) of
// Rezaee & Abdollahi (2014).
#pragma once

#include <cmath>

#include "ringleader/types.hpp"

namespace ringleader {

/// An axis-aligned rectangular obstacle with vertices (xo +- v1, yo +- v2), and its ellipse
///   A^2 (x - xo)^2 + B^2 (y - yo)^2 = 1,  A^2 = 1 / (2 v1^2),  B^2 = 1 / (2 v2^2)   (Lemma 2)
/// the least-area ellipse through the four corners.
///
/// A class, not an aggregate: A^2, B^2 and the axis ratios B/A, A/B are derived from the
/// rectangle and private, so no way of building an Obstacle leaves them out of step with the
/// centre and half sizes (braces call the constructor, `Obstacle<S>{c, h}` == `from_rectangle`).
///
/// Valid rectangle: a finite centre and half sizes v1, v2 > 0 whose A^2, B^2 (and the ratios) are
/// finite and > 0 (in double, v between about 1e-154 and 1e154; in float, 1e-19 and 1e19).
/// - `Obstacle()` is the unit obstacle: centre (0, 0), half sizes (1, 1); valid().
/// - `Obstacle(c, h)` with an invalid rectangle is that default and valid() is false: there is no
///   exception to throw in the core, so the caller asks valid() (or uses set(), which returns
///   the answer). The geometry is then a real, consistent obstacle, never NaN.
/// - `set(c, h)` with an invalid rectangle returns false and changes nothing, valid() included.
template <class S>
class Obstacle {
 public:
  /// The unit obstacle at the origin (valid).
  Obstacle() = default;

  /// The rectangle with centre c and half sizes h = (v1, v2) (Lemma 2). Invalid input: the
  /// default obstacle, with valid() false.
  Obstacle(const Vec2<S>& c, const Vec2<S>& h) { valid_ = set(c, h); }

  /// Same as the constructor.
  static Obstacle from_rectangle(const Vec2<S>& c, const Vec2<S>& h) { return Obstacle(c, h); }

  /// Rebuild from the rectangle (Lemma 2). Returns false, and leaves *this unchanged, if the
  /// rectangle is not valid (see the class comment).
  bool set(const Vec2<S>& c, const Vec2<S>& h) {
    using std::isfinite;
    if (!isfinite(c.x()) || !isfinite(c.y()) || !(h.x() > S(0)) || !(h.y() > S(0)) ||
        !isfinite(h.x()) || !isfinite(h.y()))
      return false;
    const S a2 = S(1) / (S(2) * h.x() * h.x());
    const S b2 = S(1) / (S(2) * h.y() * h.y());
    const S ab = h.y() / h.x();  // A/B = sqrt(A^2/B^2) = v2/v1
    const S ba = h.x() / h.y();
    if (!(a2 > S(0)) || !(b2 > S(0)) || !isfinite(a2) || !isfinite(b2) || !(ab > S(0)) ||
        !(ba > S(0)) || !isfinite(ab) || !isfinite(ba))
      return false;
    center_ = c;
    half_ = h;
    a2_ = a2;
    b2_ = b2;
    ab_ = ab;
    ba_ = ba;
    valid_ = true;
    return true;
  }

  /// False only if the constructor was given an invalid rectangle (and no set() succeeded since).
  bool valid() const { return valid_; }

  const Vec2<S>& center() const { return center_; }  ///< (xo, yo)
  const Vec2<S>& half() const { return half_; }      ///< (v1, v2) > 0
  S a2() const { return a2_; }                       ///< A^2 of eq. (11)
  S b2() const { return b2_; }                       ///< B^2 of eq. (11)
  S b_over_a() const { return ba_; }                 ///< B/A, the field's axis ratio in (16)-(19)
  S a_over_b() const { return ab_; }                 ///< A/B, the field's axis ratio in (16)-(19)

  /// Level of the ellipse family through p: A^2 dx^2 + B^2 dy^2 (1 on the minimum ellipse).
  S level(const Vec2<S>& p) const {
    const Vec2<S> d = p - center_;
    return a2_ * d.x() * d.x() + b2_ * d.y() * d.y();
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
    const S dx = abs(p.x() - center_.x()) - half_.x();
    const S dy = abs(p.y() - center_.y()) - half_.y();
    const S ox = dx > S(0) ? dx : S(0);
    const S oy = dy > S(0) ? dy : S(0);
    return sqrt(ox * ox + oy * oy);
  }

 private:
  Vec2<S> center_{Vec2<S>::Zero()};
  Vec2<S> half_{Vec2<S>::Ones()};
  S a2_{S(0.5)}, b2_{S(0.5)};  // 1 / (2 * 1^2): consistent with half_
  S ab_{S(1)}, ba_{S(1)};
  bool valid_{true};
};

}  // namespace ringleader
