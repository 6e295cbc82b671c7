// ringleader: the minimum-area ellipse of a rectangle, Lemma 2 and eq. (11)-(15) of
// Rezaee & Abdollahi (2014), and the same obstacle for any ellipse given by its centre, axes and
// turn (the minimum-area ellipse of a convex polygon, polygon.hpp).
#pragma once

#include <cmath>
#include <limits>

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
///
/// A general ellipse (`from_ellipse`, `set_ellipse`: the minimum-area ellipse of a convex polygon,
/// polygon.hpp) is the same obstacle in the frame of its axes, turned by `angle` about its centre:
/// with d' = R(angle)^T (p - c), the level is A^2 d'_x^2 + B^2 d'_y^2 and the field (16) is
/// R(angle) ((B/A) d'_y, -(A/B) d'_x). Its half() are the half sizes of the rectangle, in that
/// frame, whose Lemma 2 ellipse it is (1 / sqrt(2 A^2), 1 / sqrt(2 B^2)), and clearance() is the
/// distance to the ellipse (a lower bound on the distance to anything inside it). An axis-aligned
/// one (angle 0) takes the rectangle's unrotated code path.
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
    assign(c, h, a2, b2, ab, ba, S(1), S(0), false, true);
    return true;
  }

  /// The ellipse A^2 d'_x^2 + B^2 d'_y^2 = 1 with d' = R(angle)^T (p - c) (see the class
  /// comment). Invalid input (non-finite, A^2 or B^2 not > 0): the default obstacle, valid() false.
  static Obstacle from_ellipse(const Vec2<S>& c, S a2, S b2, S angle) {
    Obstacle o;
    o.valid_ = o.set_ellipse(c, a2, b2, angle);
    return o;
  }

  /// Rebuild as that ellipse. Returns false, and leaves *this unchanged, if it is not valid.
  bool set_ellipse(const Vec2<S>& c, S a2, S b2, S angle) {
    using std::cos;
    using std::isfinite;
    using std::sin;
    using std::sqrt;
    if (!isfinite(c.x()) || !isfinite(c.y()) || !(a2 > S(0)) || !(b2 > S(0)) || !isfinite(a2) ||
        !isfinite(b2) || !isfinite(angle))
      return false;
    const S ab = sqrt(a2 / b2), ba = sqrt(b2 / a2);
    const Vec2<S> h(S(1) / sqrt(S(2) * a2), S(1) / sqrt(S(2) * b2));
    if (!(ab > S(0)) || !(ba > S(0)) || !isfinite(ab) || !isfinite(ba) || !(h.x() > S(0)) ||
        !(h.y() > S(0)) || !isfinite(h.x()) || !isfinite(h.y()))
      return false;
    const bool rotated = angle != S(0);
    assign(c, h, a2, b2, ab, ba, rotated ? cos(angle) : S(1), rotated ? sin(angle) : S(0),
           rotated, false);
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

  bool rectangle() const { return rectangle_; }  ///< built from a rectangle (Lemma 2)
  bool rotated() const { return rotated_; }      ///< axes turned (only a general ellipse)
  S cos_angle() const { return cos_; }           ///< cos of the axes' turn (1: none)
  S sin_angle() const { return sin_; }           ///< sin of the axes' turn (0: none)

  /// d (relative to the centre) in the frame of the axes: R^T d (d itself when not rotated).
  Vec2<S> to_frame(const Vec2<S>& d) const {
    if (!rotated_) return d;
    return Vec2<S>(cos_ * d.x() + sin_ * d.y(), -sin_ * d.x() + cos_ * d.y());
  }
  /// A vector of the axes' frame in the world: R d.
  Vec2<S> from_frame(const Vec2<S>& d) const {
    if (!rotated_) return d;
    return Vec2<S>(cos_ * d.x() - sin_ * d.y(), sin_ * d.x() + cos_ * d.y());
  }

  /// Level of the ellipse family through p: A^2 dx^2 + B^2 dy^2 (1 on the minimum ellipse).
  S level(const Vec2<S>& p) const {
    const Vec2<S> d = to_frame(p - center_);
    return a2_ * d.x() * d.x() + b2_ * d.y() * d.y();
  }

  /// r_k = sqrt(A^2 dx^2 + B^2 dy^2 - 1), section IV-A; 0 on or inside the minimum ellipse.
  S radius(const Vec2<S>& p) const {
    using std::sqrt;
    const S l = level(p) - S(1);
    return l > S(0) ? sqrt(l) : S(0);
  }

  /// Euclidean distance from p to the rectangle (0 inside or on it); for a general ellipse, to
  /// the ellipse.
  S clearance(const Vec2<S>& p) const {
    using std::abs;
    using std::sqrt;
    if (!rectangle_) return ellipse_distance(p);
    const S dx = abs(p.x() - center_.x()) - half_.x();
    const S dy = abs(p.y() - center_.y()) - half_.y();
    const S ox = dx > S(0) ? dx : S(0);
    const S oy = dy > S(0) ? dy : S(0);
    return sqrt(ox * ox + oy * oy);
  }

 private:
  /// The one place a valid obstacle's fields are set (set_rectangle, set_ellipse).
  void assign(const Vec2<S>& c, const Vec2<S>& h, S a2, S b2, S ab, S ba, S cs, S sn,
              bool rotated, bool rectangle) {
    center_ = c;
    half_ = h;
    a2_ = a2;
    b2_ = b2;
    ab_ = ab;
    ba_ = ba;
    cos_ = cs;
    sin_ = sn;
    rotated_ = rotated;
    rectangle_ = rectangle;
    valid_ = true;
  }

  /// Distance from p to the ellipse (0 on or inside): Eberly's bisection ("Distance from a point
  /// to an ellipse", 2013) in the axes' frame, a fixed bound of 200 halvings.
  S ellipse_distance(const Vec2<S>& p) const {
    using std::abs;
    using std::sqrt;
    if (!(level(p) > S(1))) return S(0);
    const Vec2<S> d = to_frame(p - center_);
    S e0 = S(1) / sqrt(a2_), e1 = S(1) / sqrt(b2_);
    S y0 = abs(d.x()), y1 = abs(d.y());
    if (e0 < e1) {
      const S te = e0, ty = y0;
      e0 = e1;
      y0 = y1;
      e1 = te;
      y1 = ty;
    }
    if (y1 > S(0)) {
      if (y0 > S(0)) {
        const S z0 = y0 / e0, z1 = y1 / e1;
        const S r0 = (e0 / e1) * (e0 / e1);
        const S n0 = r0 * z0;
        S s0 = z1 - S(1), s1 = sqrt(n0 * n0 + z1 * z1) - S(1), sm = S(0);
        for (int i = 0; i < 200; ++i) {
          sm = (s0 + s1) / S(2);
          if (sm == s0 || sm == s1) break;
          const S q0 = n0 / (sm + r0), q1 = z1 / (sm + S(1));
          const S g = q0 * q0 + q1 * q1 - S(1);
          if (g > S(0)) s0 = sm;
          else if (g < S(0)) s1 = sm;
          else break;
        }
        const S x0 = r0 * y0 / (sm + r0), x1 = y1 / (sm + S(1));
        return sqrt((x0 - y0) * (x0 - y0) + (x1 - y1) * (x1 - y1));
      }
      return abs(y1 - e1);
    }
    const S numer = e0 * y0, denom = e0 * e0 - e1 * e1;
    if (numer < denom) {
      const S xd = numer / denom;
      const S x0 = e0 * xd, x1 = e1 * sqrt(S(1) - xd * xd);
      return sqrt((x0 - y0) * (x0 - y0) + x1 * x1);
    }
    return abs(y0 - e0);
  }

  Vec2<S> center_{Vec2<S>::Zero()};
  Vec2<S> half_{Vec2<S>::Ones()};
  S a2_{S(0.5)}, b2_{S(0.5)};  // 1 / (2 * 1^2): consistent with half_
  S ab_{S(1)}, ba_{S(1)};
  S cos_{S(1)}, sin_{S(0)};
  bool rotated_{false};
  bool rectangle_{true};
  bool valid_{true};
};

}  // namespace ringleader
