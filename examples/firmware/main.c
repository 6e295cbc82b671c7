/* The firmware example (Cortex-M4F, e.g. QEMU's mps2-an386): runs the fixed scenario of
 * scenario.h through the C API and prints each control step's force over semihosting, then the
 * swarm of swarm.h (SW_N robot nodes exchanging their state messages over an in-memory bus:
 * point masses, then unicycles with the safety filter), then
 * the stack one control step and one node tick used (measured by painting the stack below the
 * caller). No heap, no C library I/O. */
#include <stdint.h>

#include "run_scenario.h"
#include "run_swarm.h"
#include "semihost.h"

#define SCN_LIT(x) x##f
#include "scenario.h"
#include "swarm.h"

#define STACK_PAINT_BYTES 4096u
#define STACK_PATTERN 0xC0FFEE11u

static uint32_t g_max_step_stack;

/* rl_robot_step with the stack below us painted first and scanned after: the deepest word it
 * touched gives the step's stack use (its frame and everything it calls). */
static rl_status measured_step(rl_robot* r, int32_t n_sub, rl_real t0) {
  uintptr_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  volatile uint32_t* const lo = (volatile uint32_t*)(sp - STACK_PAINT_BYTES);
  volatile uint32_t* const hi = (volatile uint32_t*)sp;
  for (volatile uint32_t* p = lo; p < hi; ++p) *p = STACK_PATTERN;
  const rl_status st = rl_robot_step(r, n_sub, t0);
  volatile uint32_t* p = lo;
  while (p < hi && *p == STACK_PATTERN) ++p;
  const uint32_t used = (uint32_t)((uintptr_t)hi - (uintptr_t)p);
  if (used > g_max_step_stack) g_max_step_stack = used;
  return st;
}

static uint32_t g_max_tick_stack;

/* rl_node_tick, measured the same way. */
static rl_status measured_tick(rl_node* n, double now, int32_t advance, double wall,
                               unsigned char* out) {
  uintptr_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  volatile uint32_t* const lo = (volatile uint32_t*)(sp - STACK_PAINT_BYTES);
  volatile uint32_t* const hi = (volatile uint32_t*)sp;
  for (volatile uint32_t* p = lo; p < hi; ++p) *p = STACK_PATTERN;
  const rl_status st = rl_node_tick(n, now, advance, wall, out);
  volatile uint32_t* p = lo;
  while (p < hi && *p == STACK_PATTERN) ++p;
  const uint32_t used = (uint32_t)((uintptr_t)hi - (uintptr_t)p);
  if (used > g_max_tick_stack) g_max_tick_stack = used;
  return st;
}

static void put_line_u32(const char* tag, uint32_t v) {
  char buf[32];
  char tmp[12];
  int n = 0, i = 0;
  while (tag[i] != '\0' && i < 16) {
    buf[i] = tag[i];
    ++i;
  }
  buf[i++] = ' ';
  do {
    tmp[n++] = (char)('0' + (v % 10u));
    v /= 10u;
  } while (v != 0u);
  while (n > 0) buf[i++] = tmp[--n];
  buf[i++] = '\n';
  buf[i] = '\0';
  semihost_write(buf);
}

int main(void) {
  static rl_robot robot; /* the controller's whole state: static, sized at compile time */
  const scenario_io io = {semihost_write, measured_step};
  if (scenario_run(&robot, &io) != 0) {
    semihost_write("scenario set-up refused by the C API\n");
    return 1;
  }
  static rl_node nodes[SW_N]; /* the swarm's robots: static, sized at compile time */
  const swarm_io sio = {semihost_write, measured_tick};
  if (swarm_run(nodes, &sio, 0) != 0 || swarm_run(nodes, &sio, 1) != 0) {
    semihost_write("swarm set-up refused by the C API\n");
    return 1;
  }
  put_line_u32("STACK", g_max_step_stack);
  put_line_u32("STACK_TICK", g_max_tick_stack);
  put_line_u32("ROBOT_BYTES", (uint32_t)sizeof robot);
  put_line_u32("NODE_BYTES", (uint32_t)sizeof nodes[0]);
  put_line_u32("NODE_OBJECT", (uint32_t)rl_node_storage_size());
  put_line_u32("DONE", SCN_STEPS);
  return 0;
}
