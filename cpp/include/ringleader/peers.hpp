// ringleader: what one robot knows of the others, from the state messages that reached it
// (docs/protocol.md, "Replay rules" and "Presence"). The robot process, the in-process network
// simulator and a firmware robot all keep this table; the controller (onboard.hpp) is fed from it
// at each tick. Knowledge is sample and hold: a peer's state is exactly as last received.
//
// Rules, per sender id, against the newest (incarnation, seq) ever accepted from it (kept after
// the peer is forgotten, so a late copy cannot resurrect old state):
//   - an older incarnation, or the same one with seq <= the last accepted: kReplayed;
//   - a newer incarnation replaces the peer entirely (a restart keeps nothing of the old one);
//   - the receiver's own id: kSelf;
//   - after the sender's liveliness token went away (mark_dead), a message of an incarnation no
//     newer and stamped no later than that moment was in flight then: kDead (no ghost);
//     a newer incarnation, a later stamp, or a new token (mark_alive) lifts the rule;
//   - 'leaving' is accepted (it advances the watermark) and forgets the peer when the receiver's
//     clock reaches the message's stamp: at once, unless the receiver is behind the sender (a
//     robot running late at the end of a mission must not lose its peers in its last ticks
//     because they finished first); its liveliness token going away meanwhile is expected and
//     waits for the same moment. 'frozen' and 'joining' peers stay known but are not active (no
//     leader feedback, no leader copy).
//   - a stream that fell silent loses its claim (forgery, docs/protocol.md "Identity"): when
//     nothing was accepted from a sender for more than silent_timeout, a message that the rules
//     above call kReplayed but that is itself recent (stamped within silent_timeout of the
//     receiver's clock) starts a new stream: it is accepted and becomes the watermark (counted
//     as a takeover). So a forged newer incarnation or sequence number makes the receivers deaf
//     to the real sender only while the forgery goes on, and for at most silent_timeout after;
//     an old recording replayed later is still kReplayed (its stamps are old);
//   - ids above max_id (reset()) are not of this mission: kForeign, and they take no slot.
// A peer silent for more than silent_timeout (receiver's clock) is left out of the fresh set and
// forgotten by expire(). The last kForgetLog forgettings are kept (time, id, why) for statistics.
//
// Fixed capacity (a template parameter), no heap, no exceptions. Lookup is a binary search over
// the slots' ids; a new id takes a free slot, else the longest-forgotten one, else kCapacity.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "ringleader/wire.hpp"

namespace ringleader {

/// Why a peer was forgotten (counters).
enum class Forgotten : std::uint8_t { kLiveliness = 0, kLeaving, kExpired, kCount };

/// One forgetting, for statistics (receiver's clock).
struct ForgetEvent {
  double t = 0;
  std::uint16_t id = 0;
  Forgotten why = Forgotten::kLiveliness;
};

template <int Capacity>
class PeerTable {
 public:
  static_assert(Capacity >= 1 && Capacity <= 65535, "Capacity: 1..65535");
  static constexpr int kCapacity = Capacity;
  static constexpr int kForgetLog = 64;  ///< forgettings kept for statistics (a ring)

  struct Peer {
    wire::StateMsg state{};      ///< last accepted (watermark: state.incarnation, state.seq)
    double received = 0;         ///< receiver's clock at acceptance
    double dead_t = 0;           ///< receiver's clock when its token went away (if dead)
    std::uint32_t dead_inc = 0;  ///< the newest incarnation known then
    std::uint32_t accepted = 0, replayed = 0, restarts = 0, takeovers = 0;
    std::uint32_t batch_arrived = 0;  ///< records that came through ingest_batch()
    std::uint32_t last_call = 0;      ///< ingest call of the last acceptance (relay duplicates)
    std::uint16_t id = 0;
    bool has_state = false;      ///< anything accepted ever
    bool live = false;           ///< known now
    bool dead = false;           ///< the dead rule above is armed
    bool leaving = false;        ///< said 'leaving' stamped leave_at, ahead of our clock then
    double leave_at = 0;
  };

  PeerTable() = default;
  PeerTable(int self_id, double silent_timeout) { reset(self_id, silent_timeout); }

  /// Forget everything. silent_timeout (receiver seconds) must be > 0 and finite (else 1 s is
  /// used and false returned); ids above max_id (1..65535) are kForeign; at most max_peers
  /// (1..Capacity; 0: Capacity) slots are used.
  bool reset(int self_id, double silent_timeout, int max_id = 65535, int max_peers = 0) {
    clear();  // in place: no temporary table on the stack (a firmware task's stack is small)
    self_id_ = self_id;
    const bool ok = silent_timeout > 0.0 && silent_timeout < 1e9 && max_id >= 1 &&
                    max_id <= 65535 && max_peers >= 0 && max_peers <= Capacity;
    silent_ = (silent_timeout > 0.0 && silent_timeout < 1e9) ? silent_timeout : 1.0;
    max_id_ = (max_id >= 1 && max_id <= 65535) ? max_id : 65535;
    limit_ = (max_peers >= 1 && max_peers <= Capacity) ? max_peers : Capacity;
    return ok;
  }
  int max_id() const { return max_id_; }
  int max_peers() const { return limit_; }

  int self_id() const { return self_id_; }
  double silent_timeout() const { return silent_; }

  /// Decode one message of n bytes that arrived on the key of robot key_id (-1: no key check)
  /// at receiver time `now`, and take it in. The verdict is counted.
  wire::Verdict offer(const unsigned char* p, std::size_t n, int key_id, double now) {
    return offer(p, n, key_id, now, [](const wire::StateMsg&) { return wire::Verdict::kAccepted; });
  }

  /// The same, with check(const wire::StateMsg&) -> Verdict run on the decoded message before the
  /// table's rules (the robot node's plausibility bounds); a verdict other than kAccepted is
  /// counted and returned.
  template <class Check>
  wire::Verdict offer(const unsigned char* p, std::size_t n, int key_id, double now, Check&& check) {
    wire::StateMsg m;
    wire::Verdict v = wire::decode(p, n, key_id, m);
    if (v == wire::Verdict::kAccepted) v = check(static_cast<const wire::StateMsg&>(m));
    if (v != wire::Verdict::kAccepted) return count(v);
    return accept(m, now);
  }

  /// Take in a decoded message (the rules above). O(log Capacity).
  wire::Verdict accept(const wire::StateMsg& m, double now) {
    if (static_cast<int>(m.id) > max_id_) return count(wire::Verdict::kForeign);
    int k = find(m.id);
    Peer* p = k >= 0 ? &slots_[index_[static_cast<std::size_t>(k)]] : nullptr;
    if (p != nullptr && p->dead) {
      if (m.incarnation <= p->dead_inc && m.t <= p->dead_t) return count(wire::Verdict::kDead);
      p->dead = false;
    }
    if (p == nullptr || !p->has_state) {
      if (static_cast<int>(m.id) == self_id_) return count(wire::Verdict::kSelf);
      if (p == nullptr) {
        p = insert(m.id);
        if (p == nullptr) return count(wire::Verdict::kCapacity);
      }
    } else {
      const wire::StateMsg& old = p->state;
      const bool older = m.incarnation < old.incarnation ||
                         (m.incarnation == old.incarnation && m.seq <= old.seq);
      if (older) {
        // The newest stream fell silent and this message is recent: a new stream (the rule
        // "a stream that fell silent loses its claim" above).
        if (!(now - p->received > silent_ && m.t >= now - silent_)) {
          ++p->replayed;
          return count(wire::Verdict::kReplayed);
        }
        ++p->takeovers;
        ++takeovers_;
      } else if (m.incarnation > old.incarnation) {
        ++p->restarts;
      }
    }
    const bool was_live = p->live;
    const std::uint8_t was_status =
        p->has_state ? p->state.status : static_cast<std::uint8_t>(wire::kActive);
    p->state = m;
    p->has_state = true;
    p->received = now;
    p->last_call = call_;
    ++p->accepted;
    ++accepted_;
    last_ = wire::Verdict::kAccepted;
    if (m.status == wire::kLeaving) {
      if (was_live && m.t > now) {  // it leaves at its time m.t, ahead of ours: wait for it
        p->state.status = was_status;
        p->leaving = true;
        p->leave_at = m.t;
        return wire::Verdict::kAccepted;
      }
      p->leaving = false;
      if (was_live) forget_peer(*p, Forgotten::kLeaving, now);
      return wire::Verdict::kAccepted;
    }
    p->leaving = false;
    p->live = true;
    return wire::Verdict::kAccepted;
  }

  /// Take in every record of one relay batch (docs/protocol.md, "Relays") at receiver time
  /// `now`: records of the receiver's own id are skipped, and so is a record a second relay
  /// brought too (the same sender, incarnation and seq as accepted earlier in this ingest call;
  /// begin_ingest() starts a call). Returns the number of records, or -1 for a malformed batch
  /// (nothing taken in).
  int ingest_batch(const unsigned char* p, std::size_t n, double now) {
    return ingest_batch(p, n, now, [](const wire::StateMsg&) { return wire::Verdict::kAccepted; });
  }

  /// The same, with check() run on each decoded record as in offer().
  template <class Check>
  int ingest_batch(const unsigned char* p, std::size_t n, double now, Check&& check) {
    const int count_ = wire::batch_count(p, n);
    if (count_ < 0) {
      ++bad_batches_;
      return -1;
    }
    ++batches_;
    wire::BatchReader reader(p);
    for (int i = 0; i < count_; ++i) {
      int sender = 0;
      std::size_t size = 0;
      const unsigned char* rec = reader.next(sender, size);
      if (sender == self_id_) continue;
      int k = find(static_cast<std::uint16_t>(sender));
      Peer* peer = k >= 0 ? &slots_[index_[static_cast<std::size_t>(k)]] : nullptr;
      if (peer != nullptr && peer->has_state && peer->last_call == call_) {
        // Seen in this call already? Compare the record's (incarnation, seq) with the watermark.
        const std::uint32_t inc = wire::detail::get32(rec + 8), seq = wire::detail::get32(rec + 12);
        if (inc == peer->state.incarnation && seq == peer->state.seq) {
          ++relay_duplicates_;
          continue;
        }
      }
      if (peer == nullptr && sender >= 1 && sender <= max_id_)
        peer = insert(static_cast<std::uint16_t>(sender));  // for the per-link counter
      if (peer != nullptr) ++peer->batch_arrived;
      else ++batch_arrived_other_;
      offer(rec, size, sender, now, check);
    }
    return count_;
  }

  /// Start an ingest call (once per control tick, before its batches).
  void begin_ingest() { ++call_; }

  /// The sender's liveliness token went away at receiver time `now`: forget it at once and arm
  /// the dead rule. True if it was known (live) before.
  bool mark_dead(int id, double now) {
    Peer* p = get_slot(id);
    if (p == nullptr || !p->has_state) return false;
    p->dead = true;
    p->dead_inc = p->state.incarnation;
    p->dead_t = now;
    if (!p->live) return false;
    if (p->leaving && p->leave_at > now) return false;  // it said when: forgotten then
    forget_peer(*p, Forgotten::kLiveliness, now);
    return true;
  }

  /// A liveliness token appeared: lift the dead rule (the peer comes back with its next message).
  void mark_alive(int id) {
    Peer* p = get_slot(id);
    if (p != nullptr) p->dead = false;
  }

  /// Forget a peer at once (its watermark stays). True if it was known.
  bool forget(int id, Forgotten why = Forgotten::kLiveliness, double now = 0.0) {
    Peer* p = get_slot(id);
    if (p == nullptr || !p->live) return false;
    forget_peer(*p, why, now);
    return true;
  }

  /// Forget the peers silent for more than silent_timeout at `now`; writes their ids, sorted,
  /// to out (at most max_out of them; all are forgotten) and returns how many were forgotten.
  /// (Peers whose announced leaving time has come are forgotten first, as 'leaving', and are
  /// not among them.)
  int expire(double now, int* out, int max_out) {
    const double limit = now - silent_;
    int n = 0;
    for (int k = 0; k < used_; ++k) {
      Peer& p = slots_[index_[static_cast<std::size_t>(k)]];
      if (p.live && p.leaving && now >= p.leave_at) {
        p.leaving = false;
        forget_peer(p, Forgotten::kLeaving, now);
        continue;
      }
      if (p.live && p.received < limit) {
        forget_peer(p, Forgotten::kExpired, now);
        if (out != nullptr && n < max_out) out[n] = p.id;
        ++n;
      }
    }
    return n;
  }

  /// Calls f(const Peer&) for every known peer heard within silent_timeout at `now`, in id
  /// order: what a robot uses at a tick. Returns how many.
  template <class F>
  int for_each_fresh(double now, F&& f) const {
    const double limit = now - silent_;
    int n = 0;
    for (int k = 0; k < used_; ++k) {
      const Peer& p = slots_[index_[static_cast<std::size_t>(k)]];
      if (p.live && p.received >= limit && !(p.leaving && now >= p.leave_at)) {
        f(p);
        ++n;
      }
    }
    return n;
  }

  /// How many fresh peers (see for_each_fresh) are behind but keeping up: their last state is
  /// older than `max_age` and no older than `window` (now - sender's stamp, seconds of the
  /// receiver's clock). A robot that is catching up after a stall waits, bounded, for these
  /// before it ticks (docs/design.md, "Catching up in step"), so that it does not run ahead on
  /// their old states; a peer older than `window` (hung, gone, partitioned) is not waited for.
  int lagging(double now, double max_age, double window) const {
    int n = 0;
    for_each_fresh(now, [&n, now, max_age, window](const Peer& p) {
      const double age = now - p.state.t;
      n += (age > max_age && age <= window) ? 1 : 0;
    });
    return n;
  }

  /// Calls f(const Peer&) for every slot that ever accepted a message, in id order.
  template <class F>
  void for_each_known_ever(F&& f) const {
    for (int k = 0; k < used_; ++k) {
      const Peer& p = slots_[index_[static_cast<std::size_t>(k)]];
      if (p.has_state || p.batch_arrived) f(p);
    }
  }

  /// The slot of id (any state), or nullptr.
  const Peer* peer(int id) const {
    const int k = find_c(id);
    return k >= 0 ? &slots_[index_[static_cast<std::size_t>(k)]] : nullptr;
  }

  int live_count() const {
    int n = 0;
    for (int k = 0; k < used_; ++k) n += slots_[index_[static_cast<std::size_t>(k)]].live ? 1 : 0;
    return n;
  }

  /// Counters: verdicts (index: wire::Verdict), forgettings (index: Forgotten), totals.
  std::uint64_t verdicts(wire::Verdict v) const { return verdicts_[static_cast<std::size_t>(v)]; }
  std::uint64_t forgotten(Forgotten f) const { return forgotten_[static_cast<std::size_t>(f)]; }
  std::uint64_t accepted() const { return accepted_; }
  std::uint64_t batches() const { return batches_; }
  std::uint64_t bad_batches() const { return bad_batches_; }
  std::uint64_t relay_duplicates() const { return relay_duplicates_; }
  std::uint64_t batch_arrived_other() const { return batch_arrived_other_; }
  std::uint64_t takeovers() const { return takeovers_; }
  /// Forgettings so far (all of them counted; the last kForgetLog kept).
  std::uint64_t forget_events() const { return forget_n_; }
  /// The i-th of the kept forgettings, oldest first (0 <= i < min(forget_events(), kForgetLog)).
  const ForgetEvent& forget_event(int i) const {
    const int kept = forget_n_ < static_cast<std::uint64_t>(kForgetLog) ? forget_head_ : kForgetLog;
    const int slot = (forget_head_ - kept + i + 2 * kForgetLog) % kForgetLog;
    return forget_log_[static_cast<std::size_t>(slot)];
  }
  /// Count a verdict decided elsewhere (e.g. a key naming no robot: kMalformed).
  wire::Verdict count(wire::Verdict v) {
    if (v != wire::Verdict::kAccepted) ++verdicts_[static_cast<std::size_t>(v)];
    last_ = v;
    return v;
  }
  /// The verdict of the last message offered or accepted (kAccepted included).
  wire::Verdict last_verdict() const { return last_; }

 private:
  void forget_peer(Peer& p, Forgotten why, double now) {
    p.live = false;
    ++forgotten_[static_cast<std::size_t>(why)];
    ForgetEvent& e = forget_log_[static_cast<std::size_t>(forget_head_)];
    e.t = now;
    e.id = p.id;
    e.why = why;
    forget_head_ = (forget_head_ + 1) % kForgetLog;
    ++forget_n_;
  }

  int find_c(int id) const {
    int lo = 0, hi = used_ - 1;
    while (lo <= hi) {
      const int mid = (lo + hi) / 2;
      const int v = slots_[index_[static_cast<std::size_t>(mid)]].id;
      if (v == id) return mid;
      if (v < id) lo = mid + 1;
      else hi = mid - 1;
    }
    return -1;
  }
  int find(std::uint16_t id) const { return find_c(id); }
  Peer* get_slot(int id) {
    const int k = find_c(id);
    return k >= 0 ? &slots_[index_[static_cast<std::size_t>(k)]] : nullptr;
  }

  // A slot for a new id: a free one, else the one forgotten longest ago (never a live peer).
  Peer* insert(std::uint16_t id) {
    std::uint16_t s;
    if (used_ < limit_) {
      s = static_cast<std::uint16_t>(used_);
    } else {
      int best = -1;
      for (int k = 0; k < used_; ++k) {
        const Peer& p = slots_[index_[static_cast<std::size_t>(k)]];
        if (p.live) continue;
        if (best < 0 || p.received < slots_[index_[static_cast<std::size_t>(best)]].received)
          best = k;
      }
      if (best < 0) return nullptr;
      s = index_[static_cast<std::size_t>(best)];
      for (int k = best; k + 1 < used_; ++k)
        index_[static_cast<std::size_t>(k)] = index_[static_cast<std::size_t>(k + 1)];
      --used_;
    }
    int pos = used_;  // keep index_ sorted by id
    while (pos > 0 && slots_[index_[static_cast<std::size_t>(pos - 1)]].id > id) {
      index_[static_cast<std::size_t>(pos)] = index_[static_cast<std::size_t>(pos - 1)];
      --pos;
    }
    index_[static_cast<std::size_t>(pos)] = s;
    ++used_;
    slots_[s] = Peer();
    slots_[s].id = id;
    return &slots_[s];
  }

  void clear() {
    for (Peer& p : slots_) p = Peer();
    index_.fill(0);
    used_ = 0;
    call_ = 0;
    verdicts_.fill(0);
    forgotten_.fill(0);
    accepted_ = batches_ = bad_batches_ = relay_duplicates_ = 0;
    batch_arrived_other_ = takeovers_ = 0;
    for (ForgetEvent& e : forget_log_) e = ForgetEvent();
    forget_n_ = 0;
    forget_head_ = 0;
    last_ = wire::Verdict::kAccepted;
  }

  std::array<Peer, static_cast<std::size_t>(Capacity)> slots_{};
  std::array<std::uint16_t, static_cast<std::size_t>(Capacity)> index_{};  // slots by id
  int used_ = 0;
  int self_id_ = 0;
  double silent_ = 1.0;
  std::uint32_t call_ = 0;
  std::array<std::uint64_t, static_cast<std::size_t>(wire::Verdict::kCount)> verdicts_{};
  std::array<std::uint64_t, static_cast<std::size_t>(Forgotten::kCount)> forgotten_{};
  std::uint64_t accepted_ = 0, batches_ = 0, bad_batches_ = 0, relay_duplicates_ = 0;
  std::uint64_t batch_arrived_other_ = 0, takeovers_ = 0;
  std::array<ForgetEvent, static_cast<std::size_t>(kForgetLog)> forget_log_{};
  std::uint64_t forget_n_ = 0;
  int forget_head_ = 0;  // next slot of forget_log_
  int max_id_ = 65535;
  int limit_ = Capacity;  // slots in use at most (max_peers)
  wire::Verdict last_ = wire::Verdict::kAccepted;
};

}  // namespace ringleader
