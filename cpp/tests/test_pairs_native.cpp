// The dispatched all-pairs kernel of eq. (6) (AVX-512, each pair once, when this build targets
// it) agrees with the portable loop, for double and float, for sizes around the vector width,
// with near-coincident and coincident robots (the softening floor) included.
#include <cmath>
#include <cstdio>

#include "check.hpp"
#include "ringleader/stepper.hpp"

using namespace ringleader;

template <class S>
double worst_rel(int n, S spread, bool crowd) {
  Stepper<S> w;
  WorldParams<S> p;
  p.robot.formation.kr = S(10);
  p.leader.fixed = true;
  CHECK(w.configure(p) == kOk);
  unsigned seed = 12345u + unsigned(n);
  auto rnd = [&seed]() {
    seed = seed * 1664525u + 1013904223u;
    return S((seed >> 8) & 0xffff) / S(65536);
  };
  for (int i = 0; i < n; ++i)
    CHECK(w.add_robot(i + 1, Vec2<S>(spread * rnd(), spread * rnd()), Vec2<S>::Zero(),
                      S(1) + S(9) * rnd(), S(1)) == kOk);
  if (crowd && n >= 2) {
    CHECK(w.add_robot(n + 1, w.state(0).p + Vec2<S>(S(1e-4), S(0)), Vec2<S>::Zero(), S(2), S(1)) == kOk);
    CHECK(w.add_robot(n + 2, w.state(1).p, Vec2<S>::Zero(), S(3), S(1)) == kOk);
  }
  Stepper<S> v = w;
  w.sum_repulsion();
  v.sum_repulsion_portable();
  double scale = 0, worst = 0;
  for (int k = 0; k < w.size(); ++k) scale = std::fmax(scale, double(v.repulsion(k).norm()));
  for (int k = 0; k < w.size(); ++k)
    worst = std::fmax(worst, double((w.repulsion(k) - v.repulsion(k)).norm()) / (scale + 1e-300));
  CHECK(w.last_min_pair_d2() == v.last_min_pair_d2());
  return worst;
}

template <class S>
void run(const char* name, double tol) {
  double worst = 0;
  for (int n : {1, 2, 3, 7, 8, 9, 15, 16, 17, 33, 100, 257})
    for (bool crowd : {false, true}) worst = std::fmax(worst, worst_rel<S>(n, S(10), crowd));
  CHECK(worst <= tol);
  std::printf("[%s] dispatched vs portable kernel: worst relative difference %.3g (avx512 path: %s)\n",
              name, worst,
#if defined(RINGLEADER_HAVE_AVX512_PAIRS)
              "yes"
#else
              "no"
#endif
  );
}

int main() {
  run<double>("double", 1e-12);
  run<float>("float", 1e-6);
  TEST_MAIN_END();
}
