#include "testing.hpp"

#include "ilc/noise.hpp"

#include <random>

namespace ilc {
namespace {

TEST(Noise, TwoTrialsGiveHalfTheMeanSquareOfTheDifference) {
  const Vector y1 = (Vector(4) << 1.0, 2.0, 3.0, 4.0).finished();
  const Vector y2 = (Vector(4) << 1.5, 1.0, 3.0, 6.0).finished();
  // Differences 0.5, -1, 0, 2: mean square 5.25 / 4, halved.
  const NoiseEstimate e = estimate_noise_variance({y1, y2});
  EXPECT_DOUBLE_EQ(e.r_n, 5.25 / 8.0);
  EXPECT_EQ(e.degrees, 4);
}

TEST(Noise, RecoversTheKnownVarianceOfSimulatedTrials) {
  // A large repeating part (the response to u plus d) and white noise of known variance: the
  // estimate must lie within 4 standard deviations of the truth, sqrt(2 / (n (m - 1))).
  std::mt19937_64 rng(7);
  for (double r_n : {3.3e-9, 5e-5, 2.0}) {
    for (int m : {2, 3, 6}) {
      const Eigen::Index n = 4000;
      std::normal_distribution<double> noise(0.0, std::sqrt(r_n));
      Vector repeating(n);
      for (Eigen::Index t = 0; t < n; ++t) repeating[t] = 1e3 * std::sin(0.01 * t) + 5.0;
      std::vector<Vector> trials;
      for (int j = 0; j < m; ++j) {
        Vector y = repeating;
        for (Eigen::Index t = 0; t < n; ++t) y[t] += noise(rng);
        trials.push_back(y);
      }
      const NoiseEstimate e = estimate_noise_variance(trials);
      EXPECT_EQ(e.degrees, n * (m - 1));
      EXPECT_NEAR(e.r_n, r_n, 4.0 * e.relative_std * r_n) << "r_n " << r_n << " m " << m;
    }
  }
}

TEST(Noise, RefusesTooFewTrialsAndMismatchedLengths) {
  const Vector y = Vector::Ones(5);
  EXPECT_EQ(testing::error_message([&] { estimate_noise_variance({y}); }),
            "number of trials 1 must be at least 2 (repeated trials)");
  EXPECT_EQ(testing::error_message([&] { estimate_noise_variance({y, Vector::Ones(4)}); }),
            "trial 1 has 4 samples, expected 5");
  Vector bad = y;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(testing::error_message([&] { estimate_noise_variance({y, bad}); }),
            "trial 1 sample 2 is nan, expected a finite number");
}

}  // namespace
}  // namespace ilc
