// ringleader C API (cpp/include/ringleader/c/ringleader.h) over ringleader::Onboard<float, N, M>
// (rl_robot_*) and ringleader::Node<float, N, M, H> (rl_node_*).
// Translation only: no control logic here. Placement-new into the caller's storage; no heap, no
// exceptions, no RTTI, no static data.
#include "ringleader/c/ringleader.h"

// The minimum-area ellipse of a polygon (polygon.hpp: the outer products q q^T and d d^T of
// Eigen fixed-size vectors, lines 176 and 214) inlined into this file makes arm-none-eabi-g++
// -O2 (the firmware preset's strict warnings) report a "potential null pointer dereference"
// inside Eigen's evaluators (CoreEvaluators.h, mapbase_evaluator::coeff): a false positive of
// its value-range analysis on Eigen's own map of a fixed-size vector, with no pointer of ours
// on the path. GCC reports it at Eigen's line, whose pragma state is set before Eigen is
// included, so a push/pop around our polygon code does not reach it: -Wnull-dereference is off
// for this file only (every other target keeps it, test_polygon's build of the same ellipse
// code and the firmware example's own sources included).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wnull-dereference"
#endif

#ifndef RINGLEADER_MAX_PROGRAM_CODE
#define RINGLEADER_MAX_PROGRAM_CODE RL_MAX_PROGRAM_CODE
#endif

#include <cmath>
#include <cstddef>
#include <limits>
#include <new>
#include <type_traits>

#include "ringleader/node.hpp"
#include "ringleader/onboard.hpp"
#include "ringleader/polygon.hpp"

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

// rl_params -> the core's parameters of one robot (its controller, body model and leader), for
// rl_robot_init() and rl_node_init() alike. The core validates them (invalid_parameter(), also
// run by configure()); here only what the C types cannot say: an int32 outside the enums' range
// would not survive the cast to int8 intact, and leader_ra / leader_tau (kept for source
// compatibility) must say the controller's ra and tau (one r_a, one tau: eq. 21-23, IV-B).
bool robot_params(const rl_params& p, ringleader::ControllerParams<S>& cp,
                  ringleader::BodyModel<S>& m, ringleader::LeaderParams<S>& lp) {
  if (p.field != RL_FIELD_ROTATIONAL && p.field != RL_FIELD_TRADITIONAL) return false;
  if (p.mode != RL_MODE_FORMATION && p.mode != RL_MODE_OWN_FORCE) return false;
  cp.formation.alpha = p.alpha;
  cp.formation.kr = p.kr;
  cp.formation.min_distance = p.min_distance;
  cp.ks = p.ks;
  cp.q = p.q;
  cp.max_force = p.max_force;
  cp.avoidance.ra = p.ra;
  cp.avoidance.tau = p.tau;
  cp.avoidance.r_floor = p.r_floor;
  cp.avoidance.field = static_cast<ringleader::FieldKind>(p.field);
  cp.mode = static_cast<ringleader::DesiredMode>(p.mode);
  if (!load(cp.own_force.fx, p.own_fx) || !load(cp.own_force.fy, p.own_fy)) return false;
  m.mass = p.mass;
  m.damping = p.damping;
  m.kd = p.kd;
  lp.fixed = p.leader_fixed != 0;
  lp.kp = p.leader_kp;
  if (!(p.leader_tau == p.tau) || !(p.leader_ra == p.ra)) return false;
  if (!load(lp.program.fx, p.leader_fx) || !load(lp.program.fy, p.leader_fy)) return false;
  return ringleader::invalid_parameter(cp) == nullptr &&
         ringleader::invalid_parameter(m) == nullptr && ringleader::invalid_parameter(lp) == nullptr;
}

// rl_obstacle[0..n) -> Obstacle (through set(): a half size <= 0 or a non-finite one is refused).
bool obstacles(const rl_obstacle* obs, int32_t n, ringleader::Obstacle<S>* out) {
  for (int32_t j = 0; j < n; ++j) {
    if (!out[j].set(ringleader::Vec2<S>(obs[j].cx, obs[j].cy),
                    ringleader::Vec2<S>(obs[j].half_x, obs[j].half_y)) ||
        !ringleader::all_finite(out[j].center()))
      return false;
  }
  return true;
}

using Polygon = ringleader::ConvexPolygon<S, RL_MAX_POLYGON_VERTICES>;
static_assert(RL_POLYGON_OK == static_cast<int>(ringleader::PolygonCheck::kOk) &&
                  RL_POLYGON_TOO_FEW == static_cast<int>(ringleader::PolygonCheck::kTooFew) &&
                  RL_POLYGON_TOO_MANY == static_cast<int>(ringleader::PolygonCheck::kTooMany) &&
                  RL_POLYGON_NON_FINITE == static_cast<int>(ringleader::PolygonCheck::kNonFinite) &&
                  RL_POLYGON_DEGENERATE == static_cast<int>(ringleader::PolygonCheck::kDegenerate) &&
                  RL_POLYGON_NOT_CONVEX == static_cast<int>(ringleader::PolygonCheck::kNotConvex),
              "C polygon reasons must equal ringleader::PolygonCheck");

// rl_polygon -> the core's check of it, and (if p is given and it passes) the polygon itself.
ringleader::PolygonCheck polygon(const rl_polygon& in, Polygon* p) {
  if (in.xy == nullptr || in.n_vertices < 3) return ringleader::PolygonCheck::kTooFew;
  if (in.n_vertices > RL_MAX_POLYGON_VERTICES) return ringleader::PolygonCheck::kTooMany;
  ringleader::Vec2<S> v[RL_MAX_POLYGON_VERTICES];
  for (int32_t k = 0; k < in.n_vertices; ++k) v[k] = ringleader::Vec2<S>(in.xy[2 * k], in.xy[2 * k + 1]);
  return p != nullptr ? p->set(v, in.n_vertices) : Polygon::check(v, in.n_vertices);
}

// Rectangles then polygons into buf[0..RL_MAX_OBSTACLES): the number kept in *count, the
// capacity flag in *st. false (why set) when an argument or a polygon is refused.
bool shapes(const rl_obstacle* rects, int32_t n_rects, const rl_polygon* polys, int32_t n_polys,
            ringleader::Obstacle<S>* buf, int32_t* count, rl_status* st, int32_t* why) {
  if (why != nullptr) *why = RL_POLYGON_OK;
  if (n_rects < 0 || n_polys < 0 || (n_rects > 0 && rects == nullptr) ||
      (n_polys > 0 && polys == nullptr))
    return false;
  for (int32_t k = 0; k < n_polys; ++k) {  // all of them, before anything is computed
    const ringleader::PolygonCheck c = polygon(polys[k], nullptr);
    if (c != ringleader::PolygonCheck::kOk) {
      if (why != nullptr) *why = static_cast<int32_t>(c);
      return false;
    }
  }
  const int32_t kr = n_rects < RL_MAX_OBSTACLES ? n_rects : RL_MAX_OBSTACLES;
  if (!obstacles(rects, kr, buf)) return false;
  const int32_t room = RL_MAX_OBSTACLES - kr;
  const int32_t kp = n_polys < room ? n_polys : room;
  for (int32_t k = 0; k < kp; ++k) {
    Polygon p;
    if (polygon(polys[k], &p) != ringleader::PolygonCheck::kOk) return false;  // (checked above)
    buf[kr + k] = p.obstacle();
    if (!buf[kr + k].valid()) return false;
  }
  *count = kr + kp;
  if (kr < n_rects || kp < n_polys) *st |= RL_CAPACITY_EXCEEDED;
  return true;
}

}  // namespace

extern "C" {

int32_t rl_polygon_ellipse(const rl_polygon* poly, rl_real out[5]) {
  if (poly == nullptr) return RL_POLYGON_TOO_FEW;
  Polygon p;
  const ringleader::PolygonCheck c = polygon(*poly, &p);
  if (c != ringleader::PolygonCheck::kOk || out == nullptr) return static_cast<int32_t>(c);
  const ringleader::Obstacle<S> o = p.obstacle();
  out[0] = o.center().x();
  out[1] = o.center().y();
  out[2] = S(1) / std::sqrt(o.a2());
  out[3] = S(1) / std::sqrt(o.b2());
  out[4] = std::atan2(o.sin_angle(), o.cos_angle());
  return RL_POLYGON_OK;
}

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
  ringleader::ControllerParams<S> cp;
  ringleader::BodyModel<S> m;
  ringleader::LeaderParams<S> lp;
  if (!robot_params(*p, cp, m, lp)) return RL_INVALID_ARGUMENT;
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
  if (!obstacles(obs, n, buf)) return RL_INVALID_ARGUMENT;
  return st | im->robot.set_obstacles(buf, n);
}

rl_status rl_robot_set_obstacle_shapes(rl_robot* r, const rl_obstacle* rects, int32_t n_rects,
                                       const rl_polygon* polys, int32_t n_polys, int32_t* why) {
  Impl* im = impl(r);
  if (why != nullptr) *why = RL_POLYGON_OK;
  if (im == nullptr) return RL_INVALID_ARGUMENT;
  ringleader::Obstacle<S> buf[RL_MAX_OBSTACLES];
  int32_t count = 0;
  rl_status st = RL_OK;
  if (!shapes(rects, n_rects, polys, n_polys, buf, &count, &st, why)) return RL_INVALID_ARGUMENT;
  return st | im->robot.set_obstacles(buf, count);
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

// --- the robot node (rl_node_*) over ringleader::Node<float, N, M, H> ----------------------------

namespace {

using NodeT = ringleader::Node<S, RL_MAX_NEIGHBOURS, RL_MAX_OBSTACLES, RL_NODE_HISTORY>;
constexpr std::uint32_t kNodeMagic = 0x524c4e44u;  // "RLND": rl_node_init() succeeded

struct NodeImpl {
  NodeT node;
  std::uint32_t magic;
};

static_assert(sizeof(NodeImpl) <= sizeof(rl_node), "RL_NODE_BYTES too small for this build");
static_assert(sizeof(rl_node) - sizeof(NodeImpl) <= 512, "RL_NODE_BYTES needlessly loose");
static_assert(alignof(NodeImpl) <= alignof(rl_node), "rl_node under-aligned");
static_assert(RL_STATE_BYTES == ringleader::wire::kStateSize, "RL_STATE_BYTES: state message v1");
static_assert(RL_SAFETY_ACTIVE == ringleader::kSafetyActive &&
                  RL_SAFETY_INFEASIBLE == ringleader::kSafetyInfeasible,
              "C safety flags must equal ringleader::StatusFlag");
static_assert(RL_STATE_MAX_BYTES == ringleader::wire::kStateSizeV2,
              "RL_STATE_MAX_BYTES: state message v2");
static_assert(RL_MAX_OUTSIDE == ringleader::kMaxOutside, "RL_MAX_OUTSIDE must equal kMaxOutside");
static_assert(RL_PEER_REJECTED == ringleader::kPeerRejected &&
                  RL_LEADER_OUTLIER == ringleader::kLeaderOutlier &&
                  RL_AWAITING_LEADER == ringleader::kAwaitingLeader,
              "C node status flags must equal ringleader::StatusFlag");
using V = ringleader::wire::Verdict;
constexpr int verdict(V v) { return static_cast<int>(v); }
static_assert(RL_VERDICT_ACCEPTED == verdict(V::kAccepted) &&
                  RL_VERDICT_TRUNCATED == verdict(V::kTruncated) &&
                  RL_VERDICT_OVERSIZED == verdict(V::kOversized) &&
                  RL_VERDICT_MALFORMED == verdict(V::kMalformed) &&
                  RL_VERDICT_NONFINITE == verdict(V::kNonfinite) &&
                  RL_VERDICT_SPOOFED == verdict(V::kSpoofed) &&
                  RL_VERDICT_REPLAYED == verdict(V::kReplayed) &&
                  RL_VERDICT_SELF == verdict(V::kSelf) && RL_VERDICT_DEAD == verdict(V::kDead) &&
                  RL_VERDICT_CAPACITY == verdict(V::kCapacity) &&
                  RL_VERDICT_FOREIGN == verdict(V::kForeign) &&
                  RL_VERDICT_IMPLAUSIBLE == verdict(V::kImplausible) &&
                  RL_VERDICT_FUTURE == verdict(V::kFuture) &&
                  RL_VERDICT_COUNT == verdict(V::kCount),
              "C verdicts must equal ringleader::wire::Verdict");
static_assert(RL_SAYS_ACTIVE == ringleader::wire::kActive &&
                  RL_SAYS_FROZEN == ringleader::wire::kFrozen &&
                  RL_SAYS_LEAVING == ringleader::wire::kLeaving &&
                  RL_SAYS_JOINING == ringleader::wire::kJoining,
              "C sender status must equal ringleader::wire's");

NodeImpl* node_impl(rl_node* n) {
  if (n == nullptr) return nullptr;
  NodeImpl* p = std::launder(static_cast<NodeImpl*>(static_cast<void*>(n)));
  return p->magic == kNodeMagic ? p : nullptr;
}
const NodeImpl* node_impl(const rl_node* n) {
  if (n == nullptr) return nullptr;
  const NodeImpl* p = std::launder(static_cast<const NodeImpl*>(static_cast<const void*>(n)));
  return p->magic == kNodeMagic ? p : nullptr;
}

ringleader::BodyState<S> body(const rl_real p[2], const rl_real v[2]) {
  ringleader::BodyState<S> b;
  if (p != nullptr) b.p = vec(p);
  if (v != nullptr) b.v = vec(v);
  return b;
}

}  // namespace

extern "C" {

size_t rl_node_storage_size(void) { return sizeof(NodeImpl); }

void rl_node_params_default(rl_node_params* p) {
  if (p == nullptr) return;
  const ringleader::NodeParams<S> np{};
  *p = rl_node_params{};
  rl_params_default(&p->robot);
  p->robot.dt = np.dt;
  p->robot.has_leader = np.has_leader ? 1 : 0;
  p->id = np.id;
  p->incarnation = np.incarnation;
  p->period = np.period;
  p->silent_timeout = np.silent_timeout;
  p->consensus = np.consensus;
  p->max_id = np.max_id;
  p->bounds.cx = np.bounds.cx;
  p->bounds.cy = np.bounds.cy;
  p->bounds.extent = np.bounds.extent;
  p->bounds.max_speed = np.bounds.max_speed;
  p->bounds.max_charge = np.bounds.max_charge;
  p->bounds.stamp_tolerance = np.bounds.stamp_tolerance;
  p->bounds.leader_tolerance = np.bounds.leader_tolerance;
  p->n_outside = np.n_outside;
  const ringleader::RobotParams<S> rp{};
  p->body.model = RL_MODEL_POINT;
  p->body.lookahead = rp.unicycle.lookahead;
  p->body.max_speed = rp.unicycle.max_speed;
  p->body.max_turn_rate = rp.unicycle.max_turn_rate;
  p->body.wheel_base = rp.unicycle.wheel_base;
  p->body.max_wheel_speed = rp.unicycle.max_wheel_speed;
  p->body.min_separation = rp.safety.min_separation;
  p->body.obstacle_margin = rp.safety.obstacle_margin;
  p->body.safety_gain = rp.safety.gain;
  p->body.say_heading = 0;
}

rl_status rl_node_init(rl_node* n, const rl_node_params* p) {
  if (n == nullptr) return RL_INVALID_ARGUMENT;
  NodeImpl* im = ::new (static_cast<void*>(n)) NodeImpl{};
  im->magic = 0;
  if (p == nullptr) return RL_INVALID_ARGUMENT;
  ringleader::NodeParams<S> np;  // ~2.3 KiB with its force programs (docs/firmware.md: set-up)
  if (!robot_params(p->robot, np.controller, np.model, np.leader)) return RL_INVALID_ARGUMENT;
  np.has_leader = p->robot.has_leader != 0;
  np.dt = p->robot.dt;
  np.id = p->id;
  np.incarnation = p->incarnation;
  np.period = p->period;
  np.silent_timeout = p->silent_timeout;
  np.consensus = p->consensus;
  np.max_id = p->max_id;
  np.bounds.cx = p->bounds.cx;
  np.bounds.cy = p->bounds.cy;
  np.bounds.extent = p->bounds.extent;
  np.bounds.max_speed = p->bounds.max_speed;
  np.bounds.max_charge = p->bounds.max_charge;
  np.bounds.stamp_tolerance = p->bounds.stamp_tolerance;
  np.bounds.leader_tolerance = p->bounds.leader_tolerance;
  np.n_outside = p->n_outside;
  if (p->n_outside < 0 || p->n_outside > RL_MAX_OUTSIDE) return RL_INVALID_ARGUMENT;
  for (int32_t i = 0; i < p->n_outside; ++i)
    np.outside[static_cast<std::size_t>(i)] = p->outside[i];
  const rl_body& b = p->body;
  if (b.model != RL_MODEL_POINT && b.model != RL_MODEL_UNICYCLE) return RL_INVALID_ARGUMENT;
  np.robot.model = b.model == RL_MODEL_UNICYCLE ? ringleader::RobotModel::kUnicycle
                                                : ringleader::RobotModel::kPoint;
  np.robot.unicycle.lookahead = b.lookahead;
  np.robot.unicycle.max_speed = b.max_speed;
  np.robot.unicycle.max_turn_rate = b.max_turn_rate;
  np.robot.unicycle.wheel_base = b.wheel_base;
  np.robot.unicycle.max_wheel_speed = b.max_wheel_speed;
  np.robot.safety.min_separation = b.min_separation;
  np.robot.safety.obstacle_margin = b.obstacle_margin;
  np.robot.safety.gain = b.safety_gain;
  np.state_version = b.say_heading != 0 ? 0 : 1;  // (the core's validate() checks the rest)
  const rl_status st = im->node.configure(np);
  if (st != RL_OK) return st;
  im->magic = kNodeMagic;
  return RL_OK;
}

rl_status rl_node_set_obstacles(rl_node* n, const rl_obstacle* obs, int32_t count) {
  NodeImpl* im = node_impl(n);
  if (im == nullptr || count < 0 || (count > 0 && obs == nullptr)) return RL_INVALID_ARGUMENT;
  rl_status st = RL_OK;
  if (count > RL_MAX_OBSTACLES) {
    st |= RL_CAPACITY_EXCEEDED;
    count = RL_MAX_OBSTACLES;
  }
  ringleader::Obstacle<S> buf[RL_MAX_OBSTACLES];
  if (!obstacles(obs, count, buf)) return RL_INVALID_ARGUMENT;
  return st | im->node.set_obstacles(buf, count);
}

rl_status rl_node_set_obstacle_shapes(rl_node* n, const rl_obstacle* rects, int32_t n_rects,
                                      const rl_polygon* polys, int32_t n_polys, int32_t* why) {
  NodeImpl* im = node_impl(n);
  if (why != nullptr) *why = RL_POLYGON_OK;
  if (im == nullptr) return RL_INVALID_ARGUMENT;
  ringleader::Obstacle<S> buf[RL_MAX_OBSTACLES];
  int32_t count = 0;
  rl_status st = RL_OK;
  if (!shapes(rects, n_rects, polys, n_polys, buf, &count, &st, why)) return RL_INVALID_ARGUMENT;
  return st | im->node.set_obstacles(buf, count);
}

void rl_node_start(rl_node* n, const rl_real self_p[2], const rl_real self_v[2],
                   const rl_real leader_p[2], const rl_real leader_v[2], int32_t joining) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.start(body(self_p, self_v), body(leader_p, leader_v), joining != 0);
}

void rl_node_start_pose(rl_node* n, const rl_real axle[2], rl_real theta, const rl_real leader_p[2],
                        const rl_real leader_v[2], int32_t joining) {
  NodeImpl* im = node_impl(n);
  if (im == nullptr) return;
  const ringleader::Vec2<S> a = axle != nullptr ? vec(axle) : ringleader::Vec2<S>::Zero();
  im->node.start(a, std::isfinite(theta) ? theta : S(0), body(leader_p, leader_v), joining != 0);
}

size_t rl_node_message_size(const rl_node* n) {
  const NodeImpl* im = node_impl(n);
  return im != nullptr ? im->node.message_size() : 0;
}

void rl_node_pose(const rl_node* n, rl_real pose[5]) {
  if (pose == nullptr) return;
  const NodeImpl* im = node_impl(n);
  const ringleader::UnicycleState<S> u =
      (im != nullptr && im->node.loop().unicycle()) ? im->node.loop().unicycle_state()
                                                    : ringleader::UnicycleState<S>{};
  pose[0] = u.x;
  pose[1] = u.y;
  pose[2] = u.theta;
  pose[3] = u.v;
  pose[4] = u.omega;
}

void rl_node_reset(rl_node* n) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.reset();
}

int32_t rl_node_receive(rl_node* n, const unsigned char* bytes, size_t len, int32_t key_id,
                        double now) {
  NodeImpl* im = node_impl(n);
  if (im == nullptr) return RL_VERDICT_INVALID;
  return static_cast<int32_t>(im->node.receive(bytes, len, key_id, now));
}

int32_t rl_node_receive_batch(rl_node* n, const unsigned char* bytes, size_t len, double now) {
  NodeImpl* im = node_impl(n);
  if (im == nullptr) return -1;
  return im->node.receive_batch(bytes, len, now);
}

void rl_node_begin_batches(rl_node* n) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.begin_batches();
}

void rl_node_presence(rl_node* n, int32_t id, int32_t alive, double now) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.presence(id, alive != 0, now);
}

rl_status rl_node_tick(rl_node* n, double now, int32_t advance, double wall, unsigned char* out) {
  NodeImpl* im = node_impl(n);
  if (im == nullptr || out == nullptr) return RL_INVALID_ARGUMENT;
  return im->node.tick(now, advance != 0, wall, out);
}

void rl_node_force(const rl_node* n, rl_real f[2]) {
  const NodeImpl* im = node_impl(n);
  if (f == nullptr) return;
  if (im == nullptr) {
    f[0] = f[1] = S(0);
    return;
  }
  f[0] = im->node.force().x();
  f[1] = im->node.force().y();
}

void rl_node_state(const rl_node* n, rl_real p[2], rl_real v[2]) {
  const NodeImpl* im = node_impl(n);
  if (im != nullptr) write_state(im->node.state(), p, v);
}

void rl_node_leader(const rl_node* n, rl_real p[2], rl_real v[2]) {
  const NodeImpl* im = node_impl(n);
  if (im != nullptr) write_state(im->node.leader(), p, v);
}

void rl_node_set_frozen(rl_node* n, int32_t frozen) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.set_frozen(frozen != 0);
}

void rl_node_leave(rl_node* n) {
  NodeImpl* im = node_impl(n);
  if (im != nullptr) im->node.leave();
}

void rl_node_get_stats(const rl_node* n, rl_node_stats* out) {
  if (out == nullptr) return;
  *out = rl_node_stats{};
  const NodeImpl* im = node_impl(n);
  if (im == nullptr) return;
  const NodeT::Stats& s = im->node.stats();
  const NodeT::Table& t = im->node.table();
  out->ticks = s.ticks;
  out->accepted = t.accepted();
  for (int v = 1; v < RL_VERDICT_COUNT; ++v) out->rejected[v] = t.verdicts(static_cast<V>(v));
  out->leader_outliers = s.leader_outliers;
  out->leader_updates = s.leader_updates;
  out->live_peers = t.live_count();
  out->flags = s.flags;
}

}  // extern "C"
