// ringleader C API (cpp/include/ringleader/c/ringleader.h) over ringleader::Onboard<float, N, M>.
// Translation only: no control logic here. Placement-new into the caller's storage; no heap, no
// exceptions, no RTTI, no static data.
#include "ringleader/c/ringleader.h"

#ifndef RINGLEADER_MAX_PROGRAM_CODE
#define RINGLEADER_MAX_PROGRAM_CODE RL_MAX_PROGRAM_CODE
#endif

#include <cmath>
#include <cstddef>
#include <limits>
#include <new>
#include <type_traits>

#include "ringleader/onboard.hpp"

namespace {

using S = float;
using Robot = ringleader::Onboard<S, RL_MAX_NEIGHBOURS, RL_MAX_OBSTACLES>;
constexpr std::uint32_t kMagic = 0x524c4452u;  // "RLDR": rl_robot_init() succeeded

struct Impl {
  Robot robot;
  rl_status last;
  std::uint32_t magic;
};

static_assert(std::is_same<rl_real, S>::value, "the C API is single precision");
static_assert(sizeof(Impl) <= sizeof(rl_robot), "RL_ROBOT_BYTES too small for this build");
static_assert(sizeof(rl_robot) - sizeof(Impl) <= 256, "RL_ROBOT_BYTES needlessly loose");
static_assert(alignof(Impl) <= alignof(rl_robot), "rl_robot under-aligned");
static_assert(RL_MAX_PROGRAM_CODE == ringleader::Program<S>::kMaxCode,
              "RL_MAX_PROGRAM_CODE must equal RINGLEADER_MAX_PROGRAM_CODE");
static_assert(RL_OK == ringleader::kOk && RL_INSIDE_ELLIPSE == ringleader::kInsideEllipse &&
                  RL_NON_FINITE_INPUT == ringleader::kNonFiniteInput &&
                  RL_EXPRESSION_NON_FINITE == ringleader::kExpressionNonFinite &&
                  RL_SATURATED == ringleader::kSaturated && RL_AT_CENTRE == ringleader::kAtCentre &&
                  RL_COINCIDENT == ringleader::kCoincident &&
                  RL_CAPACITY_EXCEEDED == ringleader::kCapacityExceeded &&
                  RL_NON_FINITE_OUTPUT == ringleader::kNonFiniteOutput &&
                  RL_INVALID_ARGUMENT == ringleader::kInvalidArgument,
              "C status flags must equal ringleader::StatusFlag");

Impl* impl(rl_robot* r) {
  if (r == nullptr) return nullptr;
  Impl* p = std::launder(static_cast<Impl*>(static_cast<void*>(r)));
  return p->magic == kMagic ? p : nullptr;
}
const Impl* impl(const rl_robot* r) {
  if (r == nullptr) return nullptr;
  const Impl* p = std::launder(static_cast<const Impl*>(static_cast<const void*>(r)));
  return p->magic == kMagic ? p : nullptr;
}

ringleader::Vec2<S> vec(const rl_real v[2]) { return ringleader::Vec2<S>(v[0], v[1]); }

bool load(ringleader::Program<S>& out, const rl_program& in) {
  if (in.size == 0) {
    out = ringleader::Program<S>::constant(S(0));
    return true;
  }
  if (in.ops == nullptr || in.args == nullptr) return false;
  return out.assign(in.ops, in.args, in.size);
}

}  // namespace

extern "C" {

size_t rl_robot_storage_size(void) { return sizeof(Impl); }

void rl_params_default(rl_params* p) {
  if (p == nullptr) return;
  const ringleader::ControllerParams<S> cp{};
  const ringleader::BodyModel<S> m{};
  const ringleader::LeaderParams<S> lp{};
  *p = rl_params{};
  p->alpha = cp.formation.alpha;
  p->kr = cp.formation.kr;
  p->min_distance = cp.formation.min_distance;
  p->ks = cp.ks;
  p->q = cp.q;
  p->max_force = cp.max_force;
  p->ra = cp.avoidance.ra;
  p->tau = cp.avoidance.tau;
  p->r_floor = cp.avoidance.r_floor;
  p->field = static_cast<int32_t>(cp.avoidance.field);
  p->mode = static_cast<int32_t>(cp.mode);
  p->mass = m.mass;
  p->damping = m.damping;
  p->kd = m.kd;
  p->dt = S(1e-3);
  p->has_leader = 1;
  p->leader_fixed = lp.fixed ? 1 : 0;
  p->leader_kp = lp.kp;
  p->leader_tau = cp.avoidance.tau;
  p->leader_ra = cp.avoidance.ra;
}

rl_status rl_robot_init(rl_robot* r, const rl_params* p) {
  if (r == nullptr) return RL_INVALID_ARGUMENT;
  Impl* im = ::new (static_cast<void*>(r)) Impl{};
  im->last = RL_OK;
  im->magic = 0;
  if (p == nullptr) return RL_INVALID_ARGUMENT;
  // An int32 outside the enums' range would not survive the cast to int8 intact.
  if (p->field != RL_FIELD_ROTATIONAL && p->field != RL_FIELD_TRADITIONAL) return RL_INVALID_ARGUMENT;
  if (p->mode != RL_MODE_FORMATION && p->mode != RL_MODE_OWN_FORCE) return RL_INVALID_ARGUMENT;
  ringleader::ControllerParams<S> cp;
  cp.formation.alpha = p->alpha;
  cp.formation.kr = p->kr;
  cp.formation.min_distance = p->min_distance;
  cp.ks = p->ks;
  cp.q = p->q;
  cp.max_force = p->max_force;
  cp.avoidance.ra = p->ra;
  cp.avoidance.tau = p->tau;
  cp.avoidance.r_floor = p->r_floor;
  cp.avoidance.field = static_cast<ringleader::FieldKind>(p->field);
  cp.mode = static_cast<ringleader::DesiredMode>(p->mode);
  if (!load(cp.own_force.fx, p->own_fx) || !load(cp.own_force.fy, p->own_fy))
    return RL_INVALID_ARGUMENT;
  ringleader::BodyModel<S> m;
  m.mass = p->mass;
  m.damping = p->damping;
  m.kd = p->kd;
  ringleader::LeaderParams<S> lp;
  lp.fixed = p->leader_fixed != 0;
  lp.kp = p->leader_kp;
  // The leader feedback's r_a and tau are the controller's (one r_a, one tau: eq. 21-23, IV-B);
  // leader_ra and leader_tau are kept for source compatibility and must say the same.
  if (!(p->leader_tau == p->tau) || !(p->leader_ra == p->ra)) return RL_INVALID_ARGUMENT;
  if (!load(lp.program.fx, p->leader_fx) || !load(lp.program.fy, p->leader_fy))
    return RL_INVALID_ARGUMENT;
  // The one validation of each struct (also run by configure() below).
  if (ringleader::invalid_parameter(cp) != nullptr || ringleader::invalid_parameter(m) != nullptr ||
      ringleader::invalid_parameter(lp) != nullptr)
    return RL_INVALID_ARGUMENT;
  const rl_status st = im->robot.configure(cp, m, lp, p->has_leader != 0, p->dt);
  if (st != RL_OK) return st;
  im->magic = kMagic;
  return RL_OK;
}

void rl_robot_set_state(rl_robot* r, const rl_real p[2], const rl_real v[2]) {
  Impl* im = impl(r);
  if (im == nullptr || p == nullptr || v == nullptr) return;
  im->robot.set_state(ringleader::BodyState<S>{vec(p), vec(v)});
}

// Copy a body's state out to caller arrays (either may be null).
static void write_state(const ringleader::BodyState<S>& s, rl_real p[2], rl_real v[2]) {
  if (p != nullptr) {
    p[0] = s.p.x();
    p[1] = s.p.y();
  }
  if (v != nullptr) {
    v[0] = s.v.x();
    v[1] = s.v.y();
  }
}

void rl_robot_get_state(const rl_robot* r, rl_real p[2], rl_real v[2]) {
  const Impl* im = impl(r);
  if (im != nullptr) write_state(im->robot.state(), p, v);
}

void rl_robot_set_leader(rl_robot* r, const rl_real p[2], const rl_real v[2]) {
  Impl* im = impl(r);
  if (im == nullptr || p == nullptr || v == nullptr) return;
  im->robot.set_leader(ringleader::BodyState<S>{vec(p), vec(v)});
}

void rl_robot_get_leader(const rl_robot* r, rl_real p[2], rl_real v[2]) {
  const Impl* im = impl(r);
  if (im != nullptr) write_state(im->robot.leader(), p, v);
}

void rl_robot_set_frozen(rl_robot* r, int32_t frozen) {
  Impl* im = impl(r);
  if (im != nullptr) im->robot.set_frozen(frozen != 0);
}

void rl_robot_reset(rl_robot* r) {
  Impl* im = impl(r);
  if (im != nullptr) im->robot.reset();
}

rl_status rl_robot_set_neighbours(rl_robot* r, const rl_neighbour* nb, int32_t n) {
  Impl* im = impl(r);
  if (im == nullptr || n < 0 || (n > 0 && nb == nullptr)) return RL_INVALID_ARGUMENT;
  rl_status st = RL_OK;
  if (n > RL_MAX_NEIGHBOURS) {
    st |= RL_CAPACITY_EXCEEDED;
    n = RL_MAX_NEIGHBOURS;
  }
  ringleader::Neighbour<S> buf[RL_MAX_NEIGHBOURS];
  S r_min[RL_MAX_NEIGHBOURS];
  bool active[RL_MAX_NEIGHBOURS];
  for (int32_t i = 0; i < n; ++i) {
    buf[i].p = ringleader::Vec2<S>(nb[i].x, nb[i].y);
    buf[i].q = nb[i].q;
    r_min[i] = nb[i].r_min;
    active[i] = nb[i].active != 0;
  }
  return st | im->robot.set_neighbours(buf, r_min, active, n);
}

rl_status rl_robot_set_obstacles(rl_robot* r, const rl_obstacle* obs, int32_t n) {
  Impl* im = impl(r);
  if (im == nullptr || n < 0 || (n > 0 && obs == nullptr)) return RL_INVALID_ARGUMENT;
  rl_status st = RL_OK;
  if (n > RL_MAX_OBSTACLES) {
    st |= RL_CAPACITY_EXCEEDED;
    n = RL_MAX_OBSTACLES;
  }
  ringleader::Obstacle<S> buf[RL_MAX_OBSTACLES];
  for (int32_t j = 0; j < n; ++j) {
    if (!buf[j].set(ringleader::Vec2<S>(obs[j].cx, obs[j].cy),
                    ringleader::Vec2<S>(obs[j].half_x, obs[j].half_y)) ||
        !ringleader::all_finite(buf[j].center()))
      return RL_INVALID_ARGUMENT;
  }
  return st | im->robot.set_obstacles(buf, n);
}

rl_status rl_robot_step(rl_robot* r, int32_t n_sub, rl_real t0) {
  Impl* im = impl(r);
  if (im == nullptr || n_sub < 0) return RL_INVALID_ARGUMENT;
  im->last = im->robot.advance(n_sub, t0);
  return im->last;
}

void rl_robot_force(const rl_robot* r, rl_real f[2]) {
  const Impl* im = impl(r);
  if (f == nullptr) return;
  if (im == nullptr) {
    f[0] = f[1] = S(0);
    return;
  }
  const ringleader::Vec2<S>& v = im->robot.controller().force();
  f[0] = v.x();
  f[1] = v.y();
}

rl_status rl_robot_status(const rl_robot* r) {
  const Impl* im = impl(r);
  return im == nullptr ? RL_INVALID_ARGUMENT : im->last;
}

rl_real rl_robot_min_obstacle_radius(const rl_robot* r) {
  const Impl* im = impl(r);
  return im == nullptr ? std::numeric_limits<S>::infinity()
                       : im->robot.controller().min_obstacle_radius();
}

}  // extern "C"
