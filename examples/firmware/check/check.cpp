// Host reference for the firmware example: runs examples/firmware/scenario.h in double precision
// with ringleader::Onboard<double> (the C++ core, no C layer) and compares a run's output (the
// firmware under QEMU, or the host build of the same C program) with it.
//
//   fw_check OUTPUT.txt     compare; exit 0 if every force is within 1e-4 relative
//   fw_check --reference    print the double run in the firmware's format (as decimals)
//
// The firmware prints, per control step k, "F k fx fy status" with fx, fy the float's bits in
// hex (exact), then "P x y vx vy" (the state after the last step), "STACK bytes" and "DONE steps".
// The driver below must do what examples/firmware/run_scenario.c does.
#include <array>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#define SCN_LIT(x) x
#include "../scenario.h"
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

float from_hex(const char* s) {
  const std::uint32_t u = static_cast<std::uint32_t>(std::strtoul(s, nullptr, 16));
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  static Run ref;
  reference(ref);
  if (argc == 2 && std::strcmp(argv[1], "--reference") == 0) {
    for (int k = 0; k < SCN_STEPS; ++k) {
      const Step& s = ref.steps[static_cast<std::size_t>(k)];
      std::printf("F %d %.9g %.9g %" PRIx32 "\n", k, s.fx, s.fy, s.status);
    }
    std::printf("P %.9g %.9g %.9g %.9g\ninside %d steps\n", ref.x, ref.y, ref.vx, ref.vy, ref.inside);
    return 0;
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
  std::printf("fw_check: %s\n", bad == 0 ? "OK" : "FAILED");
  return bad == 0 ? 0 : 1;
}
