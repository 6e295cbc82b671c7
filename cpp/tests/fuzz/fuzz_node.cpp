// Fuzz target: one robot node, cpp/include/ringleader/node.hpp (docs/fuzzing.md): whatever its
// peers send and whenever, the force it applies stays finite and within max_force, its state and
// leader copy stay finite, and the message it says decodes.
//
// The input is a script (fuzz_check.hpp's Script; tests/fuzz/make_corpus.py writes seeds):
//   header: id u8 (mod 8, + 1); flags u8 (bit 0 has_leader, 1 joining, 2 leader fixed, 3 tight
//           plausibility bounds, 4 robot 2 is an own-force robot, 5 float, 6 max_id 8,
//           7 own-force mode); max_force u8 (0.25 + 0.25 x b); consensus u8 (b / 255);
//           leader kp u8 (0.1 x b); leader force fx, fy i8 (0.05 x b); period u8 (0.01 s x
//           (b mod 4 + 1), sub-step 5 ms); start x, y i8 (0.25 x b); obstacles u8 (mod 3), each
//           centre x, y i8 (0.25 x b), half sizes u8, u8 (0.05 x (b + 1))
//   then ops, opcode u8 mod 10, the receiver's clock `now` moved by op 6 and by ticks:
//     0 receive        a message (read_msg, stamped near now) on key u8 (< 128: its own id;
//                      else b mod 10 - 1)
//     1 receive raw    key u8 as above, n u8, n payload bytes
//     2 batch          count u8 (mod 8), then count x (sender u8 mod 10, message)
//     3 batch raw      n u16, n bytes
//     4 begin_batches  5 presence id u8 (mod 9), alive u8 (bit 0)
//     6 advance        now += 0.01 s x u8
//     7 tick           periods u8 (now += period x (b mod 4); 0: the same time again),
//                      advance u8 (bit 0), wall f64 (any bits)
//     8 command        u8 mod 4: frozen, unfrozen, leave, stand still
//     9 reset
// Peer ids are 0..8 on a 4-peer node (full tables, refusals, evictions). After every tick: the
// force is finite and |f| <= max_force, state and leader copy finite (and inside the workspace at
// the tick a joining robot adopts one), no kNonFiniteOutput, the
// message out decodes under the node's id with seq one more than the last, stamp now, status
// valid; the table holds at most 4 live peers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "ringleader/node.hpp"
#include "ringleader/wire.hpp"

// -DRL_FUZZ_TRACE: print each verdict and tick to stderr (to read what a saved input does).
#ifdef RL_FUZZ_TRACE
#define TRACE(...) std::fprintf(stderr, __VA_ARGS__)
#else
#define TRACE(...) ((void)0)
#endif

namespace {

namespace wire = ringleader::wire;
using rl_fuzz::Script;
using wire::StateMsg;
using wire::Verdict;
constexpr int kPeers = 4;
constexpr int kObstacles = 2;

int key_from(std::uint8_t k, int id) { return k < 128 ? id : k % 10 - 1; }

template <class S>
bool finite(const ringleader::Vec2<S>& v) {
  return std::isfinite(static_cast<double>(v.x())) && std::isfinite(static_cast<double>(v.y()));
}

template <class S>
void run(Script& s, int id, std::uint8_t flags) {
  using NodeT = ringleader::Node<S, kPeers, kObstacles, 32>;
  ringleader::NodeParams<S> p;
  p.id = id;
  p.incarnation = 3;
  p.controller.formation.alpha = S(2);
  p.controller.formation.kr = S(1);
  p.controller.ks = S(1);
  p.controller.q = S(1);
  p.controller.max_force = S(0.25 + 0.25 * s.u8());
  p.model = ringleader::BodyModel<S>{S(1), S(1), S(1)};
  p.has_leader = (flags & 1) != 0;
  p.leader.fixed = (flags & 4) != 0;
  p.consensus = s.u8() / 255.0;
  p.leader.kp = S(0.1 * s.u8());
  p.leader.program.fx = ringleader::Program<S>::constant(S(0.05 * s.i8()));
  p.leader.program.fy = ringleader::Program<S>::constant(S(0.05 * s.i8()));
  if (flags & 128) {
    p.controller.mode = ringleader::DesiredMode::kOwnForce;
    p.controller.own_force.fx = ringleader::Program<S>::constant(S(1e3));  // saturated
  }
  p.dt = S(0.005);
  p.period = 0.01 * (s.u8() % 4 + 1);
  p.silent_timeout = 0.5;
  if (flags & 8) {
    p.bounds.extent = 20;
    p.bounds.max_speed = 5;
    p.bounds.max_charge = 5;
    p.bounds.stamp_tolerance = 0.1;
    p.bounds.leader_tolerance = 1.0;
  }
  if (flags & 16) {
    p.outside[0] = 2;
    p.n_outside = 1;
  }
  if (flags & 64) p.max_id = 8;
  NodeT node;
  FUZZ_CHECK(node.configure(p) == ringleader::kOk);
  const double max_force = static_cast<double>(p.controller.max_force);

  ringleader::BodyState<S> self;
  self.p = ringleader::Vec2<S>(S(0.25 * s.i8()), S(0.25 * s.i8()));
  const int n_obs = s.u8() % 3;
  ringleader::Obstacle<S> obs[2];
  for (int i = 0; i < n_obs; ++i) {
    const ringleader::Vec2<S> c(S(0.25 * s.i8()), S(0.25 * s.i8()));
    const ringleader::Vec2<S> h(S(0.05 * (s.u8() + 1)), S(0.05 * (s.u8() + 1)));
    obs[i] = ringleader::Obstacle<S>::from_rectangle(c, h);
  }
  FUZZ_CHECK(node.set_obstacles(obs, n_obs) == ringleader::kOk);
  node.start(self, ringleader::BodyState<S>{}, (flags & 2) != 0);

  double now = 0.0;
  std::uint32_t last_seq = 0;
  unsigned char buf[wire::kBatchHeader + 8 * wire::kBatchRecord + 256];
  unsigned char out[wire::kMaxStateSize];
  for (int step = 0; step < 2048 && !s.done(); ++step) {
    switch (s.u8() % 10) {
      case 0: {
        const StateMsg m = rl_fuzz::read_msg(s, now);
        const int key = key_from(s.u8(), m.id);
        wire::encode(m, buf);
        const Verdict v = node.receive(buf, wire::kStateSize, key, now);
        TRACE("t=%.2f receive id=%d seq=%u: %s\n", now, m.id, m.seq, wire::reject_name(v));
        (void)v;
        break;
      }
      case 1: {
        const int key = key_from(s.u8(), -1);
        const std::size_t n = s.bytes(buf, s.u8());
        const Verdict v = node.receive(buf, n, key, now);
        TRACE("t=%.2f receive raw n=%zu: %s\n", now, n, wire::reject_name(v));
        (void)v;
        break;
      }
      case 2: {
        const int count = s.u8() % 8;
        buf[0] = 'R';
        buf[1] = 'B';
        buf[2] = 1;
        buf[3] = 0;
        wire::detail::put16(buf + 4, static_cast<std::uint16_t>(count));
        std::size_t n = wire::kBatchHeader;
        for (int i = 0; i < count; ++i) {
          wire::detail::put16(buf + n, static_cast<std::uint16_t>(s.u8() % 10));
          wire::encode(rl_fuzz::read_msg(s, now), buf + n + 2);
          n += wire::kBatchRecord;
        }
        FUZZ_CHECK(node.receive_batch(buf, n, now) == count);
        break;
      }
      case 3: {
        const std::size_t n = s.bytes(buf, s.u16() % sizeof buf);
        FUZZ_CHECK(node.receive_batch(buf, n, now) == wire::batch_count(buf, n));
        break;
      }
      case 4:
        node.begin_batches();
        break;
      case 5: {
        const int pid = s.u8() % 9;
        node.presence(pid, (s.u8() & 1) != 0, now);
        break;
      }
      case 6:
        now += 0.01 * s.u8();
        break;
      case 7: {
        now += p.period * (s.u8() % 4);
        const bool advance = (s.u8() & 1) != 0;
        const double wall = s.f64();
        const std::uint64_t ticks = node.stats().ticks;
        const bool awaiting = node.awaiting_leader();
        const ringleader::Status st = node.tick(now, advance, wall, out);
        TRACE("t=%.2f tick: flags 0x%x, live %d, |f| %g, p (%g, %g), leader (%g, %g)\n", now,
              static_cast<unsigned>(st), node.table().live_count(),
              static_cast<double>(node.force().norm()), static_cast<double>(node.state().p.x()),
              static_cast<double>(node.state().p.y()), static_cast<double>(node.leader().p.x()),
              static_cast<double>(node.leader().p.y()));
        FUZZ_CHECK((st & ringleader::kNonFiniteOutput) == 0);
        FUZZ_CHECK(node.stats().ticks == ticks + 1);
        const auto& f = node.force();
        FUZZ_CHECK(finite(f));
        FUZZ_CHECK(static_cast<double>(f.norm()) <= max_force * (1.0 + 1e-5));
        FUZZ_CHECK(finite(node.state().p) && finite(node.state().v));
        FUZZ_CHECK(finite(node.leader().p) && finite(node.leader().v));
        StateMsg m;
        FUZZ_CHECK(wire::decode(out, node.message_size(), id, m) == Verdict::kAccepted);
        FUZZ_CHECK(m.id == id && m.incarnation == p.incarnation);
        FUZZ_CHECK(m.seq == last_seq + 1);
        FUZZ_CHECK(m.t == now);
        FUZZ_CHECK(m.wall == (std::isfinite(wall) ? wall : 0.0));
        last_seq = m.seq;
        if (awaiting && !node.awaiting_leader()) {
          // It has just adopted the peers' copy (or kept its own): the copy it says, as of
          // before this tick's integration, is inside the workspace.
          const ringleader::PlausibilityBounds& b = p.bounds;
          FUZZ_CHECK(std::fabs(m.lx - b.cx) <= b.extent && std::fabs(m.ly - b.cy) <= b.extent);
        }
        FUZZ_CHECK(node.table().live_count() <= kPeers);
        break;
      }
      case 8:
        switch (s.u8() % 4) {
          case 0: node.set_frozen(true); break;
          case 1: node.set_frozen(false); break;
          case 2: node.leave(); break;
          default: node.stand_still(); break;
        }
        break;
      default:
        node.reset();
        last_seq = 0;
        FUZZ_CHECK(node.table().live_count() == 0 && node.seq() == 0);
        break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Script s(data, size);
  const int id = s.u8() % 8 + 1;
  const std::uint8_t flags = s.u8();
  if (flags & 32) run<float>(s, id, flags);
  else run<double>(s, id, flags);
  return 0;
}
