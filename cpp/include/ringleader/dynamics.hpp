// ringleader: robot dynamics, eq. (1), (7) and (10) of Rezaee & Abdollahi (2014).
//
//   M x'' + B x' = f - kd x'      (per axis, fully actuated, nondimensional)
//
// Integrator: the exact zero-order-hold (ZOH) discretisation. Over one step of length h the
// control force f is held constant (as a sampled-data controller does), and the linear part is
// solved in closed form with a = (B + kd) / M:
//
//   v(h) = v e^{-a h} + f (1 - e^{-a h}) / (B + kd)
//   x(h) = x + v (1 - e^{-a h}) / a + f (h - (1 - e^{-a h}) / a) / (B + kd)
//
// It is exact for the damping, unconditionally stable, and has no sub-stages (so the direction
// latch of NOTES item 3 cannot be bypassed). The only error is holding f over h (first order in h);
// docs/reproduction.md shows the outcome converged by halving h.
#pragma once

#include <cmath>

#include "ringleader/types.hpp"

namespace ringleader {

/// Parameters of eq. (1): mass M > 0, damper B >= 0, damping gain kd >= 0.
template <class S>
struct BodyModel {
  S mass{1};
  S damping{1};
  S kd{9};
};

/// Position and velocity of one body.
template <class S>
struct BodyState {
  Vec2<S> p{Vec2<S>::Zero()};
  Vec2<S> v{Vec2<S>::Zero()};
};

/// Precomputed ZOH coefficients for one (model, h): v' = ev v + vf f, x' = x + xv v + xf f.
template <class S>
struct ZohStep {
  S ev{1}, vf{0}, xv{0}, xf{0};

  /// Coefficients for a step h > 0 of the model. Returns false (and leaves *this unchanged)
  /// if the model or h is invalid.
  bool set(const BodyModel<S>& m, S h) {
    using std::exp;
    using std::expm1;
    if (!(m.mass > S(0)) || !(m.damping >= S(0)) || !(m.kd >= S(0)) || !(h > S(0))) return false;
    const S c = m.damping + m.kd;  // total damping
    const S a = c / m.mass;
    const S ah = a * h;
    if (ah < S(1e-4)) {
      // Series: avoids the cancellation in h - (1 - e^{-ah})/a for small a h.
      ev = S(1) - ah + ah * ah / S(2);
      xv = h * (S(1) - ah / S(2) + ah * ah / S(6));
      vf = h / m.mass * (S(1) - ah / S(2) + ah * ah / S(6));
      xf = h * h / (S(2) * m.mass) * (S(1) - ah / S(3) + ah * ah / S(12));
    } else {
      const S om = -expm1(-ah);  // 1 - e^{-ah}
      ev = S(1) - om;
      xv = om / a;
      vf = om / c;
      xf = (h - xv) / c;
    }
    return true;
  }

  /// Advance one body by one step under the constant force f.
  void apply(BodyState<S>& s, const Vec2<S>& f) const {
    s.p += xv * s.v + xf * f;
    s.v = ev * s.v + vf * f;
  }
};

}  // namespace ringleader
