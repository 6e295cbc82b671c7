// ringleader: the all-pairs charge sum of eq. (6) for double precision on AVX-512.
//
// Each unordered pair is evaluated once (Newton's third law) and its push added to both robots:
//   s_k += q_i u_ki (p_k - p_i),   s_i -= q_k u_ki (p_k - p_i),   u = 1 / max(r^2, md^2)^{3/2},
// so that the push on robot j is kr q_j s_j. 1/sqrt is rsqrt14 refined by two Newton steps
// (relative error ~1e-16, below double rounding of the rest). Included by charges.hpp on x86-64
// (GCC, Clang) unless RINGLEADER_PORTABLE_PAIRS is defined. The functions that use AVX-512 carry
// the target attribute avx512f, so the rest of a build stays baseline x86-64 (the default,
// portable build) and charge_push_all() calls them only where the CPU has AVX-512F (run-time
// check, detail::cpu_has_avx512f()); the portable loop there is the reference it is tested
// against (ctest test_pairs_native, test_pairs_dispatch_*).
#pragma once

#if defined(__GNUC__) && !defined(__clang__)
// GCC 12's own AVX-512 headers trip -Wmaybe-uninitialized (_mm512_undefined_pd); not ours.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>

#include <cmath>
#include <limits>

// On the functions that use AVX-512F instructions (and only on them).
#define RINGLEADER_TARGET_AVX512F __attribute__((target("avx512f")))

namespace ringleader {
namespace detail {

/// One pair, scalar (the few pairs inside a block of rows), same arithmetic as the vector code.
inline void pair_scalar(const double* x, const double* y, const double* q, int k, int i,
                        double md2, double* sx, double* sy, double& m2) {
  const double dx = x[k] - x[i], dy = y[k] - y[i];
  const double r2 = dx * dx + dy * dy;
  if (r2 < m2) m2 = r2;
  const double r2s = r2 > md2 ? r2 : md2;
  const double u = 1.0 / (r2s * std::sqrt(r2s));
  sx[k] += q[i] * u * dx;
  sy[k] += q[i] * u * dy;
  sx[i] -= q[k] * u * dx;
  sy[i] -= q[k] * u * dy;
}

/// 1 / max(r2, md2)^{3/2} for 8 lanes: rsqrt14 and two Newton steps.
RINGLEADER_TARGET_AVX512F inline __m512d inv_r3(__m512d r2, __m512d vmd2) {
  const __m512d half = _mm512_set1_pd(0.5);
  const __m512d three_halves = _mm512_set1_pd(1.5);
  const __m512d r2s = _mm512_max_pd(r2, vmd2);
  __m512d yv = _mm512_rsqrt14_pd(r2s);
  const __m512d hr = _mm512_mul_pd(half, r2s);
  yv = _mm512_mul_pd(yv, _mm512_fnmadd_pd(hr, _mm512_mul_pd(yv, yv), three_halves));
  yv = _mm512_mul_pd(yv, _mm512_fnmadd_pd(hr, _mm512_mul_pd(yv, yv), three_halves));
  return _mm512_mul_pd(_mm512_mul_pd(yv, yv), yv);
}

/// sx, sy (n entries) are overwritten with s_j; returns the least unsoftened r^2 over the pairs
/// (+inf with fewer than two robots). Rows are taken six at a time (register blocking: each
/// load of robot i's data serves six robots k); the fifteen pairs inside a block are scalar.
/// Only for a CPU with AVX-512F (SIGILL elsewhere): call it through charge_push_all().
RINGLEADER_TARGET_AVX512F inline double pairs_avx512(const double* x, const double* y,
                                                     const double* q, int n, double md2,
                                                     double* sx, double* sy) {
  constexpr int B = 6;
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) sx[i] = sy[i] = 0.0;
  const __m512d vmd2 = _mm512_set1_pd(md2);
  __m512d vmin = _mm512_set1_pd(inf);
  double smin = inf;
  int k0 = 0;
  for (; k0 + B <= n; k0 += B) {
    for (int a = 0; a < B; ++a)
      for (int b = a + 1; b < B; ++b) pair_scalar(x, y, q, k0 + a, k0 + b, md2, sx, sy, smin);
    __m512d xk[B], yk[B], qk[B], ax[B], ay[B];
    for (int a = 0; a < B; ++a) {
      xk[a] = _mm512_set1_pd(x[k0 + a]);
      yk[a] = _mm512_set1_pd(y[k0 + a]);
      qk[a] = _mm512_set1_pd(q[k0 + a]);
      ax[a] = _mm512_setzero_pd();
      ay[a] = _mm512_setzero_pd();
    }
    for (int i = k0 + B; i < n; i += 8) {
      const int left = n - i;
      const __mmask8 m = left >= 8 ? __mmask8(0xff) : __mmask8((1u << left) - 1u);
      const __m512d xi = _mm512_maskz_loadu_pd(m, x + i);
      const __m512d yi = _mm512_maskz_loadu_pd(m, y + i);
      const __m512d qi = _mm512_maskz_loadu_pd(m, q + i);  // 0 in dead lanes: no push there
      __m512d six = _mm512_maskz_loadu_pd(m, sx + i);
      __m512d siy = _mm512_maskz_loadu_pd(m, sy + i);
      for (int a = 0; a < B; ++a) {
        const __m512d dx = _mm512_sub_pd(xk[a], xi);
        const __m512d dy = _mm512_sub_pd(yk[a], yi);
        const __m512d r2 = _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx));
        vmin = _mm512_mask_min_pd(vmin, m, vmin, r2);
        const __m512d u = inv_r3(r2, vmd2);
        const __m512d wi = _mm512_mul_pd(qi, u);
        ax[a] = _mm512_fmadd_pd(dx, wi, ax[a]);
        ay[a] = _mm512_fmadd_pd(dy, wi, ay[a]);
        const __m512d wk = _mm512_mul_pd(qk[a], u);
        six = _mm512_fnmadd_pd(dx, wk, six);
        siy = _mm512_fnmadd_pd(dy, wk, siy);
      }
      _mm512_mask_storeu_pd(sx + i, m, six);
      _mm512_mask_storeu_pd(sy + i, m, siy);
    }
    for (int a = 0; a < B; ++a) {
      sx[k0 + a] += _mm512_reduce_add_pd(ax[a]);
      sy[k0 + a] += _mm512_reduce_add_pd(ay[a]);
    }
  }
  for (int k = k0; k < n; ++k)  // the last (< B) rows: their pairs among themselves
    for (int i = k + 1; i < n; ++i) pair_scalar(x, y, q, k, i, md2, sx, sy, smin);
  const double vm = _mm512_reduce_min_pd(vmin);
  return vm < smin ? vm : smin;
}

}  // namespace detail
}  // namespace ringleader

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
