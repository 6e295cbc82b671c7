// ringleader: the per-robot controller. Everything one robot needs to compute its own control
// force from what it knows: its own state, the positions and charges of the others it knows of,
// the leader's position, and the obstacles. Parameters (ControllerParams) are kept apart from the
// latch state the controller carries between steps (direction per obstacle, frozen formation
// force). update() allocates nothing and throws nothing; it returns status flags.
//
// The law, with the paper's equation numbers (Rezaee & Abdollahi 2014):
//   f_VS = sum_i kr q_k q_i (p_k - p_i) / r_ki^3 - ks (p_k - p_v)(|p_k - p_v|^2 - alpha^2)  (6), (9)
//   away from obstacles:            f = f_VS                                               (9)
//   inside an active region:        f = f_snap + sum_j g(|f_snap|) f_rn,j / r_j^2 (1/r_j - 1/r_a) (22)
//   after leaving:                  f = f_snap e^{-tau r} + f_VS (1 - e^{-tau r})          (23)
//   |f| <= max_force                                                          (paper-notes item 7)
// A robot with its own desired force (Example 2) uses (21) with f_des in place of f_snap, live.
//
// Several obstacles (beyond the paper): each obstacle j has its own active region r_j <= r_a and
// its own direction latch, chosen when the robot enters that region (paper-notes items 1-4) and
// dropped when it leaves. The formation force is frozen once, when the robot enters the union of
// the active regions from outside all of them; while inside any, the field terms of all the active
// obstacles add up on top of the one snapshot; after leaving all of them, (23) blends back with
// r = min_j r_j. A robot passing two obstacles in a row thus takes a fresh snapshot at each.
#pragma once

#include <array>
#include <cmath>
#include <limits>

#include "ringleader/behaviour.hpp"
#include "ringleader/charges.hpp"
#include "ringleader/dynamics.hpp"
#include "ringleader/ellipse.hpp"
#include "ringleader/expression.hpp"
#include "ringleader/formation.hpp"
#include "ringleader/obstacle_field.hpp"

namespace ringleader {

/// What a robot's desired force is: the virtual structure (eq. 9, the formation) or its own force
/// program (Example 2).
enum class DesiredMode : std::int8_t { kFormation = 0, kOwnForce = 1 };

/// Parameters of one robot's controller: the formation (eq. 2-9), obstacle avoidance (eq. 21-23),
/// and what is this robot's own: its circle gain, its charge, its force limit, its desired force.
template <class S>
struct ControllerParams {
  FormationParams<S> formation{};  ///< alpha, kr, min_distance (eq. 5, 6)
  AvoidanceParams<S> avoidance{};  ///< ra, tau, r_floor, field (eq. 21-23; paper-notes item 5)
  S ks{100};                       ///< this robot's circle gain (eq. 5), >= 0
  S q{10};                         ///< this robot's charge (eq. 6), >= 0
  S max_force{0};                  ///< |f| limit, finite; <= 0: none (paper-notes item 7)
  DesiredMode mode{DesiredMode::kFormation};
  ForceProgram<S> own_force{};     ///< used when mode == kOwnForce
};

namespace detail {
template <class S>
inline void check_fields(Check& c, const ControllerParams<S>& p, const char* const (&name)[11]) {
  check_fields(c, p.formation, {name[0], name[1], name[2]});
  check_fields(c, p.avoidance, {name[3], name[4], name[5], name[6]});
  c(non_negative(p.ks), name[7], kNonNegative);
  c(non_negative(p.q), name[8], kNonNegative);
  c(std::isfinite(p.max_force), name[9], kFinite);
  c(p.mode == DesiredMode::kFormation || p.mode == DesiredMode::kOwnForce, name[10],
    "must be formation or own force");
}
}  // namespace detail

/// The one validation of a controller's parameters (Controller::set_params, Stepper::configure,
/// Onboard::configure, the robot node, the C API and the bindings all call it): nullptr when
/// valid, else the first bad field's name ("formation.alpha", "avoidance.ra", "ks", "q",
/// "max_force", "mode", ...); *rule (if given) says what it must be.
template <class S>
inline const char* invalid_parameter(const ControllerParams<S>& p, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, p, {"formation.alpha", "formation.kr", "formation.min_distance",
                              "avoidance.ra", "avoidance.tau", "avoidance.r_floor",
                              "avoidance.field", "ks", "q", "max_force", "mode"});
  return c.result(rule);
}

/// What a robot knows of another robot.
template <class S>
struct Neighbour {
  Vec2<S> p{Vec2<S>::Zero()};
  S q{0};
};

template <class S>
inline bool all_finite(const Vec2<S>& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

/// The per-robot controller, with room for at most MaxObstacles obstacles' latches.
template <class S, int MaxObstacles = RINGLEADER_DEFAULT_MAX_OBSTACLES>
class Controller {
 public:
  static constexpr int kMaxObstacles = MaxObstacles;
  static constexpr std::size_t kObstacleSlots = static_cast<std::size_t>(MaxObstacles);

  Controller() { reset(); }
  /// With p out of range (invalid_parameter()) the controller keeps the default parameters and
  /// params_valid() is false: it never runs on parameters set_params() would refuse.
  explicit Controller(const ControllerParams<S>& p) {
    params_valid_ = set_params(p) == kOk;
    reset();
  }

  /// Replace the parameters; returns kInvalidArgument (and keeps the old ones) if out of range
  /// (invalid_parameter() says which).
  Status set_params(const ControllerParams<S>& p) {
    if (invalid_parameter(p) != nullptr) return kInvalidArgument;
    params_ = p;
    params_valid_ = true;
    return kOk;
  }
  const ControllerParams<S>& params() const { return params_; }
  /// False only if the constructor was given parameters out of range (and no set_params() has
  /// succeeded since).
  bool params_valid() const { return params_valid_; }

  /// Forget all latch state (as at power-on).
  void reset() {
    latch_.fill(Rotation::kNone);
    inside_ = false;
    has_snapshot_ = false;
    snapshot_.setZero();
    force_.setZero();
    r_min_ = std::numeric_limits<S>::infinity();
  }

  /// One control step from what the robot knows of the others: n neighbours in `nb` (a buffer
  /// the caller owns; NaN/Inf entries are skipped with kNonFiniteInput). Computes the charges'
  /// push (6) with charge_push_sum() (charges.hpp; no ids, so no coincident rule) over the
  /// neighbours taken kChunk at a time into structure of arrays on the stack, and calls
  /// update_with_repulsion().
  Status update(const BodyState<S>& self, S t, const Vec2<S>& leader, const Neighbour<S>* nb, int n,
                const Obstacle<S>* obs, int n_obs) {
    Status st = kOk;
    Vec2<S> rep = Vec2<S>::Zero();
    if (params_.mode == DesiredMode::kFormation) {
      constexpr int kChunk = 16;
      S x[kChunk], y[kChunk], q[kChunk];
      Charges<S> c;
      c.x = x;
      c.y = y;
      c.q = q;
      for (int i = 0; i < n; ++i) {
        if (!all_finite(nb[i].p) || !std::isfinite(nb[i].q)) {
          st |= kNonFiniteInput;
        } else {
          const auto u = static_cast<std::size_t>(c.n);
          x[u] = nb[i].p.x();
          y[u] = nb[i].p.y();
          q[u] = nb[i].q;
          ++c.n;
        }
        if (c.n == kChunk || (i == n - 1 && c.n > 0)) {
          S m2;
          rep += charge_push_sum(self.p, params_.q, 0, c, -1, params_.formation.kr,
                                 params_.formation.min_distance, m2, st);
          c.n = 0;
        }
      }
    }
    return st | update_with_repulsion(self, t, leader, rep, obs, n_obs);
  }

  /// One control step given the charges' push already summed (the centralized stepper sums it
  /// for all robots at once). Returns status flags; force() holds the result, always finite.
  Status update_with_repulsion(const BodyState<S>& self, S t, const Vec2<S>& leader,
                               const Vec2<S>& repulsion, const Obstacle<S>* obs, int n_obs) {
    Status st = kOk;
    r_min_ = std::numeric_limits<S>::infinity();
    if (!all_finite(self.p) || !all_finite(self.v)) {
      force_.setZero();
      return kNonFiniteInput;
    }
    // Desired force: the virtual structure (9) or the robot's own programme.
    Vec2<S> f_des;
    if (params_.mode == DesiredMode::kOwnForce) {
      f_des = params_.own_force.eval(self.p, self.v, t, st);
    } else {
      f_des = all_finite(repulsion) ? repulsion : Vec2<S>::Zero();
      if (!all_finite(repulsion)) st |= kNonFiniteInput;
      if (all_finite(leader))
        f_des += circle_pull(self.p, leader, params_.formation.alpha, params_.ks, st);
      else
        st |= kNonFiniteInput;
    }
    Vec2<S> f = f_des;
    if (n_obs > MaxObstacles) {
      st |= kCapacityExceeded;
      n_obs = MaxObstacles;
    }
    if (n_obs > 0) {
      std::array<S, kObstacleSlots> r{};
      bool any = false;
      for (int j = 0; j < n_obs; ++j) {
        const auto ju = static_cast<std::size_t>(j);
        r[ju] = obs[j].radius(self.p);
        if (r[ju] < r_min_) r_min_ = r[ju];
        if (r[ju] <= params_.avoidance.ra) {
          any = true;
          if (latch_[ju] == Rotation::kNone) {
            // Chosen once, on entry (paper-notes item 3); a robot at rest uses its desired force
            // (4).
            const Vec2<S> heading = self.v.squaredNorm() > S(0) ? self.v : f_des;
            latch_[ju] = choose_rotation(self.p, heading, obs[j].center());
          }
        } else {
          latch_[ju] = Rotation::kNone;
        }
      }
      const bool formation = params_.mode == DesiredMode::kFormation;
      if (any && !inside_ && formation) {  // fresh entry: fresh snapshot (paper-notes item 6)
        snapshot_ = f_des;
        has_snapshot_ = true;
      }
      inside_ = any;
      if (any) {
        const Vec2<S> base = formation ? snapshot_ : f_des;  // (22) or (21)
        const S g = base.norm();                             // g(|f|) = |f|
        f = base;
        for (int j = 0; j < n_obs; ++j) {
          const auto ju = static_cast<std::size_t>(j);
          if (r[ju] > params_.avoidance.ra) continue;
          const Vec2<S> dir = params_.avoidance.field == FieldKind::kRotational
                                  ? rotational_direction(obs[j], self.p, latch_[ju])
                                  : traditional_direction(obs[j], self.p);
          f += (g * field_gain(r[ju], params_.avoidance.ra, params_.avoidance.r_floor, st)) * dir;
        }
      } else if (formation && has_snapshot_) {
        f = blend_out(snapshot_, f_des, params_.avoidance.tau, r_min_);  // (23)
      }
    }
    f = saturate(f, params_.max_force, st);
    if (!all_finite(f)) {
      st |= kNonFiniteOutput;
      f.setZero();
    }
    force_ = f;
    return st;
  }

  /// The force of the last update (finite).
  const Vec2<S>& force() const { return force_; }
  /// min_j r_j at the last update (+inf without obstacles): r_m of the leader feedback.
  S min_obstacle_radius() const { return r_min_; }
  /// Whether the robot was inside some active region at the last update.
  bool inside_active_region() const { return inside_; }
  /// The latched sense for obstacle j (kNone outside its active region).
  Rotation rotation(int j) const {
    return (j >= 0 && j < MaxObstacles) ? latch_[static_cast<std::size_t>(j)] : Rotation::kNone;
  }
  const Vec2<S>& snapshot() const { return snapshot_; }
  bool has_snapshot() const { return has_snapshot_; }

 private:
  ControllerParams<S> params_{};
  bool params_valid_{true};
  std::array<Rotation, kObstacleSlots> latch_{};
  bool inside_{false};
  bool has_snapshot_{false};
  Vec2<S> snapshot_{Vec2<S>::Zero()};
  Vec2<S> force_{Vec2<S>::Zero()};
  S r_min_{std::numeric_limits<S>::infinity()};
};

}  // namespace ringleader
