// ringleader: the behavioural blend, eq. (22)-(23) of Rezaee & Abdollahi (2014), NOTES item 6.
#pragma once

#include <cmath>

#include "ringleader/types.hpp"

namespace ringleader {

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
