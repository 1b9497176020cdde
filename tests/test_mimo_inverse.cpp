// det G, adj G and the stable inverse of a square group (mimo_algorithms.hpp) against
// independent computations: the complex determinant and inverse of G(e^{iw}) (Eigen), the lifted
// block G built by loops (mimo_testing.hpp) and solved by full-pivoting LU, G G^+ e = e on the
// promised samples with that G, hand-derived determinants, and the SISO InverseIlc per axis on
// decoupled groups.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "ilc/mimo_algorithms.hpp"
#include "mimo_testing.hpp"

namespace ilc {
namespace {

using testing::error_message;
using testing::lifted_by_loops;
using testing::random_coupled;
using testing::random_stable;
using testing::random_vector;

/// G(e^{iw}) of one SISO entry by its coefficients.
std::complex<double> response(const TransferFunction& g, double w) {
  std::complex<double> b = 0.0, a = 0.0;
  const std::complex<double> z = std::exp(std::complex<double>(0.0, -w));  // q^-1
  std::complex<double> p = 1.0;
  for (double c : g.num()) b += c * p, p *= z;
  p = 1.0;
  for (double c : g.den()) a += c * p, p *= z;
  return b / a;
}

std::complex<double> poly_at(const std::vector<double>& c, std::complex<double> z) {
  std::complex<double> v = 0.0, p = 1.0;
  for (double x : c) v += x * p, p *= z;
  return v;
}

double abs_sum(const std::vector<double>& c) {
  double s = 0.0;
  for (double x : c) s += std::abs(x);
  return s;
}

Eigen::MatrixXcd response(const TransferMatrix& G, double w) {
  Eigen::MatrixXcd R(G.outputs(), G.inputs());
  for (int i = 0; i < G.outputs(); ++i)
    for (int j = 0; j < G.inputs(); ++j) R(i, j) = response(G(i, j), w);
  return R;
}

/// G_ij + D_ij: a biproper group (the feedthrough D makes det G(infinity) = det D != 0).
TransferMatrix with_feedthrough(const TransferMatrix& G, const Matrix& D) {
  std::vector<std::vector<TransferFunction>> rows;
  for (int i = 0; i < G.outputs(); ++i) {
    std::vector<TransferFunction> row;
    for (int j = 0; j < G.inputs(); ++j) {
      std::vector<double> num = G(i, j).num();
      const std::vector<double>& den = G(i, j).den();
      num.resize(std::max(num.size(), den.size()), 0.0);
      for (std::size_t k = 0; k < den.size(); ++k) num[k] += D(i, j) * den[k];
      row.emplace_back(num, den);
    }
    rows.push_back(std::move(row));
  }
  return TransferMatrix(std::move(rows));
}

/// [[g, h], [k, g]] with g = h = q^-1 / (1 - 0.8 q^-1), k = 1.5 q^-2 / (1 - 0.8 q^-1):
/// det G = q^-2 (1 - 1.5 q^-1) / (1 - 0.8 q^-1)^2, delay 2 and one zero (1.5) outside the circle.
TransferMatrix nonminimum_phase_pair() {
  const TransferFunction g({0.0, 1.0}, {1.0, -0.8});
  const TransferFunction k({0.0, 0.0, 1.5}, {1.0, -0.8});
  return TransferMatrix({{g, g}, {k, g}});
}

/// |x - e| over the samples t >= s of every channel, relative to |e| there.
double promised_error(const Vector& Gx, const Vector& e, Eigen::Index n, int channels, int s) {
  double num = 0.0, den = 0.0;
  for (int i = 0; i < channels; ++i) {
    const auto rows = n - s;
    num = std::max(
        num, (Gx.segment(i * n + s, rows) - e.segment(i * n + s, rows)).lpNorm<Eigen::Infinity>());
    den = std::max(den, e.segment(i * n + s, rows).lpNorm<Eigen::Infinity>());
  }
  return num / den;
}

// ---------------------------------------------------------------------------------------------
// det and adj.

TEST(MimoDeterminant, PolynomialsEqualTheComplexDeterminantAndAdjugate) {
  // At z = e^{iw}: N(z) = D(z) det G(z) with Eigen's complex determinant, and
  // G(z) P(z) = N(z) I with P = D adj G, each relative to the size of its evaluation (the sum
  // of the coefficients' magnitudes, or the bound of the product).
  std::mt19937_64 rng(1701);
  double worst_det = 0.0, worst_adj = 0.0;
  for (int m : {1, 2, 3})
    for (int order = 1; order <= 3; ++order)
      for (int rep = 0; rep < 3; ++rep) {
        const TransferMatrix G = random_coupled(rng, m, order);
        const TransferFunction det = determinant(G);
        const TransferMatrix adj = adjugate(G);
        for (double w : {0.0, 0.13, 0.9, 2.1, 3.1}) {
          const std::complex<double> z = std::exp(std::complex<double>(0.0, -w));  // q^-1
          const Eigen::MatrixXcd R = response(G, w);
          const std::complex<double> N = poly_at(det.num(), z), D = poly_at(det.den(), z);
          double hadamard = 1.0;
          for (int j = 0; j < m; ++j) hadamard *= R.col(j).norm();
          const double e_det = std::abs(N - D * R.determinant()) /
                               std::max(abs_sum(det.num()), std::abs(D) * hadamard);
          worst_det = std::max(worst_det, e_det);
          EXPECT_LT(e_det, 1e-12) << "m " << m << " order " << order << " w " << w;
          Eigen::MatrixXcd P(m, m);
          double p_size = 0.0;
          for (int i = 0; i < m; ++i)
            for (int j = 0; j < m; ++j) {
              ASSERT_EQ(adj(i, j).den(), det.den());  // every entry over D
              P(i, j) = poly_at(adj(i, j).num(), z);
              p_size = std::max(p_size, abs_sum(adj(i, j).num()));
            }
          const Eigen::MatrixXcd residual = R * P - N * Eigen::MatrixXcd::Identity(m, m);
          const double r_size = R.cwiseAbs().rowwise().sum().maxCoeff();
          const double e_adj =
              residual.cwiseAbs().maxCoeff() / std::max(abs_sum(det.num()), r_size * p_size);
          worst_adj = std::max(worst_adj, e_adj);
          EXPECT_LT(e_adj, 1e-12) << "m " << m << " order " << order << " w " << w;
        }
      }
  std::printf("N - D det G: %.2e, G P - N I: %.2e (relative to their evaluation)\n", worst_det,
              worst_adj);
}

TEST(MimoDeterminant, CommonDenominatorIsTheProductOfTheDistinctOnes) {
  // Rows over one denominator each (a MIMO ARX fit): D = A_0 A_1, N = det of the numerators.
  const std::vector<double> a0{1.0, -0.5}, a1{1.0, -1.2, 0.5};
  const TransferMatrix G({{TransferFunction({0.0, 1.0}, a0), TransferFunction({0.0, 0.3}, a0)},
                          {TransferFunction({0.0, 0.2}, a1), TransferFunction({0.0, 2.0}, a1)}});
  const TransferFunction det = determinant(G);
  // (q^-1)(2 q^-1) - (0.3 q^-1)(0.2 q^-1) = 1.94 q^-2 over (1 - 0.5 q^-1)(1 - 1.2 q^-1 + 0.5 q^-2).
  ASSERT_EQ(det.num().size(), 3u);
  EXPECT_EQ(det.num()[0], 0.0);
  EXPECT_EQ(det.num()[1], 0.0);
  EXPECT_NEAR(det.num()[2], 1.94, 1e-15);
  const std::vector<double> D{1.0, -1.7, 1.1, -0.25};
  ASSERT_EQ(det.den().size(), D.size());
  for (std::size_t k = 0; k < D.size(); ++k) EXPECT_NEAR(det.den()[k], D[k], 1e-15) << k;
  // One shared denominator a (a state space): D = a^2.
  const TransferMatrix P = nonminimum_phase_pair();
  const TransferFunction detP = determinant(P);
  const std::vector<double> N{0.0, 0.0, 1.0, -1.5}, D2{1.0, -1.6, 0.64};
  ASSERT_EQ(detP.num().size(), N.size());
  for (std::size_t k = 0; k < N.size(); ++k) EXPECT_NEAR(detP.num()[k], N[k], 1e-15) << k;
  ASSERT_EQ(detP.den().size(), D2.size());
  for (std::size_t k = 0; k < D2.size(); ++k) EXPECT_NEAR(detP.den()[k], D2[k], 1e-15) << k;
}

// ---------------------------------------------------------------------------------------------
// The stable inverse.

TEST(MimoStableInverse, BiproperMinimumPhaseGroupIsTheLiftedInverse) {
  // det G(infinity) = det D != 0 and no zero of det G outside the circle: G^+ is causal and is
  // the inverse of the lifted block G, which the test solves by full-pivoting LU.
  std::mt19937_64 rng(1702);
  const Eigen::Index n = 50;
  int minimum_phase = 0;
  double worst = 0.0;
  for (int m : {2, 3})
    for (int order = 1; order <= 3; ++order)
      for (int rep = 0; rep < 4; ++rep) {
        Matrix D = 0.3 * random_vector(rng, m * m).reshaped(m, m);
        D.diagonal().array() += 2.0;
        const TransferMatrix G = with_feedthrough(random_coupled(rng, m, order), D);
        const auto inv_s = make_stable_inverse(G, n, Backend::structured);
        ASSERT_EQ(inv_s->delay(), 0);
        if (inv_s->nonminimum_phase_zeros() != 0) continue;
        ++minimum_phase;
        const auto inv_d = make_stable_inverse(G, n, Backend::dense);
        EXPECT_EQ(inv_d->samples(), m * n);
        EXPECT_EQ(inv_d->backend(), Backend::dense);
        EXPECT_EQ(inv_s->backend(), Backend::structured);
        const Vector e = random_vector(rng, m * n);
        const Vector expected = lifted_by_loops(G, n).fullPivLu().solve(e);
        Vector us, ud;
        inv_s->apply(e, us);
        inv_d->apply(e, ud);
        worst = std::max(
            {worst, testing::relative_error(us, expected), testing::relative_error(ud, expected)});
        ILC_EXPECT_NEAR_REL(us, expected, 1e-9) << "m " << m << " order " << order;
        ILC_EXPECT_NEAR_REL(ud, expected, 1e-9) << "m " << m << " order " << order;
      }
  std::printf("%d minimum-phase biproper groups: G^+ e against LU solve %.2e\n", minimum_phase,
              worst);
  EXPECT_GE(minimum_phase, 8);  // the sweep is not empty
}

TEST(MimoStableInverse, RandomCoupledGroupsInvertOnThePromisedSamples) {
  // Strictly proper, delays 0-2, lightly damped, orders 1-3, 2 and 3 axes (3 x 3 of order 3:
  // det G of degree up to 27 over D of degree up to 27).
  std::mt19937_64 rng(1703);
  const Eigen::Index n = 120;
  int nonminimum_phase = 0, cases = 0;
  std::size_t degree_N = 0, degree_D = 0;
  double worst = 0.0, worst_backends = 0.0;
  for (int m : {2, 3})
    for (int order = 1; order <= 3; ++order)
      for (int rep = 0; rep < 4; ++rep) {
        const TransferMatrix G = random_coupled(rng, m, order);
        const auto inv_s = make_stable_inverse(G, n, Backend::structured);
        const auto inv_d = make_stable_inverse(G, n, Backend::dense);
        const int s = inv_s->delay() + inv_s->nonminimum_phase_zeros();
        ASSERT_LT(s, n / 2);
        const TransferFunction det = determinant(G);
        degree_N = std::max(degree_N, det.num().size() - 1);
        degree_D = std::max(degree_D, det.den().size() - 1);
        nonminimum_phase += inv_s->nonminimum_phase_zeros() > 0;
        ++cases;
        const Vector e = random_vector(rng, m * n);
        Vector us, ud;
        inv_s->apply(e, us);
        inv_d->apply(e, ud);
        const double backends = testing::relative_error(ud, us);
        worst_backends = std::max(worst_backends, backends);
        EXPECT_LT(backends, 1e-9) << "m " << m << " order " << order;
        const double err = promised_error(lifted_by_loops(G, n) * us, e, n, m, s);
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-9) << "m " << m << " order " << order << " d " << inv_s->delay()
                             << " nmp " << inv_s->nonminimum_phase_zeros();
      }
  std::printf(
      "%d groups (%d with a det zero outside the circle; degrees of N, D up to %zu, %zu): "
      "G G^+ e - e on t >= d + m %.2e, dense against structured %.2e\n",
      cases, nonminimum_phase, degree_N, degree_D, worst, worst_backends);
  EXPECT_GE(nonminimum_phase, 2);  // the anti-causal part is exercised
}

TEST(MimoStableInverse, StateSpaceGroupWithItsSharedDenominator) {
  // Every entry over a = det(I - A q^-1): D = a^m and N carries a^(m-1) (det G = c / a), a
  // common factor that stays (stable poles of N^+ that P cancels). Random stable A of 4 states,
  // 2 and 3 axes, a feedthrough on some: G G^+ e = e on the promised samples.
  std::mt19937_64 rng(1707);
  const Eigen::Index n = 120;
  double worst = 0.0;
  for (int m : {2, 3})
    for (int rep = 0; rep < 3; ++rep) {
      const int r = 4;
      Matrix A = random_vector(rng, r * r).reshaped(r, r);
      A *= 0.9 / A.eigenvalues().cwiseAbs().maxCoeff();
      const Matrix B = random_vector(rng, r * m).reshaped(r, m);
      const Matrix C = random_vector(rng, m * r).reshaped(m, r);
      const Matrix D = rep == 0 ? Matrix(Matrix::Identity(m, m)) : Matrix(Matrix::Zero(m, m));
      const TransferMatrix G = TransferMatrix::from_state_space(A, B, C, D);
      EXPECT_EQ(determinant(G).den().size(), static_cast<std::size_t>(m * r + 1));
      for (Backend b : {Backend::dense, Backend::structured}) {
        const auto inv = make_stable_inverse(G, n, b);
        const int s = inv->delay() + inv->nonminimum_phase_zeros();
        ASSERT_LT(s, n / 2);
        const Vector e = random_vector(rng, m * n);
        Vector u;
        inv->apply(e, u);
        const double err = promised_error(lifted_by_loops(G, n) * u, e, n, m, s);
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-9) << "m " << m << " rep " << rep;
      }
    }
  std::printf("state-space groups: G G^+ e - e on t >= d + m %.2e\n", worst);
}

TEST(MimoStableInverse, HandDerivedNonMinimumPhaseDeterminant) {
  const TransferMatrix G = nonminimum_phase_pair();
  const Eigen::Index n = 100;
  std::mt19937_64 rng(1704);
  const Vector e = random_vector(rng, 2 * n);
  for (Backend b : {Backend::dense, Backend::structured}) {
    const auto inv = make_stable_inverse(G, n, b);
    EXPECT_EQ(inv->delay(), 2);
    EXPECT_EQ(inv->nonminimum_phase_zeros(), 1);
    Vector u;
    inv->apply(e, u);
    EXPECT_LT(promised_error(lifted_by_loops(G, n) * u, e, n, 2, 3), 1e-12);
    // Stable: bounded by a few |e| (the causal inverse grows like 1.5^t).
    EXPECT_LT(u.norm(), 50.0 * e.norm());
  }
}

TEST(MimoStableInverse, InverseIlcOnACoupledGroupConvergesAsOneMinusGamma) {
  // On the true plant with Q = I: e_{k+1}(t) = (1 - gamma) e_k(t) for t >= d + m on every
  // channel, so z_6 = 0.4^6 z_0 there.
  std::mt19937_64 rng(1705);
  const Eigen::Index n = 100;
  for (const TransferMatrix& G : {nonminimum_phase_pair(), random_coupled(rng, 3, 3)}) {
    const int m = G.outputs();
    const Vector d = random_vector(rng, m * n);
    for (Backend b : {Backend::dense, Backend::structured}) {
      const auto inv = make_stable_inverse(G, n, b);
      const int s = inv->delay() + inv->nonminimum_phase_zeros();
      const InverseIlc alg(inv, 0.6);
      EXPECT_EQ(alg.samples(), m * n);
      LearningState state = alg.initial_state();
      for (int k = 0; k < 6; ++k) alg.step(state, G.filter(state.u, n) + d);
      const Vector z = G.filter(state.u, n) + d;
      EXPECT_LT(promised_error(z, std::pow(0.4, 6) * d, n, m, s), 1e-8) << m;
    }
  }
}

TEST(MimoStableInverse, DecoupledGroupIsTheSisoInverseIlcPerAxis) {
  // A group with zero off-diagonal entries: on each axis exactly the SISO InverseIlc (with Q),
  // one axis non-minimum-phase, one with a delay of 2.
  std::mt19937_64 rng(1706);
  const Eigen::Index n = 64;
  const std::vector<TransferFunction> axes{
      TransferFunction({0.0, 0.0, 0.2, -0.38, 0.12}, {1.0, -1.6, 0.8}),  // zeros 1.5, 0.4
      random_stable(rng, 3, true, 0.97), TransferFunction({0.0, 0.0, 0.5}, {1.0, -0.9})};
  const TransferMatrix G = TransferMatrix::diagonal(axes);
  const auto Q = zero_phase_filter(butterworth(2, 0.4), n);
  const int m = 3;
  const Vector d = random_vector(rng, m * n);
  for (Backend b : {Backend::dense, Backend::structured}) {
    const auto inv = make_stable_inverse(G, n, b);
    EXPECT_EQ(inv->delay() + inv->nonminimum_phase_zeros(), 3);
    const InverseIlc group(inv, 0.7, channelwise(Q, m));
    LearningState gs = group.initial_state();
    std::vector<InverseIlc> siso;
    std::vector<LearningState> ss;
    for (const TransferFunction& g : axes) {
      siso.emplace_back(make_stable_inverse(g, n, b), 0.7, Q);
      ss.push_back(siso.back().initial_state());
    }
    for (int k = 0; k < 5; ++k) {
      const Vector z = G.filter(gs.u, n) + d;
      group.step(gs, z);
      for (int i = 0; i < m; ++i) {
        const Vector zi = axes[static_cast<std::size_t>(i)].filter(ss[i].u) + d.segment(i * n, n);
        siso[static_cast<std::size_t>(i)].step(ss[static_cast<std::size_t>(i)], zi);
        ILC_EXPECT_NEAR_REL(Vector(gs.u.segment(i * n, n)), ss[static_cast<std::size_t>(i)].u,
                            1e-12)
            << "axis " << i << " trial " << k;
      }
    }
  }
}

TEST(MimoStableInverse, RefusesWhatHasNoStableInverseWithOneLine) {
  const TransferFunction g = TransferFunction({0.0, 0.4, 0.1}, {1.0, -0.7});
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(TransferMatrix({{g, g}, {g, g}}), 10);
            }),
            "inverse: det G of the 2 x 2 model is identically 0, expected a nonsingular model");
  // Singular up to rounding: rows 3 g and g / 3 cancel to noise, which is refused the same way.
  const TransferFunction g3({0.0, 1.2, 0.3}, {1.0, -0.7}),
      g_3({0.0, 0.4 / 3.0, 0.1 / 3.0}, {1.0, -0.7});
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(TransferMatrix({{g, g3}, {g_3, g}}), 10);
            }),
            "inverse: det G of the 2 x 2 model is identically 0, expected a nonsingular model");
  const TransferFunction one = TransferFunction::gain(1.0);
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(
                  TransferMatrix({{one, one}, {one, TransferFunction({2.0, -1.0}, {1.0})}}), 10);
            }),
            "inverse: det G zero 1 (|z| 1) is on the unit circle, expected zeros off |z| = 1 (no "
            "stable inverse exists)");
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(
                  TransferMatrix::diagonal({g, TransferFunction({0.0, 1.0, -1.0}, {1.0})}), 10);
            }),
            "inverse: G_11 zero 1 (|z| 1) is on the unit circle, expected zeros off |z| = 1 (no "
            "stable inverse exists)");
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(TransferMatrix::diagonal({g, TransferFunction::gain(0.0)}), 10);
            }),
            "inverse: det G of the 2 x 2 model is identically 0, expected a nonsingular model");
  EXPECT_EQ(error_message([] { make_stable_inverse(nonminimum_phase_pair(), 3); }),
            "inverse: det G delay 2 + non-minimum-phase zeros 1 must be less than the samples 3");
  EXPECT_EQ(error_message([&] {
              make_stable_inverse(TransferMatrix({{g, g}}), 10);
            }),
            "model is 1 x 2, expected a square transfer matrix (one output per input)");
  EXPECT_EQ(error_message([&] {
              determinant(TransferMatrix({{g, g}}));
            }),
            "model is 1 x 2, expected a square transfer matrix (one output per input)");
  EXPECT_EQ(error_message([] { make_stable_inverse(nonminimum_phase_pair(), 1); }),
            "samples n 1 must be at least 2");
  // The operator checks the stacked length.
  const auto inv = make_stable_inverse(nonminimum_phase_pair(), 10);
  Vector out;
  EXPECT_EQ(error_message([&] { inv->apply(Vector::Zero(10), out); }),
            "apply_inverse: x has 10 samples, expected 20");
}

}  // namespace
}  // namespace ilc
