// Double-double arithmetic (a value hi + lo, |lo| <= ulp(hi) / 2: about 106 significant bits)
// for the few filter passes of the constrained LQ solver whose rounding in double decides the
// result: the zeros of the weight filter H on the unit circle (docs/algorithms.md, "Constrained
// optimum"). Error-free transformations after Knuth (two_sum), Dekker (fast_two_sum, the split
// product) and the IEEE-style addition of Hida, Li & Bailey's QD library.
//
// Valid under IEEE double arithmetic with round-to-nearest and without value-changing
// optimisations (-ffast-math breaks it). Where the target has FMA (__FMA__), the product's
// error term is fma(a, b, -a b); otherwise Dekker's split, which no compiler can contract
// into an FMA on such a target.
#pragma once

#include <cmath>
#include <vector>

#include "ilc/types.hpp"

namespace ilc::detail {

struct Dd {
  double hi = 0.0;
  double lo = 0.0;
};

/// a + b = s + e exactly (no condition on the magnitudes).
inline Dd two_sum(double a, double b) {
  const double s = a + b, v = s - a;
  return {s, (a - (s - v)) + (b - v)};
}

/// a + b = s + e exactly when |a| >= |b| (or a = 0).
inline Dd fast_two_sum(double a, double b) {
  const double s = a + b;
  return {s, b - (s - a)};
}

/// a b = p + e exactly (barring overflow and underflow).
inline Dd two_prod(double a, double b) {
  const double p = a * b;
#ifdef __FMA__
  return {p, std::fma(a, b, -p)};
#else
  constexpr double split = 134217729.0;  // 2^27 + 1
  const double ta = split * a, ah = ta - (ta - a), al = a - ah;
  const double tb = split * b, bh = tb - (tb - b), bl = b - bh;
  return {p, ((ah * bh - p) + ah * bl + al * bh) + al * bl};
#endif
}

/// a + b in double-double, relative error about 2^-104 even under cancellation.
inline Dd add(Dd a, Dd b) {
  Dd s = two_sum(a.hi, b.hi);
  const Dd t = two_sum(a.lo, b.lo);
  s.lo += t.hi;
  s = fast_two_sum(s.hi, s.lo);
  s.lo += t.lo;
  return fast_two_sum(s.hi, s.lo);
}

/// a b for a double-double a and a double b.
inline Dd mul(Dd a, double b) {
  Dd p = two_prod(a.hi, b);
  p.lo += a.lo * b;
  return fast_two_sum(p.hi, p.lo);
}

/// y = (sum_j b_j q^-j) x, the causal FIR filter b over x from the zero state, each output
/// summed in double-double and rounded once: hi[t] + lo[t] is the exact sum to about 2^-104 of
/// sum_j |b_j x[t-j]|, so an output that the taps cancel (a zero of b on the unit circle) keeps
/// its relative accuracy.
inline void fir_dd(const std::vector<double>& b, const Vector& x, Vector& hi, Vector& lo) {
  const Eigen::Index n = x.size(), m = static_cast<Eigen::Index>(b.size());
  hi.resize(n);
  lo.resize(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    Dd acc{};
    for (Eigen::Index j = 0; j < m && j <= t; ++j)
      acc = add(acc, two_prod(b[static_cast<std::size_t>(j)], x[t - j]));
    hi[t] = acc.hi;
    lo[t] = acc.lo;
  }
}

}  // namespace ilc::detail
