// The least-squares fit recovers a known first-order system from its simulated data.
#include "ilc/robot/identification.hpp"

#include <gtest/gtest.h>

#include <random>

namespace ilc::robot {
namespace {

Vector simulate(double a, double b, const Vector& u) {
  Vector y = Vector::Zero(u.size());
  for (Eigen::Index t = 1; t < u.size(); ++t) y[t] = a * y[t - 1] + b * u[t - 1];
  return y;
}

TEST(Identification, ExactDataGiveTheExactModel) {
  const Vector u = random_steps(1500, 0.2, 5, 60, 10, 3);
  for (const auto& [a, b] : {std::pair{0.9, 0.1}, std::pair{0.87, 0.13}, std::pair{0.5, 2.0},
                             std::pair{-0.3, 0.7}}) {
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

}  // namespace
}  // namespace ilc::robot
