/* The firmware example's swarm over the C API's rl_node_* (examples/firmware/swarm.h), written
 * once for both the Cortex-M4F image (main.c) and the host build (host_main.c). */
#ifndef RINGLEADER_FIRMWARE_RUN_SWARM_H
#define RINGLEADER_FIRMWARE_RUN_SWARM_H

#include "ringleader/c/ringleader.h"

typedef struct swarm_io {
  void (*write)(const char* s); /* one line, with its newline */
  /* rl_node_tick, maybe wrapped */
  rl_status (*tick)(rl_node* n, double now, int32_t advance, double wall, unsigned char* out);
} swarm_io;

/* Runs the swarm of swarm.h on nodes[0..SW_N) (static storage of the caller): point masses
 * (unicycle 0) or unicycles with the safety filter (unicycle != 0: every line below prefixed
 * "U "), printing
 *   S k i x y vx vy lx ly      node i's state and leader copy after tick k, every SW_EVERY ticks
 *                              (a unicycle's: its look-ahead point's)
 *   H v v v v                  the verdicts of the four bad frames
 *   N i ticks accepted r1..r12 outliers updates live flags   node i's statistics at the end
 *   D d                        the least distance between two robots' controlled points after
 *                              any tick (robot SW_N once it has joined)
 * (floats as their bits in hex, exact; counts in decimal). Returns 0, or 1 if the C API refused
 * the set-up. */
int swarm_run(rl_node* nodes, const swarm_io* io, int unicycle);

#endif
