// The group trial-to-trial analysis: a decoupled group against the SISO analysis of each axis,
// the lifted maps against the algorithms' updates run column by column on dense matrices built
// by loops, the frequency analysis against the lifted one on long trials, and a decentralised
// design whose every axis passes the SISO check on a coupled plant that the group check fails.
#include <cmath>

#include "ilc/mimo_analysis.hpp"
#include "mimo_testing.hpp"

namespace ilc {
namespace {

using testing::lifted_by_loops;

using testing::error_message;
using testing::impulse_response;
using testing::random_stable;
using testing::toeplitz_by_loops;

TransferFunction tf(std::vector<double> num, std::vector<double> den) {
  return TransferFunction(std::move(num), std::move(den));
}

Matrix zero_phase_by_loops(const std::vector<TransferFunction>& H, int m, Eigen::Index n) {
  Matrix W = Matrix::Identity(m * n, m * n);
  for (int j = 0; j < m; ++j) {
    if (H.empty()) continue;
    const TransferFunction& h = H.size() == 1 ? H[0] : H[j];
    const Matrix L = toeplitz_by_loops(impulse_response(h.num(), h.den(), n));
    W.block(j * n, j * n, n, n) = L * L.transpose();
  }
  return W;
}

TransferMatrix random_coupled(std::mt19937_64& rng, int m, double coupling) {
  std::vector<std::vector<TransferFunction>> e(m);
  std::uniform_int_distribution<int> order(1, 2);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      TransferFunction g = random_stable(rng, order(rng), true, 0.9);
      if (i != j) {
        std::vector<double> num = g.num();
        for (double& b : num) b *= coupling;
        if (j > i) num.insert(num.begin(), 0.0);  // an extra delay above the diagonal
        g = TransferFunction(num, g.den());
      }
      e[i].push_back(g);
    }
  return TransferMatrix(e);
}

// ---------------------------------------------------------------------------------------------

struct Siso {
  double rho = -1.0, norm = -1.0;
};

void take_max(Siso& s, const MapReport& r) {
  s.rho = std::max(s.rho, r.rho);
  s.norm = std::max(s.norm, r.norm);
}

TEST(MimoAnalysis, DecoupledGroupIsTheLargestOverTheAxes) {
  std::mt19937_64 rng(21);
  const Eigen::Index n = 40;
  for (int m : {2, 3}) {
    std::vector<TransferFunction> g, p;
    for (int i = 0; i < m; ++i) {
      g.push_back(random_stable(rng, 2, true, 0.8));
      // The true plant: the model with 20 % more gain and an extra pole.
      std::vector<double> num = g.back().num();
      for (double& b : num) b *= 1.2;
      p.push_back(TransferFunction(num, g.back().den()).series(tf({0.7}, {1.0, -0.3})));
    }
    const TransferMatrix G = TransferMatrix::diagonal(g), P = TransferMatrix::diagonal(p);
    const TransferFunction H = tf({0.4}, {1.0, -0.6});
    struct Case {
      MimoTrialMap group;
      std::vector<TrialMap> axes;
    };
    std::vector<Case> cases;
    {
      Case c{MimoKalmanMap{G, MimoLqWeights{3.0, {H}, 0.0}, 0.2, 0.9, false}, {}};
      for (int i = 0; i < m; ++i) c.axes.push_back(KalmanMap{g[i], 3.0, H, 0.2, 0.9});
      cases.push_back(c);
    }
    for (double rho : {0.0, 0.5}) {
      Case c{MimoNormOptimalMap{G, 2.0, rho, 1.0, {H}}, {}};
      for (int i = 0; i < m; ++i) c.axes.push_back(NormOptimalMap{g[i], 2.0, rho, 1.0, H});
      cases.push_back(c);
    }
    for (bool q : {false, true}) {
      const std::vector<TransferFunction> Hq = q ? std::vector{H} : std::vector<TransferFunction>{};
      Case c{MimoGradientMap{G, 0.5, Hq}, {}};
      for (int i = 0; i < m; ++i)
        c.axes.push_back(
            GradientMap{g[i], 0.5, q ? std::optional<TransferFunction>(H) : std::nullopt});
      cases.push_back(c);
    }
    for (const Case& c : cases) {
      Siso lifted, frequency;
      for (int i = 0; i < m; ++i) {
        take_max(lifted, analyse_lifted(c.axes[i], p[i], n));
        take_max(frequency, analyse_frequency(c.axes[i], p[i]));
      }
      const MimoMapReport l = analyse_mimo_lifted(c.group, P, n);
      const MimoMapReport f = analyse_mimo_frequency(c.group, P);
      const MapReport one = analyse_lifted(c.axes[0], p[0], n);
      const std::string what = "m " + std::to_string(m) + " map " + std::to_string(c.group.index());
      EXPECT_EQ(l.map, one.map) << what;
      EXPECT_NEAR(l.rho, lifted.rho, 1e-12) << what;
      EXPECT_NEAR(l.norm, lifted.norm, 1e-12) << what;
      EXPECT_NEAR(f.rho, frequency.rho, 1e-12) << what;
      EXPECT_NEAR(f.norm, frequency.norm, 1e-12) << what;
    }
  }
}

TEST(MimoAnalysis, OneAxisResponseIsTheSisoResponse) {
  std::mt19937_64 rng(4);
  const TransferFunction g = random_stable(rng, 2, true), p = random_stable(rng, 3, true);
  const TransferFunction H = tf({0.5, 0.2}, {1.0, -0.5});
  const TransferMatrix G({{g}}), P({{p}});
  for (double w : {0.0, 0.3, 1.7, std::numbers::pi}) {
    EXPECT_NEAR(std::abs(mimo_trial_map_response(MimoKalmanMap{G, {2.0, {H}, 0.0}, 0.0, 1.0, false},
                                                 P, w, Vector::Constant(1, 0.7))(0, 0) -
                         trial_map_response(KalmanMap{g, 2.0, H}, p, w, 0.7)),
                0.0, 1e-14);
    EXPECT_NEAR(
        std::abs(mimo_trial_map_response(MimoNormOptimalMap{G, 1.5, 0.3, 0.8, {H}}, P, w)(0, 0) -
                 trial_map_response(NormOptimalMap{g, 1.5, 0.3, 0.8, H}, p, w)),
        0.0, 1e-14);
    EXPECT_NEAR(std::abs(mimo_trial_map_response(MimoGradientMap{G, 0.4, {H}}, P, w)(0, 0) -
                         trial_map_response(GradientMap{g, 0.4, H}, p, w)),
                0.0, 1e-14);
  }
}

// ---------------------------------------------------------------------------------------------
// The lifted maps against the algorithms' updates, run on unit vectors with dense matrices.

TEST(MimoAnalysis, LiftedMapsAreTheUpdatesColumnByColumn) {
  std::mt19937_64 rng(8);
  const Eigen::Index n = 24;
  for (int m : {2, 3}) {
    const TransferMatrix G = random_coupled(rng, m, 0.5), P = random_coupled(rng, m, 0.6);
    const Matrix Gl = lifted_by_loops(G, n), Pl = lifted_by_loops(P, n);
    const Matrix I = Matrix::Identity(m * n, m * n);
    const std::vector<TransferFunction> H{tf({0.6}, {1.0, -0.4})};
    // Kalman: z_hat = e_j, u = -M z_hat, y = P u (d = 0),
    //   d_hat' = d_hat + K (y - z_hat), z_hat' = S^-1 d_hat' with d_hat = S z_hat.
    const double zeta = 2.5;
    const Matrix M = zeta * zero_phase_by_loops(H, m, n) * Gl.transpose();
    const Matrix S = I + Gl * M;
    Vector kappa(m);
    for (int i = 0; i < m; ++i) kappa[i] = 0.3 + 0.2 * i;
    for (const Vector& K : {Vector(Vector::Constant(1, 0.6)), kappa}) {
      Matrix expected(m * n, m * n);
      for (Eigen::Index j = 0; j < m * n; ++j) {
        const Vector z_hat = I.col(j);
        const Vector u = -M * z_hat, y = Pl * u;
        Vector innovation = y - z_hat;
        for (int i = 0; i < m; ++i) innovation.segment(i * n, n) *= K.size() == 1 ? K[0] : K[i];
        const Vector d_hat = S * z_hat + innovation;
        expected.col(j) = S.fullPivLu().solve(d_hat);
      }
      const MimoKalmanMap map{G, {zeta, H, 0.1}, 0.0, 1.0, K.size() > 1};
      ILC_EXPECT_NEAR_REL(lifted_mimo_trial_map(map, P, n, K), expected, 1e-10);
    }
    // Norm-optimal: u' = (1 - r) u - M S^-1 (z - r G u) with u = e_j, z = P e_j.
    for (double rho : {0.0, 0.4}) {
      const double c = rho + 0.7, r = rho / c;
      const Matrix Mn = (1.5 / c) * zero_phase_by_loops(H, m, n) * Gl.transpose();
      const Matrix Sn = I + Gl * Mn;
      Matrix expected(m * n, m * n), error(m * n, m * n);
      for (Eigen::Index j = 0; j < m * n; ++j) {
        const Vector u = I.col(j), z = Pl * u;
        expected.col(j) = (1.0 - r) * u - Mn * Sn.fullPivLu().solve(z - r * Gl * u);
        // The error map: u_k = 0, z_k = e_j, E e_j = e_j + P u_{k+1}.
        error.col(j) = I.col(j) + Pl * (-Mn * Sn.fullPivLu().solve(I.col(j)));
      }
      const MimoNormOptimalMap map{G, 1.5, rho, 0.7, H};
      ILC_EXPECT_NEAR_REL(lifted_mimo_trial_map(map, P, n), expected, 1e-10);
      if (rho == 0.0) {
        // P's delays: every entry strictly proper, so output i is reached from t = 1.
        std::vector<Eigen::Index> idx;
        for (int i = 0; i < m; ++i)
          for (Eigen::Index t = 1; t < n; ++t) idx.push_back(i * n + t);
        ILC_EXPECT_NEAR_REL(lifted_mimo_error_map(map, P, n), Matrix(error(idx, idx)), 1e-10);
      }
    }
    // Gradient: u' = Q (u + beta G^T e), e = -P u.
    const Matrix Q = zero_phase_by_loops(H, m, n);
    Matrix expected(m * n, m * n);
    for (Eigen::Index j = 0; j < m * n; ++j) {
      const Vector u = I.col(j);
      expected.col(j) = Q * (u + 0.3 * Gl.transpose() * (-Pl * u));
    }
    ILC_EXPECT_NEAR_REL(lifted_mimo_trial_map(MimoGradientMap{G, 0.3, H}, P, n), expected, 1e-10);
    // And the library's own GradientIlc on the group's ModelOperator (no Q).
    GradientIlc alg(make_model_operator(G, n), GradientOptions{StepRule::fixed, 0.3});
    Matrix by_step(m * n, m * n);
    StepWorkspace ws;
    LearningState s = alg.initial_state();
    for (Eigen::Index j = 0; j < m * n; ++j) {
      s.u = I.col(j);
      s.iteration = 0;
      alg.step(s, P.filter(I.col(j), n), nullptr, ws);
      by_step.col(j) = s.u;
    }
    ILC_EXPECT_NEAR_REL(lifted_mimo_trial_map(MimoGradientMap{G, 0.3, {}}, P, n), by_step, 1e-10);
  }
}

TEST(MimoAnalysis, ErrorMapLeavesOutTheSamplesNoInputReaches) {
  // Output 0 is reached from t = 1 (P_00 = q^-1 ..), output 1 only from t = 2.
  const TransferMatrix P({{tf({0.0, 1.0}, {1.0, -0.5}), tf({0.0, 0.0, 0.3}, {1.0})},
                          {tf({0.0, 0.0, 0.2}, {1.0, -0.2}), tf({0.0, 0.0, 0.0, 1.0}, {1.0})}});
  const Eigen::Index n = 10;
  const MimoGradientMap map{P, 0.2, {}};
  const Matrix E = lifted_mimo_error_map(map, P, n);
  EXPECT_EQ(E.rows(), (n - 1) + (n - 2));
  // The full E is the identity on the left-out rows: its eigenvalues are 1 and E's.
  const Matrix Pl = lifted_by_loops(P, n);
  Matrix full = -0.2 * Pl * Pl.transpose();
  full.diagonal().array() += 1.0;
  for (Eigen::Index r : {Eigen::Index{0}, n, n + 1}) {
    EXPECT_EQ(full.row(r).norm(), 1.0);
    EXPECT_EQ(full(r, r), 1.0);
  }
  const MimoMapReport rep = analyse_mimo_lifted(map, P, n);
  EXPECT_EQ(rep.map, MapKind::error);
  EXPECT_EQ(rep.error_from, 2);
  Eigen::EigenSolver<Matrix> es(E, false);
  EXPECT_NEAR(rep.rho, es.eigenvalues().cwiseAbs().maxCoeff(), 1e-13);
}

// ---------------------------------------------------------------------------------------------

TEST(MimoAnalysis, LiftedApproachesFrequencyOnLongTrials) {
  // A coupled, stable, non-symmetric example: gradient learning with a 10 % model error, whose
  // error map E = I - beta P G^T is close to normal; its lifted rho and norm approach the
  // frequency values from below as n grows.
  const TransferMatrix G({{tf({0.0, 0.5}, {1.0, -0.5}), tf({0.0, 0.2}, {1.0, -0.3})},
                          {tf({0.0, 0.1}, {1.0, -0.4}), tf({0.0, 0.4}, {1.0, -0.6})}});
  const TransferMatrix P({{tf({0.0, 0.55}, {1.0, -0.5}), tf({0.0, 0.25}, {1.0, -0.3})},
                          {tf({0.0, 0.1}, {1.0, -0.45}), tf({0.0, 0.4}, {1.0, -0.6})}});
  const MimoGradientMap map{G, 0.8, {}};
  const MimoMapReport f = analyse_mimo_frequency(map, P);
  double last_rho = 1e9, last_norm = 1e9;
  for (Eigen::Index n : {25, 50, 100, 200}) {
    const MimoMapReport l = analyse_mimo_lifted(map, P, n);
    const double drho = std::abs(l.rho - f.rho), dnorm = std::abs(l.norm - f.norm);
    EXPECT_LT(drho, last_rho) << "n " << n;
    EXPECT_LT(dnorm, last_norm) << "n " << n;
    last_rho = drho;
    last_norm = dnorm;
  }
  EXPECT_LT(last_rho, 1e-3);
  EXPECT_LT(last_norm, 1e-3);
}

// ---------------------------------------------------------------------------------------------
// The headline: a decentralised design on a coupled plant.

TEST(MimoAnalysis, DecentralisedDesignPassesEveryAxisButFailsTheGroupCheck) {
  // Two axes with the same dynamics on the diagonal, coupled through the off-diagonal entries
  // (static gains 1 on the diagonal, 1.25 and 1 off it: det P(1) = -0.25), as the coupled
  // joints of the robot arm. The decentralised design takes the diagonal as its model.
  const TransferFunction g0 = tf({0.0, 0.2}, {1.0, -0.8}), g1 = tf({0.0, 0.3}, {1.0, -0.7});
  const TransferMatrix P({{g0, tf({0.0, 0.25}, {1.0, -0.8})}, {tf({0.0, 0.3}, {1.0, -0.7}), g1}});
  const TransferMatrix decentralised = TransferMatrix::diagonal({g0, g1});
  const Eigen::Index n = 100;
  const MimoLqWeights weights{10.0, {}, 0.0};
  // Each axis's SISO check, the true plant's diagonal entry as P: T = (1 - kappa) I.
  for (const TransferFunction& g : {g0, g1}) {
    const KalmanMap axis{g, 10.0, std::nullopt, 0.1, 1.0};
    const MapReport l = analyse_lifted(axis, g, n), f = analyse_frequency(axis, g);
    EXPECT_NEAR(l.rho, 0.9, 1e-9);
    EXPECT_NEAR(f.rho, 0.9, 1e-12);
    EXPECT_TRUE(l.converges() && l.monotonic());
  }
  // The group check of the same design on the coupled plant.
  const MimoKalmanMap map{decentralised, weights, 0.1, 1.0, false};
  const MimoMapReport l = analyse_mimo_lifted(map, P, n), f = analyse_mimo_frequency(map, P);
  // At kappa = 1, T = -S^-1 (P - G) M; at w = 0 its eigenvalues are +-sqrt(c01 c10 m0 m1 /
  // (s0 s1)), m_i / s_i = zeta g_i / (1 + zeta g_i^2) with g_i(1) = 1: +-sqrt(1.25) 10 / 11.
  EXPECT_NEAR(f.rho, std::sqrt(1.25) * 10.0 / 11.0, 1e-9);
  EXPECT_NEAR(f.omega_rho, 0.0, 1e-6);
  EXPECT_EQ(f.kappa_rho, 1.0);
  EXPECT_GT(l.rho, 1.0);
  EXPECT_FALSE(l.converges());
  EXPECT_FALSE(f.converges());
  std::printf(
      "decentralised on the coupled plant: lifted rho %.6f norm %.6f, frequency rho "
      "%.6f norm %.6f\n",
      l.rho, l.norm, f.rho, f.norm);
  // A group design with the coupled model converges: T = (1 - kappa) I.
  const MimoKalmanMap coupled{P, weights, 0.1, 1.0, false};
  const MimoMapReport c = analyse_mimo_lifted(coupled, P, n);
  EXPECT_NEAR(c.rho, 0.9, 1e-9);
  EXPECT_NEAR(c.norm, 0.9, 1e-9);
  // Per-output gains: the corner K = diag(1, 1) is the worst.
  const MimoKalmanMap per_output{decentralised, weights, 0.1, 1.0, true};
  const MimoMapReport k = analyse_mimo_lifted(per_output, P, n);
  EXPECT_NEAR(k.rho, l.rho, 1e-9);
  EXPECT_TRUE(k.kappa_rho_per_output == Vector::Ones(2)) << k.kappa_rho_per_output.transpose();
}

TEST(MimoAnalysis, BadInputIsNamed) {
  const TransferFunction g = tf({0.0, 1.0}, {1.0, -0.5});
  const TransferMatrix G2 = TransferMatrix::diagonal({g, g}),
                       G3 = TransferMatrix::diagonal({g, g, g});
  const TransferMatrix wide({{g, g, g}, {g, g, g}});
  EXPECT_EQ(error_message([&] {
              analyse_mimo_lifted(MimoGradientMap{G2, 1.0, {}}, G3, 10);
            }),
            "plant P is 3 x 3, expected 2 x 2 (as the model)");
  EXPECT_EQ(error_message([&] {
              analyse_mimo_lifted(MimoGradientMap{wide, 1.0, {}}, wide, 10);
            }),
            "model is 2 x 3, expected a square transfer matrix (one output per input)");
  EXPECT_EQ(
      error_message([&] {
        lifted_mimo_trial_map(MimoKalmanMap{G2, {}, 0.0, 1.0, false}, G2, 10, Vector::Ones(3));
      }),
      "kappa has 3 entries, expected 1 or 2 (one per output)");
  EXPECT_EQ(error_message([&] {
              lifted_mimo_trial_map(MimoKalmanMap{G2, {}, 0.0, 1.0, false}, G2, 10,
                                    Vector::Constant(2, 1.5));
            }),
            "kappa 1.5 must be in [0, 1]");
  EXPECT_EQ(error_message([&] {
              analyse_mimo_lifted(MimoKalmanMap{G2, {}, 0.8, 0.5, false}, G2, 10);
            }),
            "kappa_min 0.8 must be at most kappa_max 0.5");
  EXPECT_EQ(error_message([&] {
              analyse_mimo_lifted(MimoGradientMap{G2, 1.0, {g, g, g}}, G2, 10);
            }),
            "q_filter has 3 filters, expected 0, 1 or 2 (one per input)");
  EXPECT_EQ(error_message([&] {
              analyse_mimo_lifted(MimoGradientMap{G2, 1.0, {}}, G2, 1);
            }),
            "trial map: samples 1 must be >= 2");
  EXPECT_EQ(error_message([&] {
              analyse_mimo_frequency(MimoGradientMap{G2, 1.0, {}}, G2, 8);
            }),
            "frequency analysis: points 8 must be at least 16");
  EXPECT_EQ(error_message([&] {
              lifted_mimo_error_map(MimoKalmanMap{G2, {}, 0.0, 1.0, false}, G2, 10);
            }),
            "error map: the law has a Q filter, an input weight or is of the Kalman family; its "
            "error has no map of its own");
}

}  // namespace
}  // namespace ilc
