/* The firmware example's swarm, shared by the firmware (C, float, through the C API's rl_node_*)
 * and the host reference (C++, double, ringleader::Node<double> directly).
 *
 * SW_N robots, each a node, exchange their 112-byte state messages over an in-memory bus
 * (run_swarm.c): at every tick each node ticks (and says its message), then every message goes
 * to every other node before their next tick: a delay of one control period, no loss. The
 * virtual leader starts at rest at the origin and is pushed by (8, 4) e^{-t/2} (its force
 * program), so it moves off and comes to rest near (1.6, 0.8); every node runs its own copy of
 * it. Robots 1..SW_N-1 start scattered; robot SW_N joins the running mission at tick
 * SW_JOIN_TICK (it starts with a zero leader copy, says 'joining' and adopts the median of the
 * copies it hears). At tick SW_HOSTILE_TICK the bus also brings robot 1 four bad frames (a
 * truncated one, one forged for robot 3 on robot 2's key, one with a leader copy of 1e30, and a
 * replay), and robot 1 must reject each with its own verdict. The robots form the regular polygon
 * of SW_N sides about the leader, of the radius eq. (5)-(6) give (fw_check computes it).
 *
 * Gains: Scenario 1's ratio ks / (kr q^2) (the same polygon) at a tenth of its stiffness, with
 * one control step per period (dt = period = 0.02 s, 50 Hz): a float position's rounding then
 * moves the force by far less than 1e-4, so float and double stay within 1e-4 over the whole run
 * (with ks = 100 and dt = 0.002, a float robot at rest cannot resolve a velocity below
 * ulp(x) / (2 dt) ~ 6e-5, and the comparison would measure that, not the firmware).
 *
 * The swarm runs twice: point masses (the paper's robots), then unicycles (below).
 *
 * Numbers are written through SCN_LIT(x) (x##f for float, x for double). */
#ifndef RINGLEADER_FIRMWARE_SWARM_H
#define RINGLEADER_FIRMWARE_SWARM_H

#define SW_N 5
#define SW_TICKS 1500       /* 30 s */
#define SW_EVERY 50         /* ticks between two printed snapshots of every node */
#define SW_JOIN_TICK 250    /* robot SW_N joins at t = 5 s */
#define SW_HOSTILE_TICK 100 /* the bad frames, at t = 2 s */
#define SW_PERIOD 0.02      /* control period, mission s (double in both builds) */

#define SW_DT SCN_LIT(0.02) /* physics sub-step = the period: one control step per tick */
#define SW_ALPHA SCN_LIT(3.0)
#define SW_KS SCN_LIT(10.0)
#define SW_KR SCN_LIT(1.0)
#define SW_Q SCN_LIT(10.0)
#define SW_MAX_FORCE SCN_LIT(20.0)
#define SW_LEADER_FX SCN_LIT(8.0)
#define SW_LEADER_FY SCN_LIT(4.0)
#define SW_LEADER_DECAY SCN_LIT(-0.5) /* f_v = (FX, FY) exp(DECAY t) */

#define SW_SILENT_TIMEOUT 0.5
#define SW_CONSENSUS 0.1
#define SW_MAX_ID 16
#define SW_EXTENT 100.0
#define SW_MAX_SPEED 50.0
#define SW_MAX_CHARGE 100.0
#define SW_LEADER_TOLERANCE 1.0

/* The unicycle variant (SW_UNICYCLE runs, lines prefixed "U "): the same swarm of differential-
 * drive robots driven through their look-ahead points (docs/design.md, "Unicycle robots and the
 * safety filter"), each through the safety filter (pairs of look-ahead points at least
 * SW_U_MIN_SEPARATION apart, the deadlock tie-break of safety.hpp) and saying state message v2
 * with its heading (128 bytes on the bus). The start positions are the axle centres, at rest with
 * the headings SW_U_HEADING. SW_U_MIN_SEPARATION is below the final pentagon's side (3.618) but
 * above the least distance of the point-mass run's transient (2.79), so the filter binds on the
 * way (fw_check checks it did) and leaves the polygon as eq. (5)-(6) give it. */
#define SW_U_LOOKAHEAD SCN_LIT(0.2)
#define SW_U_MAX_SPEED SCN_LIT(3.0)
#define SW_U_MAX_TURN_RATE SCN_LIT(6.0) /* rad per mission s */
#define SW_U_MIN_SEPARATION SCN_LIT(3.2)
#define SW_U_GAIN SCN_LIT(4.0)
#define SW_U_HEADING {SCN_LIT(0.0), SCN_LIT(1.5), SCN_LIT(-2.0), SCN_LIT(3.0), SCN_LIT(0.5)}

/* start positions (at rest) */
#define SW_START                                                                             \
  {{SCN_LIT(4.0), SCN_LIT(1.0)}, {SCN_LIT(-2.0), SCN_LIT(3.0)}, {SCN_LIT(1.0), SCN_LIT(-4.0)}, \
   {SCN_LIT(-3.0), SCN_LIT(-2.0)}, {SCN_LIT(6.0), SCN_LIT(6.0)}}

/* The leader program of one component, c exp(DECAY t), in the bytecode of docs/design.md:
 * var t, const DECAY, mul, exp, const c, mul. */
#define SW_PROGRAM_OPS {1, 0, 4, 11, 0, 4}
#define SW_PROGRAM_LEN 6
#define SW_PROGRAM_ARGS(c) {SCN_LIT(4.0), SW_LEADER_DECAY, SCN_LIT(0.0), SCN_LIT(0.0), c, SCN_LIT(0.0)}

#endif
