// Algorithm 1 with the design values of Section V-C against a true plant with substantial
// unmodelled dynamics; the fixed-gain and traditional variants run on the same data.
#include <numbers>

#include "testing.hpp"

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
  const double r_n = paper::r_n, noise_norm = std::sqrt(r_n * static_cast<double>(n));
  Vector r(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const double s = static_cast<double>(t) / static_cast<double>(n - 1);
    r[t] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * std::min(1.0, 1.25 * s)));
  }
  const auto lq = make_lq(paper::motor_model(1), paper::lq_weights(), n, Backend::dense);
  const KalmanOptions adaptive = paper::kalman_options(GainRule::adaptive);
  const KalmanOptions fixed = paper::kalman_options(GainRule::fixed);
  SimulationOptions o;
  o.trials = 30;
  o.reference = r;
  o.r_n = r_n;
  o.seed = 2002;
  const auto ra = simulate(KalmanIlc(lq, adaptive), plant_with_resonance(), o);
  const auto rf = simulate(KalmanIlc(lq, fixed), plant_with_resonance(), o);
  const auto rt = simulate(paper::traditional_ilc(n), plant_with_resonance(), o);
  const auto& last = ra.back();
  // The true error falls far below the noise; what is measured is then noise.
  EXPECT_GT(ra.front().true_norm_2, 5.0 * noise_norm);
  EXPECT_LT(last.true_norm_2, 0.3 * noise_norm);
  EXPECT_NEAR(last.report.norm_2 / noise_norm, 1.0, 0.1);
  // kappa_k falls from ~1 towards kappa_inf and stays above it.
  EXPECT_GT(*ra.front().report.kappa, 0.999);
  for (const auto& rec : ra) EXPECT_GE(*rec.report.kappa, kappa_infinity(r_n, paper::r_delta_d));
  EXPECT_NEAR(*last.report.kappa, kappa_infinity(r_n, paper::r_delta_d),
              0.1 * kappa_infinity(r_n, paper::r_delta_d));
  // The comparison of Section V-D: adaptive ends best; kappa = 0.99 is not robust to the
  // unmodelled resonance and its error grows again.
  EXPECT_LT(last.true_norm_2, rt.back().true_norm_2);
  EXPECT_LT(last.true_norm_2, rf.back().true_norm_2);
  EXPECT_GT(rf.back().true_norm_2, 2.0 * rf[4].true_norm_2);
  EXPECT_LT(rt.back().true_norm_2, 0.3 * noise_norm);
}

// ilc/paper.hpp against the numbers as the paper prints them (Sections V-A, V-C, V-D).
TEST(PaperHeader, ValuesAreThoseOfSectionVC) {
  EXPECT_EQ(paper::motor_model(1).num(), (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(paper::motor_model(1).den(), (std::vector<double>{1.0, -0.9}));
  EXPECT_EQ(paper::motor_model(2).num(), paper::motor_model(1).num());
  EXPECT_EQ(paper::motor_model(3).num(), (std::vector<double>{0.0, 0.13}));
  EXPECT_EQ(paper::motor_model(3).den(), (std::vector<double>{1.0, -0.87}));
  EXPECT_EQ(testing::error_message([] { paper::motor_model(4); }), "motor 4 must be 1, 2 or 3");
  const LqWeights w = paper::lq_weights();
  EXPECT_EQ(w.zeta, 1e3);
  EXPECT_EQ(w.delta_g, 0.5);
  EXPECT_TRUE(w.filter_based());
  ASSERT_TRUE(w.H);
  EXPECT_EQ(w.H->num(), butterworth(2, 0.2).num());
  const KalmanOptions o = paper::kalman_options(GainRule::fixed);
  EXPECT_EQ(o.p0, 1e4);
  EXPECT_EQ(o.r_n, 5e-5);
  EXPECT_EQ(o.r_delta_d, 1e-6);
  EXPECT_EQ(o.kappa, 0.99);
  EXPECT_EQ(o.rule, GainRule::fixed);
}

// traditional_ilc(n) is (14) with Q = H H^T and L = 0.9 q^4: against dense Q and L built by
// loops from the impulse response of H (difference equation) and the definition of the shift.
TEST(PaperHeader, TraditionalIlcIsEquation14WithQAndLOfSectionVC) {
  for (const Eigen::Index n : {2, 5, 64}) {
    const TraditionalIlc ilc = paper::traditional_ilc(n);
    const TransferFunction h = paper::weight_filter();
    const Matrix H = testing::toeplitz_by_loops(testing::impulse_response(h.num(), h.den(), n));
    const Matrix Q = H * H.transpose();
    const Matrix L = testing::shift_by_loops(0.9, 4, n);
    std::mt19937_64 rng(static_cast<std::uint64_t>(n));
    LearningState s = ilc.initial_state();
    Vector u = Vector::Zero(n);
    for (int k = 0; k < 4; ++k) {
      const Vector y = testing::random_vector(rng, n);
      ilc.step(s, y);
      u = (Q * (u - L * y)).eval();
      ILC_EXPECT_NEAR_REL(s.u, u, 1e-13);
    }
  }
}

}  // namespace
}  // namespace ilc
