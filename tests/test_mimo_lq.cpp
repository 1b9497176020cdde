// The dense group LQ backend (mimo_lq.hpp) against independent computations: the SISO dense
// backend per axis for a decoupled group, and, for coupled groups, M and S formed in the test
// from the formulas (block G by loops from impulse responses, W_u^-1 from zero_phase_matrix)
// with S^-1 by a full-pivoting LU of the unfactorised I + G M.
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

/// blockdiag(H_j H_j^T) from zero_phase_matrix, or I where there is no filter.
Matrix W_u_inverse(const MimoLqWeights& w, int m, Eigen::Index n) {
  Matrix W = Matrix::Identity(m * n, m * n);
  for (int j = 0; j < m; ++j)
    if (const TransferFunction* h = w.filter(j))
      W.block(j * n, j * n, n, n) = zero_phase_matrix(*h, n);
  return W;
}

TEST(DenseMimoLq, DecoupledGroupEqualsTheSisoBackendOnEachAxis) {
  std::mt19937_64 rng(1501);
  const Eigen::Index n = 40;
  for (int m : {2, 3}) {
    for (int filters : {0, 1, m}) {
      std::vector<TransferFunction> diagonal;
      for (int i = 0; i < m; ++i) diagonal.push_back(random_stable(rng, 1 + i % 3, true, 0.97));
      MimoLqWeights w;
      w.zeta = 3.5;
      w.delta_g = 0.3;
      for (int j = 0; j < filters; ++j) w.H.push_back(random_stable(rng, 2, false, 0.8));
      const auto lq = make_dense_mimo_lq(TransferMatrix::diagonal(diagonal), w, n);
      ASSERT_EQ(lq->channels(), m);
      ASSERT_EQ(lq->trial_samples(), n);
      ASSERT_EQ(lq->samples(), m * n);
      EXPECT_EQ(lq->backend(), Backend::dense);

      const Vector x = random_vector(rng, m * n);
      const Vector Gx = lq->apply_G(x), u = lq->control(x), s = lq->solve_S(x);
      Vector energies;
      lq->model_error_energies(x, energies);
      for (int i = 0; i < m; ++i) {
        LqWeights sw;
        sw.zeta = w.zeta;
        sw.delta_g = w.delta_g;
        if (const TransferFunction* h = w.filter(i)) sw.H = *h;
        const auto siso = make_dense_lq(diagonal[static_cast<std::size_t>(i)], sw, n);
        const Vector xi = x.segment(i * n, n);
        ILC_EXPECT_NEAR_REL(Vector(Gx.segment(i * n, n)), siso->apply_G(xi), 1e-12);
        ILC_EXPECT_NEAR_REL(Vector(u.segment(i * n, n)), siso->control(xi), 1e-12);
        ILC_EXPECT_NEAR_REL(Vector(s.segment(i * n, n)), siso->solve_S(xi), 1e-12);
        EXPECT_NEAR(energies[i], siso->model_error_energy(xi),
                    1e-12 * siso->model_error_energy(xi));
      }
    }
  }
}

TEST(DenseMimoLq, CoupledGroupsAgainstTheFormulas) {
  std::mt19937_64 rng(1502);
  const Eigen::Index n = 30;
  int cases = 0;
  for (int m : {2, 3}) {
    for (int max_order : {1, 2, 3}) {
      for (int filters : {0, 1, m}) {
        const TransferMatrix G = random_coupled(rng, m, max_order);
        MimoLqWeights w;
        w.zeta = 0.5 + 10.0 * std::uniform_real_distribution<double>(0, 1)(rng);
        w.delta_g = 0.2;
        for (int j = 0; j < filters; ++j) w.H.push_back(random_stable(rng, 2, false, 0.9));
        const auto lq = make_dense_mimo_lq(G, w, n);

        const Matrix Gl = lifted_by_loops(G, n);
        const Matrix M = W_u_inverse(w, m, n) * Gl.transpose() * w.zeta;
        const Matrix S = Matrix::Identity(m * n, m * n) + Gl * M;
        const Eigen::FullPivLU<Matrix> S_lu(S);

        const Vector x = random_vector(rng, m * n);
        ILC_EXPECT_NEAR_REL(lq->apply_G(x), Vector(Gl * x), 1e-11);
        ILC_EXPECT_NEAR_REL(lq->control(x), Vector(-M * x), 1e-10);
        ILC_EXPECT_NEAR_REL(lq->solve_S(x), Vector(S_lu.solve(x)), 1e-9);
        // S (S^-1 x) = x by the unfactorised matrix.
        ILC_EXPECT_NEAR_REL(Vector(S * lq->solve_S(x)), x, 1e-9);

        const Vector GDx = w.delta_g * (Gl * x);
        Vector energies;
        lq->model_error_energies(x, energies);
        ASSERT_EQ(energies.size(), m);
        for (int i = 0; i < m; ++i)
          EXPECT_NEAR(energies[i], GDx.segment(i * n, n).squaredNorm(), 1e-11 * GDx.squaredNorm());
        EXPECT_NEAR(lq->model_error_energy(x), GDx.squaredNorm(), 1e-11 * GDx.squaredNorm());
        EXPECT_NEAR(energies.sum(), lq->model_error_energy(x), 1e-12 * GDx.squaredNorm());
        ++cases;
      }
    }
  }
  EXPECT_EQ(cases, 2 * 3 * 3);
}

TEST(DenseMimoLq, RefusesBadDesignsWithOneLineMessages) {
  std::mt19937_64 rng(1503);
  const TransferFunction g = random_stable(rng, 1, true);
  const TransferMatrix wide({{g, g, g}, {g, g, g}});
  EXPECT_EQ(error_message([&] { make_dense_mimo_lq(wide, {}, 10); }),
            "model is 2 x 3, expected a square transfer matrix (one output per input)");
  const TransferMatrix square({{g, g}, {g, g}});
  EXPECT_EQ(error_message([&] { make_dense_mimo_lq(square, {}, 1); }),
            "samples n 1 must be at least 2");
  MimoLqWeights w;
  w.H = {g, g, g};
  EXPECT_EQ(error_message([&] { make_dense_mimo_lq(square, w, 10); }),
            "H has 3 filters, expected 0, 1 or 2 (one per input)");
  w.H.clear();
  w.zeta = -1.0;
  EXPECT_NE(error_message([&] { make_dense_mimo_lq(square, w, 10); }).find("zeta -1"),
            std::string::npos);
  const auto lq = make_dense_mimo_lq(square, {}, 10);
  Vector out;
  EXPECT_EQ(error_message([&] { lq->model_error_energies(Vector::Zero(10), out); }),
            "model_error_energies: du has 10 samples, expected 20");
  EXPECT_EQ(error_message([&] { lq->solve_S(Vector::Zero(19)); }),
            "solve_S: v has 19 samples, expected 20");
}

}  // namespace
}  // namespace ilc
