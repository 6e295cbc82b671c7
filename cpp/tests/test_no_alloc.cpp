// The control step allocates nothing (docs/design.md): Stepper::step(), Controller::update() and
// Onboard-free paths, checked two ways: Eigen's runtime no-malloc guard, and a count of every
// global operator new.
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

// --- global operator new replacement: count every allocation ---
static std::atomic<long> g_news{0};

static void* counted_alloc(std::size_t n) {
  ++g_news;
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
static void* counted_alloc_aligned(std::size_t n, std::align_val_t al) {
  ++g_news;
  void* p = nullptr;
  const std::size_t a = static_cast<std::size_t>(al) < sizeof(void*) ? sizeof(void*) : static_cast<std::size_t>(al);
  if (posix_memalign(&p, a, n ? n : 1) != 0) throw std::bad_alloc();
  return p;
}

void* operator new(std::size_t n) { return counted_alloc(n); }
void* operator new[](std::size_t n) { return counted_alloc(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ++g_news;
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  ++g_news;
  return std::malloc(n ? n : 1);
}
void* operator new(std::size_t n, std::align_val_t al) { return counted_alloc_aligned(n, al); }
void* operator new[](std::size_t n, std::align_val_t al) { return counted_alloc_aligned(n, al); }
void* operator new(std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return counted_alloc_aligned(n, al);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return counted_alloc_aligned(n, al);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

using namespace ringleader;

namespace {

template <class S>
void run() {
  // The counter works at all (so "unchanged" below means something).
  {
    const long before = g_news.load();
    int* volatile probe = new int(3);
    CHECK(g_news.load() == before + 1);
    delete probe;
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
  p.formation.alpha = S(3);
  p.formation.kr = S(10);
  p.max_force = S(20);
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
  CHECK(w.steps() == 5000);
}

}  // namespace

int main() {
  run<double>();
  run<float>();
  TEST_MAIN_END();
}
