// One robot's loop on the C++ core, by hand (Rezaee & Abdollahi 2014; nondimensional units).
//
// The robot runs, each step of dt: its Controller on what it knows (its own state, where its three
// team-mates are, where the virtual leader is), then its own dynamics M x'' + B x' = f - kd x'
// (eq. 1) over dt with that force held, the exact zero-order-hold step of dynamics.hpp. The
// team-mates are simulated: they sit at three corners of the square of radius R about the leader
// and move with it; the leader moves in a straight line at constant velocity. The robot finds the
// fourth corner: its distance to the leader converges to R, the radius of the paper's closed form
// (docs/paper-notes.md "A closed form"; python/ringleader/report/metrics.py closed_form_radius), where the circle's
// pull (5) balances the charges' push (6):
//   ks R (R^2 - alpha^2) = kr q^2 / (4 R^2) * sum_{j=1}^{n-1} 1 / sin(pi j / n),  n = 4
// R is larger than alpha (here by 13 %): the charges push the square out.
//
// Exit status 0 if the final distance is within 2 % of R, else 1 (ctest example_cpp_* runs it).
#include <cmath>
#include <cstdio>

#include <ringleader/controller.hpp>
#include <ringleader/dynamics.hpp>

namespace {

using S = double;
using V = ringleader::Vec2<S>;
const S kPi = 3.14159265358979323846;

// The closed form above, solved by bisection (its left side minus its right side, times R^2,
// increases with R on (alpha, inf)).
S closed_form_radius(int n, S alpha, S ks, S kr, S q) {
  S sum = 0;
  for (int j = 1; j < n; ++j) sum += 1 / std::sin(kPi * j / n);
  const S c = kr * q * q * sum / 4;  // ks R^3 (R^2 - alpha^2) = c
  auto g = [&](S r) { return ks * r * r * r * (r * r - alpha * alpha) - c; };
  S lo = alpha, hi = 2 * alpha + 1;
  while (g(hi) <= 0) hi *= 2;
  for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
    const S mid = (lo + hi) / 2;
    (g(mid) > 0 ? hi : lo) = mid;
  }
  return (lo + hi) / 2;
}

}  // namespace

int main() {
  // The robot's controller: gains of the virtual structure (Scenario 1's, with a softer circle
  // gain ks so that the charges' push shows in the radius).
  ringleader::ControllerParams<S> params;
  params.formation.alpha = 3.0;  // circle radius, eq. (2)
  params.formation.kr = 10.0;    // charge gain, eq. (6)
  params.ks = 10.0;              // circle gain, eq. (5)
  params.q = 10.0;               // charge, eq. (6); the team-mates have the same
  params.max_force = 20.0;       // |f| limit
  ringleader::Controller<S, 4> ctl;
  if (ctl.set_params(params) != ringleader::kOk) return 2;

  // Its body: eq. (1) with M = 1, B = 1, kd = 9 (the paper's), stepped exactly over dt.
  const S dt = 0.01;
  ringleader::BodyModel<S> model;
  ringleader::ZohStep<S> zoh;
  if (!zoh.set(model, dt)) return 2;

  const S R = closed_form_radius(4, params.formation.alpha, params.ks, params.formation.kr,
                                 params.q);
  const V leader0(0.0, 0.0), leader_v(0.3, 0.1);  // the leader's straight line
  const S gap = -kPi / 4;                           // the corner left free for our robot

  ringleader::BodyState<S> self;  // starts 8 away from the leader, at rest
  self.p = V(6.0, -5.3);
  ringleader::Neighbour<S> mates[3];
  const S t_end = 15.0;
  const int steps = static_cast<int>(std::lround(t_end / dt));
  S distance = 0;
  std::printf("   t   distance to leader   |f|   (alpha = %.3f, closed-form R = %.4f)\n",
              params.formation.alpha, R);
  for (int k = 0; k <= steps; ++k) {
    const S t = k * dt;
    const V leader = leader0 + t * leader_v;
    for (int j = 0; j < 3; ++j) {  // the team-mates, as the robot hears of them
      const S th = gap + (j + 1) * kPi / 2;
      mates[j].p = leader + R * V(std::cos(th), std::sin(th));
      mates[j].q = params.q;
    }
    const ringleader::Status st = ctl.update(self, t, leader, mates, 3, nullptr, 0);
    if (st & (ringleader::kNonFiniteInput | ringleader::kNonFiniteOutput)) {
      std::printf("t = %.2f: status 0x%x\n", t, st);
      return 1;
    }
    distance = (self.p - leader).norm();
    if (k % 100 == 0)  // every 1 s
      std::printf("%5.1f   %8.4f           %6.3f%s\n", t, distance, ctl.force().norm(),
                  (st & ringleader::kSaturated) ? " (saturated)" : "");
    zoh.apply(self, ctl.force());  // the robot moves under that force for dt
  }
  const S err = std::fabs(distance - R) / R;
  const bool ok = std::isfinite(distance) && err <= 0.02;
  std::printf("final distance %.4f, closed-form R %.4f: %.2f %% off (%s 2 %%); alpha is %.1f %% off\n",
              distance, R, 100 * err, ok ? "within" : "NOT within",
              100 * std::fabs(distance - params.formation.alpha) / params.formation.alpha);
  return ok ? 0 : 1;
}
