#include "testing.hpp"

namespace ilc {
namespace {

using testing::random_vector;

TEST(Operators, ZeroPhaseFilterIsHHTransposeAndSymmetric) {
  std::mt19937_64 rng(2);
  for (Eigen::Index n : {2, 5, 300}) {
    const TransferFunction h = butterworth(2, 0.2);
    const auto q = zero_phase_filter(h, n);
    // H from the impulse response by the difference equation, laid out by loops: shares no
    // code with the library's lifting.
    const Matrix H = testing::toeplitz_by_loops(testing::impulse_response(h.num(), h.den(), n));
    const Vector x = random_vector(rng, n);
    ILC_EXPECT_NEAR_REL(q->apply(x), H * (H.transpose() * x), 1e-13);
    ILC_EXPECT_NEAR_REL(q->matrix(), H * H.transpose(), 1e-13);
    ILC_EXPECT_NEAR_REL(zero_phase_matrix(h, n), H * H.transpose(), 1e-13);
    EXPECT_TRUE(q->matrix().isApprox(q->matrix().transpose(), 1e-14));
  }
}

TEST(Operators, ShiftGainReadsAheadAndIsZeroPastTheEnd) {
  // L = 0.9 q^4: (L e)(t) = 0.9 e(t + 4), zero for t + 4 >= n.
  const Eigen::Index n = 10;
  Vector e(n);
  for (Eigen::Index t = 0; t < n; ++t) e[t] = static_cast<double>(t + 1);
  const Vector out = shifted_filter(0.9, 4, n)->apply(e);
  for (Eigen::Index t = 0; t < n; ++t) EXPECT_DOUBLE_EQ(out[t], t + 4 < n ? 0.9 * (t + 5) : 0.0);
  ILC_EXPECT_NEAR_REL(shifted_matrix(0.9, 4, n) * e, out, 0.0);
  // A negative shift delays.
  const Vector delayed = shifted_filter(2.0, -1, n)->apply(e);
  EXPECT_EQ(delayed[0], 0.0);
  EXPECT_EQ(delayed[3], 2.0 * e[2]);
}

TEST(Operators, FilterOperatorsEqualTheirMatrices) {
  std::mt19937_64 rng(9);
  const TransferFunction f = testing::random_stable(rng, 3, false);
  const Eigen::Index n = 120;
  const Vector x = random_vector(rng, n);
  for (const auto& op : {causal_filter(f, n), zero_phase_filter(f, n), shifted_filter(0.7, 3, f, n),
                         shifted_filter(1.3, -2, f, n), matrix_operator(f.lifted(n))}) {
    ILC_EXPECT_NEAR_REL(op->apply(x), op->matrix() * x, 1e-12);
  }
}

TEST(Operators, RejectTooShortTrialsAndBadMatrices) {
  EXPECT_THROW(causal_filter(TransferFunction::gain(1.0), 1), InvalidArgument);
  EXPECT_THROW(matrix_operator(Matrix::Zero(3, 4)), InvalidArgument);
  Matrix m = Matrix::Identity(3, 3);
  m(1, 2) = NAN;
  EXPECT_THROW(matrix_operator(m), InvalidArgument);
  EXPECT_THROW(shifted_filter(INFINITY, 1, 5), InvalidArgument);
}

}  // namespace
}  // namespace ilc
