// ringleader: the charges' push of eq. (6) of Rezaee & Abdollahi (2014), summed. The one place
// the sum is written, for every runtime:
//
//   charge_push_sum()  one charge (a robot: its fresh position, its charge, its id) against a set
//                      of charges (the others it knows, structure of arrays): Controller::update,
//                      Onboard (a robot process, the robot node, the C API), and the centralized
//                      stepper when its robots know each other one control period late;
//   charge_push_all()  every charge of a set against all the others (the centralized stepper):
//                      for double on a CPU with AVX-512F the kernel of detail/pairs_avx512.hpp
//                      (each unordered pair once, Newton's third law); otherwise
//                      charge_push_sum() for each charge (charge_push_all_portable()).
//
// Portable by default (docs/install.md): on x86-64 with GCC or Clang the AVX-512 kernel is
// compiled with a target attribute into every build, and charge_push_all() asks the CPU once
// (__builtin_cpu_supports, cached) whether to run it, so a baseline x86-64 build runs on any
// x86-64 CPU and at the kernel's speed where AVX-512F is there. A build that targets AVX-512F
// itself (-march=native there, RINGLEADER_NATIVE=ON) skips the question. Other architectures
// (aarch64, the Cortex-M firmware), MSVC, and builds with RINGLEADER_PORTABLE_PAIRS defined get
// the portable loop alone, with no x86 header included.
//
// The law, eq. (6), with the softening floor min_distance = md (docs/design.md, "Degenerate
// input"):
//   f_k = kr q_k sum_{i != k} q_i (p_k - p_i) / max(|p_k - p_i|, md)^3.
// The coincident-robot rule (docs/design.md): closer than md, the softened push is ~0 along a ~0
// vector, so each such pair also pushes along +-x, the robot with the larger id toward +x, at the
// floored magnitude kr q_k q_i / md^2 (the law's own value there). It needs ids: a set given
// without ids (ids == nullptr) gets the softened push alone. Either way kCoincident is reported.
//
// No heap, no exceptions; the inner loop is one vectorizable loop (omp simd where enabled).
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>

#include "ringleader/types.hpp"

#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__)) && \
    !defined(RINGLEADER_PORTABLE_PAIRS)
#include "ringleader/detail/pairs_avx512.hpp"
/// The AVX-512 kernel is compiled in (it runs where detail::cpu_has_avx512f()).
#define RINGLEADER_HAVE_AVX512_PAIRS 1
#endif

#if defined(_MSC_VER)
#define RINGLEADER_RESTRICT __restrict
#else
#define RINGLEADER_RESTRICT __restrict__
#endif

namespace ringleader {

/// A set of charges as structure of arrays: n positions (x[i], y[i]), charges q[i] >= 0 and
/// robot ids id[i] (id may be null: no coincident rule then; Id: int in the stepper, uint16 as
/// on the wire in a robot's own loop). Caller-owned buffers.
template <class S, class Id = int>
struct Charges {
  const S* x = nullptr;
  const S* y = nullptr;
  const S* q = nullptr;
  const Id* id = nullptr;
  int n = 0;
};

namespace detail {

/// sum_{i in [i0, i1)} q_i (px - x_i, py - y_i) / max(r2, md2)^{3/2} into (ax, ay), and the least
/// unsoftened r2 over i != self_at into m2. The one loop of eq. (6). An entry self_at at
/// (px, py) itself adds exactly zero (dx = dy = 0, a finite weight: see charge_push_sum()).
template <class S>
inline void push_range(S px, S py, const S* RINGLEADER_RESTRICT x, const S* RINGLEADER_RESTRICT y,
                       const S* RINGLEADER_RESTRICT q, int i0, int i1, int self_at, S md2,
                       S& ax_out, S& ay_out, S& m2_out) {
  const S inf = std::numeric_limits<S>::infinity();
  S ax = S(0), ay = S(0), m2 = m2_out;
#if defined(_OPENMP) || defined(RINGLEADER_OMP_SIMD)
#pragma omp simd reduction(+ : ax, ay) reduction(min : m2)
#endif
  for (int i = i0; i < i1; ++i) {
    const S dx = px - x[i];
    const S dy = py - y[i];
    const S r2 = dx * dx + dy * dy;
    const S r2s = r2 > md2 ? r2 : md2;  // the softening floor
    const S w = q[i] / (r2s * std::sqrt(r2s));
    ax += dx * w;
    ay += dy * w;
    const S r2o = i == self_at ? inf : r2;
    m2 = r2o < m2 ? r2o : m2;
  }
  ax_out += ax;
  ay_out += ay;
  m2_out = m2;
}

/// The coincident rule's push along x on a charge (px, py, qk, id self_id) from the entries of c
/// (other than skip) closer than md: sum of sgn kr qk q_i / md^2, sgn = +1 if self_id > id_i.
template <class S, class Id>
inline S coincident_push_x(S px, S py, S qk, int self_id, const Charges<S, Id>& c, int skip, S kr,
                           S md2) {
  S fx = S(0);
  const S mag = kr * qk / md2;
  for (int i = 0; i < c.n; ++i) {
    if (i == skip) continue;
    const S dx = px - c.x[i], dy = py - c.y[i];
    if (dx * dx + dy * dy >= md2) continue;
    fx += (self_id > static_cast<int>(c.id[i]) ? S(1) : S(-1)) * mag * c.q[i];
  }
  return fx;
}

#if defined(RINGLEADER_HAVE_AVX512_PAIRS)
/// Whether this CPU runs AVX-512F code: asked once (cpuid through __builtin_cpu_supports, which
/// also checks that the OS saves the zmm registers), then cached; no heap.
inline bool cpu_has_avx512f() {
#if defined(__AVX512F__)
  return true;  // the build targets AVX-512F: every CPU it runs on has it
#else
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  return has;
#endif
}
#endif

}  // namespace detail

/// The all-pairs kernel charge_push_all() runs for double in this build on this CPU:
/// "avx512-symmetric" (detail/pairs_avx512.hpp) or "portable" (charge_push_all_portable()).
inline const char* pairs_kernel() {
#if defined(RINGLEADER_HAVE_AVX512_PAIRS)
  if (detail::cpu_has_avx512f()) return "avx512-symmetric";
#endif
  return "portable";
}

/// The charges' push (6) on one charge qk at p (robot id self_id) from the charges of c other
/// than c's entry `skip` (the robot itself, if it is in c; -1: none). min_d2 gets the least
/// squared distance to those entries (+inf if none); kCoincident is set in st when it is below
/// min_distance^2 (then the coincident rule applies, if c has ids). Entries must be finite
/// (callers drop the others: Onboard::set_neighbours, Controller::update).
template <class S, class Id>
inline Vec2<S> charge_push_sum(const Vec2<S>& p, S qk, int self_id, const Charges<S, Id>& c,
                               int skip, S kr, S min_distance, S& min_d2, Status& st) {
  const S md2 = min_distance * min_distance;
  const S px = p.x(), py = p.y();
  S ax = S(0), ay = S(0), m2 = std::numeric_limits<S>::infinity();
  const bool has_skip = skip >= 0 && skip < c.n;
  if (has_skip && c.x[skip] == px && c.y[skip] == py &&
      std::isfinite(c.q[skip] / (md2 * std::sqrt(md2)))) {
    // Its own entry, where it is (the all-pairs case): one loop, its term exactly zero (0 times
    // a finite weight).
    detail::push_range(px, py, c.x, c.y, c.q, 0, c.n, skip, md2, ax, ay, m2);
  } else if (has_skip) {  // elsewhere (a held copy of itself): the entries around it
    detail::push_range(px, py, c.x, c.y, c.q, 0, skip, -1, md2, ax, ay, m2);
    detail::push_range(px, py, c.x, c.y, c.q, skip + 1, c.n, -1, md2, ax, ay, m2);
  } else {
    detail::push_range(px, py, c.x, c.y, c.q, 0, c.n, -1, md2, ax, ay, m2);
  }
  const S k = kr * qk;
  Vec2<S> f(k * ax, k * ay);
  if (m2 < md2) {
    st |= kCoincident;
    if (c.id != nullptr) f.x() += detail::coincident_push_x(px, py, qk, self_id, c, skip, kr, md2);
  }
  min_d2 = m2;
  return f;
}

/// Every charge of c against all the others, the portable way: charge_push_sum() for each,
/// into fx[0..n), fy[0..n). Returns the least pair distance squared (+inf for n < 2).
template <class S, class Id>
inline S charge_push_all_portable(const Charges<S, Id>& c, S kr, S min_distance, S* fx, S* fy,
                                  Status& st) {
  S m2all = std::numeric_limits<S>::infinity();
  for (int k = 0; k < c.n; ++k) {
    S m2;
    const int id = c.id != nullptr ? static_cast<int>(c.id[k]) : 0;
    const Vec2<S> f =
        charge_push_sum(Vec2<S>(c.x[k], c.y[k]), c.q[k], id, c, k, kr, min_distance, m2, st);
    fx[k] = f.x();
    fy[k] = f.y();
    if (m2 < m2all) m2all = m2;
  }
  return m2all;
}

/// Every charge of c against all the others into fx[0..n), fy[0..n), as charge_push_sum() gives
/// it for each (same law, same floor, same coincident rule; for double on a CPU with AVX-512F,
/// the pairs kernel: each pair once, relative difference ~1e-16; pairs_kernel() says which).
/// Returns the least pair distance squared (+inf for n < 2).
template <class S, class Id>
inline S charge_push_all(const Charges<S, Id>& c, S kr, S min_distance, S* fx, S* fy, Status& st) {
#if defined(RINGLEADER_HAVE_AVX512_PAIRS)
  if constexpr (std::is_same_v<S, double>) {
    if (detail::cpu_has_avx512f()) {
      const S md2 = min_distance * min_distance;
      const S m2all = detail::pairs_avx512(c.x, c.y, c.q, c.n, md2, fx, fy);
      for (int k = 0; k < c.n; ++k) {
        const S s = kr * c.q[k];
        fx[k] *= s;
        fy[k] *= s;
      }
      if (m2all < md2) {
        st |= kCoincident;
        if (c.id != nullptr)
          for (int k = 0; k < c.n; ++k)
            fx[k] += detail::coincident_push_x(c.x[k], c.y[k], c.q[k],
                                               static_cast<int>(c.id[k]), c, k, kr, md2);
      }
      return m2all;
    }
  }
#endif
  return charge_push_all_portable(c, kr, min_distance, fx, fy, st);
}

}  // namespace ringleader
