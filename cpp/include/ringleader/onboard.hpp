// ringleader: one robot's onboard loop. What a robot process (or a firmware build) runs between
// two network ticks: its own dynamics, eq. (1), integrated every physics sub-step with its own
// fresh state; the per-robot Controller; and its own copy of the virtual leader, eq. (10) with the
// feedback of section IV-B. What it knows of the others (positions, charges, their r_k and their
// leader copies) is held constant between ticks (sample and hold): it is whatever last reached it.
//
// No heap, no exceptions: capacities are template parameters.
#pragma once

#include <array>
#include <cmath>
#include <limits>

#include "ringleader/controller.hpp"
#include "ringleader/leader.hpp"

namespace ringleader {

template <class S, int MaxNeighbours = RINGLEADER_DEFAULT_MAX_NEIGHBOURS,
          int MaxObstacles = RINGLEADER_DEFAULT_MAX_OBSTACLES>
class Onboard {
 public:
  static constexpr int kMaxNeighbours = MaxNeighbours;
  static constexpr int kMaxObstacles = MaxObstacles;
  using Ctl = Controller<S, MaxObstacles>;
  static constexpr std::size_t kNeighbourSlots = static_cast<std::size_t>(MaxNeighbours);
  static constexpr std::size_t kObstacleSlots = static_cast<std::size_t>(MaxObstacles);

  /// Parameters: the robot's controller, the shared body model (robots and leader), the leader's
  /// programme and feedback gain (its r_a and tau: cp.avoidance's), the physics sub-step dt.
  /// kInvalidArgument if out of range (invalid_parameter() of each says which; nothing changed).
  Status configure(const ControllerParams<S>& cp, const BodyModel<S>& model,
                   const LeaderParams<S>& lp, bool has_leader, S dt) {
    ZohStep<S> z;
    if (invalid_parameter(lp) != nullptr || !z.set(model, dt)) return kInvalidArgument;
    Ctl c;
    if (c.set_params(cp) != kOk) return kInvalidArgument;
    ctl_ = c;
    zoh_ = z;
    model_ = model;
    lp_ = lp;
    has_leader_ = has_leader;
    dt_ = dt;
    return kOk;
  }

  void set_state(const BodyState<S>& s) { self_ = s; }
  const BodyState<S>& state() const { return self_; }
  void set_leader(const BodyState<S>& s) { leader_ = s; }
  const BodyState<S>& leader() const { return leader_; }
  void set_frozen(bool f) {
    frozen_ = f;
    if (f) self_.v.setZero();
  }
  bool frozen() const { return frozen_; }
  const Ctl& controller() const { return ctl_; }
  void reset() { ctl_.reset(); }

  /// Obstacles (copied; at most MaxObstacles, the rest ignored with kCapacityExceeded).
  Status set_obstacles(const Obstacle<S>* obs, int n) {
    Status st = kOk;
    if (n > MaxObstacles) {
      st |= kCapacityExceeded;
      n = MaxObstacles;
    }
    for (int j = 0; j < n; ++j) obs_[static_cast<std::size_t>(j)] = obs[j];
    n_obs_ = n < 0 ? 0 : n;
    ctl_.reset();
    return st;
  }

  /// What the robot knows of the others, held until the next call: positions and charges, each
  /// one's least obstacle radius r (for the leader feedback; +inf if unknown; may be null), and
  /// whether it is active (frozen robots repel but are left out of the leader feedback's mean and
  /// r_m, as in the stepper; null = all active). Entries with NaN/Inf are dropped
  /// (kNonFiniteInput); more than MaxNeighbours: kCapacityExceeded.
  Status set_neighbours(const Neighbour<S>* nb, const S* r_min, const bool* active, int n) {
    Status st = kOk;
    int k = 0;
    for (int i = 0; i < n; ++i) {
      if (k >= MaxNeighbours) {
        st |= kCapacityExceeded;
        break;
      }
      if (!all_finite(nb[i].p) || !std::isfinite(nb[i].q) || !(nb[i].q >= S(0))) {
        st |= kNonFiniteInput;
        continue;
      }
      nb_[static_cast<std::size_t>(k)] = nb[i];
      r_[static_cast<std::size_t>(k)] = (r_min && !std::isnan(r_min[i]))
                                            ? r_min[i]
                                            : std::numeric_limits<S>::infinity();
      active_[static_cast<std::size_t>(k)] = active ? active[i] : true;
      ++k;
    }
    n_nb_ = k;
    return st;
  }
  int num_neighbours() const { return n_nb_; }

  /// Advance n_sub physics sub-steps from mission time t0: at each, the controller's force from
  /// the robot's fresh state and the held knowledge, then ZOH for the robot and its leader copy.
  /// Returns the OR of the flags.
  Status advance(int n_sub, S t0) {
    Status all = kOk;
    for (int s = 0; s < n_sub; ++s) {
      const S t = t0 + static_cast<S>(s) * dt_;
      const Vec2<S> lp = has_leader_ ? leader_.p : Vec2<S>::Zero();
      if (!frozen_) all |= ctl_.update(self_, t, lp, nb_.data(), n_nb_, obs_.data(), n_obs_);
      if (has_leader_ && !lp_.fixed) {
        // The team as this robot knows it (itself fresh, the others held).
        TeamView<S> team;
        if (!frozen_ && ctl_.params().mode == DesiredMode::kFormation)
          team.add(self_.p, ctl_.min_obstacle_radius());
        for (int i = 0; i < n_nb_; ++i) {
          const auto u = static_cast<std::size_t>(i);
          if (active_[u]) team.add(nb_[u].p, r_[u]);
        }
        zoh_.apply(leader_, leader_force(lp_, ctl_.params().avoidance, leader_, t, team, all));
      }
      if (!frozen_) zoh_.apply(self_, ctl_.force());
    }
    if (!all_finite(self_.p) || !all_finite(self_.v)) {  // cannot happen with finite forces
      self_.v.setZero();
      all |= kNonFiniteOutput;
    }
    return all;
  }

  /// Least r_k of this robot over the obstacles at its current position (+inf without any).
  S own_obstacle_radius() const {
    S r_m = std::numeric_limits<S>::infinity();
    for (int j = 0; j < n_obs_; ++j) {
      const S r = obs_[static_cast<std::size_t>(j)].radius(self_.p);
      if (r < r_m) r_m = r;
    }
    return r_m;
  }

  S dt() const { return dt_; }

 private:
  Ctl ctl_{};
  ZohStep<S> zoh_{};
  BodyModel<S> model_{};
  LeaderParams<S> lp_{};
  bool has_leader_{true};
  bool frozen_{false};
  S dt_{S(1e-3)};
  BodyState<S> self_{};
  BodyState<S> leader_{};
  std::array<Neighbour<S>, kNeighbourSlots> nb_{};
  std::array<S, kNeighbourSlots> r_{};
  std::array<bool, kNeighbourSlots> active_{};
  int n_nb_{0};
  std::array<Obstacle<S>, kObstacleSlots> obs_{};
  int n_obs_{0};
};

}  // namespace ringleader
