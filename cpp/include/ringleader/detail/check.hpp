// ringleader: the building block of the parameter checks (invalid_parameter() of each parameter
// struct: BodyModel, FormationParams, AvoidanceParams, LeaderParams, ControllerParams,
// WorldParams). One check per struct, written once; a struct that holds another one checks it
// with the same function under its own field names (e.g. "avoidance.ra" in ControllerParams,
// "robot.avoidance.ra" in WorldParams), so there is one rule per parameter whoever asks.
// No heap: the names and rules are string literals.
#pragma once

#include <cmath>

namespace ringleader {
namespace detail {

/// The first rule that failed: its field's name and the rule, as literals (nullptr: none failed).
struct Check {
  const char* field = nullptr;
  const char* rule = nullptr;

  /// Record (field, rule) unless an earlier rule failed already. Returns ok.
  bool operator()(bool ok, const char* f, const char* r) {
    if (!ok && field == nullptr) {
      field = f;
      rule = r;
    }
    return ok;
  }
  bool failed() const { return field != nullptr; }
  /// The field's name (nullptr when valid); *rule_out (if given) the rule it broke.
  const char* result(const char** rule_out) const {
    if (rule_out != nullptr) *rule_out = rule;
    return field;
  }
};

template <class S>
inline bool positive(S v) {
  return v > S(0) && std::isfinite(v);
}
template <class S>
inline bool non_negative(S v) {
  return v >= S(0) && std::isfinite(v);
}

constexpr const char* kPositive = "must be > 0 and finite";
constexpr const char* kNonNegative = "must be >= 0 and finite";
constexpr const char* kFinite = "must be finite";

}  // namespace detail
}  // namespace ringleader
