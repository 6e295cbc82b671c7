// ringleader: the centralized N-robot stepper. All robots, the virtual leader and the obstacles
// of one world, advanced together with the exact ZOH step of eq. (1) (see dynamics.hpp).
//
// Layout: structure of arrays (x, y, vx, vy, q, ks in separate contiguous buffers), so that the
// all-pairs charge sum of eq. (6), the O(N^2) part, is charges.hpp's charge_push_all() (the
// AVX-512 kernel where compiled in), or with held knowledge each robot's charge_push_sum(), the
// function a robot's own loop (Onboard) calls. The rest of the law (circle pull, obstacles, blend,
// saturation) is the per-robot Controller, the same object a robot process runs, fed with the
// summed push: one law, one code path.
//
// Knowledge (set_held_knowledge, docs/design.md "Held knowledge"): fresh (every robot knows every
// other's state at every step, the default) or held (the others' states said at the previous
// control tick, each robot with its own leader copy: what the robot nodes do over an ideal
// network, equal to them to rounding; ctest test_equivalence).
//
// The body (configure_robot(), RobotParams of onboard.hpp; default the paper's point mass, no
// filter): a unicycle through its look-ahead point (unicycle.hpp) and the safety filter
// (safety.hpp), as each robot node runs them (docs/design.md, "Unicycle robots and the safety
// filter"). The structure of arrays then holds each robot's controlled point (its look-ahead
// point) and unicycle_state() its axle centre, heading and command. With the defaults the step
// is the unchanged ZOH of eq. (1), bit for bit.
//
// Memory: buffers grow only in add_robot()/add_obstacle()/reserve(); step() allocates nothing and
// throws nothing.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "ringleader/charges.hpp"
#include "ringleader/controller.hpp"
#include "ringleader/leader.hpp"
#include "ringleader/onboard.hpp"
#include "ringleader/polygon.hpp"

namespace ringleader {

/// What happened to a robot of the stepper.
enum class RobotStatus : std::uint8_t { kActive = 0, kFrozen = 1 };

/// World-wide parameters of the stepper: the body model shared by the robots and the leader,
/// the controller parameters every robot starts from (add_robot() gives each its own ks, q and
/// desired force), and the virtual leader (its IV-B feedback uses robot.avoidance's r_a and tau).
template <class S>
struct WorldParams {
  BodyModel<S> model{};        ///< eq. (1), shared by the robots and the leader
  ControllerParams<S> robot{};  ///< the template of every robot's controller
  bool has_leader{true};
  LeaderParams<S> leader{};
};

namespace detail {
template <class S>
inline void check_fields(Check& c, const WorldParams<S>& p, const char* const (&name)[15]) {
  check_fields(c, p.model, {name[0], name[1], name[2]});
  check_fields(c, p.robot, {name[3], name[4], name[5], name[6], name[7], name[8], name[9],
                            name[10], name[11], name[12], name[13]});
  check_fields(c, p.leader, {name[14]});
}
}  // namespace detail

/// The one validation of a world's parameters: nullptr when valid, else the first bad field's
/// name ("model.mass", "robot.avoidance.ra", "leader.kp", ...); *rule (if given) says what it
/// must be.
template <class S>
inline const char* invalid_parameter(const WorldParams<S>& p, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(
      c, p, {"model.mass", "model.damping", "model.kd", "robot.formation.alpha",
             "robot.formation.kr", "robot.formation.min_distance", "robot.avoidance.ra",
             "robot.avoidance.tau", "robot.avoidance.r_floor", "robot.avoidance.field",
             "robot.ks", "robot.q", "robot.max_force", "robot.mode", "leader.kp"});
  return c.result(rule);
}

template <class S, int MaxObstacles = RINGLEADER_DEFAULT_MAX_OBSTACLES>
class Stepper {
 public:
  using Ctl = Controller<S, MaxObstacles>;
  using Polygon = ConvexPolygon<S>;
  /// The safety filter of a robot takes its kSafetyPeers nearest others (the barrier rows of
  /// farther ones hold with a wide margin: at d = 0.5 and 64 robots nearer, the 65th is far).
  static constexpr int kSafetyPeers = 64;
  static constexpr int kSafetyRows = kSafetyPeers + MaxObstacles + 8;

  /// Set the world parameters; kInvalidArgument if out of range (invalid_parameter() says
  /// which; nothing changed then).
  Status configure(const WorldParams<S>& p) {
    ZohStep<S> z;
    if (invalid_parameter(p) != nullptr || !z.set(p.model, dt_)) return kInvalidArgument;
    params_ = p;
    zoh_ = z;
    for (std::size_t i = 0; i < ctl_.size(); ++i) ctl_[i].set_params(controller_params(cp_[i]));
    return kOk;
  }
  const WorldParams<S>& params() const { return params_; }

  /// Integration step h > 0.
  Status set_dt(S dt) {
    ZohStep<S> z;
    if (!z.set(params_.model, dt)) return kInvalidArgument;
    dt_ = dt;
    zoh_ = z;
    return kOk;
  }
  S dt() const { return dt_; }

  /// The robots' body and safety filter (RobotParams, onboard.hpp): before any robot is added
  /// (kInvalidArgument then, or for invalid parameters: nothing changed).
  Status configure_robot(const RobotParams<S>& rp) {
    if (size() > 0 || invalid_parameter(rp) != nullptr) return kInvalidArgument;
    rp_ = rp;
    plain_ = rp_.model == RobotModel::kPoint && !rp_.safety.enabled();
    return kOk;
  }
  const RobotParams<S>& robot() const { return rp_; }
  bool unicycle() const { return rp_.model == RobotModel::kUnicycle; }

  /// Pre-size all buffers for n robots (add_robot() then allocates nothing up to n).
  void reserve(int n) {
    const auto u = static_cast<std::size_t>(n);
    for (auto* v : {&x_, &y_, &vx_, &vy_, &q_, &fx_, &fy_}) v->reserve(u);
    id_.reserve(u);
    status_.reserve(u);
    ctl_.reserve(u);
    cp_.reserve(u);
    lead_.reserve(u);
    hskip_.reserve(u);
    deaf_.reserve(u);
    said_.reserve(u);
    held_.reserve(u);
    uni_.reserve(u);
    cmd_.reserve(u);
    peers_.reserve(u);
    sidx_.reserve(u);
    scount_.reserve(u);
  }

  /// Add a robot at rest or moving. kInvalidArgument for a duplicate id, id < 1, non-finite
  /// state, q < 0 or ks < 0. A unicycle (configure_robot()) starts at rest with its axle centre
  /// at p and heading `heading` (rad); v must be zero then (a unicycle cannot move sideways).
  Status add_robot(int id, const Vec2<S>& p, const Vec2<S>& v, S q, S ks,
                   DesiredMode mode = DesiredMode::kFormation,
                   const ForceProgram<S>& own = ForceProgram<S>{}, S heading = S(0)) {
    if (id < 1 || index_of(id) >= 0 || !all_finite(p) || !all_finite(v) || !(q >= S(0)) ||
        !(ks >= S(0)) || !std::isfinite(q) || !std::isfinite(ks) || !std::isfinite(heading) ||
        (unicycle() && !(v.x() == S(0) && v.y() == S(0))))
      return kInvalidArgument;
    UnicycleState<S> us;
    BodyState<S> b{p, v};
    if (unicycle()) {
      us.x = p.x();
      us.y = p.y();
      us.theta = wrap_angle(heading);
      b = lookahead_body(us, rp_.unicycle.lookahead);
    }
    uni_.push_back(us);
    cmd_.push_back(Vec2<S>::Zero());
    // Its safety counts: the record of this id (a robot added again after a kill goes on
    // counting in its old record), kept after remove_robot().
    int rec = -1;
    for (std::size_t k = 0; k < scount_.size(); ++k)
      if (scount_[k].id == id) rec = static_cast<int>(k);
    if (rec < 0) {
      rec = static_cast<int>(scount_.size());
      scount_.push_back(SafetyCount{id, 0, 0});
    }
    sidx_.push_back(rec);
    id_.push_back(id);
    x_.push_back(b.p.x());
    y_.push_back(b.p.y());
    vx_.push_back(b.v.x());
    vy_.push_back(b.v.y());
    q_.push_back(q);
    fx_.push_back(S(0));
    fy_.push_back(S(0));
    status_.push_back(RobotStatus::kActive);
    cp_.push_back(PerRobot{q, ks, mode, own});
    ctl_.emplace_back();
    ctl_.back().set_params(controller_params(cp_.back()));
    // Held knowledge: the reported leader (the copies' mean) as its copy; it says its state at
    // the next control tick and hears the others' from the one after (as a node started now).
    lead_.push_back(leader_);
    hskip_.push_back(-1);
    deaf_.push_back(hold_ > 0 ? 2 : 0);
    said_.grow(id_.size());
    held_.grow(id_.size());
    if (peers_.size() < id_.size()) peers_.resize(id_.size());
    return kOk;
  }

  /// Remove a robot from the world (a kill): its charge stops acting at once.
  Status remove_robot(int id) {
    const int i = index_of(id);
    if (i < 0) return kInvalidArgument;
    const auto off = static_cast<std::ptrdiff_t>(i);
    for (auto* v : {&x_, &y_, &vx_, &vy_, &q_, &fx_, &fy_}) v->erase(v->begin() + off);
    id_.erase(id_.begin() + off);
    status_.erase(status_.begin() + off);
    ctl_.erase(ctl_.begin() + off);
    cp_.erase(cp_.begin() + off);
    lead_.erase(lead_.begin() + off);
    hskip_.erase(hskip_.begin() + off);
    deaf_.erase(deaf_.begin() + off);
    uni_.erase(uni_.begin() + off);
    cmd_.erase(cmd_.begin() + off);
    sidx_.erase(sidx_.begin() + off);
    // Held knowledge: its token went, so the nodes forget it, but what they hold until their
    // next tick stays (its held entry repels until the next control tick; it says nothing more).
    said_.forget(id);
    if (hold_ > 0) gone_.push_back(id);
    match_held();
    return kOk;
  }

  /// Freeze a robot (Scenario 2): it stops where it is, velocity zero, and still repels.
  Status freeze_robot(int id) {
    const int i = index_of(id);
    if (i < 0) return kInvalidArgument;
    const auto u = static_cast<std::size_t>(i);
    status_[u] = RobotStatus::kFrozen;
    vx_[u] = vy_[u] = S(0);
    fx_[u] = fy_[u] = S(0);
    uni_[u].v = uni_[u].omega = S(0);
    return kOk;
  }

  /// A rectangle (Lemma 2's ellipse). kInvalidArgument: full, or not a rectangle.
  Status add_obstacle(const Vec2<S>& center, const Vec2<S>& half) {
    Obstacle<S> o;
    if (!all_finite(center) || !o.set(center, half)) return kInvalidArgument;
    return add_obstacle(o);
  }
  /// Any obstacle of the field (a rectangle, or an ellipse: Obstacle::from_ellipse); its
  /// clearance is Obstacle::clearance(). kInvalidArgument: full, or !o.valid().
  Status add_obstacle(const Obstacle<S>& o) {
    if (obstacles_.size() >= static_cast<std::size_t>(MaxObstacles) || !o.valid())
      return kInvalidArgument;
    obstacles_.push_back(o);
    polygons_.emplace_back();
    min_clearance_.push_back(std::numeric_limits<S>::infinity());
    return kOk;
  }
  /// A convex polygon (polygon.hpp): its minimum-area ellipse in the field, its own distance in
  /// min_clearance(). Returns the check that refused it (nothing added), or kOk; kTooMany
  /// also when the obstacles are full.
  PolygonCheck add_polygon(const Vec2<S>* v, int n) {
    if (obstacles_.size() >= static_cast<std::size_t>(MaxObstacles)) return PolygonCheck::kTooMany;
    Polygon poly;
    const PolygonCheck c = poly.set(v, n);
    if (c != PolygonCheck::kOk) return c;
    const Obstacle<S> o = poly.obstacle();
    if (!o.valid()) return PolygonCheck::kDegenerate;
    obstacles_.push_back(o);
    polygons_.push_back(poly);
    min_clearance_.push_back(std::numeric_limits<S>::infinity());
    return PolygonCheck::kOk;
  }

  /// The leader's state (every robot's copy of it, with held knowledge).
  void set_leader_state(const BodyState<S>& s) {
    leader_ = s;
    std::fill(lead_.begin(), lead_.end(), s);
  }
  /// The leader; with held knowledge, the mean of the active robots' copies (of all robots' if
  /// none is active), as simulate's network mode reports it.
  const BodyState<S>& leader_state() const { return leader_; }

  /// What each robot knows of the others (docs/design.md, "Held knowledge"). period_steps = 0
  /// (the default): every robot knows every other's state at every step, exactly. period_steps
  /// = P >= 1: as the robot nodes over an ideal network with control period P dt: at each
  /// control tick (steps() a multiple of P) every robot says its state, and from then until the
  /// next tick each robot's charge push (6) and its view of the team (IV-B) use the others'
  /// states said at the tick before (its own fresh at every step); at the first tick after this
  /// call a robot knows nobody; a robot added later says its state at the next tick and hears
  /// the others from the one after; a removed one is forgotten at the next tick. Each
  /// robot then follows its own copy of the leader, integrated with its own team view (with
  /// kp > 0 near an obstacle the copies differ, as the nodes' do; there is no agreement between
  /// them). Forgets what was held; kInvalidArgument for period_steps < 0.
  Status set_held_knowledge(int period_steps) {
    if (period_steps < 0) return kInvalidArgument;
    hold_ = period_steps;
    said_.clear();
    held_.clear();
    gone_.clear();
    std::fill(hskip_.begin(), hskip_.end(), -1);
    std::fill(deaf_.begin(), deaf_.end(), 0);
    std::fill(lead_.begin(), lead_.end(), leader_);
    return kOk;
  }
  /// The control period of held knowledge in steps (0: fresh knowledge).
  int held_knowledge() const { return hold_; }
  /// Robot i's copy of the leader (with held knowledge; otherwise the leader).
  const BodyState<S>& leader_copy(int i) const {
    return hold_ > 0 ? lead_[static_cast<std::size_t>(i)] : leader_;
  }

  /// Advance the world by one step dt: every robot's force from the state at t, then every body
  /// integrated by ZOH. Never allocates or throws; returns the OR of all controllers' flags.
  Status step() {
    const int n = size();
    Status all = kOk;
    const S t = time();
    const bool copies = hold_ > 0 && params_.has_leader && !params_.leader.fixed;
    if (hold_ > 0) {
      if (steps_ % hold_ == 0) control_tick();
      sum_repulsion_held();
    } else {
      sum_repulsion();
    }
    // Robots' forces (state at t), and the team of the leader feedback (leader.hpp TeamView).
    TeamView<S> team;
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (status_[u] != RobotStatus::kActive) continue;
      const BodyState<S> s{Vec2<S>(x_[u], y_[u]), Vec2<S>(vx_[u], vy_[u])};
      const Vec2<S> rep(fx_[u], fy_[u]);
      const Vec2<S> lp =
          !params_.has_leader ? Vec2<S>::Zero() : (hold_ > 0 ? lead_[u].p : leader_.p);
      all |= ctl_[u].update_with_repulsion(s, t, lp, rep, obstacles_.data(), num_obstacles());
      if (cp_[u].mode == DesiredMode::kFormation) team.add(s.p, ctl_[u].min_obstacle_radius());
    }
    // Leader force (section IV-B), from the same instant: one leader, or each robot's copy with
    // its own view of the team (itself fresh, the others held).
    Vec2<S> fl = Vec2<S>::Zero();
    if (params_.has_leader && !params_.leader.fixed && !copies)
      fl = leader_force(params_.leader, params_.robot.avoidance, leader_, t, team, all);
    if (copies) {
      for (int i = 0; i < n; ++i) {
        const auto u = static_cast<std::size_t>(i);
        const TeamView<S> own = held_team(i);
        zoh_.apply(lead_[u], leader_force(params_.leader, params_.robot.avoidance, lead_[u], t,
                                          own, all));
      }
    }
    if (coincident_flag_) all |= kCoincident;
    track(all);  // whole-run figures of the state at t (the current state is folded in on query)
    // Integrate.
    if (plain_) {
      for (int i = 0; i < n; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (status_[u] != RobotStatus::kActive) continue;
        BodyState<S> s{Vec2<S>(x_[u], y_[u]), Vec2<S>(vx_[u], vy_[u])};
        zoh_.apply(s, ctl_[u].force());
        x_[u] = s.p.x();
        y_[u] = s.p.y();
        vx_[u] = s.v.x();
        vy_[u] = s.v.y();
      }
    } else {
      all |= move_all();
    }
    if (params_.has_leader && !params_.leader.fixed) {
      if (copies) leader_ = mean_copy();
      else zoh_.apply(leader_, fl);
    }
    ++steps_;
    return all;
  }

  // --- state access (structure of arrays; index 0..size()-1 in insertion order) ---
  int size() const { return static_cast<int>(id_.size()); }
  int index_of(int id) const {
    for (std::size_t i = 0; i < id_.size(); ++i)
      if (id_[i] == id) return static_cast<int>(i);
    return -1;
  }
  int id(int i) const { return id_[static_cast<std::size_t>(i)]; }
  RobotStatus status(int i) const { return status_[static_cast<std::size_t>(i)]; }
  BodyState<S> state(int i) const {
    const auto u = static_cast<std::size_t>(i);
    return {Vec2<S>(x_[u], y_[u]), Vec2<S>(vx_[u], vy_[u])};
  }
  /// The charges' push (6) on robot i from the last sum_repulsion().
  Vec2<S> repulsion(int i) const {
    const auto u = static_cast<std::size_t>(i);
    return Vec2<S>(fx_[u], fy_[u]);
  }
  /// The control force of robot i at the last step (zero for a frozen robot).
  Vec2<S> force(int i) const {
    const auto u = static_cast<std::size_t>(i);
    return status_[u] == RobotStatus::kActive ? ctl_[u].force() : Vec2<S>::Zero();
  }
  const Ctl& controller(int i) const { return ctl_[static_cast<std::size_t>(i)]; }
  /// A unicycle's axle centre, heading and the command (v, omega) it applied at the last step
  /// (configure_robot(): unicycle; otherwise all zero). state(i) is its look-ahead point.
  const UnicycleState<S>& unicycle_state(int i) const { return uni_[static_cast<std::size_t>(i)]; }
  /// The command robot i applied at the last step: the force after the safety filter (point
  /// mass), (v, omega) (unicycle); the controller's force() on the paper's plain path.
  Vec2<S> applied(int i) const {
    const auto u = static_cast<std::size_t>(i);
    if (status_[u] != RobotStatus::kActive) return Vec2<S>::Zero();
    return plain_ ? ctl_[u].force() : cmd_[u];
  }
  /// Whether obstacle j was given as a polygon (add_polygon()).
  bool is_polygon(int j) const { return polygons_[static_cast<std::size_t>(j)].size() > 0; }
  const Polygon& polygon(int j) const { return polygons_[static_cast<std::size_t>(j)]; }
  int num_obstacles() const { return static_cast<int>(obstacles_.size()); }
  const Obstacle<S>& obstacle(int j) const { return obstacles_[static_cast<std::size_t>(j)]; }

  /// Mission time t = steps * dt (an integer count, so no drift).
  S time() const { return static_cast<S>(steps_) * dt_; }
  long long steps() const { return steps_; }
  void set_steps(long long k) { steps_ = k; }

  // --- whole-run figures, measured at every step ---
  /// Least squared pair distance seen by the last sum_repulsion().
  S last_min_pair_d2() const { return last_min_pair_d2_; }
  /// Least distance between two robots over every state since reset_stats(), the current one
  /// included (+inf with fewer than two robots).
  S min_pair_distance() const {
    using std::sqrt;
    const S cur = current_min_pair_d2();
    return sqrt(cur < min_pair_d2_ ? cur : min_pair_d2_);
  }
  /// Least distance from a robot (its controlled point) to obstacle j (its rectangle, its
  /// polygon, or its ellipse) over every state since reset_stats(), the current one included.
  S min_clearance(int j) const {
    const auto uj = static_cast<std::size_t>(j);
    S m = min_clearance_[uj];
    for (int i = 0; i < size(); ++i) {
      const auto u = static_cast<std::size_t>(i);
      const S c = clearance_of(uj, Vec2<S>(x_[u], y_[u]));
      if (c < m) m = c;
    }
    return m;
  }
  long long inside_ellipse_steps() const { return inside_steps_; }
  long long nonfinite_steps() const { return nonfinite_steps_; }
  long long saturated_steps() const { return saturated_steps_; }
  long long coincident_steps() const { return coincident_steps_; }
  /// Robot-steps (one robot, one step dt) at which the robot's safety filter changed its
  /// command (a barrier was binding: kSafetyActive) / found no admissible one (it braked:
  /// kSafetyInfeasible), summed over the robots since reset_stats(); the two are exclusive per
  /// robot-step, so each is at most (robots) x (steps).
  long long safety_active_steps() const { return safety_active_steps_; }
  long long safety_infeasible_steps() const { return safety_infeasible_steps_; }
  /// The same per robot: one record per id ever added (a removed robot's record stays, so the
  /// records sum to the totals), in the order the ids were first added.
  struct SafetyCount {
    int id;
    long long active, infeasible;
  };
  int num_safety_counts() const { return static_cast<int>(scount_.size()); }
  const SafetyCount& safety_count(int k) const { return scount_[static_cast<std::size_t>(k)]; }
  /// Start the whole-run figures afresh from the current state.
  void reset_stats() {
    min_pair_d2_ = std::numeric_limits<S>::infinity();
    std::fill(min_clearance_.begin(), min_clearance_.end(), std::numeric_limits<S>::infinity());
    inside_steps_ = nonfinite_steps_ = saturated_steps_ = coincident_steps_ = 0;
    safety_active_steps_ = safety_infeasible_steps_ = 0;
    for (SafetyCount& c : scount_) c.active = c.infeasible = 0;
  }

  /// The all-pairs charge sum (6) for every robot into the repulsion buffers, with the
  /// coincident-robot rule (charges.hpp); also updates the least pair distance. Public so
  /// benchmarks can time the O(N^2) kernel alone. charge_push_all(): for double on an AVX-512
  /// target the pairs kernel (each pair once), else the portable loop (sum_repulsion_portable).
  void sum_repulsion() {
    Status st = kOk;
    last_min_pair_d2_ = charge_push_all(charges(), params_.robot.formation.kr,
                                        params_.robot.formation.min_distance, fx_.data(),
                                        fy_.data(), st);
    if (st & kCoincident) coincident_flag_ = true;
  }

  /// The portable all-pairs sum: charge_push_sum() (charges.hpp) for each robot.
  void sum_repulsion_portable() {
    Status st = kOk;
    last_min_pair_d2_ = charge_push_all_portable(charges(), params_.robot.formation.kr,
                                                 params_.robot.formation.min_distance,
                                                 fx_.data(), fy_.data(), st);
    if (st & kCoincident) coincident_flag_ = true;
  }

 private:
  struct PerRobot {
    S q, ks;
    DesiredMode mode;
    ForceProgram<S> own;
  };

  ControllerParams<S> controller_params(const PerRobot& r) const {
    ControllerParams<S> c = params_.robot;
    c.ks = r.ks;
    c.q = r.q;
    c.mode = r.mode;
    c.own_force = r.own;
    return c;
  }

  /// The robots as a set of charges (structure of arrays, with their ids).
  Charges<S> charges() const {
    Charges<S> c;
    c.x = x_.data();
    c.y = y_.data();
    c.q = q_.data();
    c.id = id_.data();
    c.n = size();
    return c;
  }

  /// What the robots said at a control tick (held knowledge): structure of arrays in robot
  /// order, with each one's least obstacle radius and whether it counts in the IV-B team; n
  /// entries used, the arrays sized to the robots (resize(): outside the step), so a tick never
  /// allocates.
  struct Said {
    std::vector<S> x, y, q, r, vx, vy;  // (vx, vy, active: for the safety filter)
    std::vector<int> id;
    std::vector<char> team, active;
    std::size_t n = 0;
    long long step = 0;  // the step at which it was said
    void grow(std::size_t m) {
      if (m <= id.size()) return;
      for (auto* v : {&x, &y, &q, &r, &vx, &vy}) v->resize(m);
      id.resize(m);
      team.resize(m);
      active.resize(m);
    }
    void reserve(std::size_t m) {
      for (auto* v : {&x, &y, &q, &r, &vx, &vy}) v->reserve(m);
      id.reserve(m);
      team.reserve(m);
      active.reserve(m);
    }
    void clear() { n = 0; }
    std::size_t size() const { return n; }
    /// Forget robot `who` (its entry removed, the later ones moved up).
    void forget(int who) {
      for (std::size_t j = 0; j < n; ++j)
        if (id[j] == who) {
          for (std::size_t i = j + 1; i < n; ++i) {
            x[i - 1] = x[i];
            y[i - 1] = y[i];
            q[i - 1] = q[i];
            r[i - 1] = r[i];
            vx[i - 1] = vx[i];
            vy[i - 1] = vy[i];
            id[i - 1] = id[i];
            team[i - 1] = team[i];
            active[i - 1] = active[i];
          }
          --n;
          return;
        }
    }
  };

  /// A control tick of held knowledge: what was said at the last tick becomes what everybody
  /// knows (held), and every robot says its current state. No allocation (capacities reserved
  /// by add_robot()).
  void control_tick() {
    std::swap(said_, held_);
    gone_.clear();
    said_.n = id_.size();  // the arrays are sized to the robots (add_robot)
    said_.step = steps_;
    for (std::size_t u = 0; u < said_.n; ++u) {
      const Vec2<S> p(x_[u], y_[u]);
      S r = std::numeric_limits<S>::infinity();
      for (const Obstacle<S>& o : obstacles_) {
        const S rj = o.radius(p);
        if (rj < r) r = rj;
      }
      said_.x[u] = p.x();
      said_.y[u] = p.y();
      said_.q[u] = q_[u];
      said_.r[u] = r;
      said_.id[u] = id_[u];
      said_.vx[u] = vx_[u];
      said_.vy[u] = vy_[u];
      said_.active[u] = status_[u] == RobotStatus::kActive;
      said_.team[u] =
          status_[u] == RobotStatus::kActive && cp_[u].mode == DesiredMode::kFormation;
    }
    match_held();
    for (auto& d : deaf_)
      if (d > 0) --d;
    aggregate_held();
  }

  /// The held team's aggregate (its sum, count and two least radii), for held_team().
  void aggregate_held() {
    hsum_.setZero();
    hcount_ = 0;
    hmin1_ = hmin2_ = std::numeric_limits<S>::infinity();
    hmin1_at_ = -1;
    for (std::size_t j = 0; j < held_.size(); ++j) {
      if (!held_.team[j]) continue;
      hsum_ += Vec2<S>(held_.x[j], held_.y[j]);
      ++hcount_;
      const S r = held_.r[j];
      if (r < hmin1_) {
        hmin2_ = hmin1_;
        hmin1_ = r;
        hmin1_at_ = static_cast<int>(j);
      } else if (r < hmin2_) {
        hmin2_ = r;
      }
    }
  }

  /// hskip_[k]: robot k's own entry among the held states (-1: none). The held ids are, in the
  /// same order, a subsequence of the robots' ids and those removed since the last tick
  /// (gone_): robots are appended or erased; so one merge pass finds them.
  void match_held() {
    std::size_t j = 0;
    for (std::size_t k = 0; k < id_.size(); ++k) {
      while (j < held_.size() && held_.id[j] != id_[k] &&
             std::find(gone_.begin(), gone_.end(), held_.id[j]) != gone_.end())
        ++j;
      if (j < held_.size() && held_.id[j] == id_[k]) hskip_[k] = static_cast<int>(j++);
      else hskip_[k] = -1;
    }
  }

  /// Held knowledge: each robot's charge push (6) from the others' held states, with its own
  /// fresh position (charge_push_sum(), its own held entry left out), and the least pair distance
  /// of the current state for the whole-run figures.
  void sum_repulsion_held() {
    Charges<S> h;
    h.x = held_.x.data();
    h.y = held_.y.data();
    h.q = held_.q.data();
    h.id = held_.id.data();
    h.n = static_cast<int>(held_.size());
    const S kr = params_.robot.formation.kr, md = params_.robot.formation.min_distance;
    Status st = kOk;
    for (int k = 0; k < size(); ++k) {
      const auto u = static_cast<std::size_t>(k);
      Vec2<S> f = Vec2<S>::Zero();
      if (status_[u] == RobotStatus::kActive && cp_[u].mode == DesiredMode::kFormation &&
          deaf_[u] == 0) {
        S m2;
        f = charge_push_sum(Vec2<S>(x_[u], y_[u]), q_[u], id_[u], h, hskip_[u], kr, md, m2, st);
      }
      fx_[u] = f.x();
      fy_[u] = f.y();
    }
    if (st & kCoincident) coincident_flag_ = true;
    last_min_pair_d2_ = current_min_pair_d2();
  }

  /// Robot k's view of the team with held knowledge: itself fresh (if active and in the
  /// formation; r from its controller's last update), the others as held (those in the team).
  TeamView<S> held_team(int k) const {
    const auto u = static_cast<std::size_t>(k);
    TeamView<S> t;
    if (deaf_[u] == 0) {
      t.sum = hsum_;
      t.count = hcount_;
      t.r_m = hmin1_;
    }
    const int own = deaf_[u] == 0 ? hskip_[u] : -1;
    const auto o = static_cast<std::size_t>(own);
    if (own >= 0 && held_.team[o]) {
      t.sum -= Vec2<S>(held_.x[o], held_.y[o]);
      --t.count;
      if (own == hmin1_at_) t.r_m = hmin2_;
    }
    if (status_[u] == RobotStatus::kActive && cp_[u].mode == DesiredMode::kFormation) {
      t.sum += Vec2<S>(x_[u], y_[u]);
      ++t.count;
      const S r = ctl_[u].min_obstacle_radius();
      if (r < t.r_m) t.r_m = r;
    }
    return t;
  }

  /// The mean of the active robots' leader copies (of all robots' if none is active; the
  /// leader itself without robots).
  BodyState<S> mean_copy() const {
    BodyState<S> m;
    int c = 0;
    for (int pass = 0; pass < 2 && c == 0; ++pass)
      for (std::size_t k = 0; k < lead_.size(); ++k) {
        if (pass == 0 && status_[k] != RobotStatus::kActive) continue;
        m.p += lead_[k].p;
        m.v += lead_[k].v;
        ++c;
      }
    if (c == 0) return leader_;
    m.p /= static_cast<S>(c);
    m.v /= static_cast<S>(c);
    return m;
  }

  /// Least squared pair distance of the current state (O(N^2), for queries only).
  S current_min_pair_d2() const {
    S m = std::numeric_limits<S>::infinity();
    const int n = size();
    const S* RINGLEADER_RESTRICT x = x_.data();
    const S* RINGLEADER_RESTRICT y = y_.data();
    for (int k = 0; k < n; ++k) {
      const S xk = x[k], yk = y[k];
      S mk = m;
#if defined(_OPENMP) || defined(RINGLEADER_OMP_SIMD)
#pragma omp simd reduction(min : mk)
#endif
      for (int i = k + 1; i < n; ++i) {
        const S dx = xk - x[i], dy = yk - y[i];
        const S r2 = dx * dx + dy * dy;
        mk = r2 < mk ? r2 : mk;
      }
      m = mk;
    }
    return m;
  }

  S clearance_of(std::size_t j, const Vec2<S>& p) const {
    return polygons_[j].size() > 0 ? polygons_[j].clearance(p) : obstacles_[j].clearance(p);
  }

  /// What robot i's safety filter knows of the others, into peers_[0..m): with fresh knowledge
  /// their states now, with held knowledge the states said at the last tick but one, carried
  /// forward along their velocity to now (as a robot node carries its peers' messages); share
  /// 1/2 for an active robot (it filters too), 1 for a frozen one. More than kSafetyPeers: the
  /// kSafetyPeers nearest (nth_element: no allocation). Returns m.
  int gather_peers(int i) {
    const auto u = static_cast<std::size_t>(i);
    const Vec2<S> me(x_[u], y_[u]);
    int m = 0;
    if (hold_ == 0) {
      for (int j = 0; j < size(); ++j) {
        if (j == i) continue;
        const auto w = static_cast<std::size_t>(j);
        SafetyPeer<S>& p = peers_[static_cast<std::size_t>(m++)];
        p.p = Vec2<S>(x_[w], y_[w]);
        p.v = Vec2<S>(vx_[w], vy_[w]);
        p.share = status_[w] == RobotStatus::kActive ? S(0.5) : S(1);
      }
    } else if (deaf_[u] == 0) {
      const S age = static_cast<S>(steps_ - held_.step) * dt_;
      for (std::size_t j = 0; j < held_.size(); ++j) {
        if (static_cast<int>(j) == hskip_[u]) continue;
        SafetyPeer<S>& p = peers_[static_cast<std::size_t>(m++)];
        p.v = Vec2<S>(held_.vx[j], held_.vy[j]);
        p.p = Vec2<S>(held_.x[j], held_.y[j]) + age * p.v;
        p.share = held_.active[j] ? S(0.5) : S(1);
      }
    }
    if (m > kSafetyPeers) {
      const auto far = [&me](const SafetyPeer<S>& a, const SafetyPeer<S>& b) {
        return (a.p - me).squaredNorm() < (b.p - me).squaredNorm();
      };
      std::nth_element(peers_.begin(), peers_.begin() + (kSafetyPeers - 1),
                       peers_.begin() + m, far);
      m = kSafetyPeers;
    }
    return m;
  }

  /// The step of every robot off the paper's plain path (a unicycle, or the safety filter): each
  /// active robot's command from the states at t (the controller's force, the unicycle's
  /// reference model, the filter; as Onboard::move), then all integrated (ZOH of eq. (1), or the
  /// unicycle's exact arc U5).
  Status move_all() {
    Status all = kOk;
    const int n = size();
    const bool filter = rp_.safety.enabled();
    Qp2<S, kSafetyRows> qp;
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (status_[u] != RobotStatus::kActive) continue;
      const BodyState<S> self{Vec2<S>(x_[u], y_[u]), Vec2<S>(vx_[u], vy_[u])};
      const Vec2<S>& f = ctl_[u].force();
      const int m = filter ? gather_peers(i) : 0;
      Status st = kOk;
      if (!unicycle()) {
        Vec2<S> fa;
        st |= filter_point(rp_.safety, params_.model, zoh_, ctl_[u].params().max_force, self,
                           peers_.data(), m, obstacles_.data(), num_obstacles(), f, fa, qp);
        cmd_[u] = fa;
      } else {
        Vec2<S> c = reference_command(uni_[u], rp_.unicycle, zoh_, f, st);
        if (filter) {
          Vec2<S> cf;
          st |= filter_unicycle(rp_.safety, rp_.unicycle, uni_[u].theta, self.p, peers_.data(),
                                m, obstacles_.data(), num_obstacles(), c, cf, qp);
          c = cf;
        }
        cmd_[u] = c;
      }
      SafetyCount& sc = scount_[static_cast<std::size_t>(sidx_[u])];
      if (st & kSafetyActive) {
        ++sc.active;
        ++safety_active_steps_;
      }
      if (st & kSafetyInfeasible) {
        ++sc.infeasible;
        ++safety_infeasible_steps_;
      }
      all |= st;
    }
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (status_[u] != RobotStatus::kActive) continue;
      BodyState<S> s{Vec2<S>(x_[u], y_[u]), Vec2<S>(vx_[u], vy_[u])};
      if (!unicycle()) {
        zoh_.apply(s, cmd_[u]);
      } else {
        uni_[u].v = cmd_[u].x();
        uni_[u].omega = cmd_[u].y();
        integrate_exact(uni_[u], dt_);
        s = lookahead_body(uni_[u], rp_.unicycle.lookahead);
      }
      x_[u] = s.p.x();
      y_[u] = s.p.y();
      vx_[u] = s.v.x();
      vy_[u] = s.v.y();
    }
    return all;
  }

  void track(Status st) {
    if (last_min_pair_d2_ < min_pair_d2_) min_pair_d2_ = last_min_pair_d2_;
    const int n = size();
    for (std::size_t j = 0; j < obstacles_.size(); ++j)
      for (int i = 0; i < n; ++i) {
        const auto u = static_cast<std::size_t>(i);
        const S c = clearance_of(j, Vec2<S>(x_[u], y_[u]));
        if (c < min_clearance_[j]) min_clearance_[j] = c;
      }
    if (st & kInsideEllipse) ++inside_steps_;
    if (st & (kNonFiniteInput | kNonFiniteOutput | kExpressionNonFinite)) ++nonfinite_steps_;
    if (st & kSaturated) ++saturated_steps_;
    if (coincident_flag_) ++coincident_steps_;
    coincident_flag_ = false;
  }

  WorldParams<S> params_{};
  S dt_{S(1e-3)};
  ZohStep<S> zoh_{};
  long long steps_{0};
  BodyState<S> leader_{};
  std::vector<int> id_;
  std::vector<S> x_, y_, vx_, vy_, q_, fx_, fy_;
  std::vector<RobotStatus> status_;
  std::vector<PerRobot> cp_;
  std::vector<Ctl> ctl_;
  std::vector<Obstacle<S>> obstacles_;
  std::vector<Polygon> polygons_;  // per obstacle: its polygon (size() 0: not one)
  std::vector<S> min_clearance_;
  // The body and the safety filter (configure_robot()).
  RobotParams<S> rp_{};
  bool plain_{true};  // the paper's point mass, unfiltered: the step's original path
  std::vector<UnicycleState<S>> uni_;
  std::vector<Vec2<S>> cmd_;
  std::vector<SafetyPeer<S>> peers_;
  long long safety_active_steps_{0}, safety_infeasible_steps_{0};  // robot-steps, all robots
  std::vector<int> sidx_;              // per robot: its record in scount_
  std::vector<SafetyCount> scount_;    // per id ever added (reserve(): no allocation up to n)
  // Held knowledge (set_held_knowledge()): its period in steps (0: fresh), what was said at the
  // last tick and what is known (said at the one before), each robot's own held entry, each
  // robot's leader copy, and the held team's aggregate.
  int hold_{0};
  Said said_, held_;
  std::vector<int> hskip_;
  std::vector<int> deaf_;  // control ticks until it hears the others (a robot added meanwhile)
  std::vector<int> gone_;  // robots removed since the last tick (still in held_ until the next)
  std::vector<BodyState<S>> lead_;
  Vec2<S> hsum_{Vec2<S>::Zero()};
  int hcount_{0};
  S hmin1_{std::numeric_limits<S>::infinity()}, hmin2_{std::numeric_limits<S>::infinity()};
  int hmin1_at_{-1};
  S min_pair_d2_{std::numeric_limits<S>::infinity()};
  S last_min_pair_d2_{std::numeric_limits<S>::infinity()};
  long long inside_steps_{0}, nonfinite_steps_{0}, saturated_steps_{0}, coincident_steps_{0};
  bool coincident_flag_{false};
};

}  // namespace ringleader
