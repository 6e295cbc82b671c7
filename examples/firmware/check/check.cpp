// Host reference for the firmware example: runs examples/firmware/scenario.h in double precision
// with ringleader::Onboard<double>, and the swarm of examples/firmware/swarm.h with
// ringleader::Node<double> (the C++ core, no C layer), and compares a run's output (the firmware
// under QEMU, or the host build of the same C program) with them.
//
//   fw_check OUTPUT.txt     compare; exit 0 if every force is within 1e-4 relative, every swarm
//                           snapshot within 1e-4 absolute, the statistics equal and the polygon
//                           formed
//   fw_check --reference    print the double runs in the firmware's format (as decimals)
//
// The firmware prints, per control step k, "F k fx fy status" with fx, fy the float's bits in
// hex (exact), then "P x y vx vy" (the state after the last step); then the swarm's lines
// (examples/firmware/run_swarm.h: "S k i x y vx vy lx ly", "H v v v v", "N i counts... flags"),
// "STACK bytes", "DONE steps". The drivers below must do what examples/firmware/run_scenario.c
// and run_swarm.c do.
#include <algorithm>
#include <array>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#define SCN_LIT(x) x
#include "../scenario.h"
#include "../swarm.h"
#include "ringleader/node.hpp"
#include "ringleader/onboard.hpp"

namespace {

using S = double;
using Robot = ringleader::Onboard<S, 16, 4>;
using V = ringleader::Vec2<S>;

struct Step {
  S fx{0}, fy{0};
  std::uint32_t status{0};
};
struct Run {
  std::array<Step, SCN_STEPS> steps{};
  S x{0}, y{0}, vx{0}, vy{0};
  int inside{0};
  int found{0};
};

void reference(Run& out) {
  static Robot robot;  // ~3 KiB: keep it off the stack
  ringleader::ControllerParams<S> cp;
  cp.formation.alpha = SCN_ALPHA;
  cp.formation.kr = SCN_KR;
  cp.ks = SCN_KS;
  cp.q = SCN_Q;
  cp.max_force = SCN_MAX_FORCE;
  cp.avoidance.ra = SCN_RA;
  cp.avoidance.tau = SCN_TAU;
  ringleader::BodyModel<S> model;
  ringleader::LeaderParams<S> lp;
  lp.program.fx = ringleader::Program<S>::constant(SCN_LEADER_FX);
  lp.program.fy = ringleader::Program<S>::constant(SCN_LEADER_FY);
  lp.kp = SCN_KP;
  if (robot.configure(cp, model, lp, true, SCN_DT) != ringleader::kOk) std::abort();
  const S obs[SCN_N_OBSTACLES][4] = SCN_OBSTACLES;
  ringleader::Obstacle<S> o[SCN_N_OBSTACLES];
  for (int j = 0; j < SCN_N_OBSTACLES; ++j)
    o[j].set(V(obs[j][0], obs[j][1]), V(obs[j][2], obs[j][3]));
  robot.set_obstacles(o, SCN_N_OBSTACLES);
  const S mates[SCN_N_MATES][2] = SCN_MATE_OFFSETS;
  const V vel(SCN_VX, SCN_VY);
  for (int k = 0; k < SCN_STEPS; ++k) {
    const S t = static_cast<S>(k) * SCN_DT;
    if (k % SCN_TICK == 0) {  // network tick: the leader's state and the team-mates'
      const V lp = V(SCN_LEADER_X, SCN_LEADER_Y) + vel * t;
      robot.set_leader({lp, vel});
      ringleader::Neighbour<S> nb[SCN_N_MATES];
      for (int i = 0; i < SCN_N_MATES; ++i) {
        nb[i].p = lp + V(mates[i][0], mates[i][1]);
        nb[i].q = SCN_Q;
      }
      robot.set_neighbours(nb, nullptr, nullptr, SCN_N_MATES);
    }
    robot.set_state({V(SCN_ROBOT_X, SCN_ROBOT_Y) + vel * t, vel});  // the replayed measurement
    const std::uint32_t st = robot.advance(1, t);
    const V& f = robot.controller().force();
    out.steps[static_cast<std::size_t>(k)] = {f.x(), f.y(), st};
    if (robot.controller().inside_active_region()) ++out.inside;
  }
  out.x = robot.state().p.x();
  out.y = robot.state().p.y();
  out.vx = robot.state().v.x();
  out.vy = robot.state().v.y();
}

// --- the swarm (swarm.h, run_swarm.c) ------------------------------------------------------------

// The firmware preset's capacities (RL_MAX_NEIGHBOURS, RL_MAX_OBSTACLES, RL_NODE_HISTORY).
using NodeD = ringleader::Node<S, 16, 4, 64>;
constexpr int kSnaps = SW_TICKS / SW_EVERY;
constexpr int kVerdicts = static_cast<int>(ringleader::wire::Verdict::kCount);
constexpr int kStatFields = 1 + 1 + (kVerdicts - 1) + 3;  // ticks accepted r1..r12 out upd live

struct Swarm {
  std::array<std::array<std::array<double, 6>, SW_N>, kSnaps> snap{};  // x y vx vy lx ly
  std::array<std::array<bool, SW_N>, kSnaps> seen{};
  std::array<long, 4> hostile{{-1, -1, -1, -1}};
  std::array<std::array<unsigned long long, kStatFields>, SW_N> stats{};
  std::array<std::uint32_t, SW_N> flags{};
  std::array<bool, SW_N> have_stats{};
  double least = -1;  // the least distance between two controlled points after any tick
};

// unicycle: the variant of swarm.h's end (unicycles with the safety filter, saying v2).
void swarm_reference(Swarm& out, bool unicycle) {
  static NodeD nodes[SW_N];  // ~15 KiB each: off the stack
  static unsigned char bus[SW_N][ringleader::wire::kStateSizeV2];
  const S start[SW_N][2] = SW_START;
  const S heading[SW_N] = SW_U_HEADING;
  out.least = 1e300;
  const std::int32_t ops[SW_PROGRAM_LEN] = SW_PROGRAM_OPS;
  const S fx[SW_PROGRAM_LEN] = SW_PROGRAM_ARGS(SW_LEADER_FX);
  const S fy[SW_PROGRAM_LEN] = SW_PROGRAM_ARGS(SW_LEADER_FY);
  for (int i = 0; i < SW_N; ++i) {
    ringleader::NodeParams<S> p;
    p.controller.formation.alpha = SW_ALPHA;
    p.controller.formation.kr = SW_KR;
    p.controller.ks = SW_KS;
    p.controller.q = SW_Q;
    p.controller.max_force = SW_MAX_FORCE;
    if (!p.leader.program.fx.assign(ops, fx, SW_PROGRAM_LEN) ||
        !p.leader.program.fy.assign(ops, fy, SW_PROGRAM_LEN))
      std::abort();
    p.dt = SW_DT;
    p.id = i + 1;
    p.period = SW_PERIOD;
    p.silent_timeout = SW_SILENT_TIMEOUT;
    p.consensus = SW_CONSENSUS;
    p.max_id = SW_MAX_ID;
    p.bounds.extent = SW_EXTENT;
    p.bounds.max_speed = SW_MAX_SPEED;
    p.bounds.max_charge = SW_MAX_CHARGE;
    p.bounds.leader_tolerance = SW_LEADER_TOLERANCE;
    if (unicycle) {
      p.robot.model = ringleader::RobotModel::kUnicycle;
      p.robot.unicycle.lookahead = SW_U_LOOKAHEAD;
      p.robot.unicycle.max_speed = SW_U_MAX_SPEED;
      p.robot.unicycle.max_turn_rate = SW_U_MAX_TURN_RATE;
      p.robot.safety.min_separation = SW_U_MIN_SEPARATION;
      p.robot.safety.gain = SW_U_GAIN;
    }
    if (nodes[i].configure(p) != ringleader::kOk) std::abort();
    if (unicycle) nodes[i].start(V(start[i][0], start[i][1]), heading[i], {}, i == SW_N - 1);
    else nodes[i].start({V(start[i][0], start[i][1]), V::Zero()}, {}, i == SW_N - 1);
  }
  const std::size_t kB = nodes[0].message_size();
  for (int k = 0; k < SW_TICKS; ++k) {
    const double now = static_cast<double>(k) * SW_PERIOD;
    const int n = k < SW_JOIN_TICK ? SW_N - 1 : SW_N;
    for (int i = 0; i < n; ++i) nodes[i].tick(now, true, 0.0, bus[i]);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (j != i) nodes[j].receive(bus[i], kB, i + 1, now);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        out.least = std::min(out.least, (nodes[i].state().p - nodes[j].state().p).norm());
    if (k == SW_HOSTILE_TICK) {
      unsigned char bad[ringleader::wire::kStateSizeV2];
      const unsigned char big[8] = {0xea, 0x8c, 0xa0, 0x39, 0x59, 0x3e, 0x29, 0x46};  // 1e30
      out.hostile[0] = static_cast<long>(nodes[0].receive(bus[1], kB - 12, 2, now));
      out.hostile[1] = static_cast<long>(nodes[0].receive(bus[2], kB, 2, now));
      std::memcpy(bad, bus[1], kB);
      std::memcpy(bad + 72, big, sizeof big);
      out.hostile[2] = static_cast<long>(nodes[0].receive(bad, kB, 2, now));
      out.hostile[3] = static_cast<long>(nodes[0].receive(bus[1], kB, 2, now));
    }
    if ((k + 1) % SW_EVERY == 0) {
      const auto u = static_cast<std::size_t>((k + 1) / SW_EVERY - 1);
      for (int i = 0; i < SW_N; ++i) {
        const auto& s = nodes[i].state();
        const auto& l = nodes[i].leader();
        out.snap[u][static_cast<std::size_t>(i)] = {s.p.x(), s.p.y(), s.v.x(), s.v.y(), l.p.x(), l.p.y()};
        out.seen[u][static_cast<std::size_t>(i)] = true;
      }
    }
  }
  for (int i = 0; i < SW_N; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const auto& t = nodes[i].table();
    auto& st = out.stats[u];
    st[0] = nodes[i].stats().ticks;
    st[1] = t.accepted();
    for (int v = 1; v < kVerdicts; ++v)
      st[static_cast<std::size_t>(1 + v)] = t.verdicts(static_cast<ringleader::wire::Verdict>(v));
    st[static_cast<std::size_t>(kVerdicts + 1)] = nodes[i].stats().leader_outliers;
    st[static_cast<std::size_t>(kVerdicts + 2)] = nodes[i].stats().leader_updates;
    st[static_cast<std::size_t>(kVerdicts + 3)] = static_cast<unsigned long long>(t.live_count());
    out.flags[u] = nodes[i].stats().flags;
    out.have_stats[u] = true;
  }
}

// The radius of the regular SW_N-gon at rest about the leader, from eq. (5)-(6): the circle's
// pull ks (R^2 - alpha^2) R balances the others' push, sum_j kr q^2 / d_j^2 along the radius
// with d_j = 2 R sin(pi j / N), i.e. kr q^2 / (4 R^2) sum_j 1 / sin(pi j / N). Bisection.
double polygon_radius() {
  const double pi = std::acos(-1.0);
  double sum = 0.0;
  for (int j = 1; j < SW_N; ++j) sum += 1.0 / std::sin(pi * j / SW_N);
  const double push = SW_KR * SW_Q * SW_Q * sum / 4.0;
  double lo = SW_ALPHA, hi = 2.0 * SW_ALPHA;  // f(lo) < 0 < f(hi)
  for (int it = 0; it < 200; ++it) {
    const double r = 0.5 * (lo + hi);
    const double f = SW_KS * (r * r - SW_ALPHA * SW_ALPHA) * r - push / (r * r);
    (f < 0.0 ? lo : hi) = r;
  }
  return 0.5 * (lo + hi);
}

// The final positions (snapshot kSnaps - 1) about node 1's leader copy: the polygon's sides in
// angular order and the radii. Returns the number of failures (equal sides within 1 %, every
// radius within 1 % of polygon_radius()).
int check_polygon(const Swarm& sw, const char* what) {
  const auto& last = sw.snap[static_cast<std::size_t>(kSnaps - 1)];
  const double cx = last[0][4], cy = last[0][5];
  std::array<int, SW_N> order{};
  std::array<double, SW_N> ang{};
  for (int i = 0; i < SW_N; ++i) {
    order[static_cast<std::size_t>(i)] = i;
    ang[static_cast<std::size_t>(i)] = std::atan2(last[static_cast<std::size_t>(i)][1] - cy,
                                                  last[static_cast<std::size_t>(i)][0] - cx);
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return ang[static_cast<std::size_t>(a)] < ang[static_cast<std::size_t>(b)];
  });
  double lo = 1e300, hi = 0.0, rlo = 1e300, rhi = 0.0;
  for (int a = 0; a < SW_N; ++a) {
    const auto& p = last[static_cast<std::size_t>(order[static_cast<std::size_t>(a)])];
    const auto& q = last[static_cast<std::size_t>(order[static_cast<std::size_t>((a + 1) % SW_N)])];
    const double side = std::hypot(p[0] - q[0], p[1] - q[1]);
    const double r = std::hypot(p[0] - cx, p[1] - cy);
    lo = std::min(lo, side);
    hi = std::max(hi, side);
    rlo = std::min(rlo, r);
    rhi = std::max(rhi, r);
  }
  const double want = polygon_radius();
  const double spread = (hi - lo) / lo;
  const double rerr = std::max(std::fabs(rlo - want), std::fabs(rhi - want)) / want;
  std::printf("fw_check: swarm (%s): %d-gon, sides %.6f..%.6f (spread %.2g, limit 0.01), radii "
              "%.6f..%.6f, eq. (5)-(6) give %.6f (worst %.2g, limit 0.01)\n",
              what, SW_N, lo, hi, spread, rlo, rhi, want, rerr);
  return (spread <= 0.01 && rerr <= 0.01) ? 0 : 1;
}

// what: "" for the point masses, "unicycles" for the variant (and its separation check).
int compare_swarm(const Swarm& ref, const Swarm& got, const char* what) {
  const bool uni = what[0] != '\0';
  const double tol = 1e-4;  // absolute, nondimensional (positions, velocities, leader copies)
  int bad = 0, missing = 0;
  double worst = 0.0;
  int worst_k = -1, worst_i = -1, worst_c = -1;
  for (int k = 0; k < kSnaps; ++k)
    for (int i = 0; i < SW_N; ++i) {
      const auto u = static_cast<std::size_t>(k), w = static_cast<std::size_t>(i);
      if (!got.seen[u][w]) {
        ++missing;
        continue;
      }
      for (std::size_t c = 0; c < 6; ++c) {
        const double g = got.snap[u][w][c];
        const double e = std::isfinite(g) ? std::fabs(g - ref.snap[u][w][c]) : HUGE_VAL;
        if (e > worst) {
          worst = e;
          worst_k = (k + 1) * SW_EVERY - 1;
          worst_i = i;
          worst_c = static_cast<int>(c);
        }
      }
    }
  if (missing > 0) {
    ++bad;
    std::printf("swarm: %d snapshots missing\n", missing);
  }
  static const char* const names[6] = {"x", "y", "vx", "vy", "lx", "ly"};
  std::printf("fw_check: swarm%s%s: %d nodes, %d ticks, %d snapshots each; worst absolute "
              "difference %.3g (tick %d, node %d, %s), tolerance %g\n",
              uni ? " of " : "", what, SW_N, SW_TICKS, kSnaps, worst, worst_k, worst_i + 1,
              worst_c >= 0 ? names[worst_c] : "-", tol);
  if (!(worst <= tol)) ++bad;
  // The bad frames: each its own verdict, the same as the reference's.
  const long want[4] = {static_cast<long>(ringleader::wire::Verdict::kTruncated),
                        static_cast<long>(ringleader::wire::Verdict::kSpoofed),
                        static_cast<long>(ringleader::wire::Verdict::kImplausible),
                        static_cast<long>(ringleader::wire::Verdict::kReplayed)};
  for (int f = 0; f < 4; ++f) {
    const auto u = static_cast<std::size_t>(f);
    if (got.hostile[u] != want[f] || ref.hostile[u] != want[f]) {
      ++bad;
      std::printf("swarm: bad frame %d: verdict %ld (reference %ld), want %s\n", f, got.hostile[u],
                  ref.hostile[u], ringleader::wire::reject_name(static_cast<ringleader::wire::Verdict>(want[f])));
    }
  }
  // Statistics: equal, node by node.
  for (int i = 0; i < SW_N; ++i) {
    const auto w = static_cast<std::size_t>(i);
    if (!got.have_stats[w] || got.stats[w] != ref.stats[w] || got.flags[w] != ref.flags[w]) {
      ++bad;
      std::printf("swarm: node %d statistics differ from the reference:", i + 1);
      for (std::size_t c = 0; c < static_cast<std::size_t>(kStatFields); ++c)
        std::printf(" %llu/%llu", got.stats[w][c], ref.stats[w][c]);
      std::printf(" flags %" PRIx32 "/%" PRIx32 "\n", got.flags[w], ref.flags[w]);
    }
  }
  std::printf("fw_check: swarm: node 1 rejected %llu truncated, %llu spoofed, %llu implausible, "
              "%llu replayed; accepted %llu; statistics of all nodes %s\n",
              got.stats[0][2], got.stats[0][6], got.stats[0][1 + 11], got.stats[0][7],
              got.stats[0][1], bad == 0 ? "equal to the reference" : "checked");
  bad += check_polygon(ref, uni ? "unicycles, reference" : "reference");
  bad += check_polygon(got, uni ? "unicycles, run" : "run");
  if (uni) {  // the safety filter's separation (sampled once a tick; peers a tick old: 2 %)
    const double d = SW_U_MIN_SEPARATION;
    std::printf("fw_check: swarm of unicycles: least look-ahead distance %.6f (reference %.6f), "
                "min_separation %g (limit %g)\n", got.least, ref.least, d, d * (1 - 2e-2));
    if (!(got.least >= d * (1 - 2e-2)) || !(ref.least >= d * (1 - 2e-2))) ++bad;
    int filtered = 0;  // nodes whose filter changed their command at some tick
    for (int i = 0; i < SW_N; ++i)
      if ((got.flags[static_cast<std::size_t>(i)] & ringleader::kSafetyActive) != 0) ++filtered;
    std::printf("fw_check: swarm of unicycles: the safety filter bound in %d of %d nodes\n",
                filtered, SW_N);
    if (filtered == 0) ++bad;  // the variant must exercise the filter
  }
  return bad;
}

float from_hex(const char* s) {
  const std::uint32_t u = static_cast<std::uint32_t>(std::strtoul(s, nullptr, 16));
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

// One line of a swarm's output (run_swarm.h: S, H, N, D) into sw; false if it is none of them.
bool parse_swarm(const char* line, Swarm& sw) {
  int k;
  char a[32], b[32], c[32], d[32];
  if (line[0] == 'S' && line[1] == ' ') {
    int i;
    char e[32], f[32];
    if (std::sscanf(line, "S %d %d %31s %31s %31s %31s %31s %31s", &k, &i, a, b, c, d, e, f) == 8 &&
        (k + 1) % SW_EVERY == 0 && k < SW_TICKS && i >= 0 && i < SW_N) {
      const auto u = static_cast<std::size_t>((k + 1) / SW_EVERY - 1);
      const auto w = static_cast<std::size_t>(i);
      const char* const fields[6] = {a, b, c, d, e, f};
      for (std::size_t q = 0; q < 6; ++q) sw.snap[u][w][q] = from_hex(fields[q]);
      sw.seen[u][w] = true;
    }
    return true;
  }
  if (line[0] == 'H' && line[1] == ' ') {
    long h[4];
    if (std::sscanf(line, "H %ld %ld %ld %ld", &h[0], &h[1], &h[2], &h[3]) == 4)
      for (std::size_t q = 0; q < 4; ++q) sw.hostile[q] = h[q];
    return true;
  }
  if (line[0] == 'N' && line[1] == ' ') {  // N i ticks accepted r1..r12 outliers updates live flags
    const char* p = line + 2;
    char* end = nullptr;
    const long i = std::strtol(p, &end, 10);
    if (end != p && i >= 0 && i < SW_N) {
      const auto w = static_cast<std::size_t>(i);
      bool ok = true;
      for (std::size_t q = 0; q < static_cast<std::size_t>(kStatFields) && ok; ++q) {
        p = end;
        sw.stats[w][q] = std::strtoull(p, &end, 10);
        ok = end != p;
      }
      p = end;
      sw.flags[w] = static_cast<std::uint32_t>(std::strtoul(p, &end, 16));
      sw.have_stats[w] = ok && end != p;
    }
    return true;
  }
  if (line[0] == 'D' && line[1] == ' ') {
    if (std::sscanf(line, "D %31s", a) == 1) sw.least = from_hex(a);
    return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  static Run ref;
  reference(ref);
  static Swarm swarm_ref, swarm_ref_u;
  swarm_reference(swarm_ref, false);
  swarm_reference(swarm_ref_u, true);
  if (argc == 2 && std::strcmp(argv[1], "--reference") == 0) {
    for (int k = 0; k < SCN_STEPS; ++k) {
      const Step& s = ref.steps[static_cast<std::size_t>(k)];
      std::printf("F %d %.9g %.9g %" PRIx32 "\n", k, s.fx, s.fy, s.status);
    }
    std::printf("P %.9g %.9g %.9g %.9g\ninside %d steps\n", ref.x, ref.y, ref.vx, ref.vy, ref.inside);
    for (int k = 0; k < kSnaps; ++k)
      for (int i = 0; i < SW_N; ++i) {
        const auto& v = swarm_ref.snap[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
        std::printf("S %d %d %.9g %.9g %.9g %.9g %.9g %.9g\n", (k + 1) * SW_EVERY - 1, i, v[0], v[1],
                    v[2], v[3], v[4], v[5]);
      }
    std::printf("H %ld %ld %ld %ld\n", swarm_ref.hostile[0], swarm_ref.hostile[1],
                swarm_ref.hostile[2], swarm_ref.hostile[3]);
    for (int i = 0; i < SW_N; ++i) {
      std::printf("N %d", i);
      for (unsigned long long c : swarm_ref.stats[static_cast<std::size_t>(i)]) std::printf(" %llu", c);
      std::printf(" %08" PRIx32 "\n", swarm_ref.flags[static_cast<std::size_t>(i)]);
    }
    for (int k = 0; k < kSnaps; ++k)
      for (int i = 0; i < SW_N; ++i) {
        const auto& v = swarm_ref_u.snap[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
        std::printf("U S %d %d %.9g %.9g %.9g %.9g %.9g %.9g\n", (k + 1) * SW_EVERY - 1, i, v[0],
                    v[1], v[2], v[3], v[4], v[5]);
      }
    std::printf("U D %.9g\n", swarm_ref_u.least);
    return check_polygon(swarm_ref, "reference") + check_polygon(swarm_ref_u, "unicycles");
  }
  if (argc != 2) {
    std::fprintf(stderr, "usage: fw_check OUTPUT.txt | --reference\n");
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "r");
  if (!in) {
    std::fprintf(stderr, "fw_check: cannot open %s\n", argv[1]);
    return 2;
  }
  const double tol = 1e-4;
  static Run got;
  static Swarm swarm_got, swarm_got_u;
  std::array<bool, SCN_STEPS> seen{};
  char line[256];
  int done = -1, stack = -1, status_mismatch = 0, bad = 0, have_p = 0;
  double worst = 0.0;
  int worst_k = -1;
  while (std::fgets(line, sizeof line, in)) {
    int k;
    char a[32], b[32], c[32], d[32];
    if (std::sscanf(line, "F %d %31s %31s %31s", &k, a, b, c) == 4) {
      if (k < 0 || k >= SCN_STEPS) continue;
      const auto u = static_cast<std::size_t>(k);
      got.steps[u] = {from_hex(a), from_hex(b), static_cast<std::uint32_t>(std::strtoul(c, nullptr, 16))};
      seen[u] = true;
    } else if (std::sscanf(line, "P %31s %31s %31s %31s", a, b, c, d) == 4) {
      got.x = from_hex(a);
      got.y = from_hex(b);
      got.vx = from_hex(c);
      got.vy = from_hex(d);
      have_p = 1;
    } else if (line[0] == 'U' && line[1] == ' ') {
      parse_swarm(line + 2, swarm_got_u);
    } else if (parse_swarm(line, swarm_got)) {
      continue;
    } else if (std::sscanf(line, "STACK %d", &k) == 1) {
      stack = k;
    } else if (std::sscanf(line, "DONE %d", &k) == 1) {
      done = k;
    }
  }
  std::fclose(in);
  for (int k = 0; k < SCN_STEPS; ++k) {
    const auto u = static_cast<std::size_t>(k);
    if (!seen[u]) {
      ++bad;
      if (bad < 5) std::printf("step %d: missing\n", k);
      continue;
    }
    const Step& r = ref.steps[u];
    const Step& g = got.steps[u];
    const double err = std::hypot(g.fx - r.fx, g.fy - r.fy);
    const double scale = std::hypot(r.fx, r.fy);
    const double rel = err / (scale > 1e-3 ? scale : 1e-3);
    if (rel > worst) {
      worst = rel;
      worst_k = k;
    }
    if (!(rel <= tol)) {
      ++bad;
      if (bad < 5)
        std::printf("step %d: force (%.9g, %.9g), reference (%.9g, %.9g): rel %.3g > %g\n", k, g.fx,
                    g.fy, r.fx, r.fy, rel, tol);
    }
    if (g.status != r.status) ++status_mismatch;
  }
  const double pos_err = std::hypot(got.x - ref.x, got.y - ref.y) / std::hypot(ref.x, ref.y);
  if (!have_p || !(pos_err <= tol)) {
    ++bad;
    std::printf("final position (%.9g, %.9g), reference (%.9g, %.9g)\n", got.x, got.y, ref.x, ref.y);
  }
  if (done != SCN_STEPS) {
    ++bad;
    std::printf("DONE line missing or wrong (%d)\n", done);
  }
  std::printf("fw_check: %d steps, worst relative force error %.3g (step %d), tolerance %g\n",
              SCN_STEPS, worst, worst_k, tol);
  std::printf("fw_check: final position relative error %.3g; status flags differ in %d steps; "
              "inside an active region %d steps (reference)\n",
              pos_err, status_mismatch, ref.inside);
  if (stack >= 0) std::printf("fw_check: stack of one control step (measured by the run): %d bytes\n", stack);
  if (status_mismatch > 0) ++bad;
  bad += compare_swarm(swarm_ref, swarm_got, "");
  bad += compare_swarm(swarm_ref_u, swarm_got_u, "unicycles");
  std::printf("fw_check: %s\n", bad == 0 ? "OK" : "FAILED");
  return bad == 0 ? 0 : 1;
}
