// Minimal test harness for the core's ctest programs: no dependencies, no exceptions.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace rl_test {
inline int& failures() {
  static int f = 0;
  return f;
}
inline int& checks() {
  static int c = 0;
  return c;
}
}  // namespace rl_test

#define CHECK(cond)                                                              \
  do {                                                                           \
    ++rl_test::checks();                                                         \
    if (!(cond)) {                                                               \
      ++rl_test::failures();                                                     \
      std::printf("%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);       \
    }                                                                            \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                    \
  do {                                                                           \
    ++rl_test::checks();                                                         \
    const double rl_a_ = static_cast<double>(a), rl_b_ = static_cast<double>(b); \
    if (!(std::fabs(rl_a_ - rl_b_) <= static_cast<double>(tol))) {               \
      ++rl_test::failures();                                                     \
      std::printf("%s:%d: CHECK_NEAR failed: %s = %.17g, %s = %.17g, tol %g\n",  \
                  __FILE__, __LINE__, #a, rl_a_, #b, rl_b_, static_cast<double>(tol)); \
    }                                                                            \
  } while (0)

#define TEST_MAIN_END()                                                          \
  do {                                                                           \
    std::printf("%d checks, %d failures\n", rl_test::checks(), rl_test::failures()); \
    return rl_test::failures() == 0 ? 0 : 1;                                     \
  } while (0)
