// ringleader: the safety filter. Each robot filters its own nominal command with control barrier
// functions (CBF) on its distances to the neighbours it knows and to the obstacles, in a small
// least-distance program solved exactly (qp2.hpp), decentralized: only its own state and what it
// holds of the others (docs/design.md, "Unicycle robots and the safety filter").
//
// Barriers (d = min_separation, m = obstacle_margin):
//   pair     h_ij = |p_i - p_j|^2 - d^2                                                    (S1)
//   obstacle h_k  = (p - c)^T E_m (p - c) - 1,  E_m: the obstacle's ellipse with both semi-axes
//            grown by m (it contains every point within m of the ellipse, so of the polygon or
//            rectangle inside it)                                                         (S2)
//
// Point robot (eq. 1: M p'' = f - (B + kd) p'), relative degree two: the exponential CBF
//   h'' + k1 h' + k0 h >= 0,   k1 = 2 gamma, k0 = gamma^2 (both poles at -gamma)           (S3)
// is linear in the force f. For a pair, with dp = p_i - p_j, dv = v_i - v_j,
//   h' = 2 dp.dv,  h'' = 2 |dv|^2 + 2 dp.(a_i - a_j),  a_i = (f - (B + kd) v_i) / M,
// and the robot takes its share s of the rest, assuming the neighbour's acceleration is the
// neighbour's own business (it takes 1 - s):
//   (2 / M) dp.f >= (2 / M)(B + kd) dp.v_i - s (2 |dv|^2 + k1 h' + k0 h)                  (S4)
// s = 1/2 for a peer that is active (it runs the same filter: the two halves add up to (S3)),
// s = 1 for one that stands still (frozen, joining: a_j = 0). An obstacle is static: s = 1,
//   (2 / M) (E_m dp).f >= (2 / M)(B + kd) (E_m dp).v - (2 v^T E_m v + k1 h' + k0 h).       (S5)
// Unicycle, through its look-ahead point p (unicycle.hpp, U3): p' = R(theta) z with
// z = (v, l omega), so the look-ahead point is a single integrator in z: relative degree one,
//   h' + gamma h >= 0,  pair: 2 (R^T dp).z >= -s gamma h,  obstacle: 2 (R^T E_m dp).z >= -gamma h
// (the share ignores the neighbour's velocity, which is its own share), and the limits are rows
// of the same program: |z1| <= max_speed, |z2| <= l max_turn_rate, |z1 +- z2 b / (2 l)| <=
// max_wheel_speed. The objective |z - z_nom|^2 is |p' - p'_nom|^2: the nearest look-ahead velocity.
//
// Tie-break (unicycle): the nearest admissible command can be zero while the nominal one is not,
// when the nominal pushes straight into one barrier or into the corner of two (two robots
// head-on along an obstacle's margin, a robot driven at an obstacle its goal is behind): the
// classic deadlock of CBF filters. With z* the program's solution from z_nom, its progress
//   pi = z*.z_nom / |z_nom|^2,   w = clamp(1 - pi / pi_0, 0, 1),   pi_0 = 1/4          (S6)
// and, when w > 0 and a barrier row is active, the program is solved again from the nominal
// turned toward the boundary's tangent t (unit; J: rotation by +90 degrees):
//   z_nom' = (1 - w) z_nom + w |z_nom| t                                                (S7)
//   t = J n for the one active barrier row n; for two, n_1 and n_2: J n_k for the k with
//   n_other.(J n_k) >= 0 (exactly one of the two, as a.(J b) = -b.(J a); the first if both 0)
// the convention every robot shares: go counterclockwise round the barrier, i.e. keep right
// (two robots head-on each veer to their own right). t is admissible at the corner, so at a
// full stall (w = 1) z_nom'.t = |z_nom| and the solution moves at least (2w - 1)|z_nom| along
// the boundary. The result is the program's solution from z_nom': every row holds as before
// (the guarantee is the same); only the objective's centre moved. Decentralized (its own rows),
// deterministic, stateless; once past the saddle the nominal carries the robot on (pi >= pi_0).
//
// Procedure: if the nominal command satisfies every barrier row it is returned unchanged, bit for
// bit (kOk); otherwise the limit rows are added (point robot: the octagon inscribed in the circle
// |f| <= max_force, if max_force > 0) and the program is solved: kSafetyActive and the nearest
// admissible command; when it is empty, kSafetyInfeasible and the robot brakes (point: the force
// that stops it in one step, within max_force; unicycle: v = omega = 0).
//
// Guarantee and its limits: in continuous time, with every robot filtering, exact knowledge and
// feasible programs, h stays >= 0 once it is (pairs: if h' + gamma h >= 0 at the start for the
// point robot). Sampled (a command held over dt), held knowledge (peers' states a period old,
// carried forward along their velocity here) and braking when infeasible make it approximate;
// the margin is measured (docs/design.md). Robots closer than d already are pushed apart by (S3)
// (h recovers at rate gamma), coincident ones (dp = 0) give a zero row: dropped if it holds, else
// the program is empty and the robot brakes.
#pragma once

#include <cmath>
#include <cstdint>

#include "ringleader/detail/check.hpp"
#include "ringleader/dynamics.hpp"
#include "ringleader/ellipse.hpp"
#include "ringleader/formation.hpp"
#include "ringleader/qp2.hpp"
#include "ringleader/unicycle.hpp"

namespace ringleader {

/// Parameters of the safety filter (nondimensional lengths; gamma in 1 / mission s).
template <class S>
struct SafetyParams {
  S min_separation{0};   ///< d >= 0 between robots' controlled points (0: no pair barrier)
  S obstacle_margin{0};  ///< m >= 0 outside each obstacle's ellipse
  S gain{S(4)};          ///< gamma > 0 (S3; the unicycle's rate)
  /// The filter runs when either distance is > 0 (both 0, the default: off, the paper's law).
  bool enabled() const { return min_separation > S(0) || obstacle_margin > S(0); }
};

namespace detail {
template <class S>
inline bool finite2(const Vec2<S>& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}
template <class S>
inline void check_fields(Check& c, const SafetyParams<S>& s, const char* const (&name)[3]) {
  c(non_negative(s.min_separation), name[0], kNonNegative);
  c(non_negative(s.obstacle_margin), name[1], kNonNegative);
  c(positive(s.gain), name[2], kPositive);
}
}  // namespace detail

/// The one validation of the safety parameters: nullptr when valid, else the first bad field's
/// name ("min_separation", "obstacle_margin", "gain").
template <class S>
inline const char* invalid_parameter(const SafetyParams<S>& s, const char** rule = nullptr) {
  detail::Check c;
  detail::check_fields(c, s, {"min_separation", "obstacle_margin", "gain"});
  return c.result(rule);
}

/// What the filter knows of one neighbour: its controlled point, that point's velocity, and the
/// share of each pair barrier this robot takes (1/2: it filters too; 1: it stands still).
template <class S>
struct SafetyPeer {
  Vec2<S> p{Vec2<S>::Zero()};
  Vec2<S> v{Vec2<S>::Zero()};
  S share{S(0.5)};
};

/// E_m d for obstacle o (S2): d = p - c in the axes' frame, scaled by 1 / (semi-axis + m)^2,
/// back in the world frame.
template <class S>
inline Vec2<S> inflated_gradient(const Obstacle<S>& o, const Vec2<S>& d, S margin) {
  using std::sqrt;
  const Vec2<S> f = o.to_frame(d);
  const S ea = S(1) / sqrt(o.a2()) + margin, eb = S(1) / sqrt(o.b2()) + margin;
  return o.from_frame(Vec2<S>(f.x() / (ea * ea), f.y() / (eb * eb)));
}

/// The filter of a point robot (S3)-(S5). rows: the program, owned by the caller (capacity at
/// least n + n_obs + 8). Each peer is taken at p + ahead v (its position carried forward along
/// its velocity by `ahead` mission s: the held knowledge between ticks). Writes the command to
/// apply into f_out; returns kOk, kSafetyActive or kSafetyInfeasible (with kNonFiniteInput if a
/// peer entry was not finite: skipped; kCapacityExceeded if the rows did not fit).
template <class S, int MaxRows>
inline Status filter_point(const SafetyParams<S>& sp, const BodyModel<S>& model,
                           const ZohStep<S>& zoh, S max_force, const BodyState<S>& self,
                           const SafetyPeer<S>* peers, int n, const Obstacle<S>* obs, int n_obs,
                           const Vec2<S>& f_nom, Vec2<S>& f_out, Qp2<S, MaxRows>& qp,
                           S ahead = S(0)) {
  Status st = kOk;
  f_out = f_nom;
  if (!sp.enabled()) return st;
  const S k1 = S(2) * sp.gain, k0 = sp.gain * sp.gain;
  const S im = S(2) / model.mass;
  const S damp = model.damping + model.kd;
  qp.reset();
  bool ok = true;
  if (sp.min_separation > S(0)) {
    const S d2 = sp.min_separation * sp.min_separation;
    for (int i = 0; i < n; ++i) {
      const Vec2<S> dp = self.p - (peers[i].p + ahead * peers[i].v), dv = self.v - peers[i].v;
      if (!detail::finite2(dp) || !detail::finite2(dv) || !std::isfinite(peers[i].share)) {
        st |= kNonFiniteInput;
        continue;
      }
      const S h = dp.squaredNorm() - d2, hd = S(2) * dp.dot(dv);
      const S c = S(2) * dv.squaredNorm() + k1 * hd + k0 * h;
      ok = qp.add(im * dp, im * damp * dp.dot(self.v) - peers[i].share * c) && ok;
    }
  }
  for (int j = 0; j < n_obs; ++j) {
    const Vec2<S> d = self.p - obs[j].center();
    const Vec2<S> g = inflated_gradient(obs[j], d, sp.obstacle_margin);  // E_m d
    const S h = d.dot(g) - S(1), hd = S(2) * g.dot(self.v);
    const Vec2<S> gv = inflated_gradient(obs[j], self.v, sp.obstacle_margin);  // E_m v
    const S c = S(2) * self.v.dot(gv) + k1 * hd + k0 * h;
    ok = qp.add(im * g, im * damp * g.dot(self.v) - c) && ok;
  }
  if (!ok) st |= kCapacityExceeded;
  bool holds = true;
  for (int i = 0; i < qp.rows() && holds; ++i) holds = qp.slack(i, f_nom) >= -qp.tolerance(i, f_nom);
  if (holds) return st;
  if (max_force > S(0)) {  // the octagon inscribed in |f| <= max_force: n_k . f >= -F cos(pi/8)
    const S r = max_force * S(0.92387953251128674);
    for (int k = 0; k < 8; ++k) {
      const S a = S(0.78539816339744831) * S(k);
      qp.add(Vec2<S>(std::cos(a), std::sin(a)), -r);
    }
  }
  if (qp.solve(f_nom, f_out) == QpResult::kOptimal && detail::finite2(f_out)) return st | kSafetyActive;
  // Brake: the force that stops the robot in one step (v' = ev v + vf f = 0), within max_force.
  Status ignored = kOk;
  f_out = saturate(Vec2<S>(-(zoh.ev / zoh.vf) * self.v), max_force, ignored);
  if (!detail::finite2(f_out)) f_out.setZero();
  return st | kSafetyInfeasible;
}

/// Progress below which the unicycle filter breaks a tie, (S6): pi_0 (nondimensional).
constexpr double kTieBreakProgress = 0.25;

/// The tangent t of (S7) at the active rows act[0..na) of qp, only those < n_barrier counted
/// (barrier rows; the limit rows come after them). false if no barrier row is active.
template <class S, int MaxRows>
inline bool tie_break_tangent(const Qp2<S, MaxRows>& qp, const int* act, int na, int n_barrier,
                              Vec2<S>& t) {
  const auto turn = [](const Vec2<S>& a) { return Vec2<S>(-a.y(), a.x()); };  // J a
  int b[2] = {-1, -1}, nb = 0;
  for (int k = 0; k < na; ++k)
    if (act[k] >= 0 && act[k] < n_barrier) b[nb++] = act[k];
  if (nb == 0) return false;
  t = turn(qp.normal(b[0]));
  if (nb == 2 && qp.normal(b[1]).dot(t) < S(0)) t = turn(qp.normal(b[1]));
  return true;
}

/// The filter of a unicycle through its look-ahead point (see the header comment). p: the
/// look-ahead point; theta: the heading; u_nom = (v, omega) within the limits; peers as in
/// filter_point(); tie_break: (S6)-(S7) (on in every runtime; off: the plain nearest admissible
/// command, for tests). Writes the command to apply into u_out; returns as filter_point().
template <class S, int MaxRows>
inline Status filter_unicycle(const SafetyParams<S>& sp, const UnicycleParams<S>& up, S theta,
                              const Vec2<S>& p, const SafetyPeer<S>* peers, int n,
                              const Obstacle<S>* obs, int n_obs, const Vec2<S>& u_nom,
                              Vec2<S>& u_out, Qp2<S, MaxRows>& qp, S ahead = S(0),
                              bool tie_break = true) {
  Status st = kOk;
  u_out = u_nom;
  if (!sp.enabled()) return st;
  const S l = up.lookahead;
  const S c = std::cos(theta), s = std::sin(theta);
  const auto body = [c, s](const Vec2<S>& w) {  // R^T w
    return Vec2<S>(c * w.x() + s * w.y(), -s * w.x() + c * w.y());
  };
  qp.reset();
  bool ok = true;
  if (sp.min_separation > S(0)) {
    const S d2 = sp.min_separation * sp.min_separation;
    for (int i = 0; i < n; ++i) {
      const Vec2<S> dp = p - (peers[i].p + ahead * peers[i].v);
      if (!detail::finite2(dp) || !std::isfinite(peers[i].share)) {
        st |= kNonFiniteInput;
        continue;
      }
      const S h = dp.squaredNorm() - d2;
      ok = qp.add(S(2) * body(dp), -peers[i].share * sp.gain * h) && ok;
    }
  }
  for (int j = 0; j < n_obs; ++j) {
    const Vec2<S> d = p - obs[j].center();
    const Vec2<S> g = inflated_gradient(obs[j], d, sp.obstacle_margin);
    ok = qp.add(S(2) * body(g), -sp.gain * (d.dot(g) - S(1))) && ok;
  }
  if (!ok) st |= kCapacityExceeded;
  const Vec2<S> z_nom(u_nom.x(), l * u_nom.y());
  bool holds = true;
  for (int i = 0; i < qp.rows() && holds; ++i) holds = qp.slack(i, z_nom) >= -qp.tolerance(i, z_nom);
  if (holds) return st;
  const int n_barrier = qp.rows();
  // The limits as rows (a bound of +inf adds nothing).
  const auto bound = [&qp](const Vec2<S>& a, S b) {
    if (std::isfinite(b)) {
      qp.add(a, -b);
      qp.add(-a, -b);
    }
  };
  bound(Vec2<S>(S(1), S(0)), up.max_speed);
  bound(Vec2<S>(S(0), S(1)), l * up.max_turn_rate);
  if (up.wheel_base > S(0)) {
    const S k = up.wheel_base / (S(2) * l);
    bound(Vec2<S>(S(1), k), up.max_wheel_speed);
    bound(Vec2<S>(S(1), -k), up.max_wheel_speed);
  }
  Vec2<S> z;
  int act[2] = {-1, -1}, na = 0;
  if (qp.solve(z_nom, z, act, &na) == QpResult::kOptimal && detail::finite2(z)) {
    const S nom2 = z_nom.squaredNorm();
    const S w = nom2 > S(0) ? S(1) - z.dot(z_nom) / (nom2 * S(kTieBreakProgress)) : S(0);  // (S6)
    Vec2<S> t;
    if (tie_break && w > S(0) && tie_break_tangent(qp, act, na, n_barrier, t)) {
      const S wc = w < S(1) ? w : S(1);
      const Vec2<S> z_tb = (S(1) - wc) * z_nom + (wc * std::sqrt(nom2)) * t;  // (S7)
      Vec2<S> z2;
      if (qp.solve(z_tb, z2) == QpResult::kOptimal && detail::finite2(z2)) z = z2;
    }
    u_out = Vec2<S>(z.x(), z.y() / l);
    return st | kSafetyActive;
  }
  u_out.setZero();
  return st | kSafetyInfeasible;
}

}  // namespace ringleader
