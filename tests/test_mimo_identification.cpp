// MIMO ARX against an independent least-squares solve (normal equations in long double built by
// loops), exact recovery of noise-free coupled systems, the 1 x 1 case against identify_arx, and
// the errors of bad data.
#include <cmath>
#include <limits>

#include "ilc/mimo_identification.hpp"
#include "testing.hpp"

namespace ilc {
namespace {

using testing::error_message;

Matrix random_matrix(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols) {
  Matrix x(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j) x.col(j) = testing::random_vector(rng, rows);
  return x;
}

/// A coupled ARX system: a[i] = [a_i1 ..], b[i][j] = [b_ij1 ..], nk[i][j].
struct Arx {
  std::vector<std::vector<double>> a;
  std::vector<std::vector<std::vector<double>>> b;
  std::vector<std::vector<int>> nk;
};

/// y_i(t) = -sum_l a_il y_i(t-l) + sum_j sum_l b_ijl u_j(t - nk_ij - l + 1) + e_i(t), by loops.
Matrix simulate(const Arx& s, const Matrix& u, const Matrix& e) {
  const Eigen::Index N = u.rows();
  const int p = static_cast<int>(s.a.size());
  Matrix y = Matrix::Zero(N, p);
  for (Eigen::Index t = 0; t < N; ++t)
    for (int i = 0; i < p; ++i) {
      double v = e.size() ? e(t, i) : 0.0;
      for (std::size_t l = 0; l < s.a[i].size(); ++l)
        if (t - 1 - static_cast<Eigen::Index>(l) >= 0) v -= s.a[i][l] * y(t - 1 - l, i);
      for (std::size_t j = 0; j < s.b[i].size(); ++j)
        for (std::size_t l = 0; l < s.b[i][j].size(); ++l) {
          const Eigen::Index k = t - s.nk[i][j] - static_cast<Eigen::Index>(l);
          if (k >= 0) v += s.b[i][j][l] * u(k, j);
        }
      y(t, i) = v;
    }
  return y;
}

/// Output i's least-squares theta from the normal equations in long double (Gaussian elimination
/// with partial pivoting), the regression written out from the model's definition.
Vector normal_equations(const Matrix& u, const Matrix& y, const MimoArxOrders& o, int i) {
  const int m = static_cast<int>(u.cols());
  const int na = o.na_of(i);
  int np = na, start = na;
  for (int j = 0; j < m; ++j) {
    np += o.nb_of(i, j);
    if (o.nb_of(i, j) > 0) start = std::max(start, o.nk_of(i, j) + o.nb_of(i, j) - 1);
  }
  std::vector<std::vector<long double>> A(np, std::vector<long double>(np + 1, 0.0L));
  std::vector<long double> phi(np);
  for (Eigen::Index t = start; t < y.rows(); ++t) {
    int c = 0;
    for (int l = 1; l <= na; ++l) phi[c++] = -static_cast<long double>(y(t - l, i));
    for (int j = 0; j < m; ++j)
      for (int l = 0; l < o.nb_of(i, j); ++l) phi[c++] = u(t - o.nk_of(i, j) - l, j);
    for (int r = 0; r < np; ++r) {
      for (int k = 0; k < np; ++k) A[r][k] += phi[r] * phi[k];
      A[r][np] += phi[r] * static_cast<long double>(y(t, i));
    }
  }
  for (int c = 0; c < np; ++c) {
    int piv = c;
    for (int r = c + 1; r < np; ++r)
      if (std::fabs(A[r][c]) > std::fabs(A[piv][c])) piv = r;
    std::swap(A[c], A[piv]);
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

/// theta of a known system in the result's layout [a_i, b_i0, b_i1, ...].
Vector true_theta(const Arx& s, int i) {
  std::vector<double> v(s.a[i]);
  for (const auto& b : s.b[i]) v.insert(v.end(), b.begin(), b.end());
  return Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size()));
}

MimoArxOrders orders_of(const Arx& s) {
  MimoArxOrders o;
  o.na.clear();
  o.nb.assign(s.a.size(), {});
  o.nk = s.nk;
  for (std::size_t i = 0; i < s.a.size(); ++i) {
    o.na.push_back(static_cast<int>(s.a[i].size()));
    for (const auto& b : s.b[i]) o.nb[i].push_back(static_cast<int>(b.size()));
  }
  return o;
}

// A stable coupled 2 x 2 system: output 0 second order, output 1 first order, delays 0 .. 2.
Arx coupled_2x2() {
  return {
      {{-1.5, 0.7}, {-0.8}}, {{{0.5, 0.2}, {0.3}}, {{-0.4}, {1.0, 0.5, 0.25}}}, {{1, 2}, {1, 0}}};
}

Arx coupled_3x3() {
  return {
      {{-0.9}, {-1.2, 0.5}, {0.3, -0.2, 0.1}},
      {{{1.0}, {0.4, -0.2}, {0.1}}, {{0.3}, {0.8, 0.3}, {-0.5}}, {{-0.2, 0.1}, {0.6}, {1.2, -0.4}}},
      {{1, 1, 3}, {2, 1, 1}, {1, 0, 1}}};
}

TEST(MimoArx, MatchesNormalEquationsOnNoisyCoupledData) {
  std::mt19937_64 rng(7);
  for (const Arx& s : {coupled_2x2(), coupled_3x3()}) {
    const Eigen::Index N = 600;
    const int p = static_cast<int>(s.a.size());
    const Matrix u = random_matrix(rng, N, p);
    const Matrix y = simulate(s, u, 0.1 * random_matrix(rng, N, p));
    MimoArxOrders o = orders_of(s);
    o.nb[0][p - 1] = 0;  // leave one pair out: G_0,m-1 = 0 in the model
    const MimoArxResult r = identify_mimo_arx(u, y, o);
    for (int i = 0; i < p; ++i) {
      ILC_EXPECT_NEAR_REL(r.theta[i], normal_equations(u, y, o, i), 1e-10);
    }
    EXPECT_EQ(r.model(0, p - 1).num(), std::vector<double>{0.0});
    // The model's entries hold theta: G_ij = B_ij / A_i with the delay in the numerator.
    const Vector& t1 = r.theta[1];
    const int na1 = o.na_of(1);
    EXPECT_EQ(r.model(1, 0).den()[1], t1[0]);
    EXPECT_EQ(r.model(1, 0).num()[o.nk_of(1, 0)], t1[na1]);
    EXPECT_EQ(r.model(1, 0).num().size(), std::size_t(o.nk_of(1, 0) + o.nb_of(1, 0)));
  }
}

TEST(MimoArx, RecoversNoiseFreeCoupledSystemsExactly) {
  std::mt19937_64 rng(11);
  for (const Arx& s : {coupled_2x2(), coupled_3x3()}) {
    const int p = static_cast<int>(s.a.size());
    const Matrix u = random_matrix(rng, 400, p);
    const Matrix y = simulate(s, u, Matrix());
    const MimoArxResult r = identify_mimo_arx(u, y, orders_of(s));
    for (int i = 0; i < p; ++i) {
      ILC_EXPECT_NEAR_REL(r.theta[i], true_theta(s, i), 1e-11);
      EXPECT_NEAR(r.fit_percent[i], 100.0, 1e-7);
      EXPECT_NEAR(r.prediction_fit_percent[i], 100.0, 1e-7);
      EXPECT_LT(r.residual_variance[i], 1e-20);
    }
    // The identified transfer matrix reproduces the data (filtering, not the regression).
    const Vector ys = r.model.filter(Eigen::Map<const Vector>(u.data(), u.size()), u.rows());
    ILC_EXPECT_NEAR_REL(ys, Eigen::Map<const Vector>(y.data(), y.size()), 1e-9);
  }
}

TEST(MimoArx, OneByOneIsIdentifyArxBitForBit) {
  std::mt19937_64 rng(3);
  const Matrix u = random_matrix(rng, 300, 1);
  const Matrix y =
      simulate({{{-1.2, 0.4}}, {{{0.5, -0.3, 0.1}}}, {{2}}}, u, 0.05 * random_matrix(rng, 300, 1));
  for (const ArxOrders o : {ArxOrders{2, 3, 2}, ArxOrders{0, 4, 0}, ArxOrders{3, 1, 1}}) {
    const ArxResult a = identify_arx(u.col(0), y.col(0), o);
    const MimoArxResult m = identify_mimo_arx(u, y, MimoArxOrders::uniform(o));
    EXPECT_TRUE(bitwise_equal(m.theta[0], a.theta));
    EXPECT_EQ(m.fit_percent[0], a.fit_percent);
    EXPECT_EQ(m.prediction_fit_percent[0], a.prediction_fit_percent);
    EXPECT_EQ(m.residual_variance[0], a.residual_variance);
    EXPECT_EQ(m.equations[0], a.equations);
    EXPECT_EQ(m.model(0, 0).num(), a.model.num());
    EXPECT_EQ(m.model(0, 0).den(), a.model.den());
  }
}

TEST(MimoArx, ResidualCovarianceOverTheCommonSamples) {
  std::mt19937_64 rng(5);
  const Arx s = coupled_2x2();
  const Eigen::Index N = 500;
  const Matrix u = random_matrix(rng, N, 2);
  Matrix e = random_matrix(rng, N, 2);
  e.col(1) = 0.6 * e.col(0) + 0.8 * e.col(1);  // correlated noise across outputs
  const MimoArxOrders o = orders_of(s);
  const MimoArxResult r = identify_mimo_arx(u, simulate(s, u, 0.1 * e), o);
  // start_0 = max(2, 1 + 2 - 1, 2 + 1 - 1) = 2, start_1 = max(1, 1, 0 + 3 - 1) = 2.
  EXPECT_EQ(r.equations, (std::vector<Eigen::Index>{N - 2, N - 2}));
  const Matrix y = simulate(s, u, 0.1 * e);
  Matrix C = Matrix::Zero(2, 2);
  std::vector<Vector> res(2);
  for (int i = 0; i < 2; ++i) {
    // e_i(t) = y_i(t) - phi_i(t)^T theta_i by loops.
    res[i] = Vector(N - 2);
    for (Eigen::Index t = 2; t < N; ++t) {
      double v = y(t, i);
      const Vector& th = r.theta[i];
      int c = 0;
      for (int l = 1; l <= o.na_of(i); ++l) v += th[c++] * y(t - l, i);
      for (int j = 0; j < 2; ++j)
        for (int l = 0; l < o.nb_of(i, j); ++l) v -= th[c++] * u(t - o.nk_of(i, j) - l, j);
      res[i][t - 2] = v;
    }
  }
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 2; ++k) C(i, k) = res[i].dot(res[k]) / static_cast<double>(N - 2);
  ILC_EXPECT_NEAR_REL(r.residual_covariance, C, 1e-9);
  EXPECT_NEAR(r.residual_variance[1], res[1].squaredNorm() / (N - 2 - 5), 1e-12);
  // The noise's correlation 0.6 shows in the estimate.
  EXPECT_NEAR(C(0, 1) / std::sqrt(C(0, 0) * C(1, 1)), 0.6, 0.1);
}

TEST(MimoArx, BadDataNamesTheInputOrOutput) {
  std::mt19937_64 rng(9);
  Matrix u = random_matrix(rng, 200, 2);
  const Matrix y = simulate(coupled_2x2(), u, 0.1 * random_matrix(rng, 200, 2));
  const MimoArxOrders o = orders_of(coupled_2x2());
  EXPECT_EQ(error_message([&] { identify_mimo_arx(u.topRows(100), y, o); }),
            "MIMO ARX: input has 100 samples and output 200, expected the same length");
  EXPECT_EQ(error_message([&] { identify_mimo_arx(u.leftCols(1), y, o); }),
            "ARX nb row 0 has 2 entries, expected 1 (one per input)");
  Matrix bad = u;
  bad(7, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(error_message([&] { identify_mimo_arx(bad, y, o); }),
            "input 1 sample 7 is nan, expected a finite number");
  Matrix bady = y;
  bady(3, 0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(error_message([&] { identify_mimo_arx(u, bady, o); }),
            "output 0 sample 3 is inf, expected a finite number");
  EXPECT_EQ(error_message([&] { identify_mimo_arx(u.topRows(9), y.topRows(9), o); }),
            "MIMO ARX output 0: 9 samples give 7 equations, expected at least 10 for 5 "
            "parameters");
  // Input 1 not excited.
  Matrix one = u;
  one.col(1).setZero();
  EXPECT_EQ(error_message([&] { identify_mimo_arx(one, y, o); }),
            "MIMO ARX output 0: the regressors have rank 4, expected 5 (input 1 does not excite "
            "the model: its 1 regressors have rank 0)");
  // Input 1 equal to input 0: each alone excites, together they do not.
  Matrix same = u;
  same.col(1) = same.col(0);
  EXPECT_EQ(error_message([&] {
              identify_mimo_arx(same, y, MimoArxOrders::uniform({1, 1, 1}));
            }),
            "MIMO ARX output 0: the regressors have rank 2, expected 3 (input 0 is not excited "
            "independently of the other regressors (correlated inputs))");
}

TEST(MimoArx, OrdersAreValidatedWithTheirPlace) {
  MimoArxOrders o;
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }), "no exception");
  o.na = {1, 2, 3};
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }),
            "ARX na has 3 entries, expected 1 or 2 (one per output)");
  o.na = {1, -1};
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }),
            "ARX order na(1) -1 must be an integer in 0 .. 100");
  o.na = {1};
  o.nb = {{1, 0}, {2, 101}};
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }),
            "ARX order nb(1, 1) 101 must be an integer in 0 .. 100");
  o.nb = {{0, 0}, {1, 1}};
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }),
            "ARX output 0 has nb = 0 for every input, expected at least one input");
  o.nb = {{1}};
  o.nk = {{1, 1}};
  EXPECT_EQ(error_message([&] { o.validate(2, 2); }),
            "ARX nk has 1 rows, expected 1 (one nk for every pair) or 2 (one per output)");
}

}  // namespace
}  // namespace ilc
