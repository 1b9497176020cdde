// The true-loop estimate of `ilc check`'s plant: the spectral estimate against the frequency
// response of a known system (Horner evaluation, independent of the DFT), the ARX fit against
// the system it was fitted to, and T at a plant value against ilc::trial_map_response.
#include <gtest/gtest.h>

#include <cmath>
#include <ilc/analysis.hpp>
#include <ilc/butterworth.hpp>
#include <numbers>
#include <random>

#include "ilc/robot/true_loop.hpp"

namespace ilc::robot {
namespace {

// A damped pair at 0.06 of Nyquist (damping ratio 0.2) times a first-order lag, one sample of
// delay: the character of a motor loop with a link mode. Its impulse response falls below 1e-11
// in 700 samples (pole radius 0.963).
TransferFunction test_plant() {
  const double w = 0.06 * std::numbers::pi, r = std::exp(-0.2 * w);
  const std::vector<double> pair = {1.0, -2.0 * r * std::cos(w), r * r};
  const std::vector<double> den = {pair[0], pair[1] - 0.9 * pair[0], pair[2] - 0.9 * pair[1],
                                   -0.9 * pair[2]};
  const double gain = (1.0 - 2.0 * r * std::cos(w) + r * r) * 0.1;
  return TransferFunction({0.0, gain, 0.3 * gain}, den);
}

Vector random_input(Eigen::Index n, Eigen::Index zero_tail, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Vector u(n);
  for (Eigen::Index t = 0; t < n; ++t) u[t] = t < n - zero_tail ? g(rng) : 0.0;
  return u;
}

// With u zero long enough at the end, y = G u lies inside the record, so its DFT is the DTFT
// of the linear convolution: Y(w_k) = G(e^{i w_k}) U(w_k) exactly (to the decayed tail).
TEST(TrueLoop, SpectralEstimateIsTheFrequencyResponseForAContainedResponse) {
  const TransferFunction G = test_plant();
  const Eigen::Index n = 1200;
  const Vector u = random_input(n, 700, 1);
  const Vector y = G.filter(u);
  const SpectralEstimate e = spectral_estimate({u}, {y}, 0);
  ASSERT_EQ(e.omega.size(), static_cast<std::size_t>(n / 2));
  double worst = 0.0;
  for (std::size_t i = 0; i < e.omega.size(); ++i) {
    EXPECT_NEAR(e.omega[i], 2.0 * std::numbers::pi * static_cast<double>(i + 1) / n, 1e-15);
    const std::complex<double> g = frequency_response(G, e.omega[i]);
    worst = std::max(worst, std::abs(e.response[i] - g) / std::abs(g));
  }
  EXPECT_LT(worst, 1e-8);  // the tail left beyond the record, relative to the smallest |G|
  // The deviation measure: the bins up to the band only (w_k / pi = k / 600 <= 0.204: k <= 122).
  const Deviation d = deviation_from(G, e, 0.204);
  EXPECT_EQ(d.bins, 122);
  EXPECT_LT(d.max, 1e-8);
  EXPECT_LE(d.median, d.max);
}

TEST(TrueLoop, ArxFitOfTheSystemMatchesItsSpectralEstimate) {
  const TransferFunction G = test_plant();
  const Eigen::Index n = 1500;
  std::vector<Vector> us, ys;
  for (unsigned j = 0; j < 3; ++j) {
    us.push_back(random_input(n, 700, 10 + j));
    ys.push_back(G.filter(us.back()));
  }
  TrueLoopSettings s;
  s.orders = {3, 2, 1};  // the true structure: the fit is exact
  s.smoothing = 0;
  const TrueLoop t = fit_true_loop(us, ys, s);
  ASSERT_EQ(t.fit.den().size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(t.fit.den()[i], G.den()[i], 1e-9);
  EXPECT_GT(t.fit_percent, 99.999);
  EXPECT_LT(t.deviation.max, 1e-9);
  // A too simple model is seen by the validation.
  s.orders = {1, 1, 1};
  EXPECT_GT(fit_true_loop(us, ys, s).deviation.max, 0.5);
}

TEST(TrueLoop, ExcitationIsPrbsWithAZeroTail) {
  TrueLoopSettings s;
  s.amplitude = 0.01;
  s.tail = 0.25;
  const Vector u = true_loop_excitation(400, s, 7);
  ASSERT_EQ(u.size(), 400);
  for (Eigen::Index t = 0; t < 300; ++t) {
    EXPECT_EQ(std::abs(u[t]), 0.01) << t;
    EXPECT_EQ(u[t], u[t - t % 4]) << t;  // band 0.25: each level held 4 samples
  }
  for (Eigen::Index t = 300; t < 400; ++t) EXPECT_EQ(u[t], 0.0) << t;
}

// T is affine in the plant's value; the two-point form against the library's T for a plant
// given as a transfer function, for both families.
TEST(TrueLoop, MapAtAPlantValueAgreesWithTheLibrary) {
  const TransferFunction P = test_plant();
  const TransferFunction G({0.0, 0.1}, {1.0, -0.9});
  const std::vector<TrialMap> maps = {KalmanMap{G, 1000.0, butterworth(2, 0.2), 0.13, 1.0},
                                      TraditionalMap{butterworth(2, 0.2), 0.9, 1}};
  for (const TrialMap& map : maps) {
    for (double w : {0.0, 0.01, 0.2, 1.0, 3.0, std::numbers::pi}) {
      for (double kappa : {0.13, 0.99}) {
        const auto want = trial_map_response(map, P, w, kappa);
        const auto got = trial_map_response_at(map, frequency_response(P, w), w, kappa);
        EXPECT_NEAR(std::abs(got - want), 0.0, 1e-13 * std::max(1.0, std::abs(want)))
            << "w " << w << " kappa " << kappa;
      }
    }
  }
  // On an exact estimate the supremum over the DFT bins approaches the library's frequency
  // analysis from below (a grid of its frequencies).
  const Eigen::Index n = 4000;
  const Vector u = random_input(n, 1500, 3);
  const SpectralEstimate e = spectral_estimate({u}, {P.filter(u)}, 0);
  const TrialMap& trad = maps[1];
  const double sup = analyse_frequency(trad, P).norm;
  const double grid = spectral_map_norm(trad, e, 1.0, 1.0);
  EXPECT_LE(grid, sup * (1.0 + 1e-6));
  EXPECT_GT(grid, 0.99 * sup);
}

TEST(TrueLoop, BadInputThrows) {
  EXPECT_THROW(spectral_estimate({}, {}, 0), InvalidArgument);
  EXPECT_THROW(spectral_estimate({Vector::Ones(10)}, {Vector::Ones(9)}, 0), InvalidArgument);
  EXPECT_THROW(spectral_estimate({Vector::Ones(10)}, {Vector::Ones(10)}, -1), InvalidArgument);
  TrueLoopSettings s;
  EXPECT_THROW(fit_true_loop({Vector::Ones(10)}, {Vector::Ones(10)}, s), InvalidArgument);
  s.trials = 1;
  EXPECT_THROW(s.validate(), InvalidArgument);
  s.trials = 3;
  s.tail = 1.0;
  EXPECT_THROW(s.validate(), InvalidArgument);
}

}  // namespace
}  // namespace ilc::robot
