/* A C consumer of the C API (used by both consumer projects). */
#include <stdio.h>

#include <ringleader/c/ringleader.h>

static rl_robot robot;

int main(void) {
  rl_params p;
  const rl_real pos[2] = {4.0f, 0.0f}, zero[2] = {0.0f, 0.0f};
  rl_real f[2];
  rl_params_default(&p);
  p.leader_fixed = 1;
  if (rl_robot_init(&robot, &p) != RL_OK) return 1;
  rl_robot_set_state(&robot, pos, zero);
  if (rl_robot_step(&robot, 1, 0.0f) != RL_OK) return 1;
  rl_robot_force(&robot, f);
  printf("consumer (C): force x %g\n", (double)f[0]);
  return (f[0] < -2799.0f && f[0] > -2801.0f) ? 0 : 1;
}
