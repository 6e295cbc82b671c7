// ringleader: one robot node. Everything one robot does between the bytes it receives and the
// force it applies, in one object that every runtime runs unchanged (the robot process over
// Zenoh, simulate's network mode, a firmware robot through the C API):
//
//   receive(bytes, now)   decode (wire.hpp), plausibility bounds (below), the replay, identity
//                         and presence rules (peers.hpp): what it knows of its peers
//   tick(now) -> bytes    forget the silent, agree on the virtual leader (median rule, below),
//                         hand the held knowledge to its own loop (onboard.hpp: eq. (1), the
//                         Controller, its leader copy with eq. (10) and the feedback of IV-B),
//                         say its own state message, integrate to the next tick
//
// Parameters (NodeParams, the "model") are apart from the working state (the Node, the "data"),
// as in pinocchio; capacities are template parameters; no heap, no exceptions (status codes).
//
// What a peer's bytes may do (docs/protocol.md, "What a peer can make a robot do"): a message is
// used only if it decodes, names the key's robot, carries an id of the mission (<= max_id), lies
// within the plausibility bounds (positions and leader copy within the workspace, speeds within
// max_speed, charge within max_charge) and is stamped at most stamp_tolerance ahead of the
// receiver's clock. Its leader copy is averaged in only within leader_tolerance of ours, and the
// agreement takes the component-wise median of the differences (ours counted as zero), so a
// minority of arbitrary copies cannot drag the leader. Memory and time per call are bounded by the
// capacities whatever arrives.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ringleader/agreement.hpp"
#include "ringleader/onboard.hpp"
#include "ringleader/peers.hpp"
#include "ringleader/wire.hpp"

namespace ringleader {

/// What a peer's message may claim before a robot uses it. Positions nondimensional, speeds
/// nondimensional per mission second, times mission seconds. The defaults bound nothing a float
/// can hold meaningfully; the Python package derives tight ones from the scenario.
struct PlausibilityBounds {
  double cx = 0, cy = 0;           ///< workspace centre
  double extent = 1e9;             ///< |x - cx|, |y - cy| (state and leader copy) at most this
  double max_speed = 1e9;          ///< |v| of the state and of the leader copy at most this
  double max_charge = 1e9;         ///< q at most this (eq. 6)
  double stamp_tolerance = 0.5;    ///< a stamp at most this far ahead of the receiver's clock
  double leader_tolerance = 1e9;   ///< a leader copy farther than this from ours: not averaged in
};

/// Peers that are not part of the formation (their own desired force, Example 2): left out of
/// the mean and of r_m of the leader feedback (section IV-B), as the centralized stepper leaves
/// them out (docs/design.md, "Own-force robots"). At most kMaxOutside ids.
constexpr int kMaxOutside = 32;

/// Parameters of one robot node.
template <class S>
struct NodeParams {
  int id = 1;                          ///< 1..65535
  std::uint32_t incarnation = 1;       ///< a new process says a larger one (restart)
  ControllerParams<S> controller{};    ///< its law: eq. (5)-(9), (16)-(23); controller.q its charge
  BodyModel<S> model{};                ///< eq. (1), robots and leader
  LeaderParams<S> leader{};            ///< eq. (10), IV-B (r_a, tau: controller.avoidance)
  bool has_leader = true;
  S dt = S(1e-3);                      ///< physics sub-step (mission s)
  double period = 0.02;                ///< control period (mission s), a whole number of dt
  double silent_timeout = 1.0;         ///< a peer silent this long is forgotten (receiver s)
  double consensus = 0.1;              ///< leader agreement gain, 0..1 (0: none)
  int max_id = 65535;                  ///< ids above are not of this mission (kForeign)
  int max_peers = 0;                   ///< peers kept at most (0: MaxPeers); more: kCapacity
  PlausibilityBounds bounds{};
  std::array<std::uint16_t, static_cast<std::size_t>(kMaxOutside)> outside{};
  int n_outside = 0;
  /// The body (point mass or unicycle) and the safety filter; the defaults (point, off) are the
  /// paper's robot (onboard.hpp). A unicycle's state message carries its look-ahead point.
  RobotParams<S> robot{};
};

/// The one validation of a node's parameters (the controller's, the body model's and the
/// leader's by their own invalid_parameter()): kOk or kInvalidArgument.
template <class S>
inline Status validate(const NodeParams<S>& p) {
  const PlausibilityBounds& b = p.bounds;
  const bool ok = invalid_parameter(p.controller) == nullptr &&
      invalid_parameter(p.robot) == nullptr &&
      invalid_parameter(p.model) == nullptr && invalid_parameter(p.leader) == nullptr &&
      p.id >= 1 && p.id <= 65535 && p.max_id >= 1 && p.max_id <= 65535 && p.id <= p.max_id &&
      std::isfinite(static_cast<double>(p.dt)) && p.dt > S(0) && std::isfinite(p.period) &&
      p.period > 0.0 && p.period < 1e6 && std::isfinite(p.silent_timeout) &&
      p.silent_timeout > 0.0 && p.silent_timeout < 1e9 && p.consensus >= 0.0 &&
      p.consensus <= 1.0 && std::isfinite(b.cx) && std::isfinite(b.cy) && b.extent > 0.0 &&
      b.max_speed > 0.0 && b.max_charge >= 0.0 && b.stamp_tolerance >= 0.0 &&
      b.leader_tolerance > 0.0 && !std::isnan(b.extent + b.max_speed + b.max_charge +
                                              b.stamp_tolerance + b.leader_tolerance) &&
      p.n_outside >= 0 && p.n_outside <= kMaxOutside && p.max_peers >= 0 &&
      std::llround(p.period / static_cast<double>(p.dt)) >= 1 &&
      std::llround(p.period / static_cast<double>(p.dt)) <= 1000000;
  return ok ? kOk : kInvalidArgument;
}

/// A robot node with room for MaxPeers peers, MaxObstacles obstacles and a leader history of
/// HistoryCap ticks (the agreement compares a peer's copy with ours at the peer's stamp).
template <class S, int MaxPeers = RINGLEADER_DEFAULT_MAX_NEIGHBOURS,
          int MaxObstacles = RINGLEADER_DEFAULT_MAX_OBSTACLES, int HistoryCap = 128>
class Node {
 public:
  static constexpr int kMaxPeers = MaxPeers;
  static constexpr int kMaxObstacles = MaxObstacles;
  /// Ages of the neighbour states used at a tick, in whole control periods, kAgeMin..kAgeMax
  /// (one bin each; ages outside count in the end bins).
  static constexpr int kAgeMin = -8;
  static constexpr int kAgeMax = 247;
  static constexpr int kAgeBins = kAgeMax - kAgeMin + 1;
  using Table = PeerTable<MaxPeers>;
  using Loop = Onboard<S, MaxPeers, MaxObstacles>;

  /// Running statistics (fixed size: they do not grow with the run).
  struct Stats {
    std::uint64_t ticks = 0;
    std::uint64_t leader_outliers = 0;  ///< peer leader copies not averaged in (tolerance)
    std::uint64_t leader_updates = 0;   ///< ticks at which the agreement moved our copy
    std::uint64_t age_samples = 0;
    std::array<std::uint32_t, static_cast<std::size_t>(kAgeBins)> age_hist{};  ///< saturates
    Status flags = kOk;                 ///< OR of every tick's flags
  };

  /// Set the parameters (kInvalidArgument: nothing changed). Then start().
  Status configure(const NodeParams<S>& p) {
    if (validate(p) != kOk) return kInvalidArgument;
    if (loop_.configure(p.controller, p.model, p.leader, p.has_leader, p.dt) != kOk)
      return kInvalidArgument;  // (Onboard::configure changes nothing then)
    loop_.configure_robot(p.robot);  // (validated above)
    p_ = p;
    loop_.set_id(p.id);
    n_sub_ = static_cast<int>(std::llround(p.period / static_cast<double>(p.dt)));
    reset();
    return kOk;
  }
  const NodeParams<S>& params() const { return p_; }

  /// Obstacles (copied; at most MaxObstacles, the rest ignored with kCapacityExceeded). An
  /// obstacle whose rectangle was invalid (Obstacle::valid() false) is refused whole:
  /// kInvalidArgument, nothing changed.
  Status set_obstacles(const Obstacle<S>* obs, int n) {
    for (int j = 0; j < n; ++j)
      if (!obs[j].valid()) return kInvalidArgument;
    return loop_.set_obstacles(obs, n);
  }

  /// Where the robot starts (its own state and its leader copy), and whether it joins a running
  /// mission (then it holds still, says 'joining' and adopts the median of the first leader
  /// copies it hears, or its own after silent_timeout with none). Calls reset().
  void start(const BodyState<S>& self, const BodyState<S>& leader, bool joining) {
    start_self_ = self;
    start_leader_ = leader;
    joining_ = joining;
    reset();
  }
  /// The same for a unicycle: at rest with its axle centre at `axle`, heading `theta` (rad)
  /// (a point-mass node starts at `axle` at rest and ignores theta).
  void start(const Vec2<S>& axle, S theta, const BodyState<S>& leader, bool joining) {
    BodyState<S> self;
    self.p = axle;
    start_heading_ = theta;
    start(self, leader, joining);
  }

  /// Back to the last start(): peers, leader history, latches, statistics and sequence numbers
  /// forgotten (as at power-on; ruckig's reset()).
  void reset() {
    table_.reset(p_.id, p_.silent_timeout, p_.max_id,
                 p_.max_peers < MaxPeers ? p_.max_peers : MaxPeers);
    hist_.reset(history_depth());
    loop_.reset();
    loop_.set_frozen(false);
    if (loop_.unicycle()) loop_.set_pose(start_self_.p, start_heading_);
    else loop_.set_state(start_self_);
    loop_.set_leader(start_leader_);
    awaiting_ = joining_ && p_.has_leader && !p_.leader.fixed;
    join_deadline_ = -1.0;
    seq_ = 0;
    status_ = wire::kActive;
    stats_.ticks = stats_.leader_outliers = stats_.leader_updates = stats_.age_samples = 0;
    stats_.age_hist.fill(0);  // in place: no 1 KiB temporary on the stack
    stats_.flags = kOk;
    rejected_ = false;
  }

  // --- what arrives -----------------------------------------------------------------------

  /// One state message of n bytes that arrived on robot key_id's key (-1: no key check) at
  /// receiver time `now`. Returns the verdict (counted in the table's statistics).
  wire::Verdict receive(const unsigned char* bytes, std::size_t n, int key_id, double now) {
    const wire::Verdict v = table_.offer(bytes, n, key_id, now, checker(now));
    if (v != wire::Verdict::kAccepted) rejected_ = true;
    return v;
  }

  /// A relay batch (docs/protocol.md, "Relays"): every record as by receive(). Call
  /// begin_batches() once per tick before its batches (a record a second relay brought too is
  /// skipped). Returns the number of records, -1 for a malformed batch (nothing taken in).
  int receive_batch(const unsigned char* bytes, std::size_t n, double now) {
    const std::uint64_t before = rejections();
    const int k = table_.ingest_batch(bytes, n, now, checker(now));
    if (k < 0 || rejections() != before) rejected_ = true;
    return k;
  }
  void begin_batches() { table_.begin_ingest(); }

  /// A liveliness change of peer `id` (a token appeared or went away) at receiver time `now`.
  void presence(int id, bool alive, double now) {
    if (alive) table_.mark_alive(id);
    else table_.mark_dead(id, now);
  }

  // --- commands from its own side (the orchestrator, the robot's operator) -------------------
  void set_frozen(bool f) {
    loop_.set_frozen(f);
    if (status_ != wire::kLeaving) status_ = f ? wire::kFrozen : wire::kActive;
  }
  /// Say 'leaving' from the next message on (peers forget us when they receive it).
  void leave() { status_ = wire::kLeaving; }
  /// After a hang (SIGSTOP): the robot did not move meanwhile.
  void stand_still() { loop_.stand_still(); }
  /// A robot whose first tick comes at t > 0 (it heard the start late) brings its leader copy
  /// from the common start to t without moving itself (no team knowledge: no feedback).
  void catch_up_leader(double t) {
    if (!p_.has_leader || !(t > 0.0) || awaiting_ || !std::isfinite(t)) return;
    const BodyState<S> s = loop_.state();
    const UnicycleState<S> u = loop_.unicycle_state();
    const bool was = loop_.frozen();
    loop_.set_frozen(true);
    const double steps = std::nearbyint(t / static_cast<double>(p_.dt));
    loop_.advance(static_cast<int>(steps < 1e8 ? steps : 1e8), S(0));
    loop_.set_frozen(was);
    if (loop_.unicycle()) loop_.set_unicycle(u);
    else loop_.set_state(s);
  }

  // --- the tick -----------------------------------------------------------------------------

  /// One control tick at mission time `now` (own clock): forget the silent, agree on the leader
  /// (or adopt one when joining), set the held knowledge, write our state message at `now` into
  /// out[0..112) (wall: our wall clock, for latency statistics only), then, if `advance`,
  /// integrate to now + period. Returns the tick's status flags (also OR-ed into stats().flags).
  Status tick(double now, bool advance, double wall, unsigned char* out) {
    Status st = rejected_ ? static_cast<Status>(kPeerRejected) : static_cast<Status>(kOk);
    rejected_ = false;
    table_.expire(now, nullptr, 0);
    if (p_.has_leader && !p_.leader.fixed) {
      if (awaiting_) {
        adopt_leader(now);
        if (awaiting_) {
          if (join_deadline_ < 0.0) join_deadline_ = now + p_.silent_timeout;
          else if (now >= join_deadline_) awaiting_ = false;  // nobody to hear: keep ours
        }
      } else {
        agree(now, st);
      }
    }
    // The held knowledge: every fresh peer; active = in the formation and 'active' (frozen,
    // joining and own-force peers repel but are left out of the IV-B mean and r_m).
    int n = 0;
    table_.for_each_fresh(now, [&](const typename Table::Peer& p) {
      const wire::StateMsg& m = p.state;
      const auto u = static_cast<std::size_t>(n);
      nb_[u].p = Vec2<S>(static_cast<S>(m.x), static_cast<S>(m.y));
      nb_[u].q = static_cast<S>(m.q);
      r_[u] = static_cast<S>(m.r_min);
      active_[u] = m.status == wire::kActive && !outside(m.id);
      ids_[u] = m.id;
      // The safety filter's view: carried to now along its velocity; it takes half of each
      // pair barrier if it runs the same filter (active), else (frozen, joining) all of it.
      const double age = now - m.t;
      motion_[u].v = Vec2<S>(static_cast<S>(m.vx), static_cast<S>(m.vy));
      motion_[u].p = Vec2<S>(static_cast<S>(m.x + m.vx * age), static_cast<S>(m.y + m.vy * age));
      motion_[u].share = m.status == wire::kActive ? S(0.5) : S(1);
      record_age(age);
      ++n;
    });
    // (with the ids, coincident robots are pushed apart by id as in the stepper: charges.hpp)
    st |= loop_.set_neighbours(nb_.data(), r_.data(), active_.data(), n, ids_.data(),
                               motion_.data());
    const BodyState<S>& self = loop_.state();
    const BodyState<S>& lead = loop_.leader();
    const double l4[4] = {double(lead.p.x()), double(lead.p.y()), double(lead.v.x()),
                          double(lead.v.y())};
    if (p_.has_leader) hist_.record(tick_of(now), l4);
    wire::StateMsg m;
    m.status = (awaiting_ && status_ == wire::kActive) ? static_cast<std::uint8_t>(wire::kJoining)
                                                       : status_;
    m.id = static_cast<std::uint16_t>(p_.id);
    m.incarnation = p_.incarnation;
    m.seq = ++seq_;
    m.t = now;
    m.x = double(self.p.x());
    m.y = double(self.p.y());
    m.vx = double(self.v.x());
    m.vy = double(self.v.y());
    m.q = double(p_.controller.q);
    const double r = double(loop_.own_obstacle_radius());
    m.r_min = std::isnan(r) ? std::numeric_limits<double>::infinity() : r;
    m.lx = l4[0];
    m.ly = l4[1];
    m.lvx = l4[2];
    m.lvy = l4[3];
    m.wall = std::isfinite(wall) ? wall : 0.0;
    if (!std::isfinite(m.t)) m.t = 0.0;
    wire::encode(m, out);
    if (awaiting_) st |= kAwaitingLeader;
    if (advance && !awaiting_) st |= loop_.advance(n_sub_, static_cast<S>(now));
    ++stats_.ticks;
    stats_.flags |= st;
    return st;
  }

  /// How many known peers are behind at `now` but keeping up (PeerTable::lagging): a robot
  /// catching up after a stall waits for these (docs/design.md, "Catching up in step").
  int lagging(double now, double max_age, double window) const {
    return table_.lagging(now, max_age, window);
  }

  // --- what it is ---------------------------------------------------------------------------
  const BodyState<S>& state() const { return loop_.state(); }
  const BodyState<S>& leader() const { return loop_.leader(); }
  const Vec2<S>& force() const { return loop_.controller().force(); }
  const Loop& loop() const { return loop_; }
  const Table& table() const { return table_; }
  const Stats& stats() const { return stats_; }
  std::uint32_t seq() const { return seq_; }
  std::uint8_t status() const { return status_; }
  bool awaiting_leader() const { return awaiting_; }
  int sub_steps() const { return n_sub_; }

  /// Percentile q (0..1) of the recorded ages, in whole periods (kAgeMin..kAgeMax); 0 if none.
  int age_percentile(double q) const {
    if (stats_.age_samples == 0) return 0;
    const double want = q * static_cast<double>(stats_.age_samples);
    std::uint64_t acc = 0;
    for (int i = 0; i < kAgeBins; ++i) {
      acc += stats_.age_hist[static_cast<std::size_t>(i)];
      if (static_cast<double>(acc) >= want && acc > 0) return i + kAgeMin;
    }
    return kAgeMax;
  }

 private:
  int history_depth() const {
    const double d = std::nearbyint(2.0 * p_.silent_timeout / p_.period);
    return d < 2.0 ? 2 : (d > HistoryCap ? HistoryCap : static_cast<int>(d));
  }
  std::int64_t tick_of(double t) const {
    const double k = std::nearbyint(t / p_.period);
    return (k > -1e15 && k < 1e15) ? static_cast<std::int64_t>(k) : 0;
  }
  bool outside(std::uint16_t id) const {
    for (int i = 0; i < p_.n_outside; ++i)
      if (p_.outside[static_cast<std::size_t>(i)] == id) return true;
    return false;
  }
  std::uint64_t rejections() const {
    std::uint64_t n = 0;
    for (int v = 1; v < static_cast<int>(wire::Verdict::kCount); ++v)
      n += table_.verdicts(static_cast<wire::Verdict>(v));
    return n;
  }

  /// The plausibility bounds of a decoded message at receiver time `now`.
  auto checker(double now) const {
    return [this, now](const wire::StateMsg& m) {
      const PlausibilityBounds& b = p_.bounds;
      if (m.t > now + b.stamp_tolerance) return wire::Verdict::kFuture;
      const bool inside = std::fabs(m.x - b.cx) <= b.extent && std::fabs(m.y - b.cy) <= b.extent &&
                          std::fabs(m.lx - b.cx) <= b.extent && std::fabs(m.ly - b.cy) <= b.extent;
      const bool slow = std::hypot(m.vx, m.vy) <= b.max_speed &&
                        std::hypot(m.lvx, m.lvy) <= b.max_speed;
      if (!inside || !slow || !(m.q <= b.max_charge)) return wire::Verdict::kImplausible;
      return wire::Verdict::kAccepted;
    };
  }

  void record_age(double age) {
    const double k = std::nearbyint(age / p_.period);
    int bin = k < double(kAgeMin) ? kAgeMin : (k > double(kAgeMax) ? kAgeMax : int(k));
    std::uint32_t& c = stats_.age_hist[static_cast<std::size_t>(bin - kAgeMin)];
    if (c != UINT32_MAX) {  // (a bin saturates after 2^32 samples: 2.7 years at 50 Hz)
      ++c;
      ++stats_.age_samples;
    }
  }

  /// Median of v[0..n) (n >= 1), reordering v.
  static double median(double* v, int n) {
    const int h = n / 2;
    std::nth_element(v, v + h, v + n);
    const double hi = v[h];
    if (n % 2 == 1) return hi;
    const double lo = *std::max_element(v, v + h);
    return 0.5 * (lo + hi);
  }

  /// Each active peer's copy, stamped at its tick t_s, against ours at that tick (agreement.hpp:
  /// identical computations differ by exactly zero); a copy older than our history (but stamped
  /// within silent_timeout) is carried forward along its velocity and compared with ours now.
  /// Differences beyond
  /// leader_tolerance (position) are left out; our copy then moves by consensus x the
  /// component-wise median of the differences, ours counted as zero.
  void agree(double now, Status& st) {
    if (!(p_.consensus > 0.0)) return;
    const BodyState<S>& L = loop_.leader();
    const double lead[4] = {double(L.p.x()), double(L.p.y()), double(L.v.x()), double(L.v.y())};
    int n = 0;
    bool any = false;
    table_.for_each_fresh(now, [&](const typename Table::Peer& p) {
      const wire::StateMsg& s = p.state;
      if (s.status != wire::kActive || n >= MaxPeers) return;
      const double c[4] = {s.lx, s.ly, s.lvx, s.lvy};
      double d[4];
      const double* own = hist_.at(tick_of(s.t));
      if (own != nullptr) {
        for (int i = 0; i < 4; ++i) d[i] = c[i] - own[i];
      } else {
        const double a = now - s.t;
        if (!(a <= p_.silent_timeout)) {  // stamped long ago: not a copy to compare
          ++stats_.leader_outliers;
          st |= kLeaderOutlier;
          return;
        }
        const double f[4] = {c[0] + c[2] * a, c[1] + c[3] * a, c[2], c[3]};
        for (int i = 0; i < 4; ++i) d[i] = f[i] - lead[i];
      }
      if (!(std::hypot(d[0], d[1]) <= p_.bounds.leader_tolerance)) {
        ++stats_.leader_outliers;
        st |= kLeaderOutlier;
        return;
      }
      for (int i = 0; i < 4; ++i) {
        diff_[static_cast<std::size_t>(i)][static_cast<std::size_t>(n)] = d[i];
        any = any || d[i] != 0.0;
      }
      ++n;
    });
    if (n == 0 || !any) return;  // the copies agree exactly (no obstacle: the same computation)
    double med[4];
    for (int i = 0; i < 4; ++i) {
      double* v = diff_[static_cast<std::size_t>(i)].data();
      v[n] = 0.0;  // ours
      med[i] = median(v, n + 1);
    }
    if (med[0] == 0.0 && med[1] == 0.0 && med[2] == 0.0 && med[3] == 0.0) return;
    const double g = p_.consensus;
    BodyState<S> nl;
    nl.p = Vec2<S>(static_cast<S>(lead[0] + g * med[0]), static_cast<S>(lead[1] + g * med[1]));
    nl.v = Vec2<S>(static_cast<S>(lead[2] + g * med[2]), static_cast<S>(lead[3] + g * med[3]));
    loop_.set_leader(nl);
    ++stats_.leader_updates;
  }

  /// A robot that joined a running mission takes the component-wise median of the active peers'
  /// leader copies, each carried forward along its velocity to `now`: copies stamped more than
  /// silent_timeout ago, or carried outside the workspace, are left out (a peer's old stamp times
  /// its copy's speed would put the copy anywhere: found by fuzz_node). Nothing heard: nothing.
  void adopt_leader(double now) {
    int n = 0;
    table_.for_each_fresh(now, [&](const typename Table::Peer& p) {
      const wire::StateMsg& s = p.state;
      if (s.status != wire::kActive || n >= MaxPeers) return;
      const double a = now - s.t;
      if (!(a <= p_.silent_timeout)) return;  // stamped long ago: carried that far, anything
      const double f[4] = {s.lx + s.lvx * a, s.ly + s.lvy * a, s.lvx, s.lvy};
      const PlausibilityBounds& b = p_.bounds;
      if (!(std::fabs(f[0] - b.cx) <= b.extent && std::fabs(f[1] - b.cy) <= b.extent)) return;
      for (int i = 0; i < 4; ++i)
        diff_[static_cast<std::size_t>(i)][static_cast<std::size_t>(n)] = f[i];
      ++n;
    });
    if (n == 0) return;
    double med[4];
    for (int i = 0; i < 4; ++i) med[i] = median(diff_[static_cast<std::size_t>(i)].data(), n);
    BodyState<S> nl;
    nl.p = Vec2<S>(static_cast<S>(med[0]), static_cast<S>(med[1]));
    nl.v = Vec2<S>(static_cast<S>(med[2]), static_cast<S>(med[3]));
    loop_.set_leader(nl);
    awaiting_ = false;
    hist_.reset(history_depth());
  }

  NodeParams<S> p_{};
  Loop loop_{};
  Table table_{};
  LeaderHistory<HistoryCap> hist_{};
  BodyState<S> start_self_{}, start_leader_{};
  S start_heading_{0};
  bool joining_ = false;
  bool awaiting_ = false;
  bool rejected_ = false;
  double join_deadline_ = -1.0;
  std::uint32_t seq_ = 0;
  std::uint8_t status_ = wire::kActive;
  int n_sub_ = 20;
  Stats stats_{};
  std::array<Neighbour<S>, static_cast<std::size_t>(MaxPeers)> nb_{};
  std::array<S, static_cast<std::size_t>(MaxPeers)> r_{};
  std::array<bool, static_cast<std::size_t>(MaxPeers)> active_{};
  std::array<std::uint16_t, static_cast<std::size_t>(MaxPeers)> ids_{};
  std::array<SafetyPeer<S>, static_cast<std::size_t>(MaxPeers)> motion_{};
  std::array<std::array<double, static_cast<std::size_t>(MaxPeers) + 1>, 4> diff_{};
};

}  // namespace ringleader
