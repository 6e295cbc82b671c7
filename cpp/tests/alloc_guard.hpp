// A counting guard over every heap entry point, for the "no heap in the step" tests. Include it
// in exactly one translation unit of a test program (it defines the global functions).
//
// Counted: malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign (glibc: replaced in
// the executable, forwarding to __libc_*; so the standard library's own allocations, e.g. inside
// std::vector or std::string, are caught too), and every global operator new (each form; they
// allocate through malloc here). Works with and without exceptions (-fno-exceptions: a failed
// throwing new aborts). Not for sanitizer builds (they replace malloc themselves).
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace rl_alloc {
inline std::atomic<long> g_allocs{0};  ///< every malloc-family call and every operator new
inline std::atomic<long> g_news{0};    ///< operator new calls alone
inline long allocations() { return g_allocs.load(); }
}  // namespace rl_alloc

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t n);
void* __libc_calloc(std::size_t n, std::size_t m);
void* __libc_realloc(void* p, std::size_t n);
void* __libc_memalign(std::size_t al, std::size_t n);
void __libc_free(void* p);
void* memalign(std::size_t al, std::size_t n) noexcept;

void* malloc(std::size_t n) noexcept {
  ++rl_alloc::g_allocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) noexcept {
  ++rl_alloc::g_allocs;
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) noexcept {
  ++rl_alloc::g_allocs;
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t al, std::size_t n) noexcept {
  ++rl_alloc::g_allocs;
  return __libc_memalign(al, n);
}
void* memalign(std::size_t al, std::size_t n) noexcept {
  ++rl_alloc::g_allocs;
  return __libc_memalign(al, n);
}
int posix_memalign(void** out, std::size_t al, std::size_t n) noexcept {
  ++rl_alloc::g_allocs;
  if (al < sizeof(void*) || (al & (al - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(al, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) noexcept { __libc_free(p); }
}  // extern "C"
#define RL_ALLOC_GUARD_CATCHES_MALLOC 1
#else
#define RL_ALLOC_GUARD_CATCHES_MALLOC 0
#endif

namespace rl_alloc {
inline void* counted_new(std::size_t n, bool nothrow) {
  ++g_news;
#if !RL_ALLOC_GUARD_CATCHES_MALLOC
  ++g_allocs;
#endif
  void* p = std::malloc(n != 0 ? n : 1);
  if (p == nullptr && !nothrow) std::abort();
  return p;
}
inline void* counted_new_aligned(std::size_t n, std::align_val_t al, bool nothrow) {
  ++g_news;
#if !RL_ALLOC_GUARD_CATCHES_MALLOC
  ++g_allocs;
#endif
  std::size_t a = static_cast<std::size_t>(al);
  if (a < sizeof(void*)) a = sizeof(void*);
  void* p = nullptr;
  if (posix_memalign(&p, a, n != 0 ? n : 1) != 0) p = nullptr;
  if (p == nullptr && !nothrow) std::abort();
  return p;
}
}  // namespace rl_alloc

void* operator new(std::size_t n) { return rl_alloc::counted_new(n, false); }
void* operator new[](std::size_t n) { return rl_alloc::counted_new(n, false); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return rl_alloc::counted_new(n, true);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return rl_alloc::counted_new(n, true);
}
void* operator new(std::size_t n, std::align_val_t al) {
  return rl_alloc::counted_new_aligned(n, al, false);
}
void* operator new[](std::size_t n, std::align_val_t al) {
  return rl_alloc::counted_new_aligned(n, al, false);
}
void* operator new(std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return rl_alloc::counted_new_aligned(n, al, true);
}
void* operator new[](std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return rl_alloc::counted_new_aligned(n, al, true);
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
