// ringleader: the virtual leader, eq. (10) and the feedback of section IV-B of
// Rezaee & Abdollahi (2014), paper-notes item 9.
#pragma once

#include <cmath>
#include <limits>

#include "ringleader/behaviour.hpp"
#include "ringleader/detail/check.hpp"
#include "ringleader/dynamics.hpp"
#include "ringleader/expression.hpp"

namespace ringleader {

/// Parameters of the virtual leader: its force program f_v,des(x, y, vx, vy, t) (eq. 10), whether
/// it is a fixed centre (Example 1), and the feedback gain of section IV-B. The feedback's r_a and
/// tau are not here: they are the r_a and tau of obstacle avoidance (AvoidanceParams), the same
/// two constants in the paper's eq. (21)-(23) and section IV-B, passed to leader_force().
template <class S>
struct LeaderParams {
  ForceProgram<S> program{};
  bool fixed{false};
  S kp{0};  ///< feedback gain toward the robots' mean, >= 0 (0: no feedback)
};

namespace detail {
template <class S>
inline void check_fields(Check& c, const LeaderParams<S>& l, const char* const (&name)[1]) {
  c(non_negative(l.kp), name[0], kNonNegative);
}
}  // namespace detail

/// The one validation of the leader's parameters: nullptr when valid, else the first bad field's
/// name ("kp"); *rule (if given) says what it must be. (Its programs are valid by construction:
/// Program::assign checks them.)
template <class S>
inline const char* invalid_parameter(const LeaderParams<S>& l, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, l, {"kp"});
  return c.result(rule);
}

/// Leader force, section IV-B:
///   f_v = f_v,des + kp (p_mean - p_v) (1 - exp(-tau r_m))   if r_m <= r_a,   else f_v,des,
/// with r_m the least r_k of the robots (over all obstacles), p_mean the mean of the robots'
/// positions, and r_a, tau those of obstacle avoidance (eq. 21-23). Pass have_mean = false when no
/// robot is known (no feedback then).
template <class S>
inline Vec2<S> leader_force(const LeaderParams<S>& lp, const AvoidanceParams<S>& av,
                            const BodyState<S>& s, S t, S r_m, const Vec2<S>& p_mean,
                            bool have_mean, Status& st) {
  using std::exp;
  Vec2<S> f = lp.program.eval(s.p, s.v, t, st);
  if (have_mean && r_m <= av.ra) f += (lp.kp * (S(1) - exp(-av.tau * r_m))) * (p_mean - s.p);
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
inline Vec2<S> leader_force(const LeaderParams<S>& lp, const AvoidanceParams<S>& av,
                            const BodyState<S>& s, S t, const TeamView<S>& team, Status& st) {
  const Vec2<S> mean = team.count > 0 ? Vec2<S>(team.sum / static_cast<S>(team.count)) : s.p;
  return leader_force(lp, av, s, t, team.r_m, mean, team.count > 0, st);
}

}  // namespace ringleader
