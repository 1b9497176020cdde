#include <cmath>

#include "testing.hpp"

namespace ilc {
namespace {

using testing::random_stable;
using testing::random_vector;

TEST(TransferFunction, NormalisesByA0AndTrimsTrailingZeros) {
  const TransferFunction g({0.0, 0.2, 0.0}, {2.0, -1.8, 0.0});
  EXPECT_EQ(g.num(), (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(g.den(), (std::vector<double>{1.0, -0.9}));
  EXPECT_EQ(g.order(), 1);
  EXPECT_DOUBLE_EQ(g.dc_gain(), 1.0);
}

TEST(TransferFunction, RejectsBadCoefficientsNamingThem) {
  const auto message = [](auto&& f) { return testing::error_message(f); };
  EXPECT_EQ(message([] {
              TransferFunction({1.0}, {0.0, 1.0});
            }),
            "denominator coefficient a0 0 must be nonzero (it multiplies y(t))");
  EXPECT_EQ(message([] { TransferFunction({}, {1.0}); }),
            "numerator is empty, expected at least one coefficient");
  EXPECT_EQ(message([] {
              TransferFunction({1.0, NAN}, {1.0});
            }),
            "numerator coefficient 1 is nan, expected a finite number");
  EXPECT_EQ(message([] {
              TransferFunction({1.0}, {1.0, INFINITY});
            }),
            "denominator coefficient 1 is inf, expected a finite number");
}

TEST(TransferFunction, MarkovParametersOfFirstOrderSystemInClosedForm) {
  // g(0) = 0, g(t) = 0.1 * 0.9^(t-1) for t >= 1.
  const Vector g = testing::paper_model().markov(30);
  EXPECT_EQ(g[0], 0.0);
  for (int t = 1; t < 30; ++t) EXPECT_NEAR(g[t], 0.1 * std::pow(0.9, t - 1), 1e-15) << t;
}

TEST(TransferFunction, SecondOrderMarkovParametersMatchModalClosedForm) {
  // G = 1 / ((1 - a q^-1)(1 - b q^-1)): g(t) = (a^(t+1) - b^(t+1)) / (a - b).
  const double a = 0.8, b = -0.5;
  const TransferFunction g({1.0}, {1.0, -(a + b), a * b});
  const Vector m = g.markov(40);
  for (int t = 0; t < 40; ++t)
    EXPECT_NEAR(m[t], (std::pow(a, t + 1) - std::pow(b, t + 1)) / (a - b), 1e-14) << t;
}

TEST(TransferFunction, FilteringEqualsLiftedProductAndAdjointEqualsTranspose) {
  std::mt19937_64 rng(7);
  for (int order = 1; order <= 4; ++order) {
    for (Eigen::Index n : {2, 3, 17, 200}) {
      for (bool proper : {true, false}) {
        const TransferFunction g = random_stable(rng, order, proper, 0.99);
        const Matrix G = g.lifted(n);
        const Vector u = random_vector(rng, n);
        ILC_EXPECT_NEAR_REL(g.filter(u), G * u, 1e-12);
        ILC_EXPECT_NEAR_REL(g.filter_adjoint(u), G.transpose() * u, 1e-12);
        // Lower-triangular Toeplitz with h_0 on the diagonal: against the impulse response run
        // through the difference equation in long double, laid out by loops.
        const Vector h = testing::impulse_response(g.num(), g.den(), n);
        ILC_EXPECT_NEAR_REL(G, testing::toeplitz_by_loops(h), 1e-13);
        ILC_EXPECT_NEAR_REL(g.markov(n), h, 1e-13);
      }
    }
  }
}

TEST(TransferFunction, StateSpaceRealisationReproducesTheFilter) {
  std::mt19937_64 rng(11);
  for (int order = 1; order <= 4; ++order) {
    const TransferFunction g = random_stable(rng, order, order % 2 == 0);
    const StateSpace ss = g.state_space();
    ASSERT_EQ(ss.order(), order);
    const Vector u = random_vector(rng, 100);
    Vector x = Vector::Zero(order), y(100);
    for (int t = 0; t < 100; ++t) {
      y[t] = ss.C.dot(x) + ss.D * u[t];
      x = (ss.A * x + ss.B * u[t]).eval();
    }
    ILC_EXPECT_NEAR_REL(y, g.filter(u), 1e-12);
  }
}

TEST(TransferFunction, SeriesConnectionIsTheProductOfLiftedMatrices) {
  std::mt19937_64 rng(3);
  const TransferFunction a = random_stable(rng, 2, true), b = random_stable(rng, 3, false);
  ILC_EXPECT_NEAR_REL(a.series(b).lifted(50), a.lifted(50) * b.lifted(50), 1e-12);
}

}  // namespace
}  // namespace ilc
