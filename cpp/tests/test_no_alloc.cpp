// The control step allocates nothing (docs/design.md): Stepper::step() (fresh and held
// knowledge), Controller::update() and Onboard-free paths, checked two ways: Eigen's runtime no-malloc guard, and a count of every
// malloc-family call and global operator new (alloc_guard.hpp).
#define EIGEN_RUNTIME_NO_MALLOC
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>

// Eigen's guard is an eigen_assert, compiled out under NDEBUG (Release): count it instead.
static int g_eigen_violations = 0;
#define eigen_assert(x)                 \
  do {                                  \
    if (!(x)) ++g_eigen_violations;     \
  } while (0)

#include <Eigen/Core>

#include "check.hpp"
#include "ringleader/controller.hpp"
#include "ringleader/stepper.hpp"

// --- every malloc, calloc, realloc, aligned allocation and operator new, counted ---
#include "alloc_guard.hpp"
static std::atomic<long>& g_news = rl_alloc::g_allocs;

using namespace ringleader;

namespace {

template <class S>
void run() {
  // The counter works at all (so "unchanged" below means something).
  {
    const long before = g_news.load();
    int* volatile probe = new int(3);
    CHECK(g_news.load() >= before + 1);
    delete probe;
#if RL_ALLOC_GUARD_CATCHES_MALLOC
    const long m0 = g_news.load();
    void* volatile m = std::malloc(8);
    void* volatile c = std::calloc(2, 8);
    m = std::realloc(m, 64);
    CHECK(g_news.load() == m0 + 3);
    std::free(c);
    std::free(m);
#endif
    Eigen::internal::set_is_malloc_allowed(false);
    const int v0 = g_eigen_violations;
    Eigen::Matrix<S, Eigen::Dynamic, 1> dyn(8);  // a dynamic Eigen object must trip the guard
    CHECK(g_eigen_violations > v0);
    Eigen::internal::set_is_malloc_allowed(true);
    (void)dyn;
  }
  // A world with everything: leader with a program and feedback, obstacles, saturation,
  // coincident robots, a frozen robot.
  Stepper<S> w;
  WorldParams<S> p;
  p.robot.formation.alpha = S(3);
  p.robot.formation.kr = S(10);
  p.robot.max_force = S(20);
  p.leader.kp = S(10);
  const std::int32_t ops[6] = {0, 1, 0, 5, 8, 4};
  const S args[6] = {S(8), S(0), S(4), S(0), S(0), S(0)};
  CHECK(p.leader.program.fy.assign(ops, args, 6));
  p.leader.program.fx = Program<S>::constant(S(8));
  CHECK(w.configure(p) == kOk);
  CHECK(w.set_dt(S(0.01)) == kOk);
  w.set_leader_state(BodyState<S>{Vec2<S>(S(4), S(5)), Vec2<S>::Zero()});
  const S xs[5][2] = {{S(5), S(5)}, {S(2), S(4)}, {S(4), S(4)}, {S(5), S(1)}, {S(5), S(1)}};
  for (int i = 0; i < 5; ++i)
    CHECK(w.add_robot(i + 1, Vec2<S>(xs[i][0], xs[i][1]), Vec2<S>::Zero(), S(10), S(100)) == kOk);
  CHECK(w.add_robot(6, Vec2<S>(S(0), S(0)), Vec2<S>::Zero(), S(1), S(1), DesiredMode::kOwnForce,
                    ForceProgram<S>{Program<S>::constant(S(8)), Program<S>::constant(S(8))}) == kOk);
  CHECK(w.add_obstacle(Vec2<S>(S(25), S(25)), Vec2<S>(S(4), S(3))) == kOk);
  CHECK(w.add_obstacle(Vec2<S>(S(60), S(60)), Vec2<S>(S(2), S(2))) == kOk);
  CHECK(w.freeze_robot(4) == kOk);
  // The same world with held knowledge (control period 3 steps; a leader copy per robot).
  Stepper<S> h = w;
  CHECK(h.set_held_knowledge(3) == kOk);
  CHECK(h.remove_robot(2) == kOk);  // forgotten by the held states too (outside the loop)

  Controller<S> c;
  ControllerParams<S> cp;
  cp.max_force = S(20);
  CHECK(c.set_params(cp) == kOk);
  const Obstacle<S> obs[2] = {
      Obstacle<S>::from_rectangle(Vec2<S>(S(10), S(10)), Vec2<S>(S(2), S(1.5))),
      Obstacle<S>::from_rectangle(Vec2<S>(S(12), S(9)), Vec2<S>(S(1), S(1)))};
  Neighbour<S> nb[3] = {{Vec2<S>(S(1), S(1)), S(10)}, {Vec2<S>(S(1), S(1)), S(10)},
                        {Vec2<S>(S(-3), S(2)), S(10)}};
  BodyState<S> s;
  ZohStep<S> z;
  CHECK(z.set(BodyModel<S>{}, S(0.01)));

  const long news0 = g_news.load();
  const int ev0 = g_eigen_violations;
  Eigen::internal::set_is_malloc_allowed(false);
  Status all = kOk;
  for (int k = 0; k < 5000; ++k) {
    all |= w.step();
    all |= h.step();
    s.p = Vec2<S>(S(5) + S(k) * S(0.001), S(8));
    s.v = Vec2<S>(S(1), S(0.5));
    all |= c.update(s, S(k) * S(0.01), Vec2<S>(S(4), S(5)), nb, 3, obs, 2);
    z.apply(s, c.force());
    all |= c.update_with_repulsion(s, S(0), Vec2<S>(S(4), S(5)), Vec2<S>(S(1), S(2)), obs, 2);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(g_news.load() == news0);
  CHECK(g_eigen_violations == ev0);
  // The run did go through the interesting branches.
  CHECK(w.coincident_steps() >= 1);
  CHECK((all & kSaturated) != 0);
  CHECK(w.steps() == 5000 && h.steps() == 5000);
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
