// The design check: model summary, and the trial-to-trial map against dense lifted algebra
// (T formed from the lifted matrices, eigenvalues by the complex QR algorithm, the norm from
// the eigenvalues of T^T T), and the frequency method against the lifted one on long trials.
#include <cmath>
#include <numbers>

#include "testing.hpp"

namespace ilc {
namespace {

using testing::error_message;

TransferFunction resonant(double rho, double theta, std::vector<double> num = {}) {
  const double a1 = -2 * rho * std::cos(theta), a2 = rho * rho;
  if (num.empty()) num = {1 + a1 + a2};
  return TransferFunction(num, {1, a1, a2});
}

/// Dense T from the lifted matrices, formed independently of the O(n) operators.
Matrix dense_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n, double kappa) {
  const Matrix I = Matrix::Identity(n, n), Pl = P.lifted(n);
  if (const auto* k = std::get_if<KalmanMap>(&map)) {
    const Matrix Gl = k->G.lifted(n);
    const Matrix Wu_inv = k->H ? Matrix(k->H->lifted(n) * k->H->lifted(n).transpose()) : I;
    const Matrix M = Wu_inv * Gl.transpose() * k->zeta;
    const Matrix S = I + Gl * M;
    return I - kappa * S.fullPivLu().solve(I + Pl * M);
  }
  const auto& t = std::get<TraditionalMap>(map);
  const Matrix Q = t.Hq ? Matrix(t.Hq->lifted(n) * t.Hq->lifted(n).transpose()) : I;
  return Q * (I - shifted_matrix(t.l_gain, t.l_shift, n) * Pl);
}

double dense_rho(const Matrix& T) {
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(T.cast<std::complex<double>>(), false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

double dense_norm(const Matrix& T) {
  Eigen::SelfAdjointEigenSolver<Matrix> es(T.transpose() * T, Eigen::EigenvaluesOnly);
  return std::sqrt(es.eigenvalues().maxCoeff());
}

KalmanMap paper_kalman(double kmin, double kmax) {
  return KalmanMap{testing::paper_model(), 1e3, butterworth(2, 0.2), kmin, kmax};
}

TEST(Analysis, FrequencyResponseIsTheSumOfTheMarkovParameters) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 10; ++trial) {
    const TransferFunction G = testing::random_stable(rng, 1 + trial % 4, trial % 2 == 0, 0.9);
    const Vector g = G.markov(2000);  // 0.9^2000: the tail is far below rounding
    for (double w : {0.0, 0.1, 1.0, 2.5, std::numbers::pi}) {
      std::complex<double> sum = 0.0;
      for (Eigen::Index t = 0; t < g.size(); ++t) sum += g[t] * std::polar(1.0, -w * double(t));
      EXPECT_NEAR(std::abs(frequency_response(G, w) - sum), 0.0,
                  1e-10 * std::max(1.0, std::abs(sum)));
    }
  }
}

TEST(Analysis, ModelSummaryGivesPolesDelayAndStaticGain) {
  const TransferFunction G = TransferFunction({0, 0, 0, 0.06, 0.04}, {1, -0.9})
                                 .series(resonant(0.8, 0.3 * std::numbers::pi));
  const ModelSummary s = summarize_model(G);
  ASSERT_EQ(s.poles.size(), 3u);
  EXPECT_NEAR(s.poles[0].real(), 0.9, 1e-12);  // |0.9| > 0.8
  EXPECT_NEAR(std::abs(s.poles[1]), 0.8, 1e-12);
  EXPECT_NEAR(std::arg(s.poles[1]), 0.3 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(std::arg(s.poles[2]), -0.3 * std::numbers::pi, 1e-12);
  EXPECT_TRUE(s.stable);
  EXPECT_EQ(s.delay, 3);
  EXPECT_NEAR(s.static_gain, 1.0, 1e-12);  // (0.06 + 0.04) / 0.1 times unit gain
  EXPECT_EQ(s.delay, [&] {
    const Vector g = G.markov(10);
    int d = 0;
    while (g[d] == 0.0) ++d;
    return d;
  }());
  const ModelSummary u = summarize_model(TransferFunction({0, 1}, {1, -1.2}));
  EXPECT_FALSE(u.stable);
  EXPECT_NEAR(u.static_gain, -5.0, 1e-12);
  EXPECT_TRUE(std::isinf(summarize_model(TransferFunction({0, 1}, {1, -1})).static_gain));
  EXPECT_TRUE(summarize_model(TransferFunction::gain(2.0)).poles.empty());
}

TEST(Analysis, LiftedMapMatchesDenseLiftedAlgebra) {
  std::mt19937_64 rng(2);
  for (Eigen::Index n : {2, 3, 17, 60}) {
    const TransferFunction P = testing::random_stable(rng, 3, true, 0.95);
    for (double kappa : {0.0, 0.13, 1.0}) {
      const TrialMap k = paper_kalman(0.1, 1.0);
      ILC_EXPECT_NEAR_REL(lifted_trial_map(k, P, n, kappa), dense_map(k, P, n, kappa), 1e-9) << n;
    }
    const TrialMap t = TraditionalMap{butterworth(2, 0.2), 0.9, 4};
    ILC_EXPECT_NEAR_REL(lifted_trial_map(t, P, n), dense_map(t, P, n, 1.0), 1e-10) << n;
    const TrialMap t0 = TraditionalMap{std::nullopt, 0.5, -1};
    ILC_EXPECT_NEAR_REL(lifted_trial_map(t0, P, n), dense_map(t0, P, n, 1.0), 1e-12) << n;
  }
}

TEST(Analysis, OnTheModelItselfTheKalmanMapIsOneMinusKappa) {
  const TrialMap k = paper_kalman(0.13, 1.0);
  const Matrix T = lifted_trial_map(k, testing::paper_model(), 50, 0.3);
  ILC_EXPECT_NEAR_REL(T, 0.7 * Matrix::Identity(50, 50), 1e-9);
  const MapReport r = analyse_lifted(k, testing::paper_model(), 50);
  EXPECT_NEAR(r.rho, 0.87, 1e-9);
  EXPECT_NEAR(r.norm, 0.87, 1e-9);
  EXPECT_EQ(r.kappa_norm, 0.13);
  const MapReport f = analyse_frequency(k, testing::paper_model());
  EXPECT_NEAR(f.norm, 0.87, 1e-12);
}

TEST(Analysis, LiftedRhoAndNormMatchDenseEigenvaluesAndSingularValues) {
  // Seeded sweep over sizes (n = 2 included), plants (lightly damped), both families.
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 24; ++trial) {
    const Eigen::Index n = trial % 4 == 0 ? 2 : 5 + trial * 3;
    const TransferFunction P =
        testing::random_stable(rng, 1 + trial % 4, true, trial % 3 ? 0.9 : 0.99);
    const bool kalman = trial % 2 == 0;
    const TrialMap map =
        kalman ? TrialMap(paper_kalman(0.05 * (trial % 5), 0.99))
               : TrialMap(TraditionalMap{butterworth(1 + trial % 3, 0.3), 0.7, trial % 3});
    const MapReport r = analyse_lifted(map, P, n);
    double rho = 0.0, norm = 0.0;
    for (double kappa :
         kalman ? std::vector<double>{0.05 * (trial % 5), 0.99} : std::vector<double>{1.0}) {
      const Matrix T = dense_map(map, P, n, kappa);
      rho = std::max(rho, dense_rho(T));
      norm = std::max(norm, dense_norm(T));
    }
    EXPECT_NEAR(r.rho, rho, 1e-8 * std::max(1.0, rho)) << "trial " << trial;
    EXPECT_NEAR(r.norm, norm, 1e-8 * std::max(1.0, norm)) << "trial " << trial;
    EXPECT_EQ(r.converges(), r.rho < 1.0);
    EXPECT_EQ(r.monotonic(), r.norm < 1.0);
  }
}

TEST(Analysis, TheEndsOfTheKappaRangeBoundTheNormInside) {
  const TransferFunction P =
      TransferFunction({0.0, 0.1}, {1, -0.9}).series(resonant(0.8, 0.3 * std::numbers::pi));
  const KalmanMap k = paper_kalman(0.1, 1.0);
  const MapReport r = analyse_lifted(k, P, 40);
  for (double kappa = 0.1; kappa <= 1.0; kappa += 0.05)
    EXPECT_LE(dense_norm(dense_map(k, P, 40, kappa)), r.norm + 1e-12) << kappa;
}

TEST(Analysis, FrequencySupremumMatchesABruteForceGrid) {
  const TransferFunction P = TransferFunction({0, 0, 0, 0.06, 0.04}, {1, -0.9})
                                 .series(resonant(0.995, 0.05 * std::numbers::pi));
  for (const TrialMap& map :
       {TrialMap(paper_kalman(0.13, 1.0)), TrialMap(TraditionalMap{butterworth(2, 0.2), 0.9, 3})}) {
    const MapReport r = analyse_frequency(map, P);
    double brute = 0.0;
    for (int i = 0; i <= 400000; ++i)
      brute = std::max(
          brute, std::abs(trial_map_response(map, P, std::numbers::pi * i / 400000, r.kappa_norm)));
    EXPECT_GE(r.norm, brute - 1e-9);
    EXPECT_LE(r.norm, brute * (1 + 1e-6));
  }
}

TEST(Analysis, FrequencyAndLiftedAgreeOnLongTrials) {
  // The model scaled by 1.6 (a gain error): T is symmetric (G M = zeta G H H^T G^T), so rho and
  // norm of the finite trial both tend to sup |T(e^{iw})|.
  const TransferFunction G = testing::paper_model();
  const TransferFunction P({0.0, 0.16}, {1, -0.9});
  const TrialMap k = paper_kalman(0.13, 1.0);
  const MapReport f = analyse_frequency(k, P);
  const MapReport l = analyse_lifted(k, P, 400);
  EXPECT_NEAR(l.norm, f.norm, 2e-3 * f.norm);
  EXPECT_NEAR(l.rho, f.rho, 2e-3 * f.rho);
  // A resonance the model lacks, both families: away from the ends of the trial the finite map
  // is the Toeplitz operator of T(e^{iw}), so the norm of its interior block tends to the
  // supremum; the whole map's norm also holds modes localised at the start (Kalman) or the end
  // (traditional, L looks ahead) of the trial, so it is at least that.
  const TransferFunction Pr = G.series(resonant(0.8, 0.3 * std::numbers::pi));
  for (const TrialMap& map : {TrialMap(k), TrialMap(TraditionalMap{butterworth(2, 0.2), 0.9, 4})}) {
    const MapReport fr = analyse_frequency(map, Pr);
    const Eigen::Index n = 400, edge = 50;
    const double kappa = fr.kappa_norm;
    const Matrix T = lifted_trial_map(map, Pr, n, kappa);
    const double interior = dense_norm(T.block(edge, edge, n - 2 * edge, n - 2 * edge));
    EXPECT_NEAR(interior, fr.norm, 2e-3 * fr.norm);
    const MapReport lr = analyse_lifted(map, Pr, n);
    EXPECT_GE(lr.norm, fr.norm - 1e-3);
    EXPECT_LE(lr.rho, lr.norm + 1e-12);
  }
}

TEST(Analysis, AutomaticMethodPicksLiftedForShortTrials) {
  const TrialMap k = paper_kalman(0.13, 1.0);
  EXPECT_EQ(analyse_trial_map(k, testing::paper_model(), 100).method, MapMethod::lifted);
  EXPECT_EQ(analyse_trial_map(k, testing::paper_model(), kLiftedMaxSamples + 1).method,
            MapMethod::frequency);
  EXPECT_EQ(analyse_trial_map(k, testing::paper_model(), 100, MapMethod::frequency).method,
            MapMethod::frequency);
}

TEST(Analysis, BadArgumentsAreNamed) {
  const TransferFunction P = testing::paper_model();
  EXPECT_EQ(error_message([&] { lifted_trial_map(paper_kalman(0.5, 0.2), P, 10); }),
            "kappa_min 0.5 must be at most kappa_max 0.2");
  EXPECT_EQ(error_message([&] { lifted_trial_map(paper_kalman(0.1, 1.0), P, 10, 1.5); }),
            "kappa 1.5 must be in [0, 1]");
  EXPECT_EQ(error_message([&] { analyse_lifted(paper_kalman(0.1, 1.0), P, 1); }),
            "trial map: samples 1 must be >= 2");
}

}  // namespace
}  // namespace ilc
