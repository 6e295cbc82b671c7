// The embedded profile (docs/firmware.md), on the host: every core header compiles under the
// strict warnings with -Werror, without exceptions or RTTI, without <iostream>, for float (the
// profile's scalar) and double; the capacities are the profile's.
#include "ringleader/ringleader.hpp"

#include <cstdio>

#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
#error "the embedded profile builds without exceptions (-fno-exceptions)"
#endif
#if defined(__cpp_rtti) || defined(__GXX_RTTI)
#error "the embedded profile builds without RTTI (-fno-rtti)"
#endif
#if defined(_GLIBCXX_IOSTREAM) || defined(_LIBCPP_IOSTREAM)
#error "the core must not include <iostream>"
#endif
#if !defined(RINGLEADER_EMBEDDED)
#error "ringleader::embedded sets RINGLEADER_EMBEDDED"
#endif

// Every template of the core, instantiated (so every member is compiled under the warnings).
template class ringleader::Controller<float>;
template class ringleader::Controller<double>;
template class ringleader::Onboard<float>;
template class ringleader::Onboard<double>;
template class ringleader::Stepper<float>;
template class ringleader::Stepper<double>;
template struct ringleader::ZohStep<float>;
template class ringleader::Program<float>;
template struct ringleader::ForceProgram<float>;
template class ringleader::Obstacle<float>;

static_assert(ringleader::Onboard<float>::kMaxNeighbours == RINGLEADER_DEFAULT_MAX_NEIGHBOURS, "");
static_assert(ringleader::Onboard<float>::kMaxObstacles == RINGLEADER_DEFAULT_MAX_OBSTACLES, "");
static_assert(ringleader::Controller<float>::kMaxObstacles == RINGLEADER_DEFAULT_MAX_OBSTACLES, "");

int main() {
  int failures = 0;
  // The Onboard object is the robot's whole state: its size is what a firmware reserves.
  const std::size_t bytes = sizeof(ringleader::Onboard<float>);
  std::printf("Onboard<float, %d, %d>: %zu bytes\n", RINGLEADER_DEFAULT_MAX_NEIGHBOURS,
              RINGLEADER_DEFAULT_MAX_OBSTACLES, bytes);
  if (RINGLEADER_DEFAULT_MAX_NEIGHBOURS <= 16 && RINGLEADER_DEFAULT_MAX_OBSTACLES <= 4 &&
      bytes > 4096u) {
    std::printf("FAIL: more than 4 KiB of state at the profile's capacities\n");
    ++failures;
  }
  // A quick step, float: finite force, no exception machinery involved.
  ringleader::Onboard<float> r;
  ringleader::ControllerParams<float> cp;
  cp.max_force = 20.0f;
  if (r.configure(cp, ringleader::BodyModel<float>{}, ringleader::LeaderParams<float>{}, true,
                  0.01f) != ringleader::kOk)
    ++failures;
  r.set_state({ringleader::Vec2<float>(4.0f, 0.0f), ringleader::Vec2<float>::Zero()});
  const ringleader::Status st = r.advance(10, 0.0f);
  const ringleader::Vec2<float> f = r.controller().force();
  if (!ringleader::all_finite(f) || (st & ringleader::kSaturated) == 0) ++failures;
  std::printf("%d checks, %d failures\n", 3, failures);
  return failures == 0 ? 0 : 1;
}
