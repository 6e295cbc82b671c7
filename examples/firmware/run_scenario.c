/* The firmware example's control loop: one robot through the C API, its team-mates held as last
 * heard and refreshed every SCN_TICK steps (examples/firmware/scenario.h). The host reference,
 * examples/firmware/check/check.cpp, does the same in double with the C++ core. */
#include "run_scenario.h"

#include <math.h>
#include <string.h>

#define SCN_LIT(x) x##f
#include "scenario.h"

static char* put_hex(char* p, uint32_t v) {
  static const char digits[] = "0123456789abcdef";
  for (int i = 7; i >= 0; --i) p[7 - i] = digits[(v >> (4 * i)) & 0xfu];
  return p + 8;
}

static char* put_dec(char* p, int32_t v) {
  char tmp[12];
  int n = 0;
  uint32_t u = v < 0 ? (uint32_t)(-(v + 1)) + 1u : (uint32_t)v;
  if (v < 0) *p++ = '-';
  do {
    tmp[n++] = (char)('0' + (u % 10u));
    u /= 10u;
  } while (u != 0u);
  while (n > 0) *p++ = tmp[--n];
  return p;
}

static uint32_t bits(rl_real x) {
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}

void scenario_format_force(char* buf, int32_t k, const rl_real f[2], rl_status st) {
  char* p = buf;
  *p++ = 'F';
  *p++ = ' ';
  p = put_dec(p, k);
  *p++ = ' ';
  p = put_hex(p, bits(f[0]));
  *p++ = ' ';
  p = put_hex(p, bits(f[1]));
  *p++ = ' ';
  p = put_hex(p, st);
  *p++ = '\n';
  *p = '\0';
}

int scenario_run(rl_robot* robot, const scenario_io* io) {
  static const rl_real mates[SCN_N_MATES][2] = SCN_MATE_OFFSETS;
  static const rl_real obs[SCN_N_OBSTACLES][4] = SCN_OBSTACLES;
  static const int32_t const_op[1] = {0};
  static const rl_real leader_fx[1] = {SCN_LEADER_FX};
  static const rl_real leader_fy[1] = {SCN_LEADER_FY};
  rl_params p;
  rl_params_default(&p);
  p.alpha = SCN_ALPHA;
  p.kr = SCN_KR;
  p.ks = SCN_KS;
  p.q = SCN_Q;
  p.max_force = SCN_MAX_FORCE;
  p.ra = SCN_RA;
  p.tau = SCN_TAU;
  p.dt = SCN_DT;
  p.leader_kp = SCN_KP;
  p.leader_tau = SCN_TAU;
  p.leader_ra = SCN_RA;
  p.leader_fx.ops = const_op;
  p.leader_fx.args = leader_fx;
  p.leader_fx.size = 1;
  p.leader_fy.ops = const_op;
  p.leader_fy.args = leader_fy;
  p.leader_fy.size = 1;
  if (rl_robot_init(robot, &p) != RL_OK) return 1;
  rl_obstacle o[SCN_N_OBSTACLES];
  for (int j = 0; j < SCN_N_OBSTACLES; ++j) {
    o[j].cx = obs[j][0];
    o[j].cy = obs[j][1];
    o[j].half_x = obs[j][2];
    o[j].half_y = obs[j][3];
  }
  if (rl_robot_set_obstacles(robot, o, SCN_N_OBSTACLES) != RL_OK) return 1;
  const rl_real vel[2] = {SCN_VX, SCN_VY};
  char line[64];
  for (int32_t k = 0; k < SCN_STEPS; ++k) {
    const rl_real t = (rl_real)k * SCN_DT;
    if (k % SCN_TICK == 0) { /* network tick: the leader's state and the team-mates' */
      const rl_real lp[2] = {SCN_LEADER_X + vel[0] * t, SCN_LEADER_Y + vel[1] * t};
      rl_robot_set_leader(robot, lp, vel);
      rl_neighbour nb[SCN_N_MATES];
      for (int i = 0; i < SCN_N_MATES; ++i) {
        nb[i].x = lp[0] + mates[i][0];
        nb[i].y = lp[1] + mates[i][1];
        nb[i].q = SCN_Q;
        nb[i].r_min = INFINITY;
        nb[i].active = 1;
      }
      if (rl_robot_set_neighbours(robot, nb, SCN_N_MATES) != RL_OK) return 1;
    }
    const rl_real self[2] = {SCN_ROBOT_X + vel[0] * t, SCN_ROBOT_Y + vel[1] * t};
    rl_robot_set_state(robot, self, vel); /* the replayed measurement */
    const rl_status st = io->step(robot, 1, t);
    rl_real f[2];
    rl_robot_force(robot, f);
    scenario_format_force(line, k, f, st);
    io->write(line);
  }
  rl_real x[2], v[2];
  rl_robot_get_state(robot, x, v);
  char* q = line;
  *q++ = 'P';
  for (int i = 0; i < 4; ++i) {
    *q++ = ' ';
    q = put_hex(q, bits(i < 2 ? x[i] : v[i - 2]));
  }
  *q++ = '\n';
  *q = '\0';
  io->write(line);
  return 0;
}
