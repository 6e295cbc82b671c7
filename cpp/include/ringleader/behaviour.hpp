// ringleader: the behavioural blend, eq. (22)-(23) of Rezaee & Abdollahi (2014),
// docs/paper-notes.md item 6,
// and the parameters of obstacle avoidance, eq. (21)-(23), shared by every robot's controller and
// the leader feedback of section IV-B (the paper's one r_a and one tau).
#pragma once

#include <cmath>

#include "ringleader/detail/check.hpp"
#include "ringleader/obstacle_field.hpp"
#include "ringleader/types.hpp"

namespace ringleader {

/// Obstacle avoidance, eq. (21)-(23): the active-region radius r_a (a robot with r_k <= r_a is
/// inside obstacle k's region; the leader feedback of IV-B acts when r_m <= r_a), the blend
/// constant tau of eq. (23) (also the smoothing constant of IV-B's 1 - e^{-tau r_m}), the floor on
/// r_k at or inside the minimum ellipse (paper-notes item 5), and the field (eq. 16-20, or the
/// traditional radial one of Fig. 4). Nondimensional.
template <class S>
struct AvoidanceParams {
  S ra{1};             ///< r_a > 0
  S tau{4};            ///< tau > 0
  S r_floor{S(1e-2)};  ///< > 0
  FieldKind field{FieldKind::kRotational};
};

namespace detail {
template <class S>
inline void check_fields(Check& c, const AvoidanceParams<S>& a, const char* const (&name)[4]) {
  c(positive(a.ra), name[0], kPositive);
  c(positive(a.tau), name[1], kPositive);
  c(positive(a.r_floor), name[2], kPositive);
  c(a.field == FieldKind::kRotational || a.field == FieldKind::kTraditional, name[3],
    "must be rotational or traditional");
}
}  // namespace detail

/// The one validation of the avoidance parameters: nullptr when valid, else the first bad
/// field's name ("ra", "tau", "r_floor", "field"); *rule (if given) says what it must be.
template <class S>
inline const char* invalid_parameter(const AvoidanceParams<S>& a, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, a, {"ra", "tau", "r_floor", "field"});
  return c.result(rule);
}

/// Eq. (23), after the robot has left the active region (r > r_a): the formation force frozen at
/// entry, f_snap, is blended out and the live formation force f_vs blended in:
///   f = f_snap exp(-tau r) + f_vs (1 - exp(-tau r)).
template <class S>
inline Vec2<S> blend_out(const Vec2<S>& f_snap, const Vec2<S>& f_vs, S tau, S r) {
  using std::exp;
  const S w = exp(-tau * r);
  return w * f_snap + (S(1) - w) * f_vs;
}

}  // namespace ringleader
