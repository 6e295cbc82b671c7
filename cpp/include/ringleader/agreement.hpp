// ringleader: agreement among the robots' copies of the virtual leader (docs/design.md, "Where
// the virtual leader lives"). Every robot runs the leader's programme, eq. (10) with the feedback
// of section IV-B, from a common start; copies drift apart only where their inputs differ (the
// feedback sees different neighbours near an obstacle, a robot joins late). Each tick a robot
// compares every active peer's copy, stamped at the peer's tick t_s, with its own copy at that
// same tick: identical computations differ by exactly zero, so the agreement corrects
// disagreement only and adds no bias (a copy carried forward along its velocity would lag while
// the leader accelerates). A peer copy older than the robot's history is carried forward along
// its velocity to `now` and compared with the current copy instead.
//
// No heap, no exceptions.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ringleader/peers.hpp"

namespace ringleader {

/// The robot's own leader copy (x, y, vx, vy) at its last `depth` ticks (a ring of Capacity).
template <int Capacity>
class LeaderHistory {
 public:
  static_assert(Capacity >= 2, "Capacity >= 2");

  /// Keep the last `depth` ticks (clamped to 2..Capacity); forgets everything.
  void reset(int depth) {
    depth_ = depth < 2 ? 2 : (depth > Capacity ? Capacity : depth);
    for (auto& t : ticks_) t = kNone;
    latest_ = kNone;
  }
  int depth() const { return depth_; }

  /// Our copy at tick number `tick` (round(t / period)).
  void record(std::int64_t tick, const double copy[4]) {
    const std::size_t s = slot(tick);
    ticks_[s] = tick;
    for (int i = 0; i < 4; ++i) vals_[s][static_cast<std::size_t>(i)] = copy[i];
    if (latest_ == kNone || tick > latest_) latest_ = tick;
  }

  /// Our copy at `tick`, if recorded and within the last `depth` ticks.
  const double* at(std::int64_t tick) const {
    if (latest_ == kNone || tick <= latest_ - depth_ || tick > latest_) return nullptr;
    const std::size_t s = slot(tick);
    return ticks_[s] == tick ? vals_[s].data() : nullptr;
  }

 private:
  static constexpr std::int64_t kNone = INT64_MIN;
  static std::size_t slot(std::int64_t tick) {
    const std::int64_t m = tick % Capacity;
    return static_cast<std::size_t>(m < 0 ? m + Capacity : m);
  }
  std::array<std::int64_t, static_cast<std::size_t>(Capacity)> ticks_{};
  std::array<std::array<double, 4>, static_cast<std::size_t>(Capacity)> vals_{};
  std::int64_t latest_ = kNone;
  int depth_ = Capacity;
};

/// Sum over the active peers heard within the table's silent timeout of (their leader copy -
/// ours at their stamp's tick), in `diff` (x, y, vx, vy); `lead` is our copy now. Returns how
/// many copies were compared (n). The robot then moves its copy by
/// consensus / (n + 1) x diff (the mean over itself and the n peers, times the gain).
template <int TableCap, int HistCap>
int leader_disagreement(const PeerTable<TableCap>& table, double now, double period,
                        const LeaderHistory<HistCap>& hist, const double lead[4],
                        double diff[4]) {
  for (int i = 0; i < 4; ++i) diff[i] = 0.0;
  int n = 0;
  table.for_each_fresh(now, [&](const typename PeerTable<TableCap>::Peer& p) {
    const wire::StateMsg& s = p.state;
    if (s.status != wire::kActive) return;
    ++n;
    const double c[4] = {s.lx, s.ly, s.lvx, s.lvy};
    const double* own = hist.at(static_cast<std::int64_t>(std::nearbyint(s.t / period)));
    if (own != nullptr) {
      for (int i = 0; i < 4; ++i) diff[i] += c[i] - own[i];
    } else {  // older than our history: carried forward along its velocity
      const double a = now - s.t;
      const double f[4] = {c[0] + c[2] * a, c[1] + c[3] * a, c[2], c[3]};
      for (int i = 0; i < 4; ++i) diff[i] += f[i] - lead[i];
    }
  });
  return n;
}

}  // namespace ringleader
