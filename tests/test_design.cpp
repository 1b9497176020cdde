#include "testing.hpp"

#include <cmath>

namespace ilc {
namespace {

// Section V-C: r_n = 5e-5, r_delta_d = 1e-6.
constexpr double kRn = 5e-5, kRd = 1e-6;

double iterate(long k, double p0, double r_n, double r_d) {
  double p = p0;
  for (long i = 0; i < k; ++i) p = p_next(p, r_n, r_d);
  return p;
}

TEST(Design, PInfinityIsTheFixedPointOfTheRecursion) {
  for (double r_n : {1e-6, 5e-5, 1.0, 30.0}) {
    for (double ratio : {1e-6, 1e-2, 0.02, 1.0, 1e3}) {
      const double r_d = ratio * r_n;
      const double p = p_infinity(r_n, r_d);
      EXPECT_NEAR(p_next(p, r_n, r_d), p, 1e-14 * p) << r_n << " " << r_d;
      // ...and the limit of the recursion from far above and from below.
      EXPECT_NEAR(iterate(20000, 1e4, r_n, r_d), p, 1e-12 * p);
      EXPECT_NEAR(iterate(20000, 1e-3 * p, r_n, r_d), p, 1e-12 * p);
    }
  }
}

TEST(Design, PrintedFormula17IsNotTheFixedPoint) {
  // (17) prints sqrt(1 + 2 r_n / r_d); the fixed point of p = p r_n / (p + r_n) + r_d solves
  // p^2 - r_d p - r_d r_n = 0, whose root has sqrt(1 + 4 r_n / r_d).
  const double printed = p_infinity_as_printed(kRn, kRd);
  const double fixed_point = p_infinity(kRn, kRd);
  EXPECT_NEAR(printed, 5.5249e-6, 1e-10);       // the paper's "5.5e-6"
  EXPECT_NEAR(kappa_of(printed, kRn), 0.0995, 1e-4);  // the paper's "0.10"
  EXPECT_NEAR(fixed_point, 7.5887e-6, 1e-10);
  EXPECT_NEAR(kappa_infinity(kRn, kRd), 0.13178, 1e-5);
  // The recursion the paper runs converges to the corrected value, not the printed one.
  EXPECT_NEAR(iterate(5000, 1e4, kRn, kRd), fixed_point, 1e-18);
  EXPECT_GT(std::abs(iterate(5000, 1e4, kRn, kRd) - printed), 2e-6);
}

TEST(Design, KappaInfinityDependsOnlyOnTheRatio) {
  for (double s : {1e-3, 1.0, 1e4}) {
    EXPECT_NEAR(kappa_infinity(s * kRn, s * kRd), kappa_infinity(kRn, kRd), 1e-14);
    EXPECT_NEAR(p_infinity(s * kRn, s * kRd), s * p_infinity(kRn, kRd), 1e-14 * s);
  }
}

TEST(Design, RDeltaForAWantedKappaRoundTrips) {
  for (double kappa : {0.01, 0.1, 0.1318, 0.5, 0.9}) {
    const double r_d = r_delta_d_for_kappa(kRn, kappa);
    EXPECT_NEAR(kappa_infinity(kRn, r_d), kappa, 1e-13) << kappa;
  }
  EXPECT_NEAR(r_delta_d_for_kappa(kRn, kappa_infinity(kRn, kRd)), kRd, 1e-18);
  EXPECT_EQ(r_delta_d_for_kappa(kRn, 0.0), 0.0);
  EXPECT_THROW(r_delta_d_for_kappa(kRn, 1.0), InvalidArgument);
  EXPECT_THROW(r_delta_d_for_kappa(-1.0, 0.5), InvalidArgument);
}

TEST(Design, KappaTendsToOneOverKPlusOneWithoutDisturbanceVariation) {
  // Section II-D: r_d = 0, p0 >> r_n gives p_k ~ r_n / k and kappa_k ~ 1 / (k + 1). Exactly,
  // 1/p_{k+1} = 1/p_k + 1/r_n, so p_k = p0 r_n / (r_n + k p0) and kappa_k = p0 / (r_n + (k+1) p0).
  const double p0 = 1e4;
  double p = p0;
  for (int k = 0; k < 200; ++k) {
    EXPECT_NEAR(p, p0 * kRn / (kRn + k * p0), 1e-15 * p) << k;
    EXPECT_NEAR(kappa_of(p, kRn), p0 / (kRn + (k + 1) * p0), 1e-15) << k;
    EXPECT_NEAR(kappa_of(p, kRn), 1.0 / (k + 1), 1e-8 / (k + 1)) << k;
    if (k > 0) {
      EXPECT_NEAR(p, kRn / k, 1e-8 * kRn / k) << k;
    }
    p = p_next(p, kRn, 0.0);
  }
}

TEST(Design, ClosedFormPAfterAgreesWithTheRecursion) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> L(-8.0, 4.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double r_n = std::pow(10.0, L(rng)), r_d = trial % 5 == 0 ? 0.0 : std::pow(10.0, L(rng));
    const double p0 = std::pow(10.0, L(rng) + 2.0);
    double p = p0;
    for (long k = 0; k <= 300; ++k) {
      ASSERT_NEAR(p_after(k, p0, r_n, r_d), p, 1e-12 * p) << trial << " k " << k;
      p = p_next(p, r_n, r_d);
    }
  }
  // Against the eigen-decomposition closed form of the Moebius map: with the fixed points
  // p+ > 0 > p-, (p_k - p+)/(p_k - p-) = rho^k (p0 - p+)/(p0 - p-), rho = lambda- / lambda+.
  const double p0 = 1e4, disc = std::sqrt(kRd * kRd + 4.0 * kRd * kRn);
  const double lp = (2.0 * kRn + kRd + disc) / 2.0, lm = (2.0 * kRn + kRd - disc) / 2.0;
  const double pp = lp - kRn, pm = lm - kRn, w = (p0 - pp) / (p0 - pm);
  for (long k : {0L, 1L, 2L, 5L, 40L, 1000L}) {
    const double q = std::pow(lm / lp, static_cast<double>(k)) * w;
    // The eigen form itself loses digits here (1 - q ~ 1e-9 at k = 0), hence the tolerance.
    const double expected = (pp - q * pm) / (1.0 - q);
    EXPECT_NEAR(p_after(k, p0, kRn, kRd), expected, 1e-6 * expected) << k;
  }
}

TEST(Design, IterationsUntilKappaBelowMatchesBruteForce) {
  for (double r_d : {0.0, kRd, 1e-5}) {
    for (double level : {0.9, 0.5, 0.2, 0.14, 0.05, 0.01}) {
      long brute = -1;
      double p = 1e4;
      for (long k = 0; k < 100000; ++k, p = p_next(p, kRn, r_d)) {
        if (kappa_of(p, kRn) < level) {
          brute = k;
          break;
        }
      }
      EXPECT_EQ(iterations_until_kappa_below(level, 1e4, kRn, r_d), brute) << r_d << " " << level;
    }
  }
  // Without disturbance variation kappa_k = p0/(r_n + (k+1) p0) < 1e-6 once k + 1 > 1e6 - r_n/p0,
  // i.e. from k = 999999 on (too far for the brute force above).
  EXPECT_EQ(iterations_until_kappa_below(1e-6, 1e4, kRn, 0.0), 999999);
}

TEST(Design, RejectsBadVariances) {
  EXPECT_THROW(p_infinity(0.0, kRd), InvalidArgument);
  EXPECT_THROW(p_infinity(kRn, -1e-9), InvalidArgument);
  EXPECT_THROW(p_infinity(NAN, kRd), InvalidArgument);
  EXPECT_THROW(p_after(3, -1.0, kRn, kRd), InvalidArgument);
  EXPECT_THROW(iterations_until_kappa_below(1.5, 1e4, kRn, kRd), InvalidArgument);
  try {
    p_infinity(-2.0, kRd);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "r_n -2 must be a finite variance > 0");
  }
}

}  // namespace
}  // namespace ilc
