// Behaviour of behaviour.hpp: the blend of eq. (23), f = f_snap e^{-tau r} + f_vs (1 - e^{-tau r}).
#include <cmath>
#include <type_traits>

#include "check.hpp"
#include "ringleader/behaviour.hpp"

using namespace ringleader;

namespace {

template <class S>
void run() {
  const S tol = std::is_same<S, double>::value ? S(1e-13) : S(1e-5);
  const Vec2<S> snap(S(3), S(-4)), live(S(-10), S(6));
  const S tau = S(4);
  const S rs[] = {S(0.01), S(0.1), S(0.25), S(0.5), S(1), S(2)};
  for (S r : rs) {
    const Vec2<S> f = blend_out(snap, live, tau, r);
    const double w = std::exp(-4.0 * static_cast<double>(r));
    CHECK_NEAR(f.x(), w * 3 + (1 - w) * -10, tol * 10);
    CHECK_NEAR(f.y(), w * -4 + (1 - w) * 6, tol * 10);
  }
  // r = 0: exactly the snapshot.
  const Vec2<S> f0 = blend_out(snap, live, tau, S(0));
  CHECK(f0 == snap);
  // Large r: the live force.
  const Vec2<S> fl = blend_out(snap, live, tau, S(50));
  CHECK_NEAR(fl.x(), -10, tol * 10);
  CHECK_NEAR(fl.y(), 6, tol * 10);
  // Monotone: the distance to the live force shrinks as r grows.
  S prev = (blend_out(snap, live, tau, S(0)) - live).norm();
  for (int k = 1; k <= 20; ++k) {
    const S d = (blend_out(snap, live, tau, S(k) / S(10)) - live).norm();
    CHECK(d < prev);
    prev = d;
  }
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
