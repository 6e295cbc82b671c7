/* ringleader C API: one robot's onboard controller (ringleader::Onboard<float, N, M> in
 * ringleader/onboard.hpp) for C firmware. Single precision, no heap, no exceptions: the robot lives
 * in an opaque block of storage whose size is known at compile time, so it can be declared
 * statically:
 *
 *   static rl_robot robot;                 // zero-initialised; rl_robot_init() makes it usable
 *   rl_params p; rl_params_default(&p); p.dt = 0.01f;
 *   rl_status st = rl_robot_init(&robot, &p);
 *   rl_robot_set_neighbours(&robot, nb, n_nb);
 *   rl_robot_set_obstacles(&robot, obs, n_obs);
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
  (4 * (8 * (RL_MAX_PROGRAM_CODE) + 4) + 208 + 20 * (RL_MAX_NEIGHBOURS) + 36 * (RL_MAX_OBSTACLES))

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
  /* formation and controller (eq. 5, 6, 21-23; NOTES items 5, 7) */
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

#ifdef __cplusplus
}
#endif

#endif /* RINGLEADER_C_RINGLEADER_H */
