// Ten significant digits of a double, fast and exact: the digits printf's "%.10g" writes, laid
// out as "%.10g" does (trajectory.csv, csv.cpp) or as Python's repr writes the double nearest to
// them (run.mcap's JSON, json.cpp), so that the two files hold the same numbers
// (docs/performance.md, "End to end"; docs/live.md, "MCAP").
//
// digits10(a) gives the significand m (10^9 <= m < 10^10) and the decimal exponent X of a > 0
// rounded to ten significant digits as printf rounds (to nearest, ties to even, on the exact
// binary value): a is scaled by an exact power of ten (one rounding, at most half an ulp of the
// scaled value: < 1e-6 for values below 1e10) and rounded to an integer. Where that rounding
// could go either way (the scaled value within 4e-6 of a half), or the power of ten is not exact
// (|a| beyond about 1e-13 .. 1e31), the digits come from std::to_chars(scientific, 9), which is
// specified to give printf's "%.9e" characters (exact, about five times slower).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace ringleader_py {

struct Digits10 {
  std::uint64_t m;  // 10^9 <= m < 10^10
  int exp;          // the value is m * 10^(exp - 9)
};

inline Digits10 digits10_exact(double a) {
  char buf[32];
  const char* end = std::to_chars(buf, buf + sizeof buf, a, std::chars_format::scientific, 9).ptr;
  std::uint64_t m = static_cast<std::uint64_t>(buf[0] - '0');  // d.ddddddddde[+-]XX
  for (int k = 2; k < 11; ++k) m = m * 10 + static_cast<std::uint64_t>(buf[k] - '0');
  int e = 0;
  std::from_chars(buf + 12 + (buf[12] == '+'), end, e);
  return {m, e};
}

inline Digits10 digits10(double a) {
  static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                        1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  std::uint64_t bits;
  std::memcpy(&bits, &a, sizeof bits);
  const int e2 = static_cast<int>((bits >> 52) & 0x7FF) - 1022;  // a = f 2^e2, 0.5 <= f < 1
  if (e2 == -1022) return digits10_exact(a);                       // (subnormal)
  // floor(log10(a)), or one less: log10(2) (e2 - 1) <= log10(a) < log10(2) e2; (e2 - 1) 78913
  // / 2^18 is floor(log10(2) (e2 - 1)) for |e2| < 2^11
  int e = ((e2 - 1) * 78913) >> 18;
  for (int tries = 0; tries < 3; ++tries) {
    const int k = 9 - e;
    if (k > 22 || k < -22) break;
    const double s = k >= 0 ? a * kPow10[k] : a / kPow10[-k];
    if (s >= 1e10) {
      ++e;
      continue;
    }
    if (s < 1e9) {
      --e;
      continue;
    }
    const std::uint64_t fl = static_cast<std::uint64_t>(s);  // s > 0: truncation is floor
    const double frac = s - static_cast<double>(fl);
    if (std::fabs(frac - 0.5) < 4e-6) break;  // too near a tie to decide here
    std::uint64_t m = fl + (frac > 0.5 ? 1 : 0);
    if (m == 10000000000ULL) return {1000000000ULL, e + 1};
    return {m, e};
  }
  return digits10_exact(a);
}

// The ten digits of m (10^9 <= m < 10^10) into out[0..10); returns how many are left without
// the trailing zeros (1 .. 10).
inline int strip_digits(std::uint64_t m, char* out) {
  static constexpr char kPairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  const auto five = [](std::uint32_t v, char* q) {  // v < 10^5 as five digits
    q[4] = static_cast<char>('0' + v % 10);
    v /= 10;
    std::memcpy(q + 2, kPairs + 2 * (v % 100), 2);
    std::memcpy(q, kPairs + 2 * (v / 100), 2);
  };
  five(static_cast<std::uint32_t>(m / 100000), out);
  five(static_cast<std::uint32_t>(m % 100000), out + 5);
  int n = 10;
  while (out[n - 1] == '0') --n;  // (out[0] != '0')
  return n;
}

inline char* put_exponent(char* p, int exp) {  // e+XX, e-XX, at least two digits
  *p++ = 'e';
  *p++ = exp < 0 ? '-' : '+';
  const int a = exp < 0 ? -exp : exp;
  if (a < 10) *p++ = '0';
  return std::to_chars(p, p + 4, a).ptr;
}

// Fixed notation of digits d[0..n) times 10^(exp - n + 1): "ddd", "dd.dd", "0.000dd"; with
// `point_zero`, an integral value gets ".0" (repr), else nothing ("%g").
inline char* put_fixed(char* p, const char* d, int n, int exp, bool point_zero) {
  if (exp < 0) {
    *p++ = '0';
    *p++ = '.';
    for (int k = 0; k < -exp - 1; ++k) *p++ = '0';
    std::memcpy(p, d, static_cast<std::size_t>(n));
    return p + n;
  }
  if (exp + 1 >= n) {
    std::memcpy(p, d, static_cast<std::size_t>(n));
    p += n;
    for (int k = 0; k < exp + 1 - n; ++k) *p++ = '0';
    if (point_zero) {
      *p++ = '.';
      *p++ = '0';
    }
    return p;
  }
  std::memcpy(p, d, static_cast<std::size_t>(exp + 1));
  p += exp + 1;
  *p++ = '.';
  std::memcpy(p, d + exp + 1, static_cast<std::size_t>(n - exp - 1));
  return p + (n - exp - 1);
}

inline char* put_scientific(char* p, const char* d, int n, int exp) {  // d.ddde+XX
  *p++ = d[0];
  if (n > 1) {
    *p++ = '.';
    std::memcpy(p, d + 1, static_cast<std::size_t>(n - 1));
    p += n - 1;
  }
  return put_exponent(p, exp);
}

// printf's "%.10g" of a finite x (at most 16 characters).
inline char* put_g10(char* p, double x) {
  if (std::signbit(x)) *p++ = '-';
  const double a = std::fabs(x);
  if (a == 0.0) {
    *p++ = '0';
    return p;
  }
  const Digits10 g = digits10(a);
  char d[10];
  const int n = strip_digits(g.m, d);
  if (g.exp >= -4 && g.exp < 10) return put_fixed(p, d, n, g.exp, false);
  return put_scientific(p, d, n, g.exp);
}

// repr(float("%.10g" % x)) of a finite x: the double nearest to x's ten digits as Python's repr
// writes it (their digits, without trailing zeros, are its shortest, but for a subnormal x:
// those are found again; fixed notation for exponents -4 .. 15, with ".0" when integral, else
// d.ddde+XX), what json.dumps writes for it; beyond 1.7976931345e308, whose ten digits are no
// double (they read back as infinity), 1.797693134e+308. At most 17 characters.
inline char* put_repr10(char* p, double x) {
  if (std::signbit(x)) *p++ = '-';
  const double a = std::fabs(x);
  if (a == 0.0) {
    std::memcpy(p, "0.0", 3);
    return p + 3;
  }
  if (a < 2.2250738585072014e-308) {  // subnormal: its shortest digits may be fewer than ten
    char t[32];
    const char* end = std::to_chars(t, t + sizeof t, a, std::chars_format::scientific, 9).ptr;
    double r = 0.0;
    std::from_chars(t, end, r);  // the double nearest to the ten digits
    end = std::to_chars(t, t + sizeof t, r, std::chars_format::scientific).ptr;  // shortest
    char d[20];
    int n = 0;
    const char* q = t;
    for (; q < end && *q != 'e'; ++q)
      if (*q != '.') d[n++] = *q;
    int exp = 0;
    std::from_chars(q + 1 + (q[1] == '+'), end, exp);
    return put_scientific(p, d, n, exp);  // (exp < -300: repr's scientific notation)
  }
  Digits10 g = digits10(a);
  if (g.exp == 308 && g.m > 1797693134ULL) g.m = 1797693134ULL;  // (1.797693135e308 is no double)
  char d[10];
  const int n = strip_digits(g.m, d);
  if (g.exp >= -4 && g.exp < 16) return put_fixed(p, d, n, g.exp, true);
  return put_scientific(p, d, n, g.exp);
}

}  // namespace ringleader_py
