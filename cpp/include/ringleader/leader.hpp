// ringleader: the virtual leader, eq. (10) and the feedback of section IV-B of
// Rezaee & Abdollahi (2014), NOTES item 9.
#pragma once

#include <cmath>

#include "ringleader/dynamics.hpp"
#include "ringleader/expression.hpp"

namespace ringleader {

/// Parameters of the virtual leader: its force program f_v,des(x, y, vx, vy, t) (eq. 10), whether
/// it is a fixed centre (Example 1), and the feedback gains of section IV-B.
template <class S>
struct LeaderParams {
  ForceProgram<S> program{};
  bool fixed{false};
  S kp{0};   ///< feedback gain toward the robots' mean
  S tau{4};  ///< smoothing constant, shared with eq. (23)
  S ra{1};   ///< active-region radius r_a, shared with eq. (21)-(22)
};

/// Leader force, section IV-B:
///   f_v = f_v,des + kp (p_mean - p_v) (1 - exp(-tau r_m))   if r_m <= r_a,   else f_v,des,
/// with r_m the least r_k of the robots (over all obstacles) and p_mean the mean of the robots'
/// positions. Pass have_mean = false when no robot is known (no feedback then).
template <class S>
inline Vec2<S> leader_force(const LeaderParams<S>& lp, const BodyState<S>& s, S t, S r_m,
                            const Vec2<S>& p_mean, bool have_mean, Status& st) {
  using std::exp;
  Vec2<S> f = lp.program.eval(s.p, s.v, t, st);
  if (have_mean && r_m <= lp.ra) f += (lp.kp * (S(1) - exp(-lp.tau * r_m))) * (p_mean - s.p);
  return f;
}

}  // namespace ringleader
