// The structured (O(n)) MIMO LQ backend against dense block computations built here, in the
// test, from TransferMatrix::lifted and zero_phase_matrix (lifted.hpp) with Eigen's LLT:
//   G_l = G.lifted(n),  W = blockdiag(H_j H_j^T) (zero_phase_matrix, I without H),
//   M = zeta W G_l^T,   S = I + G_l M,
// and against the SISO structured backend (make_structured_lq) per axis for a decoupled group.
// The figures of docs/mimo-structured.md are printed on lines starting "[ mimo-struct ]".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "ilc/lifted.hpp"
#include "ilc/mimo_lq.hpp"
#include "testing.hpp"

namespace ilc {
namespace {

using testing::error_message;
using testing::random_stable;
using testing::random_vector;
using testing::relative_error;

/// A stable denominator of the given order with one lightly damped pair at radius r when
/// order >= 2 (else a real pole at r), the rest random.
std::vector<double> denominator(std::mt19937_64& rng, int order, double r) {
  std::uniform_real_distribution<double> th(0.05, 3.0);
  std::vector<double> den{1.0};
  if (order >= 2) {
    const double t = th(rng);
    den = {1.0, -2.0 * r * std::cos(t), r * r};
  } else {
    den = {1.0, -r};
  }
  if (order > static_cast<int>(den.size()) - 1) {
    const TransferFunction rest =
        random_stable(rng, order - static_cast<int>(den.size()) + 1, true, 0.95);
    std::vector<double> d(den.size() + rest.den().size() - 1, 0.0);
    for (std::size_t i = 0; i < den.size(); ++i)
      for (std::size_t j = 0; j < rest.den().size(); ++j) d[i + j] += den[i] * rest.den()[j];
    den = d;
  }
  return den;
}

/// Numerator of degree `order` behind `delay` zeros, b_delay possibly 0 (strictly proper).
std::vector<double> numerator(std::mt19937_64& rng, int order, int delay, double scale) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> num(static_cast<std::size_t>(delay), 0.0);
  for (int k = 0; k <= order; ++k) num.push_back(scale * U(rng));
  return num;
}

/// A random coupled m x m model. shared: each row over one denominator (a MIMO ARX model);
/// otherwise every entry has its own. Orders 1-3, delays 0-2, radius up to max_radius.
TransferMatrix random_coupled(std::mt19937_64& rng, int m, bool shared, double max_radius) {
  std::uniform_int_distribution<int> order(1, 3), delay(0, 2);
  std::uniform_real_distribution<double> radius(0.5, max_radius);
  std::vector<std::vector<TransferFunction>> rows;
  for (int i = 0; i < m; ++i) {
    const std::vector<double> row_den = denominator(rng, order(rng), radius(rng));
    std::vector<TransferFunction> row;
    for (int j = 0; j < m; ++j) {
      const std::vector<double> den = shared ? row_den : denominator(rng, order(rng), radius(rng));
      const int nb = std::min<int>(static_cast<int>(den.size()) - 1, 2);
      row.emplace_back(numerator(rng, nb, delay(rng), i == j ? 0.3 : 0.1), den);
    }
    rows.push_back(std::move(row));
  }
  return TransferMatrix(std::move(rows));
}

/// The dense block reference of the design.
struct Dense {
  Matrix G, W, M, S;
  Eigen::LLT<Matrix> llt;
  Dense(const TransferMatrix& Gm, const MimoLqWeights& w, Eigen::Index n) {
    const int m = Gm.inputs();
    G = Gm.lifted(n);
    W = Matrix::Identity(m * n, m * n);
    M.resize(m * n, m * n);
    for (int j = 0; j < m; ++j) {  // W is block diagonal: M's block row j is zeta W_j G_:j^T
      if (const TransferFunction* H = w.filter(j)) {
        W.block(j * n, j * n, n, n) = zero_phase_matrix(*H, n);
        M.middleRows(j * n, n).noalias() =
            w.zeta * W.block(j * n, j * n, n, n) * G.middleCols(j * n, n).transpose();
      } else {
        M.middleRows(j * n, n) = w.zeta * G.middleCols(j * n, n).transpose();
      }
    }
    S = Matrix::Identity(m * n, m * n) + G * M;
    llt.compute(S);
  }
};

struct Worst {
  double ops = 0, solve = 0;
};

/// Every operation of the structured design against the dense reference; returns the errors.
Worst compare(const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n,
              std::mt19937_64& rng) {
  const int m = G.inputs();
  const MimoLqOperatorPtr lq = make_structured_mimo_lq(G, w, n);
  EXPECT_EQ(lq->channels(), m);
  EXPECT_EQ(lq->trial_samples(), n);
  EXPECT_EQ(lq->samples(), m * n);
  EXPECT_EQ(lq->backend(), Backend::structured);
  const Dense d(G, w, n);
  EXPECT_EQ(d.llt.info(), Eigen::Success);
  const Vector x = random_vector(rng, m * n);
  Worst worst;
  const auto ops = [&](const Vector& a, const Vector& b) {
    const double e = relative_error(a, b);
    worst.ops = std::max(worst.ops, e);
    EXPECT_LE(e, 1e-12);
  };
  ops(lq->apply_G(x), d.G * x);
  ops(lq->control(x), -(d.M * x));
  const Vector Gx = d.G * x;
  Vector energies;
  lq->model_error_energies(x, energies);
  Vector expected(m);
  for (int i = 0; i < m; ++i)
    expected[i] = w.delta_g * w.delta_g * Gx.segment(i * n, n).squaredNorm();
  ops(energies, expected);
  const double total = lq->model_error_energy(x);
  EXPECT_NEAR(total, expected.sum(), 1e-12 * std::max(expected.sum(), 1e-300));
  const Vector y = lq->solve_S(x);
  const double e = relative_error(y, d.llt.solve(x));
  worst.solve = std::max(worst.solve, e);
  EXPECT_LE(e, 1e-9) << "m " << m << " n " << n << " zeta " << w.zeta;
  return worst;
}

MimoLqWeights random_weights(std::mt19937_64& rng, int m, int kind) {
  std::uniform_real_distribution<double> cutoff(0.1, 0.8), logz(-1.0, 3.0), delta(0.0, 1.0);
  MimoLqWeights w;
  w.zeta = std::pow(10.0, logz(rng));
  w.delta_g = delta(rng);
  if (kind == 1) w.H = {butterworth(2, cutoff(rng))};
  if (kind == 2)
    for (int j = 0; j < m; ++j) w.H.push_back(butterworth(1 + j % 2, cutoff(rng)));
  return w;
}

TEST(MimoStructured, RandomCoupledModelsAgreeWithTheDenseBlockComputation) {
  std::mt19937_64 rng(1501);
  Worst worst;
  int cases = 0;
  for (Eigen::Index n : {50, 300}) {
    for (int m : {2, 3}) {
      for (int c = 0; c < (n * m > 600 ? 4 : 6); ++c) {
        const bool shared = c % 2 == 0;
        const TransferMatrix G = random_coupled(rng, m, shared, c < 3 ? 0.99 : 0.9);
        const MimoLqWeights w = random_weights(rng, m, c % 3);
        const Worst e = compare(G, w, n, rng);
        worst.ops = std::max(worst.ops, e.ops);
        worst.solve = std::max(worst.solve, e.solve);
        ++cases;
      }
    }
  }
  std::printf("[ mimo-struct ] random coupled, n 50/300, %d designs: ops %.2g, solve_S %.2g\n",
              cases, worst.ops, worst.solve);
}

// The paper's weights (zeta = 1e3, H the Butterworth of paper.hpp, delta_g = 0.5) on a 2-axis
// coupled version of the paper model: motor models (19) on the diagonal, coupling 0.03 q^-1 and
// 0.05 q^-2 over the same denominators (so each row shares its denominator).
TransferMatrix paper_coupled() {
  const TransferFunction g1 = paper::motor_model(1), g3 = paper::motor_model(3);
  return TransferMatrix({{g1, TransferFunction({0.0, 0.03}, g1.den())},
                         {TransferFunction({0.0, 0.0, 0.05}, g3.den()), g3}});
}

MimoLqWeights paper_weights() {
  MimoLqWeights w;
  w.zeta = paper::zeta;
  w.H = {paper::weight_filter()};
  w.delta_g = paper::delta_g;
  return w;
}

TEST(MimoStructured, PaperWeightsOnACoupledPaperModel) {
  std::mt19937_64 rng(1503);
  Worst worst;
  for (Eigen::Index n : {50, 300}) {
    const Worst e = compare(paper_coupled(), paper_weights(), n, rng);
    worst.ops = std::max(worst.ops, e.ops);
    worst.solve = std::max(worst.solve, e.solve);
  }
  std::printf("[ mimo-struct ] paper weights, coupled 2-axis, n 50/300: ops %.2g, solve_S %.2g\n",
              worst.ops, worst.solve);
}

/// The dense lifted matrices without S (for n = 2000, where the LLT of the (m n) x (m n) block S
/// would take minutes on the shared machine): G_l, H_j lifted, and products with them.
struct DenseProducts {
  Eigen::Index n;
  double zeta;
  Matrix G;
  std::vector<Matrix> H;  // empty: H_j = I
  DenseProducts(const TransferMatrix& Gm, const MimoLqWeights& w, Eigen::Index n_)
      : n(n_), zeta(w.zeta), G(Gm.lifted(n_)) {
    for (int j = 0; j < Gm.inputs(); ++j) {
      const TransferFunction* Hj = w.filter(j);
      H.push_back(Hj ? Hj->lifted(n) : Matrix());
    }
  }
  /// W x = blockdiag(H_j H_j^T) x.
  Vector W(const Vector& x) const {
    Vector y = x;
    for (std::size_t j = 0; j < H.size(); ++j) {
      if (H[j].size() == 0) continue;
      const Eigen::Index o = static_cast<Eigen::Index>(j) * n;
      const Vector t = H[j].transpose() * x.segment(o, n);
      y.segment(o, n) = H[j] * t;
    }
    return y;
  }
  Vector M(const Vector& z) const { return zeta * W(G.transpose() * z); }
  Vector S(const Vector& x) const { return x + G * M(x); }
};

// n = 2000: the operations against dense lifted products, and the solve by a manufactured
// solution (v = S x by dense products, solve, compare with x) and by its residual |S y - v|.
TEST(MimoStructured, LongerHorizonAgreesWithDenseLiftedProducts) {
  std::mt19937_64 rng(1502);
  const Eigen::Index n = 2000;
  double worst_ops = 0, worst_solve = 0, worst_residual = 0;
  std::vector<std::pair<TransferMatrix, MimoLqWeights>> designs;
  designs.emplace_back(paper_coupled(), paper_weights());
  for (int c = 0; c < 2; ++c)  // 2 axes: the lifted 3-axis G alone would be 288 MB here
    designs.emplace_back(random_coupled(rng, 2, c == 0, 0.99), random_weights(rng, 2, 1 + c));
  for (const auto& design : designs) {
    const TransferMatrix& G = design.first;
    const MimoLqWeights& w = design.second;
    const int m = G.inputs();
    const DenseProducts d(G, w, n);
    const MimoLqOperatorPtr lq = make_structured_mimo_lq(G, w, n);
    const Vector x = random_vector(rng, m * n);
    const Vector Gx = d.G * x;
    for (const auto& pair : {std::pair<Vector, Vector>{lq->apply_G(x), Gx},
                             std::pair<Vector, Vector>{lq->control(x), -d.M(x)}}) {
      const double e = relative_error(pair.first, pair.second);
      worst_ops = std::max(worst_ops, e);
      EXPECT_LE(e, 1e-12);
    }
    Vector energies;
    lq->model_error_energies(x, energies);
    for (int i = 0; i < m; ++i) {
      const double ref = w.delta_g * w.delta_g * Gx.segment(i * n, n).squaredNorm();
      EXPECT_NEAR(energies[i], ref, 1e-12 * ref);
    }
    const Vector v = d.S(x);
    const Vector y = lq->solve_S(v);
    const double e = relative_error(y, x);
    const double residual = relative_error(d.S(y), v);
    worst_solve = std::max(worst_solve, e);
    worst_residual = std::max(worst_residual, residual);
    EXPECT_LE(e, 1e-9) << "m " << m << " zeta " << w.zeta;
    EXPECT_LE(residual, 1e-13) << "m " << m << " zeta " << w.zeta;
  }
  std::printf(
      "[ mimo-struct ] n 2000, %zu designs (paper coupled + 2 random, 2 axes): ops %.2g, "
      "manufactured "
      "solve_S %.2g, residual %.2g\n",
      designs.size(), worst_ops, worst_solve, worst_residual);
}

// Rows of one order R (a MIMO ARX model with one H): the solve runs the fixed-size kernel
// (UniformPasses), which must agree with dense as the general one does; 2 and 3 axes.
TEST(MimoStructured, RowsOfOneOrderAgreeWithDense) {
  std::mt19937_64 rng(1508);
  for (int m : {2, 3}) {
    for (int order : {1, 3}) {
      std::vector<std::vector<TransferFunction>> rows;
      for (int i = 0; i < m; ++i) {
        const std::vector<double> den = denominator(rng, order, 0.97);
        std::vector<TransferFunction> row;
        for (int j = 0; j < m; ++j)
          row.emplace_back(numerator(rng, order - 1, 1 + (i + j) % 2, i == j ? 0.3 : 0.05), den);
        rows.push_back(std::move(row));
      }
      MimoLqWeights w;
      w.zeta = 1e3;
      w.H = {paper::weight_filter()};
      w.delta_g = 0.5;
      const Worst e = compare(TransferMatrix(std::move(rows)), w, 300, rng);
      std::printf("[ mimo-struct ] rows of one order %d, %d axes, n 300: ops %.2g, solve_S %.2g\n",
                  order, m, e.ops, e.solve);
    }
  }
}

// A decoupled group is, axis by axis, the SISO structured backend.
TEST(MimoStructured, DecoupledGroupEqualsTheSisoBackendPerAxis) {
  std::mt19937_64 rng(1504);
  double worst = 0.0;
  for (Eigen::Index n : {50, 300, 2000, 40000}) {
    const int m = 3;
    std::vector<TransferFunction> diag;
    for (int i = 0; i < m; ++i) diag.push_back(random_stable(rng, 1 + i, i != 1, 0.99));
    const TransferMatrix G = TransferMatrix::diagonal(diag);
    ASSERT_TRUE(G.decoupled());
    MimoLqWeights w;
    w.zeta = 1e3;
    w.delta_g = 0.4;
    w.H = {butterworth(2, 0.2), butterworth(1, 0.5), butterworth(3, 0.3)};
    const MimoLqOperatorPtr lq = make_structured_mimo_lq(G, w, n);
    const Vector x = random_vector(rng, m * n);
    const Vector y_solve = lq->solve_S(x), y_control = lq->control(x), y_g = lq->apply_G(x);
    Vector energies;
    lq->model_error_energies(x, energies);
    for (int i = 0; i < m; ++i) {
      LqWeights wi;
      wi.zeta = w.zeta;
      wi.delta_g = w.delta_g;
      wi.H = w.H[static_cast<std::size_t>(i)];
      const LqOperatorPtr siso = make_structured_lq(diag[static_cast<std::size_t>(i)], wi, n);
      const Vector xi = x.segment(i * n, n);
      for (const auto& [mimo, ref] :
           {std::pair<Vector, Vector>{y_solve.segment(i * n, n), siso->solve_S(xi)},
            std::pair<Vector, Vector>{y_control.segment(i * n, n), siso->control(xi)},
            std::pair<Vector, Vector>{y_g.segment(i * n, n), siso->apply_G(xi)}}) {
        const double e = relative_error(mimo, ref);
        worst = std::max(worst, e);
        EXPECT_LE(e, 1e-12) << "axis " << i << " n " << n;
      }
      const double ref_energy = siso->model_error_energy(xi);
      EXPECT_NEAR(energies[i], ref_energy, 1e-12 * ref_energy);
    }
  }
  std::printf("[ mimo-struct ] decoupled vs SISO structured per axis: %.2g\n", worst);
}

// Long horizon (beyond the block-parallel chunk and far beyond the stationary point): the solve
// recovers a manufactured solution, S x formed by the entries' filters (TransferMatrix::filter,
// filter_adjoint and the H filters), not by the Kalman factorisation.
TEST(MimoStructured, LongHorizonRecoversAManufacturedSolution) {
  std::mt19937_64 rng(1505);
  const Eigen::Index n = 100000;
  const TransferMatrix G = paper_coupled();
  const MimoLqWeights w = paper_weights();
  const MimoLqOperatorPtr lq = make_structured_mimo_lq(G, w, n);
  const Vector x = random_vector(rng, 2 * n);
  Vector v = G.filter_adjoint(x, n);
  const TransferFunction& H = w.H.front();
  for (int j = 0; j < 2; ++j) {
    v.segment(j * n, n) = H.filter(H.filter_adjoint(Vector(v.segment(j * n, n))));
  }
  v = x + w.zeta * G.filter(v, n);
  const double e = relative_error(lq->solve_S(v), x);
  std::printf("[ mimo-struct ] manufactured solution, paper coupled, n 1e5: %.2g\n", e);
  EXPECT_LE(e, 1e-9);
}

// KalmanIlc (scalar kappa, adaptive rule) on the structured operator against the same formulas
// with the dense matrices: kappa_k = p_k / (p_k + r_n), z_hat_{k+1} = z_hat_k + S^-1 kappa_k
// (y_k - z_hat_k), u_{k+1} = -M z_hat_{k+1}, r_Delta = delta_g^2 |G du|^2 / (m n - 1) + r_Delta_d,
// p_{k+1} = p_k r_n / (p_k + r_n) + r_Delta. The measured y_k comes from a perturbed plant.
TEST(MimoStructured, KalmanIlcRunsOnTheStructuredOperatorAsOnDenseFormulas) {
  std::mt19937_64 rng(1506);
  for (int m : {2, 3}) {
    const Eigen::Index n = 200;
    const TransferMatrix G = m == 2 ? paper_coupled() : random_coupled(rng, 3, true, 0.95);
    const MimoLqWeights w = m == 2 ? paper_weights() : random_weights(rng, 3, 2);
    const Dense d(G, w, n);
    const Matrix plant = 1.1 * d.G;
    const Vector r = random_vector(rng, m * n);
    const KalmanOptions o = paper::kalman_options(GainRule::adaptive);
    const KalmanIlc ilc(make_structured_mimo_lq(G, w, n), o);
    LearningState s = ilc.initial_state();
    Vector z_hat = Vector::Zero(m * n), u = Vector::Zero(m * n);
    double p = o.p0;
    double worst_u = 0.0, worst_p = 0.0;
    for (int k = 0; k < 6; ++k) {
      const Vector y = r + plant * u;  // the same measurement for both (u agrees to rounding)
      const TrialReport report = ilc.step(s, y);
      const double kappa = p / (p + o.r_n);
      ASSERT_TRUE(report.kappa.has_value());
      EXPECT_NEAR(*report.kappa, kappa, 1e-12);
      z_hat = z_hat + d.llt.solve(kappa * (y - z_hat));
      const Vector u_next = -(d.M * z_hat);
      const double r_delta = w.delta_g * w.delta_g * (d.G * (u_next - u)).squaredNorm() /
                                 static_cast<double>(m * n - 1) +
                             o.r_delta_d;
      p = p * o.r_n / (p + o.r_n) + r_delta;
      u = u_next;
      worst_u = std::max(worst_u, relative_error(s.u, u));
      worst_p = std::max(worst_p, std::abs(s.p - p) / p);
      ILC_EXPECT_NEAR_REL(s.u, u, 1e-9);
      ILC_EXPECT_NEAR_REL(s.z_hat, z_hat, 1e-9);
      EXPECT_NEAR(s.p, p, 1e-9 * p);
    }
    std::printf("[ mimo-struct ] KalmanIlc %d axes, 6 trials: u %.2g, p %.2g\n", m, worst_u,
                worst_p);
  }
}

TEST(MimoStructured, BadArgumentsAreNamed) {
  const TransferFunction g = paper::motor_model(1);
  const TransferMatrix rect({{g, g, g}, {g, g, g}});
  EXPECT_EQ(error_message([&] { make_structured_mimo_lq(rect, MimoLqWeights{}, 10); }),
            "model is 2 x 3, expected a square transfer matrix (one output per input)");
  const TransferMatrix sq = paper_coupled();
  EXPECT_EQ(error_message([&] { make_structured_mimo_lq(sq, MimoLqWeights{}, 1); }),
            "samples n 1 must be at least 2");
  MimoLqWeights w;
  w.H = {g, g, g};
  EXPECT_NE(error_message([&] {
              make_structured_mimo_lq(sq, w, 10);
            }).find("H has 3 filters, expected 0, 1 or 2 (one per input)"),
            std::string::npos);
  const MimoLqOperatorPtr lq = make_structured_mimo_lq(sq, MimoLqWeights{}, 10);
  Vector out;
  EXPECT_NE(error_message([&] { lq->model_error_energies(Vector::Zero(19), out); }),
            "no exception");
  EXPECT_NE(error_message([&] { lq->solve_S(Vector::Zero(10)); }), "no exception");
}

// Static entries (no state) and an all-zero row: the realisation has rows without states.
TEST(MimoStructured, StaticAndZeroRowsAgreeWithDense) {
  std::mt19937_64 rng(1507);
  const TransferFunction g = paper::motor_model(1);
  const TransferFunction zero = TransferFunction::gain(0.0);
  const TransferMatrix G1({{TransferFunction::gain(0.7), TransferFunction::gain(0.2)},
                           {TransferFunction::gain(-0.1), TransferFunction::gain(0.5)}});
  const TransferMatrix G2({{g, TransferFunction::gain(0.2)}, {zero, zero}});
  for (const TransferMatrix* G : {&G1, &G2}) {
    for (int kind : {0, 1}) {
      MimoLqWeights w = random_weights(rng, 2, kind);
      compare(*G, w, 60, rng);
    }
  }
}

}  // namespace
}  // namespace ilc
