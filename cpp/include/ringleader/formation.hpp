// ringleader: the virtual structure, eq. (2)-(9) of Rezaee & Abdollahi (2014).
#pragma once

#include <cmath>

#include "ringleader/charges.hpp"
#include "ringleader/detail/check.hpp"
#include "ringleader/types.hpp"

namespace ringleader {

/// Gains of the virtual structure: circle radius alpha (eq. 2), repulsion gain kr (eq. 6),
/// and the softening distance below which the charges' push stops growing.
template <class S>
struct FormationParams {
  S alpha{3};               ///< > 0
  S kr{10};                 ///< >= 0
  S min_distance{S(1e-3)};  ///< > 0: pairs closer than this push as if they were this far apart
};

namespace detail {
template <class S>
inline void check_fields(Check& c, const FormationParams<S>& f, const char* const (&name)[3]) {
  c(positive(f.alpha), name[0], kPositive);
  c(non_negative(f.kr), name[1], kNonNegative);
  c(positive(f.min_distance), name[2], kPositive);
}
}  // namespace detail

/// The one validation of the formation gains: nullptr when valid, else the first bad field's
/// name ("alpha", "kr", "min_distance"); *rule (if given) says what it must be.
template <class S>
inline const char* invalid_parameter(const FormationParams<S>& f, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, f, {"alpha", "kr", "min_distance"});
  return c.result(rule);
}

/// Pull toward the circle of radius alpha about c, eq. (5) / (9):
///   f = -ks (p - c) (|p - c|^2 - alpha^2).
/// At p == c it is zero (Lemma 1 excludes that point) and kAtCentre is reported.
template <class S>
inline Vec2<S> circle_pull(const Vec2<S>& p, const Vec2<S>& c, S alpha, S ks, Status& st) {
  const Vec2<S> d = p - c;
  const S d2 = d.squaredNorm();
  if (d2 == S(0)) st |= kAtCentre;
  return -ks * (d2 - alpha * alpha) * d;
}

/// Push on charge k from charge i, eq. (6): kr q_k q_i / r^2 along (p_k - p_i) / r.
/// Closer than min_distance the distance is floored (finite, never NaN) and kCoincident set; two
/// robots at exactly the same point push nothing on each other here (no ids: the coincident
/// rule of charges.hpp needs them). The one-pair case of charge_push_sum() (charges.hpp).
template <class S>
inline Vec2<S> charge_push(const Vec2<S>& pk, S qk, const Vec2<S>& pi, S qi, S kr,
                           S min_distance, Status& st) {
  const S x = pi.x(), y = pi.y();
  Charges<S> c;
  c.x = &x;
  c.y = &y;
  c.q = &qi;
  c.n = 1;
  S m2;
  return charge_push_sum(pk, qk, 0, c, -1, kr, min_distance, m2, st);
}

/// Saturation |f| <= max_force (paper-notes item 7), scaling the vector. max_force <= 0 means none.
template <class S>
inline Vec2<S> saturate(const Vec2<S>& f, S max_force, Status& st) {
  using std::sqrt;
  if (!(max_force > S(0))) return f;
  const S n2 = f.squaredNorm();
  if (n2 > max_force * max_force) {
    st |= kSaturated;
    return f * (max_force / sqrt(n2));
  }
  return f;
}

}  // namespace ringleader
