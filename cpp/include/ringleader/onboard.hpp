// ringleader: one robot's onboard loop. What a robot process (or a firmware build) runs between
// two network ticks: its own dynamics, eq. (1), integrated every physics sub-step with its own
// fresh state; the per-robot Controller; and its own copy of the virtual leader, eq. (10) with the
// feedback of section IV-B. What it knows of the others (positions, charges, their r_k and their
// leader copies) is held constant between ticks (sample and hold): it is whatever last reached it.
//
// The body (RobotParams, off by default: the paper's point mass, unfiltered): the paper's
// point mass of eq. (1) or a unicycle through its look-ahead point (unicycle.hpp), and the safety
// filter (safety.hpp) on the command, with the peers' states carried forward along their
// velocities between ticks (the filter only; the law uses them held). With the defaults the
// sub-step is the unchanged ZOH of eq. (1) under the controller's force, bit for bit.
//
// No heap, no exceptions: capacities are template parameters.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ringleader/charges.hpp"
#include "ringleader/controller.hpp"
#include "ringleader/leader.hpp"
#include "ringleader/qp2.hpp"
#include "ringleader/safety.hpp"
#include "ringleader/unicycle.hpp"

namespace ringleader {

/// A robot's body and its safety filter (docs/design.md, "Unicycle robots and the safety
/// filter"). Defaults: the paper's point mass, no filter.
template <class S>
struct RobotParams {
  RobotModel model{RobotModel::kPoint};
  UnicycleParams<S> unicycle{};  ///< used when model == kUnicycle
  SafetyParams<S> safety{};      ///< off unless min_separation or obstacle_margin > 0
};

/// The one validation of RobotParams: nullptr when valid, else the first bad field's name
/// ("model", "unicycle.lookahead", ..., "safety.min_separation", ...).
template <class S>
inline const char* invalid_parameter(const RobotParams<S>& r, const char** rule = nullptr) {
  detail::Check c;
  c(r.model == RobotModel::kPoint || r.model == RobotModel::kUnicycle, "model",
    "must be point or unicycle");
  detail::check_fields(c, r.unicycle, {"unicycle.lookahead", "unicycle.max_speed",
                                       "unicycle.max_turn_rate", "unicycle.wheel_base",
                                       "unicycle.max_wheel_speed"});
  detail::check_fields(c, r.safety, {"safety.min_separation", "safety.obstacle_margin",
                                     "safety.gain"});
  return c.result(rule);
}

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

  /// The body and the safety filter (kInvalidArgument: nothing changed). A unicycle starts at
  /// rest at the pose given by set_pose() (until then at the origin, heading 0).
  Status configure_robot(const RobotParams<S>& rp) {
    if (invalid_parameter(rp) != nullptr) return kInvalidArgument;
    rp_ = rp;
    if (rp_.model == RobotModel::kUnicycle) self_ = lookahead_body(uni_, rp_.unicycle.lookahead);
    return kOk;
  }
  const RobotParams<S>& robot() const { return rp_; }
  bool unicycle() const { return rp_.model == RobotModel::kUnicycle; }

  /// The controlled point's state (the point mass; a unicycle's look-ahead point, U2-U3). For a
  /// unicycle set_state() is refused (use set_pose()/set_unicycle()).
  void set_state(const BodyState<S>& s) {
    if (!unicycle()) self_ = s;
  }
  const BodyState<S>& state() const { return self_; }
  /// A unicycle at rest with its axle centre at (x, y) and heading theta (rad).
  void set_pose(const Vec2<S>& axle, S theta) {
    UnicycleState<S> u;
    u.x = axle.x();
    u.y = axle.y();
    u.theta = wrap_angle(theta);
    set_unicycle(u);
  }
  void set_unicycle(const UnicycleState<S>& u) {
    uni_ = u;
    if (unicycle()) self_ = lookahead_body(uni_, rp_.unicycle.lookahead);
  }
  /// The unicycle's axle centre, heading and held command (meaningful for a unicycle only).
  const UnicycleState<S>& unicycle_state() const { return uni_; }
  /// The command applied at the last sub-step: the force (point mass, after the filter).
  const Vec2<S>& applied_force() const { return applied_; }
  /// Stop where it is (velocity 0; a unicycle: v = omega = 0).
  void stand_still() {
    if (unicycle()) {
      uni_.v = uni_.omega = S(0);
      self_ = lookahead_body(uni_, rp_.unicycle.lookahead);
    } else {
      self_.v.setZero();
    }
  }
  void set_leader(const BodyState<S>& s) { leader_ = s; }
  const BodyState<S>& leader() const { return leader_; }
  void set_frozen(bool f) {
    frozen_ = f;
    if (f) stand_still();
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
  /// one's least obstacle radius r (for the leader feedback; +inf if unknown; may be null),
  /// whether it is active (frozen robots repel but are left out of the leader feedback's mean and
  /// r_m, as in the stepper; null = all active), and their ids (may be null; with ids and
  /// set_id(), robots closer than min_distance are pushed apart by the coincident rule of
  /// charges.hpp, as in the stepper). Kept as structure of arrays for charge_push_sum().
  /// Entries with NaN/Inf are dropped (kNonFiniteInput); more than MaxNeighbours:
  /// kCapacityExceeded.
  /// `motion` (may be null: at rest, share 1/2) is what the safety filter needs of each: its
  /// velocity, its position carried to the time of the next advance(), and its share.
  Status set_neighbours(const Neighbour<S>* nb, const S* r_min, const bool* active, int n,
                        const std::uint16_t* ids = nullptr,
                        const SafetyPeer<S>* motion = nullptr) {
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
      const auto u = static_cast<std::size_t>(k);
      nx_[u] = nb[i].p.x();
      ny_[u] = nb[i].p.y();
      nq_[u] = nb[i].q;
      nid_[u] = ids ? ids[i] : std::uint16_t{0};
      r_[u] = (r_min && !std::isnan(r_min[i])) ? r_min[i] : std::numeric_limits<S>::infinity();
      active_[u] = active ? active[i] : true;
      if (motion != nullptr && detail::finite2(motion[i].p) && detail::finite2(motion[i].v) &&
          std::isfinite(motion[i].share)) {
        motion_[u] = motion[i];
      } else {
        motion_[u] = SafetyPeer<S>{nb[i].p, Vec2<S>::Zero(), S(0.5)};
      }
      ++k;
    }
    n_nb_ = k;
    has_ids_ = ids != nullptr;
    return st;
  }
  int num_neighbours() const { return n_nb_; }
  /// This robot's id, for the coincident rule (0: none given).
  void set_id(int id) { id_ = id; }

  /// Advance n_sub physics sub-steps from mission time t0: at each, the controller's force from
  /// the robot's fresh state and the held knowledge (the charges' push by charge_push_sum()),
  /// then ZOH for the robot and its leader copy. Returns the OR of the flags.
  Status advance(int n_sub, S t0) {
    Status all = kOk;
    Charges<S, std::uint16_t> held;
    held.x = nx_.data();
    held.y = ny_.data();
    held.q = nq_.data();
    held.id = has_ids_ ? nid_.data() : nullptr;
    held.n = n_nb_;
    const ControllerParams<S>& cp = ctl_.params();
    for (int s = 0; s < n_sub; ++s) {
      const S t = t0 + static_cast<S>(s) * dt_;
      const Vec2<S> lp = has_leader_ ? leader_.p : Vec2<S>::Zero();
      if (!frozen_) {
        Vec2<S> rep = Vec2<S>::Zero();
        if (cp.mode == DesiredMode::kFormation) {
          S m2;
          rep = charge_push_sum(self_.p, cp.q, id_, held, -1, cp.formation.kr,
                                cp.formation.min_distance, m2, all);
        }
        all |= ctl_.update_with_repulsion(self_, t, lp, rep, obs_.data(), n_obs_);
      }
      if (has_leader_ && !lp_.fixed) {
        // The team as this robot knows it (itself fresh, the others held).
        TeamView<S> team;
        if (!frozen_ && cp.mode == DesiredMode::kFormation)
          team.add(self_.p, ctl_.min_obstacle_radius());
        for (int i = 0; i < n_nb_; ++i) {
          const auto u = static_cast<std::size_t>(i);
          if (active_[u]) team.add(Vec2<S>(nx_[u], ny_[u]), r_[u]);
        }
        zoh_.apply(leader_, leader_force(lp_, cp.avoidance, leader_, t, team, all));
      }
      if (!frozen_) {
        if (!unicycle() && !rp_.safety.enabled()) {
          zoh_.apply(self_, ctl_.force());  // the paper's robot: eq. (1), ZOH
        } else {
          all |= move(static_cast<S>(s) * dt_);
        }
      }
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

  /// Rows of the safety filter's program: every neighbour, every obstacle, 8 limits.
  static constexpr int kSafetyRows = MaxNeighbours + MaxObstacles + 8;

 private:
  /// One sub-step of a unicycle, or of a filtered point mass; `ahead`: mission s since the
  /// neighbours' states were set (they are carried forward by it in the filter).
  Status move(S ahead) {
    Status st = kOk;
    Qp2<S, kSafetyRows> qp;  // on the stack: ~(kSafetyRows x 3) numbers
    const Vec2<S>& f = ctl_.force();
    if (!unicycle()) {
      Vec2<S> fa;
      st |= filter_point(rp_.safety, model_, zoh_, ctl_.params().max_force, self_,
                         motion_.data(), n_nb_, obs_.data(), n_obs_, f, fa, qp, ahead);
      applied_ = fa;
      zoh_.apply(self_, fa);
      return st;
    }
    const UnicycleParams<S>& up = rp_.unicycle;
    Vec2<S> u = reference_command(uni_, up, zoh_, f, st);
    if (rp_.safety.enabled()) {
      Vec2<S> uf;
      st |= filter_unicycle(rp_.safety, up, uni_.theta, self_.p, motion_.data(), n_nb_,
                            obs_.data(), n_obs_, u, uf, qp, ahead);
      u = uf;
    }
    applied_ = f;
    uni_.v = u.x();
    uni_.omega = u.y();
    integrate_exact(uni_, dt_);
    self_ = lookahead_body(uni_, up.lookahead);
    return st;
  }

  Ctl ctl_{};
  ZohStep<S> zoh_{};
  BodyModel<S> model_{};
  LeaderParams<S> lp_{};
  bool has_leader_{true};
  bool frozen_{false};
  S dt_{S(1e-3)};
  BodyState<S> self_{};
  BodyState<S> leader_{};
  // What it knows of the others (structure of arrays, n_nb_ of them).
  std::array<S, kNeighbourSlots> nx_{}, ny_{}, nq_{};
  std::array<S, kNeighbourSlots> r_{};
  std::array<std::uint16_t, kNeighbourSlots> nid_{};
  std::array<bool, kNeighbourSlots> active_{};
  int n_nb_{0};
  int id_{0};
  bool has_ids_{false};
  std::array<Obstacle<S>, kObstacleSlots> obs_{};
  int n_obs_{0};
  RobotParams<S> rp_{};
  UnicycleState<S> uni_{};
  std::array<SafetyPeer<S>, kNeighbourSlots> motion_{};
  Vec2<S> applied_{Vec2<S>::Zero()};
};

}  // namespace ringleader
