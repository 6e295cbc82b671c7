// The all-pairs charge sum of eq. (6), checked against an independent reference: a plain scalar
// double-precision loop over the ordered pairs written below (not the stepper's code), for double
// and float, for sizes around the AVX-512 kernel's vector width (8) and row block (6), with
// near-coincident and coincident robots (the softening floor and the stepper's separation of
// robots closer than min_distance) included.
//
// Kernels compared with the reference:
//   - the portable loop (Stepper::sum_repulsion_portable), always, double and float;
//   - the dispatched sum (Stepper::sum_repulsion, what step() uses): for double the kernel that
//     the run-time dispatch of charges.hpp picks on this CPU (pairs_kernel(): the AVX-512 kernel
//     where the CPU has AVX-512F and it is compiled in, the portable loop otherwise).
// The program prints which kernels it compared and fails if it compared none. With
// --expect avx512 or --expect portable (given by CMake: this CPU's /proc/cpuinfo, or the CPU
// model qemu-x86_64 emulates) it fails unless the dispatch picked that kernel, so neither path can
// silently drop out of the test. --expect-avx512 is the same as --expect avx512.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#include "check.hpp"
#include "ringleader/stepper.hpp"

using namespace ringleader;

namespace {

constexpr double kKr = 10.0;  // repulsion gain kr of eq. (6), nondimensional

/// One robot as the reference sees it: position, charge and id, in double.
struct Body {
  double x, y, q;
  int id;
};

/// The reference push on every robot: for each ordered pair (k, i), i != k,
///   f_k += kr q_k q_i (p_k - p_i) / max(r^2, md^2)^{3/2}                      (eq. 6, softened)
/// and, for a pair closer than min_distance md, the stepper's separation along x (stepper.hpp,
/// separate_coincident): f_k.x += s kr q_k q_i / md^2, s = +1 if id_k > id_i else -1.
/// mag_k is the sum of the magnitudes of robot k's terms (the scale its rounding error is
/// measured against, so that cancellation or another robot's huge push hides nothing).
/// Also the least unsoftened squared pair distance (+inf with fewer than two robots).
void reference(const std::vector<Body>& b, double md, std::vector<double>& fx,
               std::vector<double>& fy, std::vector<double>& mag, double& min_r2) {
  const std::size_t n = b.size();
  const double md2 = md * md;
  fx.assign(n, 0.0);
  fy.assign(n, 0.0);
  mag.assign(n, 0.0);
  min_r2 = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      if (i == k) continue;
      const double dx = b[k].x - b[i].x;
      const double dy = b[k].y - b[i].y;
      const double r2 = dx * dx + dy * dy;
      if (r2 < min_r2) min_r2 = r2;
      const double r2s = r2 > md2 ? r2 : md2;
      const double c = kKr * b[k].q * b[i].q / (r2s * std::sqrt(r2s));
      fx[k] += c * dx;
      fy[k] += c * dy;
      mag[k] += c * std::sqrt(r2);
      if (r2 < md2) {
        const double sep = kKr * b[k].q * b[i].q / md2;
        fx[k] += (b[k].id > b[i].id ? 1.0 : -1.0) * sep;
        mag[k] += sep;
      }
    }
  }
}

struct Worst {
  double force = 0;     // max_k |f_k - f_ref_k| / mag_k
  double min_r2 = 0;    // |least r^2 - reference| / reference
  int cases = 0;
};

/// A world of n robots at pseudo-random places in [0, spread)^2 (charges in [1, 10)), plus, with
/// crowd, one robot 1e-4 from robot 1 and one exactly on robot 2 (both closer than min_distance).
template <class S>
void make_world(int n, S spread, bool crowd, Stepper<S>& w, std::vector<Body>& bodies) {
  WorldParams<S> p;
  p.robot.formation.kr = S(kKr);
  p.leader.fixed = true;
  CHECK(w.configure(p) == kOk);
  unsigned seed = 12345u + unsigned(n);
  auto rnd = [&seed]() {
    seed = seed * 1664525u + 1013904223u;
    return S((seed >> 8) & 0xffff) / S(65536);
  };
  auto add = [&](int id, Vec2<S> at, S q) {
    CHECK(w.add_robot(id, at, Vec2<S>::Zero(), q, S(1)) == kOk);
    bodies.push_back({double(at.x()), double(at.y()), double(q), id});
  };
  for (int i = 0; i < n; ++i) {
    const S x = spread * rnd(), y = spread * rnd();
    add(i + 1, Vec2<S>(x, y), S(1) + S(9) * rnd());
  }
  if (crowd && n >= 2) {
    add(n + 1, w.state(0).p + Vec2<S>(S(1e-4), S(0)), S(2));
    add(n + 2, w.state(1).p, S(3));
  }
  CHECK(w.size() == int(bodies.size()));
  for (int k = 0; k < w.size(); ++k) CHECK(w.id(k) == bodies[std::size_t(k)].id);
}

/// Compare the stepper's repulsion buffers (after one of its sums) with the reference.
template <class S>
void compare(const Stepper<S>& w, const std::vector<double>& fx, const std::vector<double>& fy,
             const std::vector<double>& mag, double ref_min_r2, Worst& worst) {
  for (int k = 0; k < w.size(); ++k) {
    const auto u = std::size_t(k);
    const Vec2<S> f = w.repulsion(k);
    CHECK(std::isfinite(double(f.x())) && std::isfinite(double(f.y())));
    const double diff = std::hypot(double(f.x()) - fx[u], double(f.y()) - fy[u]);
    const double inf = std::numeric_limits<double>::infinity();
    const double rel = mag[u] > 0 ? diff / mag[u] : (diff > 0 ? inf : 0.0);
    worst.force = std::fmax(worst.force, rel);
  }
  const double got = double(w.last_min_pair_d2());
  if (std::isinf(ref_min_r2)) {
    CHECK(std::isinf(got));
  } else {
    worst.min_r2 = std::fmax(worst.min_r2, std::fabs(got - ref_min_r2) / ref_min_r2);
  }
  ++worst.cases;
}

int kernels_compared = 0;

template <class S>
void run(const char* name, double tol) {
  Worst portable, dispatched;
  for (int n : {1, 2, 3, 5, 6, 7, 8, 9, 12, 13, 15, 16, 17, 33, 100, 257})
    for (bool crowd : {false, true}) {
      Stepper<S> w;
      std::vector<Body> bodies;
      make_world<S>(n, S(10), crowd, w, bodies);
      std::vector<double> fx, fy, mag;
      double min_r2 = 0;
      reference(bodies, double(w.params().robot.formation.min_distance), fx, fy, mag, min_r2);
      Stepper<S> v = w;
      v.sum_repulsion_portable();
      compare(v, fx, fy, mag, min_r2, portable);
      w.sum_repulsion();
      compare(w, fx, fy, mag, min_r2, dispatched);
    }
  const bool avx = std::is_same_v<S, double> && std::strcmp(pairs_kernel(), "avx512-symmetric") == 0;
  const char* what = avx ? "AVX-512 kernel" : "portable loop";
  CHECK(portable.cases > 0 && dispatched.cases > 0);
  CHECK(portable.force <= tol && portable.min_r2 <= tol);
  CHECK(dispatched.force <= tol && dispatched.min_r2 <= tol);
  std::printf("[%s] portable loop vs scalar double reference: %d worlds, worst relative "
              "error %.3g (force), %.3g (least r^2); tolerance %.0e\n",
              name, portable.cases, portable.force, portable.min_r2, tol);
  std::printf("[%s] dispatched sum (%s) vs scalar double reference: %d worlds, worst relative "
              "error %.3g (force), %.3g (least r^2); tolerance %.0e\n",
              name, what, dispatched.cases, dispatched.force, dispatched.min_r2, tol);
  kernels_compared += (portable.cases > 0) + (avx && dispatched.cases > 0);
}

}  // namespace

int main(int argc, char** argv) {
  const char* expect = nullptr;  // "avx512" or "portable"
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--expect-avx512") == 0) {
      expect = "avx512";
    } else if (std::strcmp(argv[a], "--expect") == 0 && a + 1 < argc &&
               (std::strcmp(argv[a + 1], "avx512") == 0 ||
                std::strcmp(argv[a + 1], "portable") == 0)) {
      expect = argv[++a];
    } else {
      std::printf("bad argument %s (expected: --expect avx512, --expect portable, "
                  "--expect-avx512)\n", argv[a]);
      return 2;
    }
  }
#if defined(RINGLEADER_HAVE_AVX512_PAIRS)
  const bool compiled_in = true;
#else
  const bool compiled_in = false;
#endif
  const bool have_avx512 = std::strcmp(pairs_kernel(), "avx512-symmetric") == 0;
  std::printf("AVX-512 kernel %s; the run-time dispatch picks: %s\n",
              compiled_in ? "compiled in" : "not compiled in", pairs_kernel());
  // Tolerances, relative to the sum of a robot's term magnitudes. Measured (GCC 12, this
  // machine): double 1.3e-15 (portable), 1.5e-15 (AVX-512); float 2.2e-7 (CMake build), 6.1e-7
  // (-march=native without -DNDEBUG: other contractions). A kernel off by one part in 1e3, or the
  // AVX-512 kernel with one Newton step instead of two (6.6e-9), fails.
  run<double>("double", 1e-12);
  run<float>("float", 5e-6);
  std::printf("kernels compared with the reference: portable loop (double, float)%s\n",
              have_avx512 ? ", AVX-512 kernel (double)" : "; AVX-512 kernel not run here");
  CHECK(kernels_compared >= (have_avx512 ? 3 : 2));
  if (expect != nullptr) {
    const bool want_avx512 = std::strcmp(expect, "avx512") == 0;
    if (want_avx512 != have_avx512)
      std::printf("--expect %s: the run-time dispatch picked %s instead\n", expect,
                  pairs_kernel());
    CHECK(want_avx512 == have_avx512);
  }
  TEST_MAIN_END();
}
