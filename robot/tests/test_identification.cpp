// The least-squares fit recovers a known first-order system from its simulated data.
#include <gtest/gtest.h>

#include <random>

#include "ilc/robot/experiment.hpp"
#include "ilc/robot/identification.hpp"

namespace ilc::robot {
namespace {

Vector simulate(double a, double b, const Vector& u) {
  Vector y = Vector::Zero(u.size());
  for (Eigen::Index t = 1; t < u.size(); ++t) y[t] = a * y[t - 1] + b * u[t - 1];
  return y;
}

TEST(Identification, ExactDataGiveTheExactModel) {
  const Vector u = random_steps(1500, 0.2, 5, 60, 10, 3);
  for (const auto& [a, b] :
       {std::pair{0.9, 0.1}, std::pair{0.87, 0.13}, std::pair{0.5, 2.0}, std::pair{-0.3, 0.7}}) {
    const FirstOrderModel m = fit_first_order(u, simulate(a, b, u));
    EXPECT_NEAR(m.a, a, 1e-10);
    EXPECT_NEAR(m.b, b, 1e-10);
    EXPECT_LT(m.residual_rms, 1e-12);
  }
}

TEST(Identification, NoisyEquationErrorStillRecoversTheModel) {
  // ARX data: y(t) = a y(t-1) + b u(t-1) + e(t), white e: least squares is consistent.
  const Vector u = random_steps(20000, 0.2, 5, 60, 10, 5);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> e(0.0, 1e-3);
  Vector y = Vector::Zero(u.size());
  for (Eigen::Index t = 1; t < u.size(); ++t) y[t] = 0.9 * y[t - 1] + 0.1 * u[t - 1] + e(rng);
  const FirstOrderModel m = fit_first_order(u, y);
  EXPECT_NEAR(m.a, 0.9, 2e-3);
  EXPECT_NEAR(m.b, 0.1, 2e-3);
  EXPECT_NEAR(m.residual_rms, 1e-3, 1e-4);
}

TEST(Identification, TransferFunctionHasTheFormOf19) {
  FirstOrderModel m;
  m.a = 0.9;
  m.b = 0.1;
  const TransferFunction g = m.transfer_function();
  const Vector markov = g.markov(4);
  EXPECT_DOUBLE_EQ(markov[0], 0.0);
  EXPECT_DOUBLE_EQ(markov[1], 0.1);
  EXPECT_NEAR(markov[2], 0.09, 1e-15);
  EXPECT_NEAR(m.static_gain(), 1.0, 1e-12);
  EXPECT_NEAR(paper_model(3).static_gain(), 1.0, 1e-12);
}

TEST(Identification, BadInputThrows) {
  EXPECT_THROW(fit_first_order(Vector::Zero(10), Vector::Zero(9)), InvalidArgument);
  EXPECT_THROW(fit_first_order(Vector::Zero(10), Vector::Zero(10)), std::runtime_error);
  EXPECT_THROW(paper_model(4), InvalidArgument);
}

// one_step_prediction (issue 15) against the predictor written out, for a 2 x 2 model with a
// second-order row and a zero entry (left out), on data with an offset the model does not have
// (so that the prediction is not y itself); rows with different denominators, a feedthrough and
// wrong sizes throw.
TEST(Identification, OneStepPredictionEqualsThePredictorWrittenOut) {
  const Eigen::Index n = 400;
  Matrix u(n, 2);
  u.col(0) = random_steps(n, 0.2, 5, 60, 10, 7);
  u.col(1) = random_steps(n, 0.2, 5, 60, 10, 8);
  const std::vector<double> a0 = {1.0, -1.5, 0.7}, a1 = {1.0, -0.8};
  const TransferMatrix G(
      {{TransferFunction({0.0, 0.3, 0.1}, a0), TransferFunction({0.0, -0.05}, a0)},
       {TransferFunction::gain(0.0), TransferFunction({0.0, 0.2}, a1)}});
  Matrix y = Matrix::Zero(n, 2);
  for (Eigen::Index t = 1; t < n; ++t) {
    y(t, 0) = 1.5 * y(t - 1, 0) + 0.3 * u(t - 1, 0) - 0.05 * u(t - 1, 1);
    y(t, 1) = 0.8 * y(t - 1, 1) + 0.2 * u(t - 1, 1);
    if (t >= 2) y(t, 0) += -0.7 * y(t - 2, 0) + 0.1 * u(t - 2, 0);
  }
  y.array() += 0.01;  // an offset the model does not have: the prediction must not be y itself
  Matrix expected = y;
  for (Eigen::Index t = 1; t < n; ++t) {  // row 1 is first order: from t = 1
    expected(t, 1) = 0.8 * y(t - 1, 1) + 0.2 * u(t - 1, 1);
    if (t < 2) continue;  // row 0 is second order: from t = 2
    expected(t, 0) = 1.5 * y(t - 1, 0) - 0.7 * y(t - 2, 0) + 0.3 * u(t - 1, 0) + 0.1 * u(t - 2, 0) -
                     0.05 * u(t - 1, 1);
  }
  const Matrix pred = one_step_prediction(G, u, y);
  EXPECT_LT((pred - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_GT((pred - y).bottomRows(n - 2).cwiseAbs().maxCoeff(), 1e-3);

  const TransferMatrix mixed(
      {{TransferFunction({0.0, 0.3}, {1.0, -0.5}), TransferFunction({0.0, 0.1}, {1.0, -0.6})},
       {TransferFunction::gain(0.0), TransferFunction({0.0, 0.2}, a1)}});
  try {
    (void)one_step_prediction(mixed, u, y);
    ADD_FAILURE() << "different denominators accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(),
                 "one-step prediction: row 0 has different or non-monic denominators, expected "
                 "one monic A_i per output (ARX)");
  }
  const TransferMatrix direct({{TransferFunction({0.5, 0.3}, a1)}});
  EXPECT_THROW((void)one_step_prediction(direct, u.leftCols(1), y.leftCols(1)), InvalidArgument);
  try {
    (void)one_step_prediction(G, u.leftCols(1), y);
    ADD_FAILURE() << "wrong sizes accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(),
                 "one-step prediction: u is 400 x 1 and y 400 x 2, expected n x 2 and n x 2");
  }
}

}  // namespace
}  // namespace ilc::robot
