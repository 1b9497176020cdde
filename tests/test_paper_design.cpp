// Algorithm 1 with the design values of Section V-C against a true plant with substantial
// unmodelled dynamics; the fixed-gain and traditional variants run on the same data.
#include "testing.hpp"

#include <numbers>

namespace ilc {
namespace {

TransferFunction plant_with_resonance() {
  // G0 = G R, R an unmodelled resonance at 0.3 of Nyquist (pole radius 0.8), unit static gain.
  const double rho = 0.8, th = 0.3 * std::numbers::pi;
  const double a1 = -2.0 * rho * std::cos(th), a2 = rho * rho;
  return testing::paper_model().series(TransferFunction({1.0 + a1 + a2}, {1.0, a1, a2}));
}

TEST(PaperDesign, AdaptiveReachesTheNoiseLevelWhereFixedGainDoesNot) {
  const Eigen::Index n = 500;
  const double r_n = 5e-5, noise_norm = std::sqrt(r_n * static_cast<double>(n));
  Vector r(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const double s = static_cast<double>(t) / static_cast<double>(n - 1);
    r[t] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * std::min(1.0, 1.25 * s)));
  }
  const auto lq = make_lq(testing::paper_model(), testing::paper_weights(), n, Backend::dense);
  KalmanOptions adaptive, fixed;
  fixed.rule = GainRule::fixed;
  fixed.kappa = 0.99;
  SimulationOptions o;
  o.trials = 30;
  o.reference = r;
  o.r_n = r_n;
  o.seed = 2002;
  const auto ra = simulate(KalmanIlc(lq, adaptive), plant_with_resonance(), o);
  const auto rf = simulate(KalmanIlc(lq, fixed), plant_with_resonance(), o);
  const auto rt = simulate(TraditionalIlc(zero_phase_filter(butterworth(2, 0.2), n),
                                          shifted_filter(0.9, 4, n)),
                           plant_with_resonance(), o);
  const auto& last = ra.back();
  // The true error falls far below the noise; what is measured is then noise.
  EXPECT_GT(ra.front().true_norm_2, 5.0 * noise_norm);
  EXPECT_LT(last.true_norm_2, 0.3 * noise_norm);
  EXPECT_NEAR(last.report.norm_2 / noise_norm, 1.0, 0.1);
  // kappa_k falls from ~1 towards kappa_inf and stays above it.
  EXPECT_GT(*ra.front().report.kappa, 0.999);
  for (const auto& rec : ra) EXPECT_GE(*rec.report.kappa, kappa_infinity(r_n, 1e-6));
  EXPECT_NEAR(*last.report.kappa, kappa_infinity(r_n, 1e-6), 0.1 * kappa_infinity(r_n, 1e-6));
  // The comparison of Section V-D: adaptive ends best; kappa = 0.99 is not robust to the
  // unmodelled resonance and its error grows again.
  EXPECT_LT(last.true_norm_2, rt.back().true_norm_2);
  EXPECT_LT(last.true_norm_2, rf.back().true_norm_2);
  EXPECT_GT(rf.back().true_norm_2, 2.0 * rf[4].true_norm_2);
  EXPECT_LT(rt.back().true_norm_2, 0.3 * noise_norm);
}

}  // namespace
}  // namespace ilc
