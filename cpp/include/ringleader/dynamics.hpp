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
// latch of docs/paper-notes.md item 3 cannot be bypassed). The only error is holding f over h
// (first order in h);
// docs/reproduction.md shows the outcome converged by halving h.
#pragma once

#include <cmath>

#include "ringleader/detail/check.hpp"
#include "ringleader/types.hpp"

namespace ringleader {

/// Parameters of eq. (1): mass M > 0, damper B >= 0, damping gain kd >= 0 (all finite).
template <class S>
struct BodyModel {
  S mass{1};
  S damping{1};
  S kd{9};
};

namespace detail {
/// The rules of BodyModel, under the names a holder gives its fields.
template <class S>
inline void check_fields(Check& c, const BodyModel<S>& m, const char* const (&name)[3]) {
  c(positive(m.mass), name[0], kPositive);
  c(non_negative(m.damping), name[1], kNonNegative);
  c(non_negative(m.kd), name[2], kNonNegative);
}
}  // namespace detail

/// The one validation of a body model: nullptr when valid, else the first bad field's name
/// ("mass", "damping", "kd"); *rule (if given) says what it must be.
template <class S>
inline const char* invalid_parameter(const BodyModel<S>& m, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, m, {"mass", "damping", "kd"});
  return c.result(rule);
}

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

  static constexpr S fact(int n) {
    S f = S(1);
    for (int i = 2; i <= n; ++i) f *= S(i);
    return f;
  }

  /// Coefficients for a step h > 0 of the model. Returns false (and leaves *this unchanged)
  /// if the model or h is invalid. With z = a h:
  ///   ev = e^{-z},  xv = h phi1(z),  vf = h phi1(z) / M,  xf = h^2 phi2(z) / M,
  ///   phi1(z) = (1 - e^{-z}) / z,  phi2(z) = (e^{-z} - 1 + z) / z^2,
  /// each evaluated without cancellation (phi2 by its Taylor series below z = 1), so float and
  /// double are both accurate for any damping, zero included.
  bool set(const BodyModel<S>& m, S h) {
    using std::exp;
    using std::expm1;
    if (invalid_parameter(m) != nullptr || !detail::positive(h)) return false;
    const S z = (m.damping + m.kd) / m.mass * h;
    S phi1, phi2;
    if (z < S(1)) {
      // phi1 = sum (-z)^n / (n+1)!,  phi2 = sum (-z)^n / (n+2)!  (Horner, 18 terms: < 1e-16)
      phi1 = S(0);
      phi2 = S(0);
      for (int n = 17; n >= 0; --n) {
        phi1 = S(1) / fact(n + 1) - z * phi1;
        phi2 = S(1) / fact(n + 2) - z * phi2;
      }
    } else {
      phi1 = -expm1(-z) / z;
      phi2 = (expm1(-z) + z) / (z * z);
    }
    ev = exp(-z);
    xv = h * phi1;
    vf = h * phi1 / m.mass;
    xf = h * h * phi2 / m.mass;
    return true;
  }

  /// Advance one body by one step under the constant force f.
  void apply(BodyState<S>& s, const Vec2<S>& f) const {
    s.p += xv * s.v + xf * f;
    s.v = ev * s.v + vf * f;
  }
};

}  // namespace ringleader
