// ringleader: the rotational field around an obstacle and the avoidance force, eq. (16)-(21) and
// Lemma 3 of Rezaee & Abdollahi (2014), with the fixes of docs/paper-notes.md items 1-5 and 8.
#pragma once

#include <cmath>
#include <cstdint>

#include "ringleader/ellipse.hpp"

namespace ringleader {

/// Sense of the rotational field on the ellipses around one obstacle (eq. 17).
enum class Rotation : std::int8_t { kNone = 0, kClockwise = 1, kCounterClockwise = -1 };

/// Which field an obstacle exerts: the paper's rotational one, or the "traditional" radial one
/// drawn dashed in Fig. 4 (paper-notes item 8), kept for comparison.
enum class FieldKind : std::int8_t { kRotational = 0, kTraditional = 1 };

/// The direction rule of section IV-A with paper-notes items 1, 2 and 4.
///
/// psi = atan2(heading) is the robot's heading and chi = atan2(c - p) the bearing to the obstacle's
/// centre; clockwise when mod(psi - chi, 2 pi) <= pi, else counterclockwise. Since
/// mod(psi - chi, 2 pi) in [0, pi]  <=>  sin(psi - chi) >= 0  <=>  cross(c - p, heading) >= 0,
/// we test the sign of that cross product: no angle wrapping, and a tie (heading straight at the
/// centre, or straight away) is detected with a relative tolerance and goes clockwise (item 2),
/// so floating-point wobble cannot flip a head-on robot's side.
/// `heading` is the velocity; if it is zero, pass the desired force instead (item 4). If both are
/// zero, the rule falls back to clockwise.
template <class S>
inline Rotation choose_rotation(const Vec2<S>& p, const Vec2<S>& heading, const Vec2<S>& center) {
  using std::abs;
  using std::sqrt;
  const Vec2<S> b = center - p;
  const S cross = b.x() * heading.y() - b.y() * heading.x();
  const S scale = sqrt(b.squaredNorm() * heading.squaredNorm());
  const S tie = S(64) * Eigen::NumTraits<S>::epsilon() * scale;
  if (abs(cross) <= tie) return Rotation::kClockwise;
  return cross >= S(0) ? Rotation::kClockwise : Rotation::kCounterClockwise;
}

/// The rotational field (17)-(19) at p, normalised as in (20).
///   clockwise:        ( (B/A)(y - yo), -(A/B)(x - xo) )   (Lemma 3, eq. 16)
///   counterclockwise: its negation.
/// It is tangent to the ellipse A^2 dx^2 + B^2 dy^2 = const through p (Lemma 3). For an ellipse
/// with turned axes (ellipse.hpp) the same in the axes' frame, turned back. At the centre
/// (inside every ellipse) it is undefined; zero is returned.
template <class S>
inline Vec2<S> rotational_direction(const Obstacle<S>& o, const Vec2<S>& p, Rotation rot) {
  using std::sqrt;
  const Vec2<S> d = o.to_frame(p - o.center());  // (d itself unless the axes are turned)
  Vec2<S> f = o.from_frame(Vec2<S>(o.b_over_a() * d.y(), -o.a_over_b() * d.x()));
  if (rot == Rotation::kCounterClockwise) f = -f;
  const S n2 = f.squaredNorm();
  if (!(n2 > S(0))) return Vec2<S>::Zero();
  return f / sqrt(n2);
}

/// The traditional field (paper-notes item 8): radially away from the obstacle's centre, unit
/// length.
template <class S>
inline Vec2<S> traditional_direction(const Obstacle<S>& o, const Vec2<S>& p) {
  using std::sqrt;
  const Vec2<S> d = p - o.center();
  const S n2 = d.squaredNorm();
  if (!(n2 > S(0))) return Vec2<S>::Zero();
  return d / sqrt(n2);
}

/// Magnitude factor of the field term in (21)-(22): (1 / r^2) (1 / r - 1 / r_a) for r <= r_a.
/// r is floored at r_floor > 0 (paper-notes item 5): at or inside the minimum ellipse the law has
/// failed; the term stays finite and kInsideEllipse is reported.
template <class S>
inline S field_gain(S r, S ra, S r_floor, Status& st) {
  if (r <= r_floor) {
    st |= kInsideEllipse;
    r = r_floor;
  }
  return (S(1) / (r * r)) * (S(1) / r - S(1) / ra);
}

/// The obstacle-avoidance force (21) for one obstacle, g(|f_des|) = |f_des| (Example 2):
///   f = f_des + g(|f_des|) f_rn / r^2 (1/r - 1/r_a)   if r <= r_a, else f_des.
/// `dir` is the unit field direction (rotational or traditional).
template <class S>
inline Vec2<S> avoidance_force(const Vec2<S>& f_des, const Vec2<S>& dir, S r, S ra, S r_floor,
                               Status& st) {
  if (r > ra) return f_des;
  return f_des + (f_des.norm() * field_gain(r, ra, r_floor, st)) * dir;
}

}  // namespace ringleader
