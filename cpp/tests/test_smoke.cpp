#include "check.hpp"
#include "ringleader/ringleader.hpp"
using namespace ringleader;
template <class S> void run() {
  Stepper<S> w;
  WorldParams<S> p;
  p.formation.alpha = 3; p.formation.kr = S(0.15); p.leader.fixed = true;
  CHECK(w.configure(p) == kOk);
  CHECK(w.set_dt(S(0.001)) == kOk);
  const S xs[4][2] = {{-3,3},{1,1},{5,2},{5,5}};
  for (int i = 0; i < 4; ++i) CHECK(w.add_robot(i+1, Vec2<S>(xs[i][0], xs[i][1]), Vec2<S>::Zero(), S(10), S(1)) == kOk);
  for (int k = 0; k < 30000; ++k) w.step();
  for (int i = 0; i < 4; ++i) std::printf("%g %g r=%g\n", double(w.state(i).p.x()), double(w.state(i).p.y()), double(w.state(i).p.norm()));
}
int main() { run<double>(); run<float>(); TEST_MAIN_END(); }
