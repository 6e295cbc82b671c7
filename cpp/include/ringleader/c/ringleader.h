/* ringleader C API: one robot's onboard controller (ringleader::Onboard<float, N, M> in
 * ringleader/onboard.hpp) for C firmware. Single precision, no heap, no exceptions: the robot lives
 * in an opaque block of storage whose size is known at compile time, so it can be declared
 * statically:
 *
 *   static rl_robot robot;                 // zero-initialised; rl_robot_init() makes it usable
 *   rl_params p; rl_params_default(&p); p.dt = 0.01f;
 *   rl_status st = rl_robot_init(&robot, &p);
 *   rl_robot_set_neighbours(&robot, nb, n_nb);
 *   rl_robot_set_obstacles(&robot, obs, n_obs);  // (rectangles; with convex polygons:
 *                                                // rl_robot_set_obstacle_shapes())
 *   st = rl_robot_step(&robot, 1, t);       // control force, then own and leader-copy dynamics
 *   rl_real f[2]; rl_robot_force(&robot, f);
 *
 * Every call is allocation-free and never fails silently: a status (bit flags, RL_* below, equal
 * to ringleader::StatusFlag) says what happened; the force is always finite.
 *
 * Capacities are fixed when the library is built (CMake: RINGLEADER_MAX_NEIGHBOURS,
 * RINGLEADER_MAX_OBSTACLES; the ringleader::c target passes them on to its users as RL_MAX_*).
 * docs/firmware.md says how to change them. */
#ifndef RINGLEADER_C_RINGLEADER_H
#define RINGLEADER_C_RINGLEADER_H

#include <stddef.h>
#include <stdint.h>

#ifndef RL_MAX_NEIGHBOURS
#define RL_MAX_NEIGHBOURS 16 /* others one robot holds */
#endif
#ifndef RL_MAX_OBSTACLES
#define RL_MAX_OBSTACLES 4 /* obstacles (each with its own direction latch) */
#endif
#ifndef RL_MAX_PROGRAM_CODE
#define RL_MAX_PROGRAM_CODE 64 /* force-program instructions (docs/design.md bytecode) */
#endif

/* Storage of one robot, in bytes: an upper bound on sizeof(the C++ object), checked by a
 * static_assert in the library (which also checks it is not loose by more than 256 bytes). */
#define RL_ROBOT_BYTES \
  (4 * (8 * (RL_MAX_PROGRAM_CODE) + 4) + 272 + 40 * (RL_MAX_NEIGHBOURS) + 48 * (RL_MAX_OBSTACLES))

#ifdef __cplusplus
extern "C" {
#endif

typedef float rl_real;
typedef uint32_t rl_status;

/* Status flags (bitwise OR). */
#define RL_OK 0u
#define RL_INSIDE_ELLIPSE (1u << 0)         /* on/inside an obstacle's minimum ellipse */
#define RL_NON_FINITE_INPUT (1u << 1)       /* a NaN/Inf input was ignored */
#define RL_EXPRESSION_NON_FINITE (1u << 2)  /* a force program gave NaN/Inf (component set to 0) */
#define RL_SATURATED (1u << 3)              /* |f| scaled down to max_force */
#define RL_AT_CENTRE (1u << 4)              /* exactly at the formation circle's centre */
#define RL_COINCIDENT (1u << 5)             /* a neighbour closer than min_distance */
#define RL_CAPACITY_EXCEEDED (1u << 6)      /* more neighbours/obstacles than the capacity */
#define RL_NON_FINITE_OUTPUT (1u << 7)      /* the force was not finite; zero instead */
#define RL_INVALID_ARGUMENT (1u << 8)       /* out of range / not initialised; nothing changed */
#define RL_SAFETY_ACTIVE (1u << 12)         /* the safety filter changed the command */
#define RL_SAFETY_INFEASIBLE (1u << 13)     /* no command satisfied every barrier: it braked */

#define RL_FIELD_ROTATIONAL 0  /* the paper's rotational field (eq. 16-21) */
#define RL_FIELD_TRADITIONAL 1 /* radial field (Fig. 4, dashed) */
#define RL_MODE_FORMATION 0    /* desired force: the virtual structure (eq. 9) */
#define RL_MODE_OWN_FORCE 1    /* desired force: the robot's own program (Example 2) */

/* A force-program component in the bytecode of docs/design.md: size instructions (ops[i],
 * args[i]); size 0 means the constant 0. Read (copied) by rl_robot_init() only. */
typedef struct rl_program {
  const int32_t* ops;
  const rl_real* args;
  int32_t size;
} rl_program;

/* Everything rl_robot_init() needs. rl_params_default() fills in the C++ defaults. */
typedef struct rl_params {
  /* formation and controller (eq. 5, 6, 21-23; paper-notes items 5, 7) */
  rl_real alpha;        /* formation circle radius */
  rl_real kr;           /* repulsion gain */
  rl_real min_distance; /* softening distance of the charges' push */
  rl_real ks;           /* this robot's circle gain */
  rl_real q;            /* this robot's charge */
  rl_real max_force;    /* |f| limit; <= 0: none */
  rl_real ra;           /* active-region radius */
  rl_real tau;          /* blend constant */
  rl_real r_floor;      /* floor on r_k at/inside the ellipse */
  int32_t field;        /* RL_FIELD_* */
  int32_t mode;         /* RL_MODE_* */
  rl_program own_fx, own_fy; /* used when mode == RL_MODE_OWN_FORCE */
  /* body model, eq. (1), shared by the robot and its copy of the leader */
  rl_real mass, damping, kd;
  rl_real dt; /* physics sub-step */
  /* virtual leader, eq. (10) and section IV-B */
  int32_t has_leader;   /* 0: no leader (centre at the origin, no leader dynamics) */
  int32_t leader_fixed; /* 1: fixed centre (Example 1) */
  rl_real leader_kp; /* feedback gain (>= 0), with the controller's ra and tau above */
  rl_real leader_tau, leader_ra; /* kept for source compatibility: must equal tau and ra */
  rl_program leader_fx, leader_fy;
} rl_params;

/* What a robot knows of another one. r_min: that robot's least obstacle radius (for the leader
 * feedback; NaN or +Inf if unknown). active: 0 for a frozen robot (it still repels). */
typedef struct rl_neighbour {
  rl_real x, y, q, r_min;
  int32_t active;
} rl_neighbour;

/* An axis-aligned rectangular obstacle: centre and half sizes (> 0). */
typedef struct rl_obstacle {
  rl_real cx, cy, half_x, half_y;
} rl_obstacle;

/* A convex polygon obstacle (either orientation): n_vertices vertices in order round it, vertex
 * k at (xy[2 k], xy[2 k + 1]). The core replaces it by its minimum-area enclosing ellipse
 * (ringleader/polygon.hpp: Khachiyan's algorithm, in double, once when it is set, never in the
 * control step), which takes the place of Lemma 2's rectangle ellipse in the rotational field and
 * the safety filter. */
#define RL_MAX_POLYGON_VERTICES 16
typedef struct rl_polygon {
  const rl_real* xy;
  int32_t n_vertices; /* 3..RL_MAX_POLYGON_VERTICES */
} rl_polygon;

/* Why a polygon was refused (ringleader::PolygonCheck; 0: it was not). */
#define RL_POLYGON_OK 0
#define RL_POLYGON_TOO_FEW 1     /* fewer than 3 vertices (or xy NULL) */
#define RL_POLYGON_TOO_MANY 2    /* more than RL_MAX_POLYGON_VERTICES */
#define RL_POLYGON_NON_FINITE 3  /* a vertex with NaN/Inf */
#define RL_POLYGON_DEGENERATE 4  /* a repeated vertex, three collinear ones, or zero area */
#define RL_POLYGON_NOT_CONVEX 5  /* turns both ways, or winds more than once (a star) */

/* The ellipse the core puts in the place of *poly: out[0..5) = centre x, y, semi-axes a, b and
 * the angle (rad) of the a axis from +x. Returns RL_POLYGON_* (out untouched unless OK). */
int32_t rl_polygon_ellipse(const rl_polygon* poly, rl_real out[5]);

/* One robot: opaque, suitably aligned storage; declare it anywhere (static, stack, struct). */
typedef struct rl_robot {
  union {
    unsigned char bytes[RL_ROBOT_BYTES];
    double align_d;
    int64_t align_i;
    void* align_p;
  } u;
} rl_robot;

/* sizeof the C++ object actually used (<= RL_ROBOT_BYTES). */
size_t rl_robot_storage_size(void);

void rl_params_default(rl_params* p);

/* Build the robot in *r from *p: state, leader copy and neighbours zero, no obstacles.
 * RL_INVALID_ARGUMENT (robot left unusable) if a parameter or program is invalid. */
rl_status rl_robot_init(rl_robot* r, const rl_params* p);

void rl_robot_set_state(rl_robot* r, const rl_real p[2], const rl_real v[2]);
void rl_robot_get_state(const rl_robot* r, rl_real p[2], rl_real v[2]);
void rl_robot_set_leader(rl_robot* r, const rl_real p[2], const rl_real v[2]);
void rl_robot_get_leader(const rl_robot* r, rl_real p[2], rl_real v[2]);
void rl_robot_set_frozen(rl_robot* r, int32_t frozen);
/* Forget the direction latches and the frozen formation force (as at power-on). */
void rl_robot_reset(rl_robot* r);

/* Held until the next call. More than RL_MAX_NEIGHBOURS: the rest ignored, RL_CAPACITY_EXCEEDED;
 * NaN/Inf or negative charge: that entry dropped, RL_NON_FINITE_INPUT. */
rl_status rl_robot_set_neighbours(rl_robot* r, const rl_neighbour* nb, int32_t n);
/* Copied; resets the latches. A half size <= 0: RL_INVALID_ARGUMENT, nothing changed. */
rl_status rl_robot_set_obstacles(rl_robot* r, const rl_obstacle* obs, int32_t n);
/* Rectangles and convex polygons: obstacles rects[0..n_rects), then polys[0..n_polys) (each its
 * minimum-area ellipse, as rl_polygon_ellipse()); otherwise as rl_robot_set_obstacles(). A
 * refused polygon: RL_INVALID_ARGUMENT, nothing changed, and (why not NULL) *why its RL_POLYGON_*
 * reason (RL_POLYGON_OK otherwise). Every polygon is checked, even past the capacity. */
rl_status rl_robot_set_obstacle_shapes(rl_robot* r, const rl_obstacle* rects, int32_t n_rects,
                                       const rl_polygon* polys, int32_t n_polys, int32_t* why);

/* n_sub physics sub-steps from mission time t0: the control force from the robot's own fresh
 * state and the held knowledge, then the exact ZOH step of the robot and its leader copy.
 * Returns the OR of the steps' flags (also kept for rl_robot_status()). */
rl_status rl_robot_step(rl_robot* r, int32_t n_sub, rl_real t0);

/* The force of the last control step (finite), and that step's status. */
void rl_robot_force(const rl_robot* r, rl_real f[2]);
rl_status rl_robot_status(const rl_robot* r);
/* This robot's least obstacle radius at the last step (+Inf without obstacles): what it tells
 * the others as their r_min. */
rl_real rl_robot_min_obstacle_radius(const rl_robot* r);

/* ---------------------------------------------------------------------------------------------
 * A robot in a swarm: the robot node (ringleader::Node<float, RL_MAX_NEIGHBOURS, RL_MAX_OBSTACLES,
 * RL_NODE_HISTORY> in ringleader/node.hpp). Everything one robot does between the bytes it
 * receives and the force it applies: decoding the peers' state messages (docs/protocol.md, state
 * message v1, RL_STATE_BYTES bytes), the plausibility, replay and identity rules, what it knows of
 * its peers (sample and hold, expiry after silent_timeout), its own dynamics and controller (the
 * rl_robot above), its leader copy with the median agreement and the IV-B feedback, joining a
 * running mission, leaving, and its own state message. The loop, once per control period:
 *
 *   static rl_node node;
 *   rl_node_params p; rl_node_params_default(&p); p.id = 3; ... ; rl_node_init(&node, &p);
 *   rl_node_start(&node, pos, vel, leader_pos, leader_vel, 0);
 *   for (;;) {
 *     while (a message m of n bytes arrived on robot k's key)
 *       rl_node_receive(&node, m, n, k, now);             (a verdict, RL_VERDICT_*)
 *     rl_status st = rl_node_tick(&node, now, 1, wall, out); (send out[0..RL_STATE_BYTES))
 *     rl_node_force(&node, f);                              (apply f until the next tick)
 *   }
 *
 * Times (now, wall, the bounds' tolerances) are double: mission seconds stay exact to well below a
 * period after hours, which a float would not (at t = 1e4 s a float's step is 1e-3 s). Every call
 * is allocation-free; on storage rl_node_init() has not accepted, calls do nothing and say so. */

#ifndef RL_NODE_HISTORY
#define RL_NODE_HISTORY 64 /* ticks of its own leader copy a node keeps for the agreement */
#endif
#define RL_STATE_BYTES 112     /* one state message v1 */
#define RL_STATE_MAX_BYTES 128 /* one state message v2 (a unicycle that says its heading) */
#define RL_MAX_OUTSIDE 32  /* ids a node may list as outside the formation (own-force robots) */

/* Storage of one node, in bytes: an upper bound on sizeof(the C++ object) (the same on 32- and
 * 64-bit targets: it holds no pointer), checked by a static_assert in the library, which also
 * checks it is not loose by more than 512 bytes. Per neighbour: its peer-table slot (the last
 * message, decoded), the held knowledge (the safety filter's view of it included) and the
 * agreement's workspace; per history tick: a
 * leader copy (4 doubles) and its tick number; per instruction: 8 copies (the parameters' and
 * the loop's force programs, 2 components each). */
#define RL_NODE_BYTES                                                                   \
  (2976 + 64 * (RL_MAX_PROGRAM_CODE) + 312 * (RL_MAX_NEIGHBOURS) + 48 * (RL_MAX_OBSTACLES) + \
   40 * (RL_NODE_HISTORY))

/* Node status flags of rl_node_tick() (besides the control step's RL_* above). */
#define RL_PEER_REJECTED (1u << 9)   /* a message since the last tick was rejected (a verdict) */
#define RL_LEADER_OUTLIER (1u << 10) /* a peer's leader copy too far from ours to average in */
#define RL_AWAITING_LEADER (1u << 11) /* joining: no leader copy heard yet, the robot holds still */

/* Verdicts of rl_node_receive() (why a message was not used; 0: it was), ringleader::wire. */
#define RL_VERDICT_ACCEPTED 0
#define RL_VERDICT_TRUNCATED 1   /* shorter than RL_STATE_BYTES */
#define RL_VERDICT_OVERSIZED 2   /* longer than RL_STATE_BYTES */
#define RL_VERDICT_MALFORMED 3   /* bad magic/version/status/flags, id 0, q < 0 or r_min < 0 */
#define RL_VERDICT_NONFINITE 4   /* NaN/Inf in a float field */
#define RL_VERDICT_SPOOFED 5     /* the payload's id is not the id its key names */
#define RL_VERDICT_REPLAYED 6    /* older incarnation, or same incarnation and seq <= the last */
#define RL_VERDICT_SELF 7        /* carries the receiver's own id */
#define RL_VERDICT_DEAD 8        /* said before its sender's liveliness token went away */
#define RL_VERDICT_CAPACITY 9    /* the peer table is full of live peers */
#define RL_VERDICT_FOREIGN 10    /* an id above the mission's largest (max_id) */
#define RL_VERDICT_IMPLAUSIBLE 11 /* outside the plausibility bounds */
#define RL_VERDICT_FUTURE 12     /* stamped further ahead of our clock than stamp_tolerance */
#define RL_VERDICT_COUNT 13
#define RL_VERDICT_INVALID (-1)  /* not a verdict: the node is not initialised */

/* The status byte of a state message (byte 3). */
#define RL_SAYS_ACTIVE 0
#define RL_SAYS_FROZEN 1
#define RL_SAYS_LEAVING 2
#define RL_SAYS_JOINING 3

/* What a peer's message may claim before the node uses it (docs/protocol.md, "What a peer can
 * make a robot do"). Positions nondimensional, speeds per mission second, times mission s. */
typedef struct rl_bounds {
  double cx, cy;           /* workspace centre */
  double extent;           /* |x - cx|, |y - cy| of the state and the leader copy at most this */
  double max_speed;        /* |v| of the state and of the leader copy at most this */
  double max_charge;       /* q at most this (eq. 6) */
  double stamp_tolerance;  /* a stamp at most this far ahead of our clock */
  double leader_tolerance; /* a leader copy farther than this from ours is not averaged in */
} rl_bounds;

/* The body and the safety filter of a node (docs/design.md, "Unicycle robots and the safety
 * filter"; RobotParams in onboard.hpp). The defaults (rl_node_params_default): the paper's point
 * mass, no filter. A unicycle's controlled point (rl_node_state, the messages' x, y, vx, vy) is
 * its look-ahead point; rl_node_pose gives its axle centre, heading and command. */
#define RL_MODEL_POINT 0
#define RL_MODEL_UNICYCLE 1
typedef struct rl_body {
  int32_t model;          /* RL_MODEL_POINT or RL_MODEL_UNICYCLE */
  rl_real lookahead;      /* l > 0: the controlled point ahead of the axle (unicycle) */
  rl_real max_speed;      /* |v| bound, > 0 (1e30: none) */
  rl_real max_turn_rate;  /* |omega| bound (rad per mission s), > 0 (1e30: none) */
  rl_real wheel_base;     /* >= 0 (0: no wheel-speed limit) */
  rl_real max_wheel_speed; /* |v +- omega wheel_base / 2| bound, > 0 */
  rl_real min_separation; /* safety filter: least distance to a neighbour, >= 0 (0: none) */
  rl_real obstacle_margin; /* safety filter: least distance outside an obstacle's ellipse, >= 0 */
  rl_real safety_gain;    /* gamma > 0 (per mission s) */
  int32_t say_heading;    /* != 0: a unicycle says state message v2 (RL_STATE_MAX_BYTES, with its
                             heading); the caller's tick buffer must then hold RL_STATE_MAX_BYTES.
                             0: v1 (RL_STATE_BYTES), whose fields are all its peers need. */
} rl_body;

/* Everything rl_node_init() needs. rl_node_params_default() fills in the C++ defaults (and
 * rl_params_default()'s for robot). */
typedef struct rl_node_params {
  rl_params robot;       /* its controller, body model and leader, as for rl_robot_init();
                            robot.dt is the physics sub-step */
  int32_t id;            /* 1..max_id */
  uint32_t incarnation;  /* a restarted robot says a larger one */
  double period;         /* control period (mission s), a whole number of robot.dt */
  double silent_timeout; /* a peer silent this long is forgotten (receiver s) */
  double consensus;      /* leader agreement gain, 0..1 (0: none) */
  int32_t max_id;        /* ids above are not of this mission (RL_VERDICT_FOREIGN) */
  rl_bounds bounds;
  uint16_t outside[RL_MAX_OUTSIDE]; /* peers outside the formation (their own desired force) */
  int32_t n_outside;
  rl_body body; /* the paper's point mass, unfiltered, by default */
} rl_node_params;

/* Statistics of a node (fixed size). */
typedef struct rl_node_stats {
  uint64_t ticks;
  uint64_t accepted;                  /* messages taken in */
  uint64_t rejected[RL_VERDICT_COUNT]; /* by verdict ([RL_VERDICT_ACCEPTED] is 0) */
  uint64_t leader_outliers;           /* peer leader copies not averaged in */
  uint64_t leader_updates;            /* ticks at which the agreement moved our copy */
  int32_t live_peers;                 /* peers known now */
  rl_status flags;                    /* OR of every tick's status */
} rl_node_stats;

/* One node: opaque, suitably aligned storage; declare it anywhere (static, stack, struct). */
typedef struct rl_node {
  union {
    unsigned char bytes[RL_NODE_BYTES];
    double align_d;
    int64_t align_i;
    void* align_p;
  } u;
} rl_node;

/* sizeof the C++ object actually used (<= RL_NODE_BYTES). */
size_t rl_node_storage_size(void);

void rl_node_params_default(rl_node_params* p);

/* Build the node in *n from *p (state and leader copy zero, no peers, no obstacles); then
 * rl_node_start(). RL_INVALID_ARGUMENT (node left unusable) if a parameter is out of range. */
rl_status rl_node_init(rl_node* n, const rl_node_params* p);
/* Copied; as rl_robot_set_obstacles(). */
rl_status rl_node_set_obstacles(rl_node* n, const rl_obstacle* obs, int32_t count);
/* Copied; as rl_robot_set_obstacle_shapes(). */
rl_status rl_node_set_obstacle_shapes(rl_node* n, const rl_obstacle* rects, int32_t n_rects,
                                      const rl_polygon* polys, int32_t n_polys, int32_t* why);

/* Where it starts: its own state and its leader copy; joining != 0: it joins a running mission
 * (holds still, says RL_SAYS_JOINING and adopts the median of the first leader copies it hears,
 * or keeps its own after silent_timeout with none). Forgets peers and statistics. */
void rl_node_start(rl_node* n, const rl_real self_p[2], const rl_real self_v[2],
                   const rl_real leader_p[2], const rl_real leader_v[2], int32_t joining);
/* The same for a unicycle (body.model RL_MODEL_UNICYCLE): at rest with its axle centre at
 * axle[0..1] and heading theta (rad). (A point mass starts at axle at rest.) */
void rl_node_start_pose(rl_node* n, const rl_real axle[2], rl_real theta, const rl_real leader_p[2],
                        const rl_real leader_v[2], int32_t joining);
/* Back to the last rl_node_start() (as at power-on). */
void rl_node_reset(rl_node* n);

/* One message of len bytes that arrived on robot key_id's key (-1: no key check) at our time
 * `now`: its verdict (RL_VERDICT_*; counted), or RL_VERDICT_INVALID. */
int32_t rl_node_receive(rl_node* n, const unsigned char* bytes, size_t len, int32_t key_id,
                        double now);
/* A relay batch (docs/protocol.md, "Relays"): every record as by rl_node_receive(). Call
 * rl_node_begin_batches() once per tick before its batches. Returns the number of records, -1 for
 * a malformed batch (nothing taken in) or an uninitialised node. */
int32_t rl_node_receive_batch(rl_node* n, const unsigned char* bytes, size_t len, double now);
void rl_node_begin_batches(rl_node* n);
/* Peer id's liveliness token appeared (alive != 0) or went away, at our time `now`. */
void rl_node_presence(rl_node* n, int32_t id, int32_t alive, double now);

/* One control tick at mission time `now`: forget the silent, agree on the leader, write our
 * state message stamped `now` into out[0..rl_node_message_size()) (RL_STATE_BYTES; a unicycle
 * with body.say_heading: RL_STATE_MAX_BYTES) (wall: our wall clock, statistics only),
 * then, if advance != 0, the control force and dynamics to now + period. Returns the tick's
 * status (RL_* flags; RL_INVALID_ARGUMENT and nothing written if not initialised or out is
 * NULL). */
rl_status rl_node_tick(rl_node* n, double now, int32_t advance, double wall, unsigned char* out);

/* Bytes of the state message rl_node_tick() writes (0 if not initialised). */
size_t rl_node_message_size(const rl_node* n);
/* A unicycle's axle centre x, y, heading theta (rad), command v and omega (zeros for a point
 * mass or an uninitialised node). */
void rl_node_pose(const rl_node* n, rl_real pose[5]);

/* The force of the last control step (finite), its own state, its leader copy. */
void rl_node_force(const rl_node* n, rl_real f[2]);
void rl_node_state(const rl_node* n, rl_real p[2], rl_real v[2]);
void rl_node_leader(const rl_node* n, rl_real p[2], rl_real v[2]);

/* Hold still and say RL_SAYS_FROZEN (frozen != 0), or resume. */
void rl_node_set_frozen(rl_node* n, int32_t frozen);
/* Say RL_SAYS_LEAVING from the next message on (peers forget us when they receive it). */
void rl_node_leave(rl_node* n);

/* Its statistics (zeros if not initialised). */
void rl_node_get_stats(const rl_node* n, rl_node_stats* out);

#ifdef __cplusplus
}
#endif

#endif /* RINGLEADER_C_RINGLEADER_H */
