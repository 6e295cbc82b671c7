/* The firmware example's swarm: SW_N robot nodes through the C API, and the in-memory bus between
 * them (examples/firmware/swarm.h). The host reference, examples/firmware/check/check.cpp, does
 * the same in double with ringleader::Node directly. */
#include "run_swarm.h"

#include <math.h>
#include <string.h>

#define SCN_LIT(x) x##f
#include "swarm.h"

static char* put_hex(char* p, uint32_t v) {
  static const char digits[] = "0123456789abcdef";
  for (int i = 7; i >= 0; --i) p[7 - i] = digits[(v >> (4 * i)) & 0xfu];
  return p + 8;
}

static char* put_u32(char* p, uint32_t u) {
  char tmp[12];
  int n = 0;
  do {
    tmp[n++] = (char)('0' + (u % 10u));
    u /= 10u;
  } while (u != 0u);
  while (n > 0) *p++ = tmp[--n];
  return p;
}

static char* put_real(char* p, rl_real x) {
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  *p++ = ' ';
  return put_hex(p, u);
}

static char* put_count(char* p, uint64_t c) {
  *p++ = ' ';
  return put_u32(p, c > 0xffffffffu ? 0xffffffffu : (uint32_t)c);
}

/* "U " before every line of the unicycle run. */
static char* tag(char* p, int unicycle) {
  if (unicycle) {
    *p++ = 'U';
    *p++ = ' ';
  }
  return p;
}

static void snapshot(const rl_node* n, int32_t k, int i, const swarm_io* io, int unicycle) {
  char line[96];
  rl_real x[2], v[2], lx[2], lv[2];
  rl_node_state(n, x, v);
  rl_node_leader(n, lx, lv);
  char* p = tag(line, unicycle);
  *p++ = 'S';
  *p++ = ' ';
  p = put_u32(p, (uint32_t)k);
  *p++ = ' ';
  p = put_u32(p, (uint32_t)i);
  p = put_real(p, x[0]);
  p = put_real(p, x[1]);
  p = put_real(p, v[0]);
  p = put_real(p, v[1]);
  p = put_real(p, lx[0]);
  p = put_real(p, lx[1]);
  *p++ = '\n';
  *p = '\0';
  io->write(line);
}

static void statistics(const rl_node* n, int i, const swarm_io* io, int unicycle) {
  char line[256];
  rl_node_stats s;
  rl_node_get_stats(n, &s);
  char* p = tag(line, unicycle);
  *p++ = 'N';
  *p++ = ' ';
  p = put_u32(p, (uint32_t)i);
  p = put_count(p, s.ticks);
  p = put_count(p, s.accepted);
  for (int v = 1; v < RL_VERDICT_COUNT; ++v) p = put_count(p, s.rejected[v]);
  p = put_count(p, s.leader_outliers);
  p = put_count(p, s.leader_updates);
  p = put_count(p, (uint64_t)s.live_peers);
  *p++ = ' ';
  p = put_hex(p, s.flags);
  *p++ = '\n';
  *p = '\0';
  io->write(line);
}

/* The least distance between two of nodes[0..n)'s controlled points, below `least`. */
static rl_real least_pair(const rl_node* nodes, int n, rl_real least) {
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      rl_real a[2], b[2], va[2], vb[2];
      rl_node_state(&nodes[i], a, va);
      rl_node_state(&nodes[j], b, vb);
      const rl_real dx = a[0] - b[0], dy = a[1] - b[1];
      const rl_real d = sqrtf(dx * dx + dy * dy);
      if (d < least) least = d;
    }
  return least;
}

int swarm_run(rl_node* nodes, const swarm_io* io, int unicycle) {
  static const rl_real start[SW_N][2] = SW_START;
  static const rl_real heading[SW_N] = SW_U_HEADING;
  static const int32_t ops[SW_PROGRAM_LEN] = SW_PROGRAM_OPS;
  static const rl_real fx[SW_PROGRAM_LEN] = SW_PROGRAM_ARGS(SW_LEADER_FX);
  static const rl_real fy[SW_PROGRAM_LEN] = SW_PROGRAM_ARGS(SW_LEADER_FY);
  static unsigned char bus[SW_N][RL_STATE_MAX_BYTES]; /* the bus: what each node said last */
  rl_real least = 1e30f;
  const rl_real zero[2] = {0.0f, 0.0f};
  for (int i = 0; i < SW_N; ++i) {
    rl_node_params p;
    rl_node_params_default(&p);
    p.robot.alpha = SW_ALPHA;
    p.robot.ks = SW_KS;
    p.robot.kr = SW_KR;
    p.robot.q = SW_Q;
    p.robot.max_force = SW_MAX_FORCE;
    p.robot.dt = SW_DT;
    p.robot.leader_fx.ops = ops;
    p.robot.leader_fx.args = fx;
    p.robot.leader_fx.size = SW_PROGRAM_LEN;
    p.robot.leader_fy.ops = ops;
    p.robot.leader_fy.args = fy;
    p.robot.leader_fy.size = SW_PROGRAM_LEN;
    p.id = i + 1;
    p.period = SW_PERIOD;
    p.silent_timeout = SW_SILENT_TIMEOUT;
    p.consensus = SW_CONSENSUS;
    p.max_id = SW_MAX_ID;
    p.bounds.extent = SW_EXTENT;
    p.bounds.max_speed = SW_MAX_SPEED;
    p.bounds.max_charge = SW_MAX_CHARGE;
    p.bounds.leader_tolerance = SW_LEADER_TOLERANCE;
    if (unicycle) {
      p.body.model = RL_MODEL_UNICYCLE;
      p.body.lookahead = SW_U_LOOKAHEAD;
      p.body.max_speed = SW_U_MAX_SPEED;
      p.body.max_turn_rate = SW_U_MAX_TURN_RATE;
      p.body.min_separation = SW_U_MIN_SEPARATION;
      p.body.safety_gain = SW_U_GAIN;
      p.body.say_heading = 1;
    }
    if (rl_node_init(&nodes[i], &p) != RL_OK) return 1;
    if (unicycle) rl_node_start_pose(&nodes[i], start[i], heading[i], zero, zero, i == SW_N - 1);
    else rl_node_start(&nodes[i], start[i], zero, zero, zero, i == SW_N - 1);
  }
  for (int32_t k = 0; k < SW_TICKS; ++k) {
    const double now = (double)k * SW_PERIOD;
    const int n = k < SW_JOIN_TICK ? SW_N - 1 : SW_N; /* robot SW_N is not there before */
    for (int i = 0; i < n; ++i) io->tick(&nodes[i], now, 1, 0.0, bus[i]);
    for (int i = 0; i < n; ++i) /* every message to every other node */
      for (int j = 0; j < n; ++j)
        if (j != i) rl_node_receive(&nodes[j], bus[i], rl_node_message_size(&nodes[i]), i + 1, now);
    least = least_pair(nodes, n, least);
    if (k == SW_HOSTILE_TICK) { /* four bad frames for robot 1 */
      unsigned char bad[RL_STATE_MAX_BYTES];
      const size_t size = rl_node_message_size(&nodes[1]);
      static const unsigned char big[8] = {0xea, 0x8c, 0xa0, 0x39, 0x59, 0x3e, 0x29, 0x46}; /* 1e30 */
      int32_t v[4];
      v[0] = rl_node_receive(&nodes[0], bus[1], RL_STATE_BYTES - 12, 2, now); /* truncated */
      v[1] = rl_node_receive(&nodes[0], bus[2], size, 2, now);                /* 3's, on 2's key */
      memcpy(bad, bus[1], sizeof bad);
      memcpy(bad + 72, big, sizeof big); /* lx (little-endian f64 at offset 72) = 1e30 */
      v[2] = rl_node_receive(&nodes[0], bad, size, 2, now);
      v[3] = rl_node_receive(&nodes[0], bus[1], size, 2, now); /* again: a replay */
      char line[64];
      char* p = tag(line, unicycle);
      *p++ = 'H';
      for (int f = 0; f < 4; ++f) {
        *p++ = ' ';
        p = put_u32(p, (uint32_t)v[f]);
      }
      *p++ = '\n';
      *p = '\0';
      io->write(line);
    }
    if ((k + 1) % SW_EVERY == 0)
      for (int i = 0; i < SW_N; ++i) snapshot(&nodes[i], k, i, io, unicycle);
  }
  for (int i = 0; i < SW_N; ++i) statistics(&nodes[i], i, io, unicycle);
  char line[32];
  char* p = tag(line, unicycle);
  *p++ = 'D';
  p = put_real(p, least);
  *p++ = '\n';
  *p = '\0';
  io->write(line);
  return 0;
}
