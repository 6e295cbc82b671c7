// ringleader: the virtual leader, eq. (10) and the feedback of section IV-B of
// Rezaee & Abdollahi (2014), NOTES item 9.
#pragma once

#include <cmath>
#include <limits>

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

/// The team as the leader feedback of section IV-B sees it: the robots of the formation (active,
/// not frozen, not driven by their own force program) with their positions and least r_k. The
/// one place this is decided, for the centralized stepper and every robot node alike
/// (docs/design.md, "Own-force robots"): add() each such robot once.
template <class S>
struct TeamView {
  Vec2<S> sum{Vec2<S>::Zero()};
  int count{0};
  S r_m{std::numeric_limits<S>::infinity()};

  void add(const Vec2<S>& p, S r) {
    sum += p;
    ++count;
    if (r < r_m) r_m = r;
  }
};

/// Leader force of section IV-B from a TeamView (no robot in it: no feedback).
template <class S>
inline Vec2<S> leader_force(const LeaderParams<S>& lp, const BodyState<S>& s, S t,
                            const TeamView<S>& team, Status& st) {
  const Vec2<S> mean = team.count > 0 ? Vec2<S>(team.sum / static_cast<S>(team.count)) : s.p;
  return leader_force(lp, s, t, team.r_m, mean, team.count > 0, st);
}

}  // namespace ringleader
