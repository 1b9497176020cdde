// ARX identification against an independent least-squares solve (normal equations in long
// double, Gaussian elimination), exact recovery of known systems, and model error modelling
// against the known error of a simulated plant.
#include <cmath>
#include <numbers>

#include "testing.hpp"

namespace ilc {
namespace {

using testing::error_message;
using testing::random_vector;

/// Solves (Phi^T Phi) theta = Phi^T y in long double by Gaussian elimination with partial
/// pivoting: a different algorithm, in more precision, from the QR of identify_arx.
Vector normal_equations(const Vector& u, const Vector& y, int na, int nb, int nk) {
  const Eigen::Index N = y.size();
  const Eigen::Index start = std::max<Eigen::Index>(na, nk + nb - 1);
  const int np = na + nb;
  std::vector<std::vector<long double>> A(np, std::vector<long double>(np + 1, 0.0L));
  std::vector<long double> phi(np);
  for (Eigen::Index t = start; t < N; ++t) {
    for (int i = 0; i < na; ++i) phi[i] = -static_cast<long double>(y[t - i - 1]);
    for (int j = 0; j < nb; ++j) phi[na + j] = u[t - nk - j];
    for (int r = 0; r < np; ++r) {
      for (int c = 0; c < np; ++c) A[r][c] += phi[r] * phi[c];
      A[r][np] += phi[r] * static_cast<long double>(y[t]);
    }
  }
  for (int c = 0; c < np; ++c) {
    int p = c;
    for (int r = c + 1; r < np; ++r)
      if (std::fabs(A[r][c]) > std::fabs(A[p][c])) p = r;
    std::swap(A[c], A[p]);
    for (int r = c + 1; r < np; ++r) {
      const long double f = A[r][c] / A[c][c];
      for (int k = c; k <= np; ++k) A[r][k] -= f * A[c][k];
    }
  }
  Vector theta(np);
  for (int r = np - 1; r >= 0; --r) {
    long double s = A[r][np];
    for (int k = r + 1; k < np; ++k) s -= A[r][k] * static_cast<long double>(theta[k]);
    theta[r] = static_cast<double>(s / A[r][r]);
  }
  return theta;
}

/// y(t) = -a_1 y(t-1) - ... + b_1 u(t-nk) + ... + e(t), written out as the difference equation.
Vector arx_simulate(const std::vector<double>& a, const std::vector<double>& b, int nk,
                    const Vector& u, const Vector& e) {
  const Eigen::Index N = u.size();
  Vector y = Vector::Zero(N);
  for (Eigen::Index t = 0; t < N; ++t) {
    double v = e.size() ? e[t] : 0.0;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (t - 1 - static_cast<Eigen::Index>(i) >= 0) v -= a[i] * y[t - 1 - i];
    for (std::size_t j = 0; j < b.size(); ++j) {
      const Eigen::Index s = t - nk - static_cast<Eigen::Index>(j);
      if (s >= 0) v += b[j] * u[s];
    }
    y[t] = v;
  }
  return y;
}

TEST(Arx, PaperModel19PrintsWithALeadingZeroForTheDelay) {
  std::mt19937_64 rng(19);
  const Vector u = random_vector(rng, 400);
  const Vector y = arx_simulate({-0.9}, {0.1}, 1, u, Vector());
  const ArxResult r = identify_arx(u, y, {1, 1, 1});
  ASSERT_EQ(r.model.num().size(), 2u);
  ASSERT_EQ(r.model.den().size(), 2u);
  EXPECT_EQ(r.model.num()[0], 0.0);
  EXPECT_NEAR(r.model.num()[1], 0.1, 1e-13);
  EXPECT_NEAR(r.model.den()[1], -0.9, 1e-13);
  EXPECT_NEAR(r.fit_percent, 100.0, 1e-9);
  EXPECT_NEAR(r.prediction_fit_percent, 100.0, 1e-9);
  EXPECT_LT(r.residual_variance, 1e-26);
  EXPECT_EQ(r.equations, 399);
}

TEST(Arx, RecoversKnownSystemsExactlyFromNoiseFreeData) {
  // Seeded sweep: orders 1..4, delays 0..3, lightly damped poles included.
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int na = 1 + trial % 4, nb = 1 + (trial / 4) % 3, nk = (trial / 12) % 4;
    TransferFunction G0 = testing::random_stable(rng, na, false, trial % 5 == 0 ? 0.995 : 0.95);
    std::vector<double> a(G0.den().begin() + 1, G0.den().end());
    a.resize(na, 0.0);
    std::vector<double> b(G0.num().begin(), G0.num().end());
    b.resize(nb, 0.0);
    if (b[0] == 0.0) b[0] = 0.3;
    const Vector u = random_vector(rng, 300);
    const Vector y = arx_simulate(a, b, nk, u, Vector());
    const ArxResult r = identify_arx(u, y, {na, nb, nk});
    Vector expected(na + nb);
    for (int i = 0; i < na; ++i) expected[i] = a[i];
    for (int j = 0; j < nb; ++j) expected[na + j] = b[j];
    ILC_EXPECT_NEAR_REL(r.theta, expected, 1e-8) << "na " << na << " nb " << nb << " nk " << nk;
    // The printed model: nk leading zeros, then b.
    for (int i = 0; i < nk && i < static_cast<int>(r.model.num().size()); ++i)
      EXPECT_EQ(r.model.num()[i], 0.0);
    EXPECT_NEAR(r.fit_percent, 100.0, 1e-5);
  }
}

TEST(Arx, MatchesAnIndependentNormalEquationsSolveOnNoisyData) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 12; ++trial) {
    const int na = 1 + trial % 3, nb = 1 + trial % 2, nk = trial % 4;
    const Vector u = random_vector(rng, 500);
    const Vector e = random_vector(rng, 500, 0.05);
    const Vector y = arx_simulate({-1.5, 0.7, 0.1}, {0.2, 0.1}, 2, u, e);
    const ArxResult r = identify_arx(u, y, {na, nb, nk});
    ILC_EXPECT_NEAR_REL(r.theta, normal_equations(u, y, na, nb, nk), 1e-9);
  }
}

TEST(Arx, FitAndResidualVarianceAreThoseOfTheDefinitions) {
  // Equation-error noise of variance 0.01: the residual variance estimates it; the fit is the
  // NRMSE of the simulated output (from rest) written out here by hand.
  std::mt19937_64 rng(3);
  const Eigen::Index N = 6000;
  const Vector u = random_vector(rng, N);
  const Vector e = random_vector(rng, N, 0.1);
  const Vector y = arx_simulate({-0.9}, {0.1}, 1, u, e);
  const ArxResult r = identify_arx(u, y, {1, 1, 1});
  EXPECT_NEAR(r.residual_variance, 0.01, 0.01 * 4 * std::sqrt(2.0 / N));
  const Vector ysim = arx_simulate({r.theta[0]}, {r.theta[1]}, 1, u, Vector());
  double num = 0.0, den = 0.0;
  for (Eigen::Index t = 0; t < N; ++t) {
    num += (y[t] - ysim[t]) * (y[t] - ysim[t]);
    den += (y[t] - y.mean()) * (y[t] - y.mean());
  }
  EXPECT_NEAR(r.fit_percent, 100.0 * (1.0 - std::sqrt(num / den)), 1e-9);
  EXPECT_LT(r.fit_percent, r.prediction_fit_percent);  // the noise is coloured by 1/A
}

TEST(Arx, BadInputIsNamed) {
  const Vector u = Vector::LinSpaced(50, 0.0, 1.0);
  EXPECT_EQ(error_message([&] {
              identify_arx(u, Vector::Zero(49), {1, 1, 1});
            }),
            "input has 50 samples and output 49, expected the same length");
  EXPECT_EQ(error_message([&] {
              identify_arx(u, u, {-1, 1, 1});
            }),
            "ARX order na -1 must be an integer in 0 .. 100");
  EXPECT_EQ(error_message([&] {
              identify_arx(u, u, {1, 0, 1});
            }),
            "ARX order nb 0 must be an integer in 1 .. 100");
  EXPECT_EQ(error_message([&] {
              identify_arx(u.head(5), u.head(5), {2, 2, 1});
            }),
            "ARX: 5 samples give 3 equations, expected at least 8 for na + nb = 4 parameters");
  EXPECT_EQ(error_message([&] {
              identify_arx(Vector::Ones(50), u, {1, 2, 1});
            }),
            "ARX: the regressors have rank 2, expected 3 (the input does not excite a model of "
            "this order)");
  Vector bad = u;
  bad[7] = std::nan("");
  EXPECT_EQ(error_message([&] {
              identify_arx(u, bad, {1, 1, 1});
            }),
            "output sample 7 is nan, expected a finite number");
}

TEST(ModelError, RecoversTheKnownRelativeErrorOfASimulatedPlant) {
  // G0 = G R (example 2's machine): the relative error is |R - 1| exactly.
  const TransferFunction G = testing::paper_model();
  const double rho = 0.8, th = 0.3 * std::numbers::pi;
  const double a1 = -2 * rho * std::cos(th), a2 = rho * rho;
  const TransferFunction R({1 + a1 + a2}, {1, a1, a2});
  const TransferFunction G0 = G.series(R);
  std::mt19937_64 rng(5);
  const Vector u = random_vector(rng, 4000);
  const ModelErrorModel e = model_error_model(G, u, G0.filter(u), {200, 2.0});
  const ModelErrorBound b = relative_error_bound(e, G, 257);
  for (Eigen::Index i = 0; i < b.frequency.size(); ++i) {
    const double w = std::numbers::pi * b.frequency[i];
    const double truth = std::abs(frequency_response(R, w) - 1.0);
    EXPECT_NEAR(b.relative[i], truth, 1e-6 * std::max(1.0, truth)) << "w/pi " << b.frequency[i];
    EXPECT_NEAR(b.upper[i], b.relative[i], 1e-6);  // noise free: no margin
  }
  double in_band = 0.0;  // |R - 1| grows with w up to the resonance: the last grid point <= 0.2
  for (int i = 0; i <= 51; ++i)
    in_band = std::max(in_band, std::abs(frequency_response(R, std::numbers::pi * i / 256) - 1.0));
  EXPECT_NEAR(max_in_band(b, 0.2, false), in_band, 1e-6);
  EXPECT_NEAR(max_in_band(b, 0.2, true), in_band, 1e-5);
}

TEST(ModelError, TheMarginCoversTheTrueErrorWithNoise) {
  const TransferFunction G = testing::paper_model();
  const TransferFunction G0({0.0, 0.1, 0.012}, {1.0, -0.9});  // a zero the model lacks
  std::mt19937_64 rng(9);
  const Vector u = random_vector(rng, 3000);
  const Vector y = G0.filter(u) + random_vector(rng, 3000, 0.02);
  const ModelErrorModel e = model_error_model(G, u, y, {40, 2.0});
  EXPECT_NEAR(e.noise_variance, 4e-4, 4e-4 * 0.1);
  const ModelErrorBound b = relative_error_bound(e, G, 201);
  int covered = 0;
  for (Eigen::Index i = 0; i < b.frequency.size(); ++i) {
    const double w = std::numbers::pi * b.frequency[i];
    const double truth = std::abs(frequency_response(G0, w) - frequency_response(G, w)) /
                         std::abs(frequency_response(G, w));
    covered += b.upper[i] >= truth;
    EXPECT_GT(b.upper[i], b.relative[i]);
  }
  EXPECT_GE(covered, 190) << "of 201";
}

TEST(ModelError, BadInputIsNamed) {
  const Vector u = Vector::LinSpaced(50, 0.0, 1.0);
  const TransferFunction G = testing::paper_model();
  EXPECT_EQ(error_message([&] {
              model_error_model(G, u, u, {30, 2.0});
            }),
            "model error: 50 samples, expected at least 60 for a FIR of order 30");
  EXPECT_EQ(error_message([&] {
              model_error_model(G, u, u, {0, 2.0});
            }),
            "model error FIR order 0 must be an integer in 1 .. 1000");
  EXPECT_EQ(error_message([&] {
              model_error_model(G, u, u, {3, -1.0});
            }),
            "model error margin sigmas -1 must be a finite number >= 0");
  const ModelErrorBound b{Vector::LinSpaced(3, 0, 1), Vector::Ones(3), Vector::Ones(3)};
  EXPECT_EQ(error_message([&] { max_in_band(b, 1.5); }),
            "band 1.5 must be a fraction of Nyquist in (0, 1]");
}

}  // namespace
}  // namespace ilc
