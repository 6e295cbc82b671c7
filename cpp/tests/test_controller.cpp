// Behaviour of controller.hpp: the per-robot law (5), (6), (9), (21)-(23) with its latch state.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "check.hpp"
#include "ringleader/controller.hpp"

using namespace ringleader;

namespace {

template <class S>
bool is_double() {
  return std::is_same<S, double>::value;
}
template <class S>
bool finite(const Vec2<S>& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

template <class S>
ControllerParams<S> base_params() {
  ControllerParams<S> p;
  p.formation.alpha = S(3);
  p.formation.kr = S(1);
  p.ks = S(1);
  p.q = S(1);
  return p;
}

template <class S>
ForceProgram<S> constant_force(S fx, S fy) {
  ForceProgram<S> f;
  f.fx = Program<S>::constant(fx);
  f.fy = Program<S>::constant(fy);
  return f;
}

template <class S>
void alone_about_fixed_leader() {
  Controller<S> c;
  ControllerParams<S> p = base_params<S>();
  p.ks = S(100);
  CHECK(c.set_params(p) == kOk);
  ZohStep<S> z;
  CHECK(z.set(BodyModel<S>{}, S(1e-3)));
  const Vec2<S> L(S(2), S(-1));
  BodyState<S> s;
  s.p = Vec2<S>(S(5), S(5));
  for (int k = 0; k < 20000; ++k) {
    const Status st = c.update(s, S(k) * S(1e-3), L, nullptr, 0, nullptr, 0);
    if (k == 0) CHECK(st == kOk);
    z.apply(s, c.force());
  }
  CHECK_NEAR((s.p - L).norm(), 3, is_double<S>() ? 1e-9 : 1e-4);
  CHECK(s.v.norm() < (is_double<S>() ? S(1e-9) : S(1e-4)));
  // Invalid parameters are rejected and the old ones kept.
  ControllerParams<S> bad = p;
  bad.formation.alpha = S(0);
  CHECK(c.set_params(bad) == kInvalidArgument);
  bad = p;
  bad.max_force = std::numeric_limits<S>::quiet_NaN();
  CHECK(c.set_params(bad) == kInvalidArgument);
  bad = p;
  bad.avoidance.r_floor = S(0);
  CHECK(c.set_params(bad) == kInvalidArgument);
  CHECK(c.params().ks == S(100) && c.params().formation.alpha == S(3));
}

// Obstacle at the origin, half (2, 1.5): A^2 = 1/8, B^2 = 1/4.5. (-3.5, 0) has r = 0.73 < r_a = 1.
template <class S>
Obstacle<S> obstacle0() {
  return Obstacle<S>::from_rectangle(Vec2<S>(S(0), S(0)), Vec2<S>(S(2), S(1.5)));
}

template <class S>
void direction_latch() {
  Controller<S> c;
  ControllerParams<S> p = base_params<S>();
  p.mode = DesiredMode::kOwnForce;
  p.own_force = constant_force(S(1), S(0));
  CHECK(c.set_params(p) == kOk);
  const Obstacle<S> o = obstacle0<S>();
  const Vec2<S> L(S(0), S(0));
  BodyState<S> s;
  s.p = Vec2<S>(S(-3.5), S(0));
  s.v = Vec2<S>(S(1), S(-0.1));  // obstacle on its left: counterclockwise
  c.update(s, S(0), L, nullptr, 0, &o, 1);
  CHECK(c.inside_active_region());
  CHECK(c.rotation(0) == Rotation::kCounterClockwise);
  // Heading flips while inside: the latch holds.
  s.v = Vec2<S>(S(1), S(0.1));
  s.p = Vec2<S>(S(-3.4), S(0.1));
  c.update(s, S(0), L, nullptr, 0, &o, 1);
  CHECK(c.rotation(0) == Rotation::kCounterClockwise);
  {
    Status st = kOk;
    const Vec2<S> expect = avoidance_force(
        Vec2<S>(S(1), S(0)), rotational_direction(o, s.p, Rotation::kCounterClockwise),
        o.radius(s.p), p.avoidance.ra, p.avoidance.r_floor, st);
    CHECK_NEAR(c.force().x(), expect.x(), 1e-5 * expect.norm());
    CHECK_NEAR(c.force().y(), expect.y(), 1e-5 * expect.norm());
  }
  // Leaves: the latch is dropped.
  s.p = Vec2<S>(S(-10), S(0));
  c.update(s, S(0), L, nullptr, 0, &o, 1);
  CHECK(!c.inside_active_region());
  CHECK(c.rotation(0) == Rotation::kNone);
  // Re-enters with the new heading: a fresh choice (obstacle now on its right: clockwise).
  s.p = Vec2<S>(S(-3.5), S(0));
  c.update(s, S(0), L, nullptr, 0, &o, 1);
  CHECK(c.rotation(0) == Rotation::kClockwise);
  // At rest, the desired force decides (paper-notes 4): f_des = (1, 0) straight at the centre:
  // a tie,
  // clockwise.
  Controller<S> c2(p);
  BodyState<S> rest;
  rest.p = Vec2<S>(S(-3.5), S(0));
  c2.update(rest, S(0), L, nullptr, 0, &o, 1);
  CHECK(c2.rotation(0) == Rotation::kClockwise);
  ControllerParams<S> p3 = p;
  p3.own_force = constant_force(S(1), S(-0.2));  // at rest, desired force turned right: CCW
  Controller<S> c3(p3);
  c3.update(rest, S(0), L, nullptr, 0, &o, 1);
  CHECK(c3.rotation(0) == Rotation::kCounterClockwise);
  // Only obstacles within r_a latch.
  CHECK(c3.rotation(1) == Rotation::kNone && c3.rotation(-1) == Rotation::kNone);
}

// Formation mode: snapshot on entry (paper-notes 6), held while inside, (23) after exit, fresh on
// re-entry.
template <class S>
void snapshot_and_blend() {
  const S rtol = is_double<S>() ? S(1e-12) : S(1e-5);
  ControllerParams<S> p = base_params<S>();
  Controller<S> c(p);
  const Obstacle<S> o = obstacle0<S>();
  const auto vs = [&](const Vec2<S>& x, const Vec2<S>& L) {
    Status st = kOk;
    return Vec2<S>(circle_pull(x, L, p.formation.alpha, p.ks, st));
  };
  BodyState<S> s;
  s.p = Vec2<S>(S(-3.5), S(0));
  s.v = Vec2<S>(S(1), S(0.2));
  Vec2<S> L(S(-8), S(0.5));
  CHECK(!c.has_snapshot());
  c.update(s, S(0), L, nullptr, 0, &o, 1);
  const Vec2<S> snap = vs(s.p, L);
  CHECK(c.has_snapshot());
  CHECK((c.snapshot() - snap).norm() <= rtol * snap.norm());
  const auto inside_force = [&](const Vec2<S>& x) {
    Status st = kOk;
    return Vec2<S>(snap + snap.norm() * field_gain(o.radius(x), p.avoidance.ra, p.avoidance.r_floor, st) *
                              rotational_direction(o, x, c.rotation(0)));
  };
  Vec2<S> e = inside_force(s.p);
  CHECK((c.force() - e).norm() <= rtol * e.norm());
  // Still inside, the leader and the robot moved: the snapshot is held, the field is live.
  s.p = Vec2<S>(S(-3.3), S(0.4));
  L = Vec2<S>(S(-9), S(2));
  c.update(s, S(0.1), L, nullptr, 0, &o, 1);
  CHECK(c.snapshot() == snap || (c.snapshot() - snap).norm() <= rtol * snap.norm());
  CHECK((vs(s.p, L) - snap).norm() > S(1));  // the live f_VS differs a lot
  e = inside_force(s.p);
  CHECK((c.force() - e).norm() <= rtol * e.norm());
  // After exit: (23) blend with the live f_VS.
  s.p = Vec2<S>(S(-6), S(0));  // r = sqrt(36/8 - 1) = 1.87
  c.update(s, S(0.2), L, nullptr, 0, &o, 1);
  CHECK(!c.inside_active_region());
  e = blend_out(snap, vs(s.p, L), p.avoidance.tau, o.radius(s.p));
  CHECK((c.force() - e).norm() <= rtol * e.norm());
  CHECK_NEAR(c.min_obstacle_radius(), std::sqrt(3.5), 1e-5);
  // Fresh entry: a fresh snapshot.
  s.p = Vec2<S>(S(-3.4), S(0.2));
  L = Vec2<S>(S(-7), S(-1));
  c.update(s, S(0.3), L, nullptr, 0, &o, 1);
  const Vec2<S> snap2 = vs(s.p, L);
  CHECK((c.snapshot() - snap2).norm() <= rtol * snap2.norm());
  CHECK((snap2 - snap).norm() > S(1));
  // Without obstacles: plain f_VS.
  Controller<S> c0(p);
  c0.update(s, S(0), L, nullptr, 0, nullptr, 0);
  CHECK((c0.force() - snap2).norm() <= rtol * snap2.norm());
  CHECK(c0.min_obstacle_radius() == std::numeric_limits<S>::infinity());
}

// kOwnForce: (21) with the live desired force; no snapshot.
template <class S>
void own_force_mode() {
  const S rtol = is_double<S>() ? S(1e-12) : S(1e-5);
  ControllerParams<S> p = base_params<S>();
  p.mode = DesiredMode::kOwnForce;
  const std::int32_t ops[1] = {1};
  const S args[1] = {S(0)};
  CHECK(p.own_force.fx.assign(ops, args, 1));  // fx = x
  p.own_force.fy = Program<S>::constant(S(2));
  Controller<S> c(p);
  const Obstacle<S> o = obstacle0<S>();
  BodyState<S> s;
  s.v = Vec2<S>(S(1), S(0));
  const Vec2<S> pts[] = {Vec2<S>(S(-3.5), S(0.3)), Vec2<S>(S(-3.2), S(0.6)), Vec2<S>(S(-2.9), S(1))};
  for (const Vec2<S>& x : pts) {
    s.p = x;
    // Neighbours are ignored in this mode.
    const Neighbour<S> nb[1] = {{Vec2<S>(x + Vec2<S>(S(0.1), S(0))), S(5)}};
    c.update(s, S(0), Vec2<S>(S(100), S(100)), nb, 1, &o, 1);
    Status st = kOk;
    const Vec2<S> fd(x.x(), S(2));
    const Vec2<S> e = avoidance_force(fd, rotational_direction(o, x, c.rotation(0)), o.radius(x),
                                      p.avoidance.ra, p.avoidance.r_floor, st);
    CHECK(c.inside_active_region());
    CHECK((c.force() - e).norm() <= rtol * e.norm());
  }
  CHECK(!c.has_snapshot());
  s.p = Vec2<S>(S(-20), S(3));
  c.update(s, S(0), Vec2<S>::Zero(), nullptr, 0, &o, 1);
  CHECK(c.force() == Vec2<S>(S(-20), S(2)));
}

template <class S>
void bad_inputs() {
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  ControllerParams<S> p = base_params<S>();
  Controller<S> c(p), ref(p);
  BodyState<S> s;
  s.p = Vec2<S>(S(1), S(2));
  const Vec2<S> L(S(0), S(0));
  const Neighbour<S> nb[3] = {{Vec2<S>(nan, S(0)), S(1)}, {Vec2<S>(S(3), S(3)), nan},
                              {Vec2<S>(S(-1), S(0.5)), S(2)}};
  Status st = c.update(s, S(0), L, nb, 3, nullptr, 0);
  CHECK((st & kNonFiniteInput) != 0);
  CHECK(finite(c.force()));
  ref.update(s, S(0), L, nb + 2, 1, nullptr, 0);
  CHECK(c.force() == ref.force());
  // NaN / Inf own state: zero force and kNonFiniteInput.
  BodyState<S> b = s;
  b.p.x() = nan;
  CHECK(c.update(b, S(0), L, nb + 2, 1, nullptr, 0) == kNonFiniteInput);
  CHECK(c.force() == Vec2<S>::Zero());
  b = s;
  b.v.y() = inf;
  CHECK(c.update(b, S(0), L, nb + 2, 1, nullptr, 0) == kNonFiniteInput);
  CHECK(c.force() == Vec2<S>::Zero());
  // NaN leader / repulsion: flagged, finite.
  st = c.update(s, S(0), Vec2<S>(nan, S(0)), nb + 2, 1, nullptr, 0);
  CHECK((st & kNonFiniteInput) != 0 && finite(c.force()));
  st = c.update_with_repulsion(s, S(0), L, Vec2<S>(inf, S(0)), nullptr, 0);
  CHECK((st & kNonFiniteInput) != 0 && finite(c.force()));
  // More obstacles than capacity.
  Controller<S, 2> small(p);
  Obstacle<S> obs[3];
  for (int j = 0; j < 3; ++j)
    obs[j] = Obstacle<S>::from_rectangle(Vec2<S>(S(10 * (j + 1)), S(0)), Vec2<S>(S(1), S(1)));
  st = small.update(s, S(0), L, nullptr, 0, obs, 3);
  CHECK((st & kCapacityExceeded) != 0);
  CHECK(finite(small.force()));
  st = small.update(s, S(0), L, nullptr, 0, obs, 2);
  CHECK((st & kCapacityExceeded) == 0);
}

template <class S>
void degenerate_inputs_stay_finite() {
  ControllerParams<S> p = base_params<S>();
  p.q = S(10);
  p.ks = S(100);
  const Obstacle<S> o = obstacle0<S>();
  const Vec2<S> centre = o.center();
  struct Case {
    Vec2<S> self, vel, leader, nb;
    S q_self, q_nb;
    int n_nb, n_obs;
    Status expect;
  };
  const Case cases[] = {
      {Vec2<S>(S(5), S(5)), Vec2<S>(S(1), S(0)), Vec2<S>(S(0), S(0)), Vec2<S>(S(5), S(5)), S(10), S(10), 1, 0, kCoincident},
      {Vec2<S>(S(7), S(1)), Vec2<S>(S(0), S(0)), Vec2<S>(S(7), S(1)), Vec2<S>(S(0), S(9)), S(10), S(10), 1, 0, kAtCentre},
      {centre, Vec2<S>(S(1), S(1)), Vec2<S>(S(9), S(9)), Vec2<S>(S(5), S(5)), S(10), S(10), 1, 1, kInsideEllipse},
      {Vec2<S>(S(0.5), S(0.2)), Vec2<S>(S(0), S(0)), Vec2<S>(S(9), S(9)), Vec2<S>(S(5), S(5)), S(10), S(10), 1, 1, kInsideEllipse},
      {Vec2<S>(S(-2.1), S(0)), Vec2<S>(S(0), S(0)), Vec2<S>(S(-2.1), S(0)), Vec2<S>(S(-2.1), S(0)), S(0), S(0), 1, 1, kAtCentre},
      {centre, Vec2<S>(S(0), S(0)), centre, centre, S(0), S(10), 1, 1, kInsideEllipse | kAtCentre},
      {centre, Vec2<S>(S(0), S(0)), centre, centre, S(10), S(10), 1, 1, kInsideEllipse | kAtCentre | kCoincident},
  };
  const FieldKind kinds[] = {FieldKind::kRotational, FieldKind::kTraditional};
  for (FieldKind fk : kinds)
    for (const Case& k : cases) {
      ControllerParams<S> pp = p;
      pp.q = k.q_self;
      pp.avoidance.field = fk;
      Controller<S> c(pp);
      BodyState<S> s;
      s.p = k.self;
      s.v = k.vel;
      const Neighbour<S> nb[1] = {{k.nb, k.q_nb}};
      for (int rep = 0; rep < 3; ++rep) {  // first entry and latched steps
        const Status st = c.update(s, S(0), k.leader, nb, k.n_nb, &o, k.n_obs);
        CHECK(finite(c.force()));
        CHECK((st & k.expect) == k.expect);
        CHECK((st & kNonFiniteOutput) == 0);
      }
    }
}

// update() with a neighbour buffer == update_with_repulsion() with the push summed by
// charge_push_sum() (charges.hpp) over the same neighbours as structure of arrays, and close to
// the pair-by-pair sum of eq. (6).
template <class S>
void update_equals_update_with_repulsion() {
  ControllerParams<S> p = base_params<S>();
  p.q = S(3);
  p.max_force = S(50);
  Controller<S> a(p), b(p);
  const Obstacle<S> o = obstacle0<S>();
  const Neighbour<S> nb[4] = {{Vec2<S>(S(1), S(5)), S(2)}, {Vec2<S>(S(-4), S(1)), S(10)},
                              {Vec2<S>(S(-3.9), S(-0.5)), S(1)}, {Vec2<S>(S(6), S(6)), S(0)}};
  S x[4], y[4], q[4];
  for (int i = 0; i < 4; ++i) {
    x[i] = nb[i].p.x();
    y[i] = nb[i].p.y();
    q[i] = nb[i].q;
  }
  Charges<S> c;
  c.x = x;
  c.y = y;
  c.q = q;
  c.n = 4;
  const double tol = is_double<S>() ? 1e-13 : 1e-5;
  BodyState<S> s;
  s.v = Vec2<S>(S(0.5), S(0.1));
  for (int k = 0; k < 30; ++k) {
    s.p = Vec2<S>(S(-6) + S(k) * S(0.2), S(0.3));
    Status sa = a.update(s, S(k), Vec2<S>(S(1), S(1)), nb, 4, &o, 1);
    Status sr = kOk;
    S m2;
    const Vec2<S> rep =
        charge_push_sum(s.p, p.q, 0, c, -1, p.formation.kr, p.formation.min_distance, m2, sr);
    Vec2<S> pairs = Vec2<S>::Zero();
    for (const auto& n : nb)
      pairs += charge_push(s.p, p.q, n.p, n.q, p.formation.kr, p.formation.min_distance, sr);
    CHECK_NEAR((rep - pairs).norm(), 0, tol * double(pairs.norm()));
    Status sb = b.update_with_repulsion(s, S(k), Vec2<S>(S(1), S(1)), rep, &o, 1) | sr;
    // (to rounding: the compiler may vectorize the inlined sum's reduction differently here)
    CHECK_NEAR((a.force() - b.force()).norm(), 0, tol * (1.0 + double(b.force().norm())));
    CHECK(sa == sb);
    CHECK(a.rotation(0) == b.rotation(0));
  }
}

// More neighbours than update()'s chunk of structure of arrays on the stack, with NaN/Inf
// entries among them: the push is the pair-by-pair sum over the finite ones.
template <class S>
void update_sums_any_number_of_neighbours() {
  ControllerParams<S> p = base_params<S>();
  p.q = S(2);
  p.formation.kr = S(3);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  Neighbour<S> nb[53];
  Vec2<S> want = Vec2<S>::Zero();
  const BodyState<S> self{Vec2<S>(S(0.25), S(-0.5)), Vec2<S>::Zero()};
  Status sw = kOk;
  for (int i = 0; i < 53; ++i) {
    const S a = S(0.37) * S(i);
    nb[i] = {Vec2<S>(S(4) * std::cos(a) + S(0.1) * S(i), S(4) * std::sin(a)), S(1) + S(i % 5)};
    if (i % 17 == 3) nb[i].p.x() = nan;
    if (i % 17 == 9) nb[i].q = std::numeric_limits<S>::infinity();
    if (i % 17 != 3 && i % 17 != 9)
      want += charge_push(self.p, p.q, nb[i].p, nb[i].q, p.formation.kr,
                          p.formation.min_distance, sw);
  }
  // Far from the circle's centre so the pull does not swamp the push; no saturation.
  Controller<S> c(p);
  const Vec2<S> leader(S(0.25), S(-3.5));  // |p - leader| = alpha: the pull is ~0
  const Status st = c.update(self, S(0), leader, nb, 53, nullptr, 0);
  CHECK((st & kNonFiniteInput) != 0);
  Status s0 = kOk;
  const Vec2<S> pull = circle_pull(self.p, leader, p.formation.alpha, p.ks, s0);
  const double tol = is_double<S>() ? 1e-12 : 1e-4;
  CHECK(want.norm() > S(1));
  CHECK_NEAR((c.force() - pull - want).norm(), 0, tol * double(want.norm()));
}

// Two obstacles in a row (beyond the paper): own force (8, 8) from (0, 0) past obstacles at
// (10, 10) and (25, 25), half (2, 1.5); never inside either rectangle; ends beyond both.
template <class S>
void two_obstacles_in_a_row() {
  ControllerParams<S> p = base_params<S>();
  p.mode = DesiredMode::kOwnForce;
  p.own_force = constant_force(S(8), S(8));
  Controller<S> c(p);
  const Obstacle<S> obs[2] = {
      Obstacle<S>::from_rectangle(Vec2<S>(S(10), S(10)), Vec2<S>(S(2), S(1.5))),
      Obstacle<S>::from_rectangle(Vec2<S>(S(25), S(25)), Vec2<S>(S(2), S(1.5)))};
  const S dt = S(1e-3);
  ZohStep<S> z;
  CHECK(z.set(BodyModel<S>{}, dt));
  BodyState<S> s;
  S least[2] = {std::numeric_limits<S>::infinity(), std::numeric_limits<S>::infinity()};
  bool entered[2] = {false, false}, ok = true;
  int k = 0;
  for (; k < 200000 && !(s.p.x() > S(30) && s.p.y() > S(30)); ++k) {
    const Status st = c.update(s, S(k) * dt, Vec2<S>::Zero(), nullptr, 0, obs, 2);
    ok = ok && (st & (kInsideEllipse | kNonFiniteOutput)) == 0;
    for (int j = 0; j < 2; ++j) {
      if (c.rotation(j) != Rotation::kNone) entered[j] = true;
      least[j] = std::min(least[j], obs[j].clearance(s.p));
    }
    z.apply(s, c.force());
    ok = ok && finite(s.p) && finite(s.v);
  }
  CHECK(ok);
  CHECK(least[0] > S(0));
  CHECK(least[1] > S(0));
  CHECK(entered[0]);
  CHECK(s.p.x() > S(30) && s.p.y() > S(30));
  std::printf("  two obstacles: t = %g, clearances %g %g, entered %d %d\n", double(S(k) * dt),
              double(least[0]), double(least[1]), int(entered[0]), int(entered[1]));
}

bool named(const char* got, const char* want) {
  if (got != nullptr && std::strcmp(got, want) == 0) return true;
  std::printf("  invalid_parameter: got %s, want %s\n", got ? got : "(valid)", want);
  return false;
}

// One validation per struct: each bad field is named (the first in the struct's order when
// several are bad), with the rule it broke, and set_params() refuses exactly what it names.
template <class S>
void each_bad_field_is_named() {
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const ControllerParams<S> good = base_params<S>();
  const char* rule = "unset";
  CHECK(invalid_parameter(good, &rule) == nullptr && rule == nullptr);
  struct Case {
    void (*spoil)(ControllerParams<S>&);
    const char* field;
    const char* rule;
  };
  const Case cases[] = {
      {[](ControllerParams<S>& p) { p.formation.alpha = S(0); }, "formation.alpha", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.formation.alpha = std::numeric_limits<S>::infinity(); }, "formation.alpha", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.formation.kr = S(-1); }, "formation.kr", "must be >= 0 and finite"},
      {[](ControllerParams<S>& p) { p.formation.min_distance = S(0); }, "formation.min_distance", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.avoidance.ra = std::numeric_limits<S>::quiet_NaN(); }, "avoidance.ra", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.avoidance.tau = S(-4); }, "avoidance.tau", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.avoidance.r_floor = S(0); }, "avoidance.r_floor", "must be > 0 and finite"},
      {[](ControllerParams<S>& p) { p.avoidance.field = static_cast<FieldKind>(5); }, "avoidance.field", "must be rotational or traditional"},
      {[](ControllerParams<S>& p) { p.ks = S(-1); }, "ks", "must be >= 0 and finite"},
      {[](ControllerParams<S>& p) { p.q = std::numeric_limits<S>::infinity(); }, "q", "must be >= 0 and finite"},
      {[](ControllerParams<S>& p) { p.max_force = std::numeric_limits<S>::quiet_NaN(); }, "max_force", "must be finite"},
      {[](ControllerParams<S>& p) { p.mode = static_cast<DesiredMode>(3); }, "mode", "must be formation or own force"},
      // Two bad fields: the first one is named.
      {[](ControllerParams<S>& p) { p.q = S(-1); p.formation.kr = S(-1); }, "formation.kr", "must be >= 0 and finite"},
  };
  Controller<S> c(good);
  for (const Case& k : cases) {
    ControllerParams<S> bad = good;
    k.spoil(bad);
    const char* r = nullptr;
    CHECK(named(invalid_parameter(bad, &r), k.field));
    CHECK(r != nullptr && std::strcmp(r, k.rule) == 0);
    CHECK(c.set_params(bad) == kInvalidArgument);
  }
  CHECK(c.set_params(good) == kOk);
  // The parts on their own, under their own names.
  AvoidanceParams<S> a;
  CHECK(invalid_parameter(a) == nullptr);
  a.tau = nan;
  CHECK(named(invalid_parameter(a), "tau"));
  FormationParams<S> f;
  f.min_distance = -inf;
  CHECK(named(invalid_parameter(f), "min_distance"));
  BodyModel<S> m;
  CHECK(invalid_parameter(m) == nullptr);
  m.kd = S(-9);
  CHECK(named(invalid_parameter(m), "kd"));
  m = BodyModel<S>{};
  m.mass = S(0);
  CHECK(named(invalid_parameter(m), "mass"));
}

template <class S>
void run() {
  {  // the constructor never keeps parameters set_params() would refuse
    ControllerParams<S> bad;
    bad.q = S(-10);
    bad.avoidance.r_floor = S(0);
    Controller<S> c(bad);
    CHECK(!c.params_valid());
    CHECK(c.params().q == ControllerParams<S>().q);
    CHECK(c.set_params(ControllerParams<S>()) == kOk && c.params_valid());
    Controller<S> good{ControllerParams<S>()};
    CHECK(good.params_valid());
  }
  each_bad_field_is_named<S>();
  alone_about_fixed_leader<S>();
  direction_latch<S>();
  snapshot_and_blend<S>();
  own_force_mode<S>();
  bad_inputs<S>();
  degenerate_inputs_stay_finite<S>();
  update_equals_update_with_repulsion<S>();
  update_sums_any_number_of_neighbours<S>();
  two_obstacles_in_a_row<S>();
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
