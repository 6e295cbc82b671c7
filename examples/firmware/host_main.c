/* The firmware example's control loop built for the host (stdout), so the host ctest runs the
 * same C program as the Cortex-M4F image and compares it with the double reference. */
#include <stdio.h>

#include "run_scenario.h"

#define SCN_LIT(x) x##f
#include "scenario.h"

static void write_stdout(const char* s) { fputs(s, stdout); }

int main(void) {
  static rl_robot robot;
  const scenario_io io = {write_stdout, rl_robot_step};
  if (scenario_run(&robot, &io) != 0) {
    fputs("scenario set-up refused by the C API\n", stdout);
    return 1;
  }
  printf("DONE %d\n", SCN_STEPS);
  return 0;
}
