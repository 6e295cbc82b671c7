/* The firmware example's control loop and swarm built for the host (stdout), so the host ctest
 * runs the same C program as the Cortex-M4F image and compares it with the double reference. */
#include <stdio.h>

#include "run_scenario.h"
#include "run_swarm.h"

#define SCN_LIT(x) x##f
#include "scenario.h"
#include "swarm.h"

static void write_stdout(const char* s) { fputs(s, stdout); }

int main(void) {
  static rl_robot robot;
  const scenario_io io = {write_stdout, rl_robot_step};
  if (scenario_run(&robot, &io) != 0) {
    fputs("scenario set-up refused by the C API\n", stdout);
    return 1;
  }
  static rl_node nodes[SW_N];
  const swarm_io sio = {write_stdout, rl_node_tick};
  if (swarm_run(nodes, &sio, 0) != 0 || swarm_run(nodes, &sio, 1) != 0) {
    fputs("swarm set-up refused by the C API\n", stdout);
    return 1;
  }
  printf("DONE %d\n", SCN_STEPS);
  return 0;
}
