/* The C API (ringleader/c/ringleader.h) from C: static storage, parameters, neighbours and
 * obstacles, a step, the force and the status; bad input refused with RL_INVALID_ARGUMENT. */
#include <math.h>
#include <stdio.h>

#include "ringleader/c/ringleader.h"

static int g_checks = 0, g_failures = 0;
#define CHECK(c)                                                           \
  do {                                                                     \
    ++g_checks;                                                            \
    if (!(c)) {                                                            \
      ++g_failures;                                                        \
      printf("%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c);         \
    }                                                                      \
  } while (0)

static int near(float a, float b, float rel) {
  return fabsf(a - b) <= rel * (fabsf(b) > 1.0f ? fabsf(b) : 1.0f);
}

static rl_robot g_robot; /* zero-initialised static storage, as firmware declares it */

int main(void) {
  rl_params p;
  rl_real f[2];
  rl_real x[2], v[2];
  const rl_real zero[2] = {0.0f, 0.0f};

  CHECK(rl_robot_storage_size() <= sizeof(rl_robot));
  printf("rl_robot: %u bytes (object %u), RL_MAX_NEIGHBOURS %d, RL_MAX_OBSTACLES %d\n",
         (unsigned)sizeof(rl_robot), (unsigned)rl_robot_storage_size(), RL_MAX_NEIGHBOURS,
         RL_MAX_OBSTACLES);

  /* Not initialised yet: refused, nothing read. */
  CHECK(rl_robot_step(&g_robot, 1, 0.0f) == RL_INVALID_ARGUMENT);
  CHECK(rl_robot_status(&g_robot) == RL_INVALID_ARGUMENT);
  rl_robot_force(&g_robot, f);
  CHECK(f[0] == 0.0f && f[1] == 0.0f);

  /* The C++ defaults. */
  rl_params_default(&p);
  CHECK(p.alpha == 3.0f && p.kr == 10.0f && p.ks == 100.0f && p.q == 10.0f);
  CHECK(p.max_force == 0.0f && p.ra == 1.0f && p.tau == 4.0f && p.mass == 1.0f && p.kd == 9.0f);
  CHECK(p.field == RL_FIELD_ROTATIONAL && p.mode == RL_MODE_FORMATION && p.has_leader == 1);

  /* Bad parameters and programs are refused, and leave the robot unusable. */
  p.alpha = 0.0f;
  CHECK(rl_robot_init(&g_robot, &p) == RL_INVALID_ARGUMENT);
  CHECK(rl_robot_step(&g_robot, 1, 0.0f) == RL_INVALID_ARGUMENT);
  rl_params_default(&p);
  {
    const int32_t bad_ops[1] = {99};
    const rl_real bad_args[1] = {0.0f};
    p.leader_fx.ops = bad_ops;
    p.leader_fx.args = bad_args;
    p.leader_fx.size = 1;
    CHECK(rl_robot_init(&g_robot, &p) == RL_INVALID_ARGUMENT);
  }
  rl_params_default(&p);
  p.dt = -1.0f;
  CHECK(rl_robot_init(&g_robot, &p) == RL_INVALID_ARGUMENT);
  rl_params_default(&p);
  p.field = 7;
  CHECK(rl_robot_init(&g_robot, &p) == RL_INVALID_ARGUMENT);

  /* Example 1's fixed centre at the origin; the robot at (4, 0), one neighbour at (-4, 0):
   * f = -ks (|d|^2 - alpha^2) d + kr q q / r^2 = -100 * 7 * 4 + 1000 / 64 (eq. 5, 6). */
  rl_params_default(&p);
  p.leader_fixed = 1;
  p.dt = 0.01f;
  CHECK(rl_robot_init(&g_robot, &p) == RL_OK);
  {
    const rl_real pos[2] = {4.0f, 0.0f};
    rl_neighbour nb[2] = {{-4.0f, 0.0f, 10.0f, INFINITY, 1}, {NAN, 0.0f, 10.0f, INFINITY, 1}};
    rl_robot_set_state(&g_robot, pos, zero);
    rl_robot_set_leader(&g_robot, zero, zero);
    CHECK(rl_robot_set_neighbours(&g_robot, nb, 2) == RL_NON_FINITE_INPUT); /* the NaN one dropped */
    CHECK(rl_robot_set_neighbours(&g_robot, nb, 1) == RL_OK);
  }
  CHECK(rl_robot_step(&g_robot, 1, 0.0f) == RL_OK);
  CHECK(rl_robot_status(&g_robot) == RL_OK);
  rl_robot_force(&g_robot, f);
  CHECK(near(f[0], -2800.0f + 15.625f, 1e-6f) && f[1] == 0.0f);
  rl_robot_get_state(&g_robot, x, v);
  CHECK(x[0] < 4.0f && v[0] < 0.0f); /* it moved inward, by the ZOH step */
  rl_robot_get_leader(&g_robot, x, v);
  CHECK(x[0] == 0.0f && x[1] == 0.0f); /* a fixed centre does not move */
  CHECK(isinf(rl_robot_min_obstacle_radius(&g_robot)));

  /* Saturation, and the status that says so. */
  p.max_force = 20.0f;
  CHECK(rl_robot_init(&g_robot, &p) == RL_OK);
  {
    const rl_real pos[2] = {4.0f, 0.0f};
    rl_robot_set_state(&g_robot, pos, zero);
  }
  CHECK((rl_robot_step(&g_robot, 1, 0.0f) & RL_SATURATED) != 0);
  rl_robot_force(&g_robot, f);
  CHECK(near(hypotf(f[0], f[1]), 20.0f, 1e-6f));

  /* Obstacles: a bad one refused, too many flagged, one close by gives a finite radius. */
  {
    rl_obstacle obs[RL_MAX_OBSTACLES + 1];
    int j;
    for (j = 0; j <= RL_MAX_OBSTACLES; ++j) {
      obs[j].cx = 100.0f + 10.0f * (float)j;
      obs[j].cy = 0.0f;
      obs[j].half_x = 1.0f;
      obs[j].half_y = 1.0f;
    }
    obs[0].cx = 5.5f;
    obs[1].half_y = 0.0f;
    CHECK(rl_robot_set_obstacles(&g_robot, obs, 2) == RL_INVALID_ARGUMENT);
    obs[1].half_y = 1.0f;
    CHECK(rl_robot_set_obstacles(&g_robot, obs, RL_MAX_OBSTACLES + 1) == RL_CAPACITY_EXCEEDED);
    CHECK(rl_robot_set_obstacles(&g_robot, obs, 1) == RL_OK);
  }
  CHECK(rl_robot_step(&g_robot, 1, 0.0f) != RL_INVALID_ARGUMENT);
  CHECK(rl_robot_min_obstacle_radius(&g_robot) < 2.0f);
  rl_robot_force(&g_robot, f);
  CHECK(isfinite(f[0]) && isfinite(f[1]));

  /* Frozen: no force update, no motion. */
  rl_robot_get_state(&g_robot, x, v);
  rl_robot_set_frozen(&g_robot, 1);
  CHECK(rl_robot_step(&g_robot, 5, 0.0f) == RL_OK);
  {
    rl_real x2[2], v2[2];
    rl_robot_get_state(&g_robot, x2, v2);
    CHECK(x2[0] == x[0] && x2[1] == x[1] && v2[0] == 0.0f && v2[1] == 0.0f);
  }

  printf("%d checks, %d failures\n", g_checks, g_failures);
  return g_failures == 0 ? 0 : 1;
}
