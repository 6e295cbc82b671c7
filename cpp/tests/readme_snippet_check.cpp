// ctest readme_snippet: README.md's C++ snippet (extracted at configure time, compiled, run) must
// print the force the paper's equations give for its inputs. This program computes that force
// from the equations alone, written out here with no ringleader header, and compares it with the
// line the snippet printed (argv[1]):
//   f_VS = sum_i kr q q_i (p - p_i) / |p - p_i|^3 - ks (p - c)(|p - c|^2 - alpha^2)   eq. (6), (9)
//   r    = sqrt(A^2 dx^2 + B^2 dy^2 - 1),  A^2 = 1 / (2 v1^2),  B^2 = 1 / (2 v2^2)      Lemma 2
//   first step inside the active region (r <= r_a): f = f_VS + |f_VS| f_rn / r^2 (1/r - 1/r_a)
//   with f_rn the unit rotational field (16)-(20), clockwise when cross(c_o - p, v) >= 0,
//   then |f| <= max_force (paper-notes item 7).
// The inputs below are the snippet's: if you change the numbers there, change them here.
#include <cmath>
#include <cstdio>
#include <cstring>

namespace {

struct P {
  double x, y;
};

// --- The snippet's inputs ---------------------------------------------------------------------
const double kAlpha = 3.0, kKr = 0.15, kKs = 1.0, kQ = 10.0, kMaxForce = 20.0;
const double kRa = 1.0;  // ControllerParams' default active-region radius
const P kSelfP{3.2, 1.0}, kSelfV{0.2, 0.6};
const P kOthers[3] = {{0.5, 3.1}, {-3.0, 0.4}, {0.2, -3.0}};
const double kOthersQ[3] = {10.0, 10.0, 10.0};
const P kLeader{0.0, 0.0};
const P kObsCentre{4.2, 1.2}, kObsHalf{0.6, 0.4};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::printf("usage: readme_snippet_check '<the snippet's output>'\n");
    return 2;
  }
  // f_VS: the charges' push (6) and the circle's pull (5).
  double fx = 0, fy = 0;
  for (int i = 0; i < 3; ++i) {
    const double dx = kSelfP.x - kOthers[i].x, dy = kSelfP.y - kOthers[i].y;
    const double r = std::sqrt(dx * dx + dy * dy);
    fx += kKr * kQ * kOthersQ[i] * dx / (r * r * r);
    fy += kKr * kQ * kOthersQ[i] * dy / (r * r * r);
  }
  const double lx = kSelfP.x - kLeader.x, ly = kSelfP.y - kLeader.y;
  const double pull = -kKs * (lx * lx + ly * ly - kAlpha * kAlpha);
  fx += pull * lx;
  fy += pull * ly;
  // The obstacle: Lemma 2's ellipse, its radius r, the rotational field, the avoidance term.
  const double a2 = 1 / (2 * kObsHalf.x * kObsHalf.x), b2 = 1 / (2 * kObsHalf.y * kObsHalf.y);
  const double ox = kSelfP.x - kObsCentre.x, oy = kSelfP.y - kObsCentre.y;
  const double r = std::sqrt(a2 * ox * ox + b2 * oy * oy - 1);
  if (!(r > 0.01 && r <= kRa)) {
    std::printf("readme_snippet_check: the robot is not in the obstacle's active region (r = %g):"
                " the snippet should show the obstacle's field at work\n", r);
    return 1;
  }
  const double cross = (kObsCentre.x - kSelfP.x) * kSelfV.y - (kObsCentre.y - kSelfP.y) * kSelfV.x;
  const double sense = cross >= 0 ? 1.0 : -1.0;  // clockwise: +( (B/A) dy, -(A/B) dx )
  double gx = sense * (kObsHalf.x / kObsHalf.y) * oy, gy = -sense * (kObsHalf.y / kObsHalf.x) * ox;
  const double gn = std::sqrt(gx * gx + gy * gy);
  gx /= gn;
  gy /= gn;
  const double g = std::sqrt(fx * fx + fy * fy) * (1 / (r * r)) * (1 / r - 1 / kRa);
  fx += g * gx;
  fy += g * gy;
  const double n = std::sqrt(fx * fx + fy * fy);
  const bool saturated = n > kMaxForce;
  if (saturated) {
    fx *= kMaxForce / n;
    fy *= kMaxForce / n;
  }

  double got_x = NAN, got_y = NAN;
  if (std::sscanf(argv[1], "force %lf %lf", &got_x, &got_y) != 2) {
    std::printf("readme_snippet_check: the snippet printed \"%s\", not \"force <fx> <fy>\"\n", argv[1]);
    return 1;
  }
  const bool said_saturated = std::strstr(argv[1], "(saturated)") != nullptr;
  const double tol = 2e-6;  // the snippet prints 6 decimals
  const bool ok = std::fabs(got_x - fx) <= tol && std::fabs(got_y - fy) <= tol &&
                  said_saturated == saturated;
  std::printf("README snippet: force %.6f %.6f%s\nthe equations: force %.6f %.6f%s (r = %.6f)\n%s\n",
              got_x, got_y, said_saturated ? " (saturated)" : "", fx, fy,
              saturated ? " (saturated)" : "", r, ok ? "equal" : "DIFFERENT");
  return ok ? 0 : 1;
}
