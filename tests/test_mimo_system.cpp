// TransferMatrix and the stacked-signal model operator against independent computations: the
// lifted block matrix built by loops from impulse responses, a state-space simulation by loops,
// and C (e^{iw} I - A)^-1 B + D.
#include <complex>
#include <random>

#include "mimo_testing.hpp"

namespace ilc {
namespace {

using testing::lifted_by_loops;
using testing::random_coupled;

using testing::error_message;
using testing::impulse_response;
using testing::random_stable;
using testing::random_vector;
using testing::toeplitz_by_loops;

TEST(TransferMatrix, FilterAndAdjointEqualTheLiftedBlockMatrix) {
  std::mt19937_64 rng(15);
  for (int m : {1, 2, 3}) {
    const TransferMatrix G = random_coupled(rng, m, 3);
    const Eigen::Index n = 57;
    const Matrix L = lifted_by_loops(G, n);
    ILC_EXPECT_NEAR_REL(G.lifted(n), L, 1e-13);
    const Vector u = random_vector(rng, m * n);
    ILC_EXPECT_NEAR_REL(G.filter(u, n), L * u, 1e-12);
    ILC_EXPECT_NEAR_REL(G.filter_adjoint(u, n), L.transpose() * u, 1e-12);
  }
}

TEST(TransferMatrix, NonSquareShapesAndStackedView) {
  std::mt19937_64 rng(3);
  std::vector<std::vector<TransferFunction>> rows(2);
  for (auto& row : rows)
    for (int j = 0; j < 3; ++j) row.push_back(random_stable(rng, 2, false));
  const TransferMatrix G(rows);
  EXPECT_EQ(G.outputs(), 2);
  EXPECT_EQ(G.inputs(), 3);
  EXPECT_FALSE(G.square());
  const Eigen::Index n = 20;
  const Vector u = random_vector(rng, 3 * n);
  const Vector y = G.filter(u, n);
  ASSERT_EQ(y.size(), 2 * n);
  // Channel i of the output, by the SISO filters.
  for (int i = 0; i < 2; ++i) {
    Vector yi = Vector::Zero(n);
    for (int j = 0; j < 3; ++j) yi += G(i, j).filter(u.segment(j * n, n));
    ILC_EXPECT_NEAR_REL(Vector(stacked(y, n).col(i)), yi, 1e-14);
  }
  EXPECT_EQ(G.filter_adjoint(y, n).size(), 3 * n);
  EXPECT_EQ(error_message([&] { G.filter(y, n); }),
            "filter: u has 40 samples, expected 60 (3 channels of 20)");
  EXPECT_EQ(error_message([&] { make_model_operator(G, n); }),
            "model is 2 x 3, expected a square transfer matrix (one output per input)");
}

TEST(TransferMatrix, DiagonalIsDecoupledAndActsPerChannel) {
  std::mt19937_64 rng(8);
  const std::vector<TransferFunction> d{random_stable(rng, 2, true), random_stable(rng, 3, true)};
  const TransferMatrix G = TransferMatrix::diagonal(d);
  EXPECT_TRUE(G.decoupled());
  const Eigen::Index n = 40;
  const Vector u = random_vector(rng, 2 * n);
  const Vector y = G.filter(u, n);
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(Vector(y.segment(i * n, n)),
              d[static_cast<std::size_t>(i)].filter(u.segment(i * n, n)));
  EXPECT_FALSE(random_coupled(rng, 2, 2).decoupled());
}

// x(t+1) = A x + B u, y = C x + D u from x(0) = 0, by loops.
Vector simulate_state_space(const Matrix& A, const Matrix& B, const Matrix& C, const Matrix& D,
                            const Vector& u, Eigen::Index n) {
  const Eigen::Index m = B.cols(), p = C.rows();
  Vector x = Vector::Zero(A.rows()), y(p * n);
  for (Eigen::Index t = 0; t < n; ++t) {
    Vector ut(m);
    for (Eigen::Index j = 0; j < m; ++j) ut[j] = u[j * n + t];
    const Vector yt = C * x + D * ut;
    for (Eigen::Index i = 0; i < p; ++i) y[i * n + t] = yt[i];
    x = A * x + B * ut;
  }
  return y;
}

TEST(TransferMatrix, FromStateSpaceHasTheStateSpaceResponse) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    const Eigen::Index r = 2 + trial % 4, m = 1 + trial % 3, p = 1 + (trial + 1) % 3;
    Matrix A(r, r);
    for (Eigen::Index i = 0; i < r; ++i)
      for (Eigen::Index j = 0; j < r; ++j) A(i, j) = N(rng);
    // Scale to spectral radius 0.9: a stable system, lightly damped.
    const double radius = A.eigenvalues().cwiseAbs().maxCoeff();
    A *= 0.9 / radius;
    Matrix B(r, m), C(p, r), D(p, m);
    for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = N(rng);
    for (Eigen::Index i = 0; i < C.size(); ++i) C.data()[i] = N(rng);
    for (Eigen::Index i = 0; i < D.size(); ++i) D.data()[i] = trial % 2 ? N(rng) : 0.0;
    const TransferMatrix G = TransferMatrix::from_state_space(A, B, C, D);
    ASSERT_EQ(G.outputs(), p);
    ASSERT_EQ(G.inputs(), m);
    const Eigen::Index n = 200;
    const Vector u = random_vector(rng, m * n);
    ILC_EXPECT_NEAR_REL(G.filter(u, n), simulate_state_space(A, B, C, D, u, n), 1e-10);
    const double w = 0.37;
    const std::complex<double> z = std::polar(1.0, w);
    const Eigen::MatrixXcd expected =
        C.cast<std::complex<double>>() *
            (z * Eigen::MatrixXcd::Identity(r, r) - A.cast<std::complex<double>>())
                .partialPivLu()
                .solve(B.cast<std::complex<double>>()) +
        D.cast<std::complex<double>>();
    EXPECT_LT((G.frequency_response(w) - expected).norm(), 1e-10 * expected.norm());
  }
}

TEST(TransferMatrix, FromStateSpaceOfASisoRealisationIsTheTransferFunction) {
  std::mt19937_64 rng(5);
  const TransferFunction g = random_stable(rng, 4, false);
  const StateSpace s = g.state_space();
  const TransferMatrix G =
      TransferMatrix::from_state_space(s.A, s.B, s.C, Matrix::Constant(1, 1, s.D));
  const Eigen::Index n = 100;
  ILC_EXPECT_NEAR_REL(G(0, 0).markov(n), g.markov(n), 1e-11);
}

TEST(TransferMatrix, BadShapesAreRefusedWithOneLine) {
  const TransferFunction g = TransferFunction::gain(1.0);
  EXPECT_EQ(error_message([] { TransferMatrix({}); }),
            "transfer has no rows, expected at least one");
  EXPECT_EQ(error_message([&] {
              TransferMatrix({{g, g}, {g}});
            }),
            "transfer row 1 has 1 entries, expected 2 (as row 0)");
  EXPECT_EQ(error_message([&] {
              TransferMatrix({{g}, {}});
            }),
            "transfer row 1 is empty, expected at least one entry");
  const Matrix A = Matrix::Identity(3, 3) * 0.5;
  EXPECT_EQ(error_message([&] {
              TransferMatrix::from_state_space(A, Matrix::Ones(2, 1), Matrix::Ones(1, 3),
                                               Matrix::Zero(1, 1));
            }),
            "state space: B has 2 rows, expected 3 (the rows of A)");
  Matrix Abad = A;
  Abad(1, 2) = std::nan("");
  EXPECT_EQ(error_message([&] {
              TransferMatrix::from_state_space(Abad, Matrix::Ones(3, 1), Matrix::Ones(1, 3),
                                               Matrix::Zero(1, 1));
            }),
            "state space: A(1, 2) is nan, expected a finite number");
  EXPECT_EQ(error_message([&] {
              TransferMatrix::from_state_space(A, Matrix::Ones(3, 1), Matrix::Ones(1, 3),
                                               Matrix::Zero(2, 1));
            }),
            "state space: D has 2 rows, expected 1 (the rows of C)");
}

TEST(Channelwise, AppliesTheOperatorToEachChannelAsTheBlockDiagonalMatrix) {
  std::mt19937_64 rng(31);
  const Eigen::Index n = 23;
  const auto q = zero_phase_filter(random_stable(rng, 2, false), n);
  const Matrix Q = q->matrix();
  for (int m : {1, 2, 3}) {
    const auto op = channelwise(q, m);
    ASSERT_EQ(op->samples(), m * n);
    // The reference: blockdiag(Q, ..., Q) written out entry by entry.
    Matrix B = Matrix::Zero(m * n, m * n);
    for (int j = 0; j < m; ++j)
      for (Eigen::Index r = 0; r < n; ++r)
        for (Eigen::Index c = 0; c < n; ++c) B(j * n + r, j * n + c) = Q(r, c);
    EXPECT_EQ(op->matrix(), B);
    const Vector x = random_vector(rng, m * n);
    ILC_EXPECT_NEAR_REL(op->apply(x), B * x, 1e-14);
  }
  EXPECT_EQ(error_message([&] { channelwise(nullptr, 2); }),
            "channelwise needs an operator, got none");
  EXPECT_NE(error_message([&] { channelwise(q, 0); }).find("channels"), std::string::npos);
}

TEST(MimoModelOperator, DenseAndStructuredEqualTheLiftedProduct) {
  std::mt19937_64 rng(99);
  const TransferMatrix G = random_coupled(rng, 3, 3);
  const Eigen::Index n = 64;
  const Matrix L = lifted_by_loops(G, n);
  const Vector x = random_vector(rng, 3 * n);
  for (Backend b : {Backend::dense, Backend::structured}) {
    const ModelOperatorPtr op = make_model_operator(G, n, b);
    EXPECT_EQ(op->samples(), 3 * n);
    Vector y, ya;
    op->apply(x, y);
    op->apply_adjoint(x, ya);
    ILC_EXPECT_NEAR_REL(y, L * x, 1e-12);
    ILC_EXPECT_NEAR_REL(ya, L.transpose() * x, 1e-12);
  }
}

// A gradient ILC on a coupled group, with the true plant as the model: the SISO algorithm runs on
// the stacked signals unchanged, so e_k = (I - beta G G^T)^k e_0 with the block G, monotonic in
// |e|_2 for 0 < beta < 2 / |G|^2.
TEST(MimoModelOperator, GradientIlcOnACoupledGroupFollowsTheBlockRecursion) {
  std::mt19937_64 rng(4);
  const TransferMatrix G = random_coupled(rng, 2, 2);
  const Eigen::Index n = 80;
  const Matrix L = lifted_by_loops(G, n);
  const double norm2 = Eigen::JacobiSVD<Matrix>(L).singularValues()(0);
  GradientOptions options;
  options.beta = 1.0 / (norm2 * norm2);
  const GradientIlc ilc(make_model_operator(G, n), options);
  const Vector d = random_vector(rng, 2 * n);
  const Matrix E = Matrix::Identity(2 * n, 2 * n) - options.beta * L * L.transpose();
  LearningState s = ilc.initial_state();
  Vector expected = d;
  double last = d.norm();
  for (int k = 0; k < 10; ++k) {
    const Vector z = L * s.u + d;
    ILC_EXPECT_NEAR_REL(z, expected, 1e-11);
    EXPECT_LE(z.norm(), last * (1 + 1e-12));
    last = z.norm();
    ilc.step(s, z);
    expected = E * expected;
  }
  EXPECT_LT(last, d.norm());
}

TEST(MimoLqWeights, FilterPerInputAndBadValues) {
  MimoLqWeights w;
  EXPECT_EQ(w.filter(2), nullptr);
  w.H = {TransferFunction({0.5}, {1.0, -0.5})};
  EXPECT_EQ(w.filter(0), &w.H[0]);
  EXPECT_EQ(w.filter(2), &w.H[0]);
  w.validate(3);
  w.H.push_back(TransferFunction::gain(2.0));
  EXPECT_EQ(w.filter(1), &w.H[1]);
  EXPECT_EQ(error_message([&] { w.validate(3); }),
            "H has 2 filters, expected 0, 1 or 3 (one per input)");
  w.validate(2);
  w.zeta = 0.0;
  EXPECT_EQ(error_message([&] { w.validate(2); }), "zeta 0 must be a finite number > 0");
  w.zeta = 1.0;
  w.delta_g = -1.0;
  EXPECT_EQ(error_message([&] { w.validate(2); }), "delta_g -1 must be a finite number >= 0");
}

}  // namespace
}  // namespace ilc
