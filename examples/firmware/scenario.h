/* The firmware example's fixed scenario, shared by the firmware (C, float, through the C API)
 * and the host reference (C++, double, ringleader::Onboard<double> directly).
 *
 * One robot with the paper's Scenario 3 gains replays a fixed path, as if its estimator measured
 * it: at step k its state is p0 + v t, v (t = k dt), set before the control step. Every SCN_TICK
 * steps a network tick brings the leader's state (on its own fixed path) and the three
 * team-mates' positions (on the circle about the leader), held until the next tick; in between,
 * the robot runs its own copy of the leader (force program (8, 8), feedback kp = 10). Its path
 * passes an obstacle's active region (entry, direction latch, frozen formation force, exit, blend
 * back); a second obstacle is far off. Each step's force is printed.
 *
 * A replayed path (rather than the robot's own integrated one) keeps the comparison about the
 * control law: float and double then differ only by the law's rounding, not by two integrations
 * drifting apart over hundreds of steps.
 *
 * Numbers are written through SCN_LIT(x), which the includer defines (x##f for float, x for
 * double), so both builds read the same decimal constants. */
#ifndef RINGLEADER_FIRMWARE_SCENARIO_H
#define RINGLEADER_FIRMWARE_SCENARIO_H

#define SCN_STEPS 800
#define SCN_TICK 25 /* steps between two network ticks */
#define SCN_N_MATES 3
#define SCN_N_OBSTACLES 2

#define SCN_DT SCN_LIT(0.01)
#define SCN_ALPHA SCN_LIT(3.0)
#define SCN_KR SCN_LIT(10.0)
#define SCN_KS SCN_LIT(100.0)
#define SCN_Q SCN_LIT(10.0)
#define SCN_MAX_FORCE SCN_LIT(1000.0)
#define SCN_RA SCN_LIT(1.0)
#define SCN_TAU SCN_LIT(4.0)
#define SCN_KP SCN_LIT(10.0)
#define SCN_LEADER_FX SCN_LIT(8.0)
#define SCN_LEADER_FY SCN_LIT(8.0)

/* the robot's replayed path and the leader's path: p0 + v t */
#define SCN_ROBOT_X SCN_LIT(14.0)
#define SCN_ROBOT_Y SCN_LIT(14.0)
#define SCN_LEADER_X SCN_LIT(12.0)
#define SCN_LEADER_Y SCN_LIT(13.0)
#define SCN_VX SCN_LIT(1.6)
#define SCN_VY SCN_LIT(0.6)

/* team-mates: offsets from the leader (on the circle of radius alpha) */
#define SCN_MATE_OFFSETS \
  {{SCN_LIT(0.0), SCN_LIT(3.0)}, {SCN_LIT(-3.0), SCN_LIT(0.0)}, {SCN_LIT(0.0), SCN_LIT(-3.0)}}

/* obstacles: cx, cy, half_x, half_y */
#define SCN_OBSTACLES                                          \
  {{SCN_LIT(20.0), SCN_LIT(19.0), SCN_LIT(2.0), SCN_LIT(1.5)}, \
   {SCN_LIT(60.0), SCN_LIT(10.0), SCN_LIT(3.0), SCN_LIT(3.0)}}

#endif
