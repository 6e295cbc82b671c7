// ringleader: a unicycle (differential-drive) robot driven by the paper's law through its
// look-ahead point (docs/design.md, "Unicycle robots and the safety filter").
//
//   axle centre (x, y), heading theta;  inputs: forward speed v, turn rate omega
//     x' = v cos(theta),  y' = v sin(theta),  theta' = omega                          (U1)
//   look-ahead point, a distance l > 0 ahead of the axle (near-identity diffeomorphism):
//     p = (x, y) + l (cos theta, sin theta)                                            (U2)
//     p' = J(theta) (v, omega),  J = [cos -l sin; sin l cos],  det J = l               (U3)
//     (v, omega) = J^-1 p' = (cos p'_x + sin p'_y,  (-sin p'_x + cos p'_y) / l)        (U4)
//
// Reference model: the paper's damped double integrator, eq. (1), for the look-ahead point. Its
// velocity state is the look-ahead point's actual velocity (U3); each sub-step of length h the
// law's force f gives the ZOH velocity at the end of the step, w = e^{-ah} p' + vf f (dynamics.hpp),
// and the look-ahead point is commanded to move at w: (v, omega) = J^-1(theta) w (U4), scaled
// down by one common factor until every limit holds (speed, turn rate, wheel speeds), which
// keeps the direction of p' (J is linear), then held over the step and integrated exactly (U5).
// Unsaturated, p moves as the paper's point mass would (to first order in h); saturated, the
// velocity state is the saturated one (no wind-up).
//
// Exact integration for constant (v, omega) over h (arc; the straight line its limit):
//   theta(h) = theta + omega h
//   (x, y)(h) = (x, y) + v h sinc(omega h / 2) (cos, sin)(theta + omega h / 2)         (U5)
// (the chord of the arc: 2 (v / omega) sin(omega h / 2) = v h sinc(omega h / 2)); sinc is a
// Taylor series for small arguments, so there is no division by omega.
//
// What the model leaves out: wheel slip, acceleration and jerk limits (v and omega change at
// once), motor dynamics, the robot's footprint (only the look-ahead point is controlled).
//
// No heap, no exceptions; status codes.
#pragma once

#include <cmath>
#include <cstdint>

#include "ringleader/detail/check.hpp"
#include "ringleader/dynamics.hpp"
#include "ringleader/types.hpp"

namespace ringleader {

/// Which body a robot has: the paper's point mass (eq. 1) or a unicycle through its look-ahead
/// point (this header).
enum class RobotModel : std::int8_t { kPoint = 0, kUnicycle = 1 };

/// Parameters of a unicycle (nondimensional lengths, per mission second). A limit of +inf bounds
/// nothing; wheel_base = 0 means no wheel-speed limit.
template <class S>
struct UnicycleParams {
  S lookahead{S(0.1)};       ///< l > 0: distance of the controlled point ahead of the axle
  S max_speed{S(1e30)};      ///< |v| <= max_speed, > 0
  S max_turn_rate{S(1e30)};  ///< |omega| <= max_turn_rate (rad/s), > 0
  S wheel_base{0};           ///< distance between the wheels, >= 0 (0: no wheel limit)
  S max_wheel_speed{S(1e30)};  ///< |v +- omega wheel_base / 2| <= this, > 0 (with wheel_base > 0)
};

namespace detail {
template <class S>
inline bool positive_or_inf(S v) {
  return v > S(0) && !std::isnan(v);
}
template <class S>
inline void check_fields(Check& c, const UnicycleParams<S>& u, const char* const (&name)[5]) {
  c(positive(u.lookahead), name[0], kPositive);
  c(positive_or_inf(u.max_speed), name[1], "must be > 0");
  c(positive_or_inf(u.max_turn_rate), name[2], "must be > 0");
  c(non_negative(u.wheel_base), name[3], kNonNegative);
  c(positive_or_inf(u.max_wheel_speed), name[4], "must be > 0");
}
}  // namespace detail

/// The one validation of unicycle parameters: nullptr when valid, else the first bad field's
/// name ("lookahead", "max_speed", "max_turn_rate", "wheel_base", "max_wheel_speed").
template <class S>
inline const char* invalid_parameter(const UnicycleParams<S>& u, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, u, {"lookahead", "max_speed", "max_turn_rate", "wheel_base",
                              "max_wheel_speed"});
  return c.result(rule);
}

/// State of a unicycle: axle centre, heading (rad, kept in [-pi, pi]) and the command held now.
template <class S>
struct UnicycleState {
  S x{0}, y{0}, theta{0};
  S v{0}, omega{0};
};

/// The look-ahead point (U2).
template <class S>
inline Vec2<S> lookahead_point(S x, S y, S theta, S l) {
  using std::cos;
  using std::sin;
  return Vec2<S>(x + l * cos(theta), y + l * sin(theta));
}

/// The axle centre of a look-ahead point p with heading theta: the inverse of (U2).
template <class S>
inline Vec2<S> axle_centre(const Vec2<S>& p, S theta, S l) {
  using std::cos;
  using std::sin;
  return Vec2<S>(p.x() - l * cos(theta), p.y() - l * sin(theta));
}

/// The look-ahead point's velocity under (v, omega) (U3).
template <class S>
inline Vec2<S> lookahead_velocity(S theta, S v, S omega, S l) {
  using std::cos;
  using std::sin;
  const S c = cos(theta), s = sin(theta);
  return Vec2<S>(c * v - s * l * omega, s * v + c * l * omega);
}

/// (v, omega) that move the look-ahead point at w (U4), the inverse of lookahead_velocity().
template <class S>
inline Vec2<S> command_for_velocity(S theta, const Vec2<S>& w, S l) {
  using std::cos;
  using std::sin;
  const S c = cos(theta), s = sin(theta);
  return Vec2<S>(c * w.x() + s * w.y(), (-s * w.x() + c * w.y()) / l);
}

/// The common factor k in (0, 1] that brings (v, omega) within every limit of u (1 if within
/// already). Scaling both by one factor keeps the look-ahead point's direction (U3 is linear).
template <class S>
inline S command_scale(S v, S omega, const UnicycleParams<S>& u) {
  using std::abs;
  S k = S(1);
  const auto limit = [&k](S value, S bound) {
    const S a = abs(value);
    if (a > bound && a * k > bound) k = bound / a;
  };
  limit(v, u.max_speed);
  limit(omega, u.max_turn_rate);
  if (u.wheel_base > S(0)) {
    const S half = u.wheel_base / S(2);
    limit(v + omega * half, u.max_wheel_speed);
    limit(v - omega * half, u.max_wheel_speed);
  }
  return k;
}

/// (v, omega) scaled down to the limits (command_scale()); kSaturated if it had to be.
/// Non-finite input: (0, 0) and kNonFiniteOutput.
template <class S>
inline Vec2<S> saturate_command(const Vec2<S>& cmd, const UnicycleParams<S>& u, Status& st) {
  if (!std::isfinite(cmd.x()) || !std::isfinite(cmd.y())) {
    st |= kNonFiniteOutput;
    return Vec2<S>::Zero();
  }
  const S k = command_scale(cmd.x(), cmd.y(), u);
  if (k < S(1)) {
    st |= kSaturated;
    return cmd * k;
  }
  return cmd;
}

/// sin(z) / z, without division near 0 (Taylor to z^8: relative error < 1e-17 for |z| < 1e-2).
template <class S>
inline S sinc(S z) {
  using std::abs;
  using std::sin;
  if (abs(z) < S(1e-2)) {
    const S z2 = z * z;
    return S(1) - z2 / S(6) * (S(1) - z2 / S(20) * (S(1) - z2 / S(42) * (S(1) - z2 / S(72))));
  }
  return sin(z) / z;
}

/// theta wrapped into [-pi, pi].
template <class S>
inline S wrap_angle(S a) {
  using std::remainder;
  return remainder(a, S(2) * S(3.14159265358979323846));
}

/// Advance s by h under its held (s.v, s.omega), exactly (U5).
template <class S>
inline void integrate_exact(UnicycleState<S>& s, S h) {
  using std::cos;
  using std::sin;
  const S half = s.omega * h / S(2);
  const S chord = s.v * h * sinc(half);
  const S mid = s.theta + half;
  s.x += chord * cos(mid);
  s.y += chord * sin(mid);
  s.theta = wrap_angle(s.theta + s.omega * h);
}

/// The reference model's command (see the header comment): the ZOH velocity of eq. (1) at the
/// end of one step under force f, from the look-ahead point's velocity now, turned into
/// (v, omega) by (U4) and scaled into the limits. Returns the OR of kSaturated/kNonFiniteOutput.
template <class S>
inline Vec2<S> reference_command(const UnicycleState<S>& s, const UnicycleParams<S>& u,
                                 const ZohStep<S>& zoh, const Vec2<S>& f, Status& st) {
  const Vec2<S> w0 = lookahead_velocity(s.theta, s.v, s.omega, u.lookahead);
  const Vec2<S> w = zoh.ev * w0 + zoh.vf * f;
  return saturate_command(command_for_velocity(s.theta, w, u.lookahead), u, st);
}

/// The look-ahead point of s as the law sees it: position (U2) and velocity (U3).
template <class S>
inline BodyState<S> lookahead_body(const UnicycleState<S>& s, S l) {
  BodyState<S> b;
  b.p = lookahead_point(s.x, s.y, s.theta, l);
  b.v = lookahead_velocity(s.theta, s.v, s.omega, l);
  return b;
}

}  // namespace ringleader
