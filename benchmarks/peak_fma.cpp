// Single-core double-precision FMA peak of this machine (built by benchmarks/peak_flops.py with
// g++ -O3 -march=native). Register-blocked: NACC independent accumulators, each updated by
// acc = acc * a + b (one FMA, 2 flops per lane), so the FMA latency (4 cycles) is hidden by
// NACC / (2 ports) >= 4 independent chains. Prints one JSON line per variant.
//
// Also measures the core clock with a chain of dependent integer multiplies (3 cycles each), so the
// theoretical peak can be given for the clock the core actually ran at.
#include <immintrin.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

static double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Dependent chain of 'iters' x 8 integer multiplies (imul r64, r64: 3 cycles latency on Intel
// cores since Sandy Bridge; an add-immediate chain would not do: Golden Cove folds those at
// rename).
static double clock_ghz(long iters) {
  long x = 1, one = 1;
  asm volatile("" : "+r"(one));
  const double t0 = now();
  for (long i = 0; i < iters; ++i) {
    asm volatile(
        "imul %1, %0\n\timul %1, %0\n\timul %1, %0\n\timul %1, %0\n\t"
        "imul %1, %0\n\timul %1, %0\n\timul %1, %0\n\timul %1, %0\n\t"
        : "+r"(x) : "r"(one));
  }
  const double t = now() - t0;
  if (x != 1) std::abort();
  return 3.0 * 8.0 * double(iters) / t / 1e9;  // loop overhead runs on other ports
}

#define NACC 16

#if defined(__AVX512F__)
__attribute__((noinline)) static double fma512(long iters, double seed) {
  __m512d acc[NACC];
  for (int j = 0; j < NACC; ++j) acc[j] = _mm512_set1_pd(seed + j * 1e-3);
  const __m512d a = _mm512_set1_pd(0.999999999);
  const __m512d b = _mm512_set1_pd(1e-9);
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 16
    for (int j = 0; j < NACC; ++j) acc[j] = _mm512_fmadd_pd(acc[j], a, b);
  }
  __m512d s = acc[0];
  for (int j = 1; j < NACC; ++j) s = _mm512_add_pd(s, acc[j]);
  return _mm512_reduce_add_pd(s);
}
#endif

#if defined(__AVX2__) && defined(__FMA__)
__attribute__((noinline)) static double fma256(long iters, double seed) {
  __m256d acc[NACC];
  for (int j = 0; j < NACC; ++j) acc[j] = _mm256_set1_pd(seed + j * 1e-3);
  const __m256d a = _mm256_set1_pd(0.999999999);
  const __m256d b = _mm256_set1_pd(1e-9);
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 16
    for (int j = 0; j < NACC; ++j) acc[j] = _mm256_fmadd_pd(acc[j], a, b);
  }
  __m256d s = acc[0];
  for (int j = 1; j < NACC; ++j) s = _mm256_add_pd(s, acc[j]);
  double o[4];
  _mm256_storeu_pd(o, s);
  return o[0] + o[1] + o[2] + o[3];
}
#endif

template <class F>
static void run(const char* name, F f, int lanes, long iters, int reps) {
  double best = 0, sink = 0;
  for (int r = 0; r < reps; ++r) {
    const double t0 = now();
    sink += f(iters, 1.0 + r);
    const double t = now() - t0;
    const double gf = double(iters) * NACC * lanes * 2.0 / t / 1e9;
    if (gf > best) best = gf;
  }
  std::printf("{\"variant\": \"%s\", \"gflops\": %.3f, \"lanes\": %d, \"accumulators\": %d, \"sink\": %g}\n",
              name, best, lanes, NACC, sink);
}

int main(int argc, char** argv) {
  const long iters = argc > 1 ? std::atol(argv[1]) : 20000000L;
  const int reps = argc > 2 ? std::atoi(argv[2]) : 5;
  double ghz = 0;
  for (int r = 0; r < reps; ++r) {
    const double g = clock_ghz(iters * 4);
    if (g > ghz) ghz = g;
  }
  std::printf("{\"variant\": \"clock\", \"ghz\": %.4f}\n", ghz);
#if defined(__AVX512F__)
  run("avx512", fma512, 8, iters, reps);
#endif
#if defined(__AVX2__) && defined(__FMA__)
  run("avx2", fma256, 4, iters, reps);
#endif
  // Clock again after the vector loops (AVX-512 licence down-clocking, if any, shows here).
  ghz = 0;
  for (int r = 0; r < reps; ++r) {
    const double g = clock_ghz(iters * 4);
    if (g > ghz) ghz = g;
  }
  std::printf("{\"variant\": \"clock_after\", \"ghz\": %.4f}\n", ghz);
  return 0;
}
