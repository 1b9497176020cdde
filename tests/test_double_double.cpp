// The double-double kernels of the constrained LQ solver (src/double_double.hpp), against
// __float128 (113-bit significand: a product of two doubles and the sums below are exact in it
// or nearly so), and against the plain double sum they replace.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "double_double.hpp"
#include "ilc/paper.hpp"

namespace ilc::detail {
namespace {

using Quad = __float128;

double quad_abs(Quad x) { return static_cast<double>(x < 0 ? -x : x); }

TEST(DoubleDouble, TwoSumAndTwoProdAreExact) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mant(-1.0, 1.0);
  std::uniform_int_distribution<int> exp(-60, 60);
  for (int i = 0; i < 20000; ++i) {
    const double a = std::ldexp(mant(rng), exp(rng)), b = std::ldexp(mant(rng), exp(rng));
    const Dd s = two_sum(a, b);
    EXPECT_EQ(static_cast<Quad>(a) + static_cast<Quad>(b),
              static_cast<Quad>(s.hi) + static_cast<Quad>(s.lo))
        << a << " + " << b;
    EXPECT_EQ(s.hi, a + b);
    const Dd p = two_prod(a, b);
    EXPECT_EQ(static_cast<Quad>(a) * static_cast<Quad>(b),
              static_cast<Quad>(p.hi) + static_cast<Quad>(p.lo))
        << a << " * " << b;
    EXPECT_EQ(p.hi, a * b);
  }
}

TEST(DoubleDouble, AddAndMulKeepAbout104Bits) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 20000; ++i) {
    // Operands that cancel to about 1e-12 of their size: the double sum keeps 4 digits, the
    // double-double one about 20.
    const Dd a = two_sum(1.0 + u(rng), u(rng) * 1e-17);
    const Dd b = two_sum(-(a.hi + u(rng) * 1e-12), u(rng) * 1e-17);
    // Exact in __float128: the high parts cancel exactly, and what is left fits in 113 bits.
    const Quad exact = (static_cast<Quad>(a.hi) + b.hi) + (static_cast<Quad>(a.lo) + b.lo);
    const Dd s = add(a, b);
    EXPECT_LE(quad_abs(static_cast<Quad>(s.hi) + s.lo - exact), 0x1p-104 * quad_abs(exact));
    const double c = u(rng) * 3.0;
    const Quad exact_p = static_cast<Quad>(a.hi) * c + static_cast<Quad>(a.lo) * c;
    const Dd p = mul(a, c);
    EXPECT_LE(quad_abs(static_cast<Quad>(p.hi) + p.lo - exact_p), 0x1p-103 * quad_abs(exact_p));
  }
}

// The Butterworth numerator b_0 (1 + q^-1)^2 of the paper's weight filter on a signal with a
// large smooth part and a small alternating one: the output is almost only what b cancels.
TEST(DoubleDouble, FirOfTheButterworthNumeratorKeepsWhatItsZerosCancel) {
  const std::vector<double> b = paper::weight_filter().num();
  ASSERT_EQ(b.size(), 3u);
  const Eigen::Index n = 4000;
  Vector x(n);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Eigen::Index t = 0; t < n; ++t)
    x[t] = (t % 2 ? -1.0 : 1.0) * (1.0 + 1e-9 * u(rng)) + std::sin(0.001 * static_cast<double>(t));
  Vector hi, lo;
  fir_dd(b, x, hi, lo);
  double worst_dd = 0.0, worst_double = 0.0;
  for (Eigen::Index t = 2; t < n; ++t) {
    Quad exact = 0;
    double plain = 0.0, size = 0.0;
    for (std::size_t j = 0; j < 3; ++j) {
      exact += static_cast<Quad>(b[j]) * x[t - static_cast<Eigen::Index>(j)];
      plain += b[j] * x[t - static_cast<Eigen::Index>(j)];
      size += std::abs(b[j] * x[t - static_cast<Eigen::Index>(j)]);
    }
    EXPECT_EQ(hi[t], static_cast<double>(static_cast<Quad>(hi[t]) + lo[t]));  // normalised
    worst_dd = std::max(worst_dd, quad_abs(static_cast<Quad>(hi[t]) + lo[t] - exact) / size);
    worst_double = std::max(worst_double, quad_abs(static_cast<Quad>(plain) - exact) / size);
  }
  EXPECT_LE(worst_dd, 1e-30);
  // The plain double sum loses the digits that the constrained solver needs (so this test can
  // tell the two apart).
  EXPECT_GE(worst_double, 1e-18);
}

}  // namespace
}  // namespace ilc::detail
