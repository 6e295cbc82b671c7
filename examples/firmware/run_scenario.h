/* The firmware example's control loop over the C API (examples/firmware/scenario.h), written
 * once for both the Cortex-M4F image (main.c) and the host build (host_main.c). */
#ifndef RINGLEADER_FIRMWARE_RUN_SCENARIO_H
#define RINGLEADER_FIRMWARE_RUN_SCENARIO_H

#include "ringleader/c/ringleader.h"

typedef struct scenario_io {
  void (*write)(const char* s);                             /* one line, with its newline */
  rl_status (*step)(rl_robot* r, int32_t n_sub, rl_real t0); /* rl_robot_step, maybe wrapped */
} scenario_io;

/* Runs SCN_STEPS control steps on *robot (static storage of the caller), printing each step's
 * force. Returns 0 on success, 1 if the C API refused the set-up. */
int scenario_run(rl_robot* robot, const scenario_io* io);

/* "F k fx fy status" with fx, fy the float's bits in hex; exact, no printf needed. */
void scenario_format_force(char* buf, int32_t k, const rl_real f[2], rl_status st);

#endif
