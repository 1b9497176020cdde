#include "ilc/design.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "ilc/types.hpp"

namespace ilc {
namespace {

void check_variances(double r_n, double r_delta_d) {
  require_positive(r_n, "r_n", "variance");
  require_non_negative(r_delta_d, "r_delta_d", "variance");
}

using Mat2 = std::array<double, 4>;  // row major [a b; c d]

Mat2 multiply(const Mat2& x, const Mat2& y) {
  Mat2 r{x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2],
         x[2] * y[1] + x[3] * y[3]};
  // A Moebius map is unchanged by scaling its matrix: keep the entries near 1.
  const double s = std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]) + std::abs(r[3]);
  for (double& e : r) e /= s;
  return r;
}

}  // namespace

double kappa_of(double p, double r_n) { return p / (p + r_n); }

double p_next(double p, double r_n, double r_delta) { return p * r_n / (p + r_n) + r_delta; }

double p_infinity(double r_n, double r_delta_d) {
  check_variances(r_n, r_delta_d);
  if (r_delta_d == 0.0) return 0.0;
  return r_delta_d / 2.0 * (1.0 + std::sqrt(1.0 + 4.0 * r_n / r_delta_d));
}

double p_infinity_as_printed(double r_n, double r_delta_d) {
  check_variances(r_n, r_delta_d);
  if (r_delta_d == 0.0) return 0.0;
  return r_delta_d / 2.0 * (1.0 + std::sqrt(1.0 + 2.0 * r_n / r_delta_d));
}

double kappa_infinity(double r_n, double r_delta_d) {
  return kappa_of(p_infinity(r_n, r_delta_d), r_n);
}

double r_delta_d_for_kappa(double r_n, double kappa_inf) {
  require_positive(r_n, "r_n", "variance");
  require_in(kappa_inf, "kappa_inf", closed(0), open(1));
  return r_n * kappa_inf * kappa_inf / (1.0 - kappa_inf);
}

double p_after(long k, double p0, double r_n, double r_delta_d) {
  check_variances(r_n, r_delta_d);
  require_positive(p0, "p0");
  require(k >= 0, "iteration k", static_cast<double>(k), ">= 0");
  // p_{k+1} = ((r_n + r_d) p_k + r_d r_n) / (p_k + r_n): the Moebius map of [r_n + r_d, r_d r_n;
  // 1, r_n]. Its k-th iterate is the map of the k-th matrix power, taken by repeated squaring.
  Mat2 power{1.0, 0.0, 0.0, 1.0};
  Mat2 base{r_n + r_delta_d, r_delta_d * r_n, 1.0, r_n};
  for (long e = k; e > 0; e >>= 1) {
    if (e & 1) power = multiply(power, base);
    base = multiply(base, base);
  }
  return (power[0] * p0 + power[1]) / (power[2] * p0 + power[3]);
}

long iterations_until_kappa_below(double level, double p0, double r_n, double r_delta_d) {
  require_in(level, "kappa level", open(0), open(1));
  const auto below = [&](long k) { return kappa_of(p_after(k, p0, r_n, r_delta_d), r_n) < level; };
  if (below(0)) return 0;
  // kappa_k is monotone in k and tends to kappa_inf: it falls below the level only when the
  // level lies above kappa_inf and p0 lies above p_inf.
  if (level <= kappa_infinity(r_n, r_delta_d) || p0 <= p_infinity(r_n, r_delta_d)) return -1;
  long hi = 1;
  while (!below(hi)) {
    if (hi > std::numeric_limits<long>::max() / 2) return -1;
    hi *= 2;
  }
  long lo = hi / 2;  // not below at lo, below at hi
  while (hi - lo > 1) {
    const long mid = lo + (hi - lo) / 2;
    (below(mid) ? hi : lo) = mid;
  }
  return hi;
}

}  // namespace ilc
