/* The C API (ringleader/c/ringleader.h) from C: static storage, parameters, neighbours and
 * obstacles, a step, the force and the status; bad input refused with RL_INVALID_ARGUMENT. Then
 * the robot node (rl_node_*): three nodes exchanging their state messages through the C API only,
 * against values computed here by hand, and what a bad message gets (its verdict); unicycles with
 * the safety filter; convex polygon obstacles (their ellipses against closed forms). */
#include <math.h>
#include <stdio.h>
#include <string.h>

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

/* ---- the robot node ---------------------------------------------------------------------- */

#define NN 3
#define PERIOD 0.02
static rl_node g_nodes[NN];
static unsigned char g_bus[NN][RL_STATE_BYTES];

/* Little-endian f64 / u16 / u32 fields of a state message (docs/protocol.md, state message v1). */
static void put_f64(unsigned char* m, int off, double d) {
  uint64_t u;
  int i;
  memcpy(&u, &d, sizeof u);
  for (i = 0; i < 8; ++i) m[off + i] = (unsigned char)(u >> (8 * i));
}
static double get_f64(const unsigned char* m, int off) {
  uint64_t u = 0;
  double d;
  int i;
  for (i = 7; i >= 0; --i) u = (u << 8) | m[off + i];
  memcpy(&d, &u, sizeof d);
  return d;
}
static void put_u16(unsigned char* m, int off, unsigned v) {
  m[off] = (unsigned char)(v & 0xffu);
  m[off + 1] = (unsigned char)(v >> 8);
}
static unsigned get_u16(const unsigned char* m, int off) {
  return (unsigned)m[off] | ((unsigned)m[off + 1] << 8);
}
static void put_u32(unsigned char* m, int off, uint32_t v) {
  int i;
  for (i = 0; i < 4; ++i) m[off + i] = (unsigned char)(v >> (8 * i));
}
static uint32_t get_u32(const unsigned char* m, int off) {
  return (uint32_t)m[off] | ((uint32_t)m[off + 1] << 8) | ((uint32_t)m[off + 2] << 16) |
         ((uint32_t)m[off + 3] << 24);
}

/* Gains of the firmware example's swarm (ks = 10, kr = 1, q = 10, alpha = 3), a fixed centre at
 * the origin (Example 1), one control step per period. */
static void node_params(rl_node_params* p, int id) {
  rl_node_params_default(p);
  p->robot.ks = 10.0f;
  p->robot.kr = 1.0f;
  p->robot.q = 10.0f;
  p->robot.max_force = 20.0f;
  p->robot.dt = 0.02f;
  p->robot.leader_fixed = 1;
  p->id = id;
  p->period = PERIOD;
  p->silent_timeout = 0.5;
  p->max_id = 100;
  p->bounds.extent = 100.0;
  p->bounds.max_speed = 50.0;
  p->bounds.max_charge = 100.0;
  p->bounds.stamp_tolerance = 0.1;
}

static const rl_real g_start[NN][2] = {{4.0f, 0.5f}, {-1.0f, 3.0f}, {-2.0f, -3.5f}};

/* One tick of the bus: every node ticks, then every message goes to every other node. The
 * verdicts are checked to be RL_VERDICT_ACCEPTED; returns node 1's tick status. */
static rl_status bus_tick(int k) {
  const double now = (double)k * PERIOD;
  rl_status st[NN];
  int i, j;
  for (i = 0; i < NN; ++i) st[i] = rl_node_tick(&g_nodes[i], now, 1, 0.0, g_bus[i]);
  for (i = 0; i < NN; ++i)
    for (j = 0; j < NN; ++j)
      if (j != i)
        CHECK(rl_node_receive(&g_nodes[j], g_bus[i], RL_STATE_BYTES, i + 1, now) ==
              RL_VERDICT_ACCEPTED);
  return st[0];
}

static void node_refuses_until_initialised(void) {
  static rl_node n; /* zero storage: not a node */
  unsigned char out[RL_STATE_BYTES];
  rl_node_stats s;
  rl_real f[2] = {1.0f, 1.0f};
  rl_node_params p;
  memset(out, 0xab, sizeof out);
  CHECK(rl_node_storage_size() <= sizeof(rl_node));
  CHECK(rl_node_tick(&n, 0.0, 1, 0.0, out) == RL_INVALID_ARGUMENT);
  CHECK(out[0] == 0xab); /* nothing written */
  CHECK(rl_node_receive(&n, out, sizeof out, 2, 0.0) == RL_VERDICT_INVALID);
  CHECK(rl_node_receive_batch(&n, out, sizeof out, 0.0) == -1);
  rl_node_force(&n, f);
  CHECK(f[0] == 0.0f && f[1] == 0.0f);
  rl_node_get_stats(&n, &s);
  CHECK(s.ticks == 0 && s.accepted == 0 && s.live_peers == 0);

  rl_node_params_default(&p); /* the C++ defaults */
  CHECK(p.id == 1 && p.incarnation == 1 && p.period == 0.02 && p.silent_timeout == 1.0);
  CHECK(p.consensus == 0.1 && p.max_id == 65535 && p.n_outside == 0);
  CHECK(p.bounds.extent == 1e9 && p.bounds.stamp_tolerance == 0.5);
  CHECK(p.robot.alpha == 3.0f && p.robot.ks == 100.0f && p.robot.dt == 0.001f);

  /* Bad parameters: refused, the node left unusable. */
  node_params(&p, 0);
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT); /* id 0 */
  node_params(&p, 101);
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT); /* id > max_id */
  node_params(&p, 1);
  p.consensus = 1.5;
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT);
  node_params(&p, 1);
  p.period = 0.001; /* less than one sub-step */
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT);
  node_params(&p, 1);
  p.n_outside = RL_MAX_OUTSIDE + 1;
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT);
  node_params(&p, 1);
  p.robot.alpha = -1.0f; /* the controller's own validation */
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT);
  node_params(&p, 1);
  p.bounds.extent = NAN;
  CHECK(rl_node_init(&n, &p) == RL_INVALID_ARGUMENT);
  CHECK(rl_node_tick(&n, 0.0, 1, 0.0, out) == RL_INVALID_ARGUMENT);
  CHECK(rl_node_init(&n, NULL) == RL_INVALID_ARGUMENT);
}

/* Three nodes see each other through their messages and the first force from what they heard is
 * eq. (5)-(6) computed here: f = -ks (|p|^2 - alpha^2) p + sum_j kr q^2 (p - p_j) / |p - p_j|^3. */
static void three_nodes_see_each_other(void) {
  rl_node_params p;
  rl_node_stats s;
  const rl_real zero[2] = {0.0f, 0.0f};
  rl_real x[2], v[2], f[2];
  int i;
  for (i = 0; i < NN; ++i) {
    node_params(&p, i + 1);
    CHECK(rl_node_init(&g_nodes[i], &p) == RL_OK);
    rl_node_start(&g_nodes[i], g_start[i], zero, zero, zero, 0);
  }
  CHECK(bus_tick(0) == RL_SATURATED); /* nobody known yet: the circle's pull alone, saturated */
  /* What node 1 said at t = 0: its start, its id, 'active', seq 1. */
  CHECK(g_bus[0][0] == 'R' && g_bus[0][1] == 'L' && g_bus[0][2] == 1);
  CHECK(g_bus[0][3] == RL_SAYS_ACTIVE && get_u16(g_bus[0], 4) == 1 && get_u32(g_bus[0], 12) == 1);
  CHECK(get_f64(g_bus[0], 16) == 0.0 && get_f64(g_bus[0], 24) == 4.0 && get_f64(g_bus[0], 32) == 0.5);
  CHECK(get_f64(g_bus[0], 56) == 10.0 && isinf(get_f64(g_bus[0], 64)));
  rl_node_get_stats(&g_nodes[0], &s);
  CHECK(s.ticks == 1 && s.accepted == 2);
  /* Node 1's next control step: its own state now, the others where they said they were. */
  rl_node_state(&g_nodes[0], x, v);
  CHECK(x[0] < 4.0f && fabsf(x[1]) < 0.5f); /* pulled toward the circle of radius 3 */
  {
    const double ks = 10.0, kr = 1.0, q = 10.0, alpha = 3.0;
    const double px = x[0], py = x[1], d2 = px * px + py * py;
    double fx = -ks * (d2 - alpha * alpha) * px, fy = -ks * (d2 - alpha * alpha) * py;
    int j;
    for (j = 1; j < NN; ++j) {
      const double dx = px - (double)g_start[j][0], dy = py - (double)g_start[j][1];
      const double r = sqrt(dx * dx + dy * dy);
      fx += kr * q * q * dx / (r * r * r);
      fy += kr * q * q * dy / (r * r * r);
    }
    {
      const double norm = sqrt(fx * fx + fy * fy), scale = norm > 20.0 ? 20.0 / norm : 1.0;
      CHECK(bus_tick(1) == (norm > 20.0 ? RL_SATURATED : RL_OK));
      rl_node_force(&g_nodes[0], f);
      CHECK(near(f[0], (float)(fx * scale), 1e-5f) && near(f[1], (float)(fy * scale), 1e-5f));
    }
  }
  rl_node_get_stats(&g_nodes[0], &s);
  CHECK(s.ticks == 2 && s.accepted == 4 && s.live_peers == 2 && s.rejected[RL_VERDICT_REPLAYED] == 0);
  /* Run on: the three form the equilateral triangle about the centre (equal sides within 1 %),
   * every force finite. */
  for (i = 2; i < 1500; ++i) {
    int j;
    bus_tick(i);
    for (j = 0; j < NN; ++j) {
      rl_node_force(&g_nodes[j], f);
      CHECK(isfinite(f[0]) && isfinite(f[1]));
    }
  }
  {
    rl_real a[2], b[2], c[2];
    double ab, bc, ca, lo, hi;
    rl_node_state(&g_nodes[0], a, v);
    rl_node_state(&g_nodes[1], b, v);
    rl_node_state(&g_nodes[2], c, v);
    ab = hypot(a[0] - b[0], a[1] - b[1]);
    bc = hypot(b[0] - c[0], b[1] - c[1]);
    ca = hypot(c[0] - a[0], c[1] - a[1]);
    lo = fmin(ab, fmin(bc, ca));
    hi = fmax(ab, fmax(bc, ca));
    printf("triangle: sides %.6f %.6f %.6f, radius %.6f\n", ab, bc, ca, hypot(a[0], a[1]));
    CHECK(lo > 4.0 && (hi - lo) / lo < 0.01);
    CHECK(fabs(hypot(a[0], a[1]) - hypot(b[0], b[1])) < 0.01);
  }
  rl_node_get_stats(&g_nodes[1], &s);
  CHECK(s.ticks == 1500 && s.accepted == 3000 && (s.flags & RL_INVALID_ARGUMENT) == 0);
}

/* Bad messages: each gets its verdict, is counted, flags the next tick, and moves nothing. */
static void bad_messages_get_their_verdicts(void) {
  rl_node* n = &g_nodes[0];
  unsigned char m[RL_STATE_BYTES + 4];
  rl_node_stats s0, s;
  rl_real x0[2], x[2], v[2], f0[2], f[2];
  const double now = 1500 * PERIOD;
  int k;
  rl_node_get_stats(n, &s0);
  rl_node_state(n, x0, v);
  rl_node_force(n, f0);
  memcpy(m, g_bus[1], RL_STATE_BYTES); /* robot 2's last message, already taken in */
  CHECK(rl_node_receive(n, m, 50, 2, now) == RL_VERDICT_TRUNCATED);
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES + 4, 2, now) == RL_VERDICT_OVERSIZED);
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 2, now) == RL_VERDICT_REPLAYED);
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 3, now) == RL_VERDICT_SPOOFED);
  CHECK(rl_node_receive(n, g_bus[0], RL_STATE_BYTES, 1, now) == RL_VERDICT_SELF);
  CHECK(rl_node_receive(n, NULL, RL_STATE_BYTES, 2, now) == RL_VERDICT_MALFORMED);
  m[0] = 'X';
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 2, now) == RL_VERDICT_MALFORMED);
  memcpy(m, g_bus[1], RL_STATE_BYTES);
  put_f64(m, 24, NAN);
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 2, now) == RL_VERDICT_NONFINITE);
  memcpy(m, g_bus[1], RL_STATE_BYTES);
  put_f64(m, 72, 1e300); /* the leader copy that crashed every robot of issue 9 */
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 2, now) == RL_VERDICT_IMPLAUSIBLE);
  memcpy(m, g_bus[1], RL_STATE_BYTES);
  put_f64(m, 16, now + 1.0); /* 1 s ahead of our clock; tolerance 0.1 s */
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 2, now) == RL_VERDICT_FUTURE);
  memcpy(m, g_bus[1], RL_STATE_BYTES);
  put_u16(m, 4, 101); /* id above max_id */
  CHECK(rl_node_receive(n, m, RL_STATE_BYTES, 101, now) == RL_VERDICT_FOREIGN);
  rl_node_get_stats(n, &s);
  CHECK(s.accepted == s0.accepted);
  CHECK(s.rejected[RL_VERDICT_ACCEPTED] == 0);
  for (k = 1; k < RL_VERDICT_COUNT; ++k) {
    const uint64_t want = (k == RL_VERDICT_MALFORMED) ? 2u : (k == RL_VERDICT_DEAD ||
                                                              k == RL_VERDICT_CAPACITY) ? 0u : 1u;
    CHECK(s.rejected[k] - s0.rejected[k] == want);
  }
  /* Nothing of them reached the robot: its state and force are unchanged, and the next tick says
   * a message was rejected (the one after does not). */
  rl_node_state(n, x, v);
  rl_node_force(n, f);
  CHECK(x[0] == x0[0] && x[1] == x0[1] && f[0] == f0[0] && f[1] == f0[1]);
  CHECK((bus_tick(1500) & RL_PEER_REJECTED) != 0);
  CHECK((bus_tick(1501) & RL_PEER_REJECTED) == 0);
  rl_node_force(n, f);
  CHECK(isfinite(f[0]) && isfinite(f[1]) && hypotf(f[0], f[1]) <= 20.0f * (1.0f + 1e-6f));
}

/* More peers than RL_MAX_NEIGHBOURS: the rest get RL_VERDICT_CAPACITY; a relay batch; presence. */
static void capacity_batches_and_presence(void) {
  static rl_node n;
  rl_node_params p;
  rl_node_stats s;
  unsigned char m[RL_STATE_BYTES];
  unsigned char batch[6 + 2 * (2 + RL_STATE_BYTES)];
  const rl_real zero[2] = {0.0f, 0.0f};
  int id;
  node_params(&p, 1);
  CHECK(rl_node_init(&n, &p) == RL_OK);
  rl_node_start(&n, g_start[0], zero, zero, zero, 0);
  memcpy(m, g_bus[1], sizeof m);
  put_f64(m, 16, 0.0);
  for (id = 2; id <= RL_MAX_NEIGHBOURS + 2; ++id) {
    put_u16(m, 4, (unsigned)id);
    CHECK(rl_node_receive(&n, m, sizeof m, id, 0.0) ==
          (id <= RL_MAX_NEIGHBOURS + 1 ? RL_VERDICT_ACCEPTED : RL_VERDICT_CAPACITY));
  }
  rl_node_get_stats(&n, &s);
  CHECK(s.live_peers == RL_MAX_NEIGHBOURS && s.rejected[RL_VERDICT_CAPACITY] == 1);

  /* A batch of robots 2 and 3's last messages: two records taken in; a bad header: -1. */
  node_params(&p, 1);
  CHECK(rl_node_init(&n, &p) == RL_OK);
  rl_node_start(&n, g_start[0], zero, zero, zero, 0);
  batch[0] = 'R';
  batch[1] = 'B';
  batch[2] = 1;
  batch[3] = 0;
  put_u16(batch, 4, 2);
  put_u16(batch, 6, 2);
  memcpy(batch + 8, g_bus[1], RL_STATE_BYTES);
  put_u16(batch, 8 + RL_STATE_BYTES, 3);
  memcpy(batch + 10 + RL_STATE_BYTES, g_bus[2], RL_STATE_BYTES);
  {
    const double now = get_f64(g_bus[1], 16);
    rl_node_begin_batches(&n);
    CHECK(rl_node_receive_batch(&n, batch, sizeof batch, now) == 2);
    rl_node_get_stats(&n, &s);
    CHECK(s.accepted == 2 && s.live_peers == 2);
    batch[0] = 'X';
    CHECK(rl_node_receive_batch(&n, batch, sizeof batch, now) == -1);
    CHECK(rl_node_receive_batch(&n, batch, sizeof batch - 1, now) == -1);
    /* Robot 2's token goes away: what it said before is late (in flight then), not used. */
    rl_node_presence(&n, 2, 0, now + 0.01);
    memcpy(m, g_bus[1], sizeof m);
    put_u32(m, 12, get_u32(m, 12) + 1); /* a newer seq, stamped before the token went */
    CHECK(rl_node_receive(&n, m, sizeof m, 2, now + 0.01) == RL_VERDICT_DEAD);
    put_f64(m, 16, now + 0.02); /* said after: it is back */
    rl_node_presence(&n, 2, 1, now + 0.02);
    CHECK(rl_node_receive(&n, m, sizeof m, 2, now + 0.02) == RL_VERDICT_ACCEPTED);
  }
}

/* Frozen, leaving, joining, reset: what the node says and does. */
static void frozen_leaving_joining_reset(void) {
  static rl_node a, b, j;
  rl_node_params p;
  rl_node_stats s;
  unsigned char ma[RL_STATE_BYTES], mb[RL_STATE_BYTES], mj[RL_STATE_BYTES];
  const rl_real zero[2] = {0.0f, 0.0f};
  const rl_real lead[2] = {5.0f, 5.0f}, lv[2] = {0.5f, 0.0f};
  const rl_real pa[2] = {8.0f, 5.0f}, pb[2] = {2.0f, 5.0f}, pj[2] = {5.0f, 9.0f};
  rl_real x[2], v[2], x2[2], l[2];
  int k;
  /* a moving leader (no force: it coasts, eq. 10), known to a and b, not to the joiner j */
  node_params(&p, 1);
  p.robot.leader_fixed = 0;
  CHECK(rl_node_init(&a, &p) == RL_OK);
  rl_node_start(&a, pa, zero, lead, lv, 0);
  node_params(&p, 2);
  p.robot.leader_fixed = 0;
  CHECK(rl_node_init(&b, &p) == RL_OK);
  rl_node_start(&b, pb, zero, lead, lv, 0);
  node_params(&p, 3);
  p.robot.leader_fixed = 0;
  CHECK(rl_node_init(&j, &p) == RL_OK);
  rl_node_start(&j, pj, zero, zero, zero, 1);
  CHECK((rl_node_tick(&j, 0.0, 1, 0.0, mj) & RL_AWAITING_LEADER) != 0);
  CHECK(mj[3] == RL_SAYS_JOINING);
  rl_node_state(&j, x, v);
  CHECK(x[0] == pj[0] && x[1] == pj[1]); /* it holds still */
  rl_node_tick(&a, 0.0, 1, 0.0, ma);
  rl_node_tick(&b, 0.0, 1, 0.0, mb);
  CHECK(rl_node_receive(&j, ma, sizeof ma, 1, 0.0) == RL_VERDICT_ACCEPTED);
  CHECK(rl_node_receive(&j, mb, sizeof mb, 2, 0.0) == RL_VERDICT_ACCEPTED);
  CHECK(rl_node_receive(&a, mj, sizeof mj, 3, 0.0) == RL_VERDICT_ACCEPTED); /* it repels */
  /* Its next tick adopts their copy (identical: the median is it), carried forward to now. */
  CHECK((rl_node_tick(&j, PERIOD, 0, 0.0, mj) & RL_AWAITING_LEADER) == 0);
  CHECK(mj[3] == RL_SAYS_ACTIVE);
  rl_node_leader(&j, l, v);
  CHECK(near(l[0], 5.0f + 0.5f * (float)PERIOD, 1e-6f) && l[1] == 5.0f && v[0] == 0.5f);
  rl_node_get_stats(&j, &s);
  CHECK(s.ticks == 2 && s.live_peers == 2);

  /* Frozen: it says so and does not move. */
  rl_node_set_frozen(&a, 1);
  rl_node_state(&a, x, v);
  rl_node_tick(&a, PERIOD, 1, 0.0, ma);
  CHECK(ma[3] == RL_SAYS_FROZEN);
  rl_node_state(&a, x2, v);
  CHECK(x2[0] == x[0] && x2[1] == x[1] && v[0] == 0.0f && v[1] == 0.0f);
  rl_node_set_frozen(&a, 0);
  rl_node_tick(&a, 2 * PERIOD, 1, 0.0, ma);
  CHECK(ma[3] == RL_SAYS_ACTIVE);
  /* Leaving: it says so, and a peer that hears it forgets it. */
  rl_node_leave(&a);
  rl_node_tick(&a, 3 * PERIOD, 1, 0.0, ma);
  CHECK(ma[3] == RL_SAYS_LEAVING);
  CHECK(rl_node_receive(&j, ma, sizeof ma, 1, 3 * PERIOD) == RL_VERDICT_ACCEPTED);
  rl_node_tick(&j, 3 * PERIOD, 1, 0.0, mj);
  rl_node_get_stats(&j, &s);
  CHECK(s.live_peers == 1);
  /* Reset: back to the start, statistics and sequence numbers forgotten. */
  for (k = 4; k < 10; ++k) rl_node_tick(&b, k * PERIOD, 1, 0.0, mb);
  rl_node_reset(&b);
  rl_node_get_stats(&b, &s);
  CHECK(s.ticks == 0 && s.accepted == 0 && s.live_peers == 0);
  rl_node_state(&b, x, v);
  CHECK(x[0] == pb[0] && x[1] == pb[1] && v[0] == 0.0f);
  rl_node_tick(&b, 0.0, 1, 0.0, mb);
  CHECK(get_u32(mb, 12) == 1); /* seq starts again */
}

/* Two unicycle nodes driven head-on by their own forces (each pulled toward the other's start),
 * with the safety filter (min_separation 1): the C API carries the body, the filter keeps their
 * look-ahead points apart (a measured margin: the peer's state a tick old), each robot moves along
 * its heading within its speed limit, and with say_heading its message is v2 with the heading
 * from which the axle centre follows. */
static rl_node g_uni[2];
static unsigned char g_ubus[2][RL_STATE_MAX_BYTES];
static const int32_t g_const_op[1] = {0}; /* CONST */
static const rl_real g_push_right[1] = {10.0f}, g_push_left[1] = {-10.0f}, g_zero[1] = {0.0f};

static void unicycles_keep_apart_and_say_their_heading(void) {
  rl_node_params p;
  int i, k;
  double least = 1e30;
  rl_status all = RL_OK;
  const rl_real lead[2] = {0.0f, 0.0f};
  for (i = 0; i < 2; ++i) {
    node_params(&p, i + 1);
    p.robot.mode = RL_MODE_OWN_FORCE;
    p.robot.q = 0.0f;
    p.robot.own_fx.ops = g_const_op;
    p.robot.own_fx.args = i == 0 ? g_push_right : g_push_left;
    p.robot.own_fx.size = 1;
    p.robot.own_fy.ops = g_const_op;
    p.robot.own_fy.args = g_zero;
    p.robot.own_fy.size = 1;
    p.robot.dt = 0.001f;
    p.body.model = RL_MODEL_UNICYCLE;
    p.body.lookahead = 0.2f;
    p.body.max_speed = 1.0f;
    p.body.min_separation = 1.0f;
    p.body.say_heading = i == 0; /* robot 1 says v2, robot 2 v1 */
    CHECK(rl_node_init(&g_uni[i], &p) == RL_OK);
  }
  {
    const rl_real a[2] = {-3.0f, 0.0f}, b[2] = {3.0f, 0.05f};
    rl_node_start_pose(&g_uni[0], a, 0.0f, lead, lead, 0);
    rl_node_start_pose(&g_uni[1], b, 3.14159265f, lead, lead, 0);
  }
  CHECK(rl_node_message_size(&g_uni[0]) == RL_STATE_MAX_BYTES);
  CHECK(rl_node_message_size(&g_uni[1]) == RL_STATE_BYTES);
  for (k = 0; k < 400; ++k) {
    const double now = (double)k * PERIOD;
    rl_real pa[2], pb[2], va[2], vb[2], pose[5];
    for (i = 0; i < 2; ++i) all |= rl_node_tick(&g_uni[i], now, 1, 0.0, g_ubus[i]);
    CHECK(rl_node_receive(&g_uni[1], g_ubus[0], rl_node_message_size(&g_uni[0]), 1, now) ==
          RL_VERDICT_ACCEPTED);
    CHECK(rl_node_receive(&g_uni[0], g_ubus[1], rl_node_message_size(&g_uni[1]), 2, now) ==
          RL_VERDICT_ACCEPTED);
    rl_node_state(&g_uni[0], pa, va);
    rl_node_state(&g_uni[1], pb, vb);
    {
      const double dx = pa[0] - pb[0], dy = pa[1] - pb[1], d = sqrt(dx * dx + dy * dy);
      if (d < least) least = d;
    }
    rl_node_pose(&g_uni[0], pose);
    /* the axle centre moves along its heading, within its speed limit; the look-ahead point is
     * l ahead of it */
    CHECK(fabsf(pose[3]) <= 1.0f * (1.0f + 1e-5f));
    CHECK(fabsf(pa[0] - (pose[0] + 0.2f * cosf(pose[2]))) <= 1e-4f);
    CHECK(fabsf(pa[1] - (pose[1] + 0.2f * sinf(pose[2]))) <= 1e-4f);
    if (k == 200) {
      /* robot 1's message: v2, its heading at the offset the protocol gives */
      CHECK(g_ubus[0][2] == 2 && g_ubus[1][2] == 1);
      CHECK(get_f64(g_ubus[0], 120) > 0.19 && get_f64(g_ubus[0], 120) < 0.21);
    }
  }
  printf("C API unicycles head-on: least look-ahead distance %.4f (min_separation 1)\n", least);
  CHECK(least >= 1.0 * (1.0 - 2e-2));
  CHECK((all & RL_SAFETY_ACTIVE) != 0);
  {
    rl_real pa[2], va[2];
    rl_node_state(&g_uni[0], pa, va);
    CHECK(pa[0] > -2.5f); /* it moved toward the other and stopped short of it */
  }
  /* a model out of range is refused */
  node_params(&p, 1);
  p.body.model = 7;
  CHECK(rl_node_init(&g_uni[0], &p) == RL_INVALID_ARGUMENT);
  node_params(&p, 1);
  p.body.model = RL_MODEL_UNICYCLE;
  p.body.lookahead = 0.0f;
  CHECK(rl_node_init(&g_uni[0], &p) == RL_INVALID_ARGUMENT);
}

/* Convex polygon obstacles through the C API: the ellipse the core computes for a rectangle
 * (Lemma 2: semi-axes sqrt(2) times the half sizes) and for a triangle (its Steiner
 * circumellipse: centre the centroid, area 4 pi / (3 sqrt 3) times the triangle's), refusals with
 * their reasons (nothing changed), a rectangle given as a polygon steering a robot as the same
 * rectangle given by centre and half sizes, and a unicycle node pushed straight at a hexagon (its
 * own force, the safety filter with a margin) that never enters it and gets past. */
static int inside_convex(const rl_real* xy, int n, double x, double y) {
  int k, pos = 0, neg = 0;
  for (k = 0; k < n; ++k) {
    const int j = (k + 1) % n;
    const double ex = (double)xy[2 * j] - (double)xy[2 * k];
    const double ey = (double)xy[2 * j + 1] - (double)xy[2 * k + 1];
    const double c = ex * (y - (double)xy[2 * k + 1]) - ey * (x - (double)xy[2 * k]);
    if (c > 0) ++pos;
    if (c < 0) ++neg;
  }
  return pos == n || neg == n;
}

static rl_node g_hex_node;
static unsigned char g_hex_bus[RL_STATE_MAX_BYTES];

static void polygon_obstacles(void) {
  const rl_real rect_xy[8] = {-1.0f, -0.5f, 3.0f, -0.5f, 3.0f, 1.5f, -1.0f, 1.5f};
  const rl_polygon rect = {rect_xy, 4};
  const rl_real tri_xy[6] = {0.0f, 0.0f, 3.0f, 0.0f, 0.0f, 3.0f};
  const rl_polygon tri = {tri_xy, 3};
  rl_real e[5];
  int32_t why = -1;
  CHECK(rl_polygon_ellipse(&rect, e) == RL_POLYGON_OK);
  CHECK(near(e[0], 1.0f, 1e-5f) && near(e[1], 0.5f, 1e-5f));
  CHECK(near(e[2] * e[3], 2.0f * 2.0f * 1.0f, 1e-5f)); /* sqrt2 * 2 times sqrt2 * 1 */
  CHECK(near(fmaxf(e[2], e[3]), 2.0f * 1.41421356f, 1e-5f));
  CHECK(near(fminf(e[2], e[3]), 1.41421356f, 1e-5f));
  CHECK(rl_polygon_ellipse(&tri, e) == RL_POLYGON_OK);
  CHECK(near(e[0], 1.0f, 1e-4f) && near(e[1], 1.0f, 1e-4f));
  CHECK(near(e[2] * e[3], (float)(4.0 / (3.0 * sqrt(3.0)) * 4.5), 1e-4f));
  {
    const rl_real dart[8] = {0.0f, 0.0f, 2.0f, 1.0f, 0.0f, 2.0f, 1.0f, 1.0f};
    const rl_real line[6] = {0.0f, 0.0f, 1.0f, 1.0f, 2.0f, 2.0f};
    const rl_real bad[6] = {0.0f, 0.0f, NAN, 0.0f, 0.0f, 3.0f};
    rl_real many[2 * (RL_MAX_POLYGON_VERTICES + 1)];
    int k;
    const rl_polygon p_dart = {dart, 4}, p_line = {line, 3}, p_bad = {bad, 3}, p_two = {tri_xy, 2},
                     p_null = {NULL, 3};
    rl_polygon p_many;
    for (k = 0; k <= RL_MAX_POLYGON_VERTICES; ++k) {
      many[2 * k] = cosf(0.3f * (float)k);
      many[2 * k + 1] = sinf(0.3f * (float)k);
    }
    p_many.xy = many;
    p_many.n_vertices = RL_MAX_POLYGON_VERTICES + 1;
    CHECK(rl_polygon_ellipse(&p_dart, e) == RL_POLYGON_NOT_CONVEX);
    CHECK(rl_polygon_ellipse(&p_line, e) == RL_POLYGON_DEGENERATE);
    CHECK(rl_polygon_ellipse(&p_bad, e) == RL_POLYGON_NON_FINITE);
    CHECK(rl_polygon_ellipse(&p_two, e) == RL_POLYGON_TOO_FEW);
    CHECK(rl_polygon_ellipse(&p_null, e) == RL_POLYGON_TOO_FEW);
    CHECK(rl_polygon_ellipse(&p_many, e) == RL_POLYGON_TOO_MANY);
    /* through a robot: refused with its reason, its obstacles as they were */
    {
      rl_params p;
      const rl_real pos[2] = {1.0f, 3.5f}, zero[2] = {0.0f, 0.0f};
      const rl_polygon two[2] = {{tri_xy, 3}, {dart, 4}};
      rl_real r0;
      rl_params_default(&p);
      p.leader_fixed = 1;
      p.dt = 0.01f;
      CHECK(rl_robot_init(&g_robot, &p) == RL_OK);
      rl_robot_set_state(&g_robot, pos, zero);
      rl_robot_set_leader(&g_robot, zero, zero);
      CHECK(rl_robot_set_obstacle_shapes(&g_robot, NULL, 0, &rect, 1, &why) == RL_OK);
      CHECK(why == RL_POLYGON_OK);
      rl_robot_step(&g_robot, 1, 0.0f);
      r0 = rl_robot_min_obstacle_radius(&g_robot);
      CHECK(isfinite(r0));
      rl_robot_set_state(&g_robot, pos, zero);
      CHECK(rl_robot_set_obstacle_shapes(&g_robot, NULL, 0, two, 2, &why) == RL_INVALID_ARGUMENT);
      CHECK(why == RL_POLYGON_NOT_CONVEX);
      rl_robot_step(&g_robot, 1, 0.0f);
      CHECK(rl_robot_min_obstacle_radius(&g_robot) == r0); /* the rectangle still */
      CHECK(rl_robot_set_obstacle_shapes(&g_robot, NULL, 0, &p_many, 1, NULL) ==
            RL_INVALID_ARGUMENT);
      CHECK(rl_robot_set_obstacle_shapes(&g_robot, NULL, -1, &rect, 1, &why) ==
            RL_INVALID_ARGUMENT);
      CHECK(rl_robot_set_obstacle_shapes(NULL, NULL, 0, &rect, 1, &why) == RL_INVALID_ARGUMENT);
    }
  }
  /* The rectangle as a polygon and as centre + half sizes: the same run (to float rounding). */
  {
    rl_params p;
    const rl_obstacle box = {1.0f, 0.5f, 2.0f, 1.0f};
    rl_polygon polys[RL_MAX_OBSTACLES + 1];
    rl_real xa[2], va[2], xb[2], vb[2];
    const rl_real pos[2] = {-4.0f, 0.7f}, zero[2] = {0.0f, 0.0f}, goal[2] = {6.0f, 0.7f};
    int k, j;
    double worst = 0.0;
    rl_params_default(&p);
    p.leader_fixed = 1;
    p.alpha = 0.5f;
    p.max_force = 20.0f;
    p.dt = 0.01f;
    CHECK(rl_robot_init(&g_robot, &p) == RL_OK);
    for (j = 0; j < 2; ++j) {
      rl_robot_init(&g_robot, &p);
      rl_robot_set_state(&g_robot, pos, zero);
      rl_robot_set_leader(&g_robot, goal, zero);
      if (j == 0) CHECK(rl_robot_set_obstacles(&g_robot, &box, 1) == RL_OK);
      else CHECK(rl_robot_set_obstacle_shapes(&g_robot, NULL, 0, &rect, 1, &why) == RL_OK);
      for (k = 0; k < 600; ++k) rl_robot_step(&g_robot, 1, 0.01f * (float)k);
      if (j == 0) rl_robot_get_state(&g_robot, xa, va);
      else rl_robot_get_state(&g_robot, xb, vb);
    }
    worst = fabs((double)xa[0] - (double)xb[0]) + fabs((double)xa[1] - (double)xb[1]);
    printf("C API rectangle as a polygon: end states %.6f %.6f and %.6f %.6f\n", (double)xa[0],
           (double)xa[1], (double)xb[0], (double)xb[1]);
    CHECK(worst <= 1e-3);
    CHECK(xa[0] > 3.5f); /* and it got past the box */
    /* more shapes than the capacity: flagged */
    for (j = 0; j <= RL_MAX_OBSTACLES; ++j) polys[j] = tri;
    CHECK(rl_robot_set_obstacle_shapes(&g_robot, &box, 1, polys, RL_MAX_OBSTACLES, &why) ==
          RL_CAPACITY_EXCEEDED);
  }
  /* A unicycle node pushed straight at a hexagon: never inside, and past it. */
  {
    rl_node_params p;
    rl_real hex[12];
    const rl_polygon hp = {hex, 6};
    const rl_real axle[2] = {-1.2f, 0.0f}, lead[2] = {0.0f, 0.0f};
    int k, entered = 0;
    double least = 1e30;
    rl_real pa[2], va[2];
    for (k = 0; k < 6; ++k) {
      hex[2 * k] = 3.0f + 1.0f * cosf(1.04719755f * (float)k);
      hex[2 * k + 1] = 1.0f * sinf(1.04719755f * (float)k);
    }
    node_params(&p, 1);
    p.robot.mode = RL_MODE_OWN_FORCE;
    p.robot.q = 0.0f;
    p.robot.own_fx.ops = g_const_op;
    p.robot.own_fx.args = g_push_right;
    p.robot.own_fx.size = 1;
    p.robot.own_fy.ops = g_const_op;
    p.robot.own_fy.args = g_zero;
    p.robot.own_fy.size = 1;
    p.robot.dt = 0.001f;
    p.body.model = RL_MODEL_UNICYCLE;
    p.body.lookahead = 0.2f;
    p.body.max_speed = 1.0f;
    p.body.max_turn_rate = 6.0f;
    p.body.min_separation = 0.5f;
    p.body.obstacle_margin = 0.3f;
    CHECK(rl_node_init(&g_hex_node, &p) == RL_OK);
    CHECK(rl_node_set_obstacle_shapes(&g_hex_node, NULL, 0, &hp, 1, &why) == RL_OK);
    rl_node_start_pose(&g_hex_node, axle, 0.0f, lead, lead, 0);
    for (k = 0; k < 1000; ++k) {
      rl_real pose[5];
      rl_node_tick(&g_hex_node, (double)k * PERIOD, 1, 0.0, g_hex_bus);
      rl_node_state(&g_hex_node, pa, va);
      rl_node_pose(&g_hex_node, pose);
      if (inside_convex(hex, 6, (double)pa[0], (double)pa[1]) ||
          inside_convex(hex, 6, (double)pose[0], (double)pose[1]))
        entered = 1;
      {
        const double d = hypot((double)pa[0] - 3.0, (double)pa[1]);
        if (d < least) least = d;
      }
    }
    printf("C API unicycle at a hexagon: look-ahead point at %.3f %.3f after 20 s, least distance "
           "to its centre %.3f (circumradius 1)\n", (double)pa[0], (double)pa[1], least);
    CHECK(!entered);
    CHECK(least >= 1.0);
    CHECK(pa[0] > 4.5f); /* past it */
  }
}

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

  printf("rl_node: %u bytes (object %u), RL_NODE_HISTORY %d\n", (unsigned)sizeof(rl_node),
         (unsigned)rl_node_storage_size(), RL_NODE_HISTORY);
  node_refuses_until_initialised();
  three_nodes_see_each_other();
  bad_messages_get_their_verdicts();
  capacity_batches_and_presence();
  frozen_leaving_joining_reset();
  unicycles_keep_apart_and_say_their_heading();
  polygon_obstacles();

  printf("%d checks, %d failures\n", g_checks, g_failures);
  return g_failures == 0 ? 0 : 1;
}
