// No heap anywhere in the control step, in the embedded profile (float, the profile's
// capacities, no exceptions, no RTTI): Onboard<float>::advance, Controller<float>::update and the
// C API's rl_robot_set_neighbours / rl_robot_step / rl_robot_force, each run thousands of times
// with the heap watched two ways:
//   - Eigen's runtime no-malloc check (EIGEN_RUNTIME_NO_MALLOC, set_is_malloc_allowed(false));
//   - alloc_guard.hpp: a count of every malloc, calloc, realloc, aligned allocation and
//     operator new, so the standard containers are caught too (probed first).
// The C API is also checked to translate only: its forces equal Onboard<float>'s bit for bit.
#define EIGEN_RUNTIME_NO_MALLOC
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

// Eigen's guard is an eigen_assert, compiled out under NDEBUG: count it instead.
static int g_eigen_violations = 0;
#define eigen_assert(x)             \
  do {                              \
    if (!(x)) ++g_eigen_violations; \
  } while (0)

#include <Eigen/Core>

#include "alloc_guard.hpp"
#include "ringleader/c/ringleader.h"
#include "ringleader/onboard.hpp"

namespace {

int g_checks = 0, g_failures = 0;
void check(bool ok, const char* what, int line) {
  ++g_checks;
  if (!ok) {
    ++g_failures;
    std::printf("test_embedded_no_alloc.cpp:%d: CHECK failed: %s\n", line, what);
  }
}
#define CHECK(c) check((c), #c, __LINE__)

using V = ringleader::Vec2<float>;

void probes() {
  // The guard sees each way in to the heap (so "unchanged" below means something).
  long a = rl_alloc::allocations();
  void* volatile m = std::malloc(24);
  CHECK(rl_alloc::allocations() == a + 1);
#if RL_ALLOC_GUARD_CATCHES_MALLOC
  void* volatile c = std::calloc(3, 8);
  CHECK(rl_alloc::allocations() == a + 2);
  void* volatile r = std::realloc(m, 48);
  CHECK(rl_alloc::allocations() == a + 3);
  m = r;
  std::free(c);
#endif
  std::free(m);
  a = rl_alloc::allocations();
  int* volatile p = new int(3);
  CHECK(rl_alloc::allocations() > a);
  delete p;
  a = rl_alloc::allocations();
  {
    std::vector<int> v(16, 1);
    v.push_back(2);
    CHECK(rl_alloc::allocations() > a);
  }
  a = rl_alloc::allocations();
  {
    std::string s(100, 'x');
    CHECK(rl_alloc::allocations() > a && s.size() == 100);
  }
  Eigen::internal::set_is_malloc_allowed(false);
  const int v0 = g_eigen_violations;
  {
    Eigen::Matrix<float, Eigen::Dynamic, 1> dyn(8);  // must trip Eigen's guard
    dyn.setZero();
  }
  CHECK(g_eigen_violations > v0);
  Eigen::internal::set_is_malloc_allowed(true);
}

void set_up_c(rl_robot& robot, const int32_t* ops, const float* args, int n) {
  rl_params p;
  rl_params_default(&p);
  p.max_force = 20.0f;
  p.dt = 0.01f;
  p.leader_kp = 10.0f;
  p.leader_fx.ops = ops;
  p.leader_fx.args = args;
  p.leader_fx.size = n;
  p.leader_fy.ops = ops;
  p.leader_fy.args = args;
  p.leader_fy.size = n;
  CHECK(rl_robot_init(&robot, &p) == RL_OK);
}

}  // namespace

int main() {
  probes();
  // The leader's programme: 8 + sin(t) on both axes (exercises the expression machine).
  const int32_t ops[4] = {0, 1, 8, 2};
  const float args[4] = {8.0f, 4.0f, 0.0f, 0.0f};
  static rl_robot c_robot;
  set_up_c(c_robot, ops, args, 4);
  static ringleader::Onboard<float> robot;  // the profile's capacities (16, 4)
  {
    ringleader::ControllerParams<float> cp;
    cp.max_force = 20.0f;
    ringleader::LeaderParams<float> lp;
    lp.kp = 10.0f;
    CHECK(lp.program.fx.assign(ops, args, 4));
    CHECK(lp.program.fy.assign(ops, args, 4));
    CHECK(robot.configure(cp, ringleader::BodyModel<float>{}, lp, true, 0.01f) == ringleader::kOk);
  }
  const float p0[2] = {2.0f, 1.0f}, v0[2] = {0.0f, 0.0f}, l0[2] = {0.0f, 0.0f};
  rl_robot_set_state(&c_robot, p0, v0);
  rl_robot_set_leader(&c_robot, l0, v0);
  robot.set_state({V(p0[0], p0[1]), V::Zero()});
  robot.set_leader({V::Zero(), V::Zero()});
  // Full capacity: four obstacles on the way, and 17 neighbours offered (one too many).
  const rl_obstacle c_obs[4] = {{6.0f, 6.0f, 1.0f, 0.8f}, {12.0f, 11.0f, 1.5f, 1.0f},
                                {18.0f, 19.0f, 1.0f, 1.0f}, {40.0f, 3.0f, 2.0f, 2.0f}};
  ringleader::Obstacle<float> obs[4];
  for (int j = 0; j < 4; ++j)
    obs[j].set(V(c_obs[j].cx, c_obs[j].cy), V(c_obs[j].half_x, c_obs[j].half_y));
  CHECK(rl_robot_set_obstacles(&c_robot, c_obs, 4) == RL_OK);
  CHECK(robot.set_obstacles(obs, 4) == ringleader::kOk);
  ringleader::Controller<float> ctl;  // and the bare controller, with its own neighbours buffer
  ringleader::ControllerParams<float> cp;
  cp.max_force = 20.0f;
  CHECK(ctl.set_params(cp) == ringleader::kOk);

  rl_neighbour c_nb[17];
  ringleader::Neighbour<float> nb[17];
  float r_min[17];
  bool active[17];
  ringleader::Status all = 0;
  int mismatches = 0, inside = 0;
  const long allocs0 = rl_alloc::allocations();
  const int eigen0 = g_eigen_violations;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 3000; ++k) {
    const float t = static_cast<float>(k) * 0.01f;
    if (k % 10 == 0) {  // a network tick: the others, around the leader copy
      const V lp = robot.leader().p;
      for (int i = 0; i < 17; ++i) {
        const float a = 0.37f * static_cast<float>(i);
        const V q = lp + V(3.0f + a, 3.0f - a);
        c_nb[i] = {q.x(), q.y(), 10.0f, std::numeric_limits<float>::infinity(), 1};
        nb[i].p = q;
        nb[i].q = 10.0f;
        r_min[i] = std::numeric_limits<float>::infinity();
        active[i] = true;
      }
      all |= rl_robot_set_neighbours(&c_robot, c_nb, 17);
      all |= robot.set_neighbours(nb, r_min, active, 17);
    }
    const rl_status cs = rl_robot_step(&c_robot, 1, t);
    const ringleader::Status s = robot.advance(1, t);
    all |= s;
    float f[2];
    rl_robot_force(&c_robot, f);
    const V g = robot.controller().force();
    if (cs != s || std::memcmp(&f[0], &g.x(), sizeof(float)) != 0 ||
        std::memcmp(&f[1], &g.y(), sizeof(float)) != 0)
      ++mismatches;
    if (robot.controller().inside_active_region()) ++inside;
    all |= ctl.update(robot.state(), t, robot.leader().p, nb, 16, obs, 4);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(rl_alloc::allocations() == allocs0);
  CHECK(g_eigen_violations == eigen0);
  CHECK(mismatches == 0);
  CHECK((all & ringleader::kCapacityExceeded) != 0);  // the 17th neighbour
  CHECK((all & ringleader::kSaturated) != 0);
  CHECK(inside > 0);  // went through an obstacle's active region
  std::printf("allocations in the step: %ld; C API vs Onboard<float> mismatches: %d; steps inside "
              "an active region: %d\n",
              rl_alloc::allocations() - allocs0, mismatches, inside);
  std::printf("%d checks, %d failures\n", g_checks, g_failures);
  return g_failures == 0 ? 0 : 1;
}
