// The numbered equations of Sections II-III, each against an independent dense computation.
#include <cmath>

#include "testing.hpp"

namespace ilc {
namespace {

using testing::paper_model;
using testing::paper_weights;
using testing::random_vector;

/// The lifted matrices of the paper's design, formed directly from their definitions.
struct DenseDesign {
  Matrix G, Wu_inv, Wz, M, S;
  DenseDesign(const TransferFunction& g, const LqWeights& w, Eigen::Index n) {
    G = lower_toeplitz(g.markov(n));
    if (w.H) {
      const Matrix H = lower_toeplitz(w.H->markov(n));
      Wu_inv = H * H.transpose();
    } else {
      Wu_inv = Matrix::Identity(n, n);
    }
    Wz = w.zeta * Matrix::Identity(n, n);
    M = Wu_inv * G.transpose() * Wz;
    S = Matrix::Identity(n, n) + G * M;
  }
};

KalmanOptions options(GainRule rule) {
  KalmanOptions o;
  o.rule = rule;
  return o;
}

TEST(Equation13, EqualsObserver5CombinedWith12) {
  // Solve (5) and (12) jointly for (z_hat_{k+1}, u_{k+1}):
  //   z_hat_{k+1} - G u_{k+1} = z_hat_k - G u_k + kappa (y_k - z_hat_k),  u_{k+1} + M z_hat_{k+1} =
  //   0
  // and compare with the step of the algorithm, which uses (13).
  const Eigen::Index n = 60;
  const LqWeights w = paper_weights();
  const DenseDesign d(paper_model(), w, n);
  const KalmanIlc ilc(make_dense_lq(paper_model(), w, n), options(GainRule::adaptive));
  std::mt19937_64 rng(1);
  LearningState s = ilc.initial_state();
  for (int k = 0; k < 5; ++k) {
    const Vector y = random_vector(rng, n, 0.1);
    const bool edited = k == 3;  // once, the input applied differs from the one computed
    const Vector applied = edited ? Vector(s.u + random_vector(rng, n, 0.01)) : s.u;
    const double kappa = s.p / (s.p + 5e-5);
    Matrix A = Matrix::Zero(2 * n, 2 * n);
    A.topLeftCorner(n, n).setIdentity();
    A.topRightCorner(n, n) = -d.G;
    A.bottomLeftCorner(n, n) = d.M;
    A.bottomRightCorner(n, n).setIdentity();
    Vector rhs = Vector::Zero(2 * n);
    rhs.head(n) = s.z_hat - d.G * applied + kappa * (y - s.z_hat);
    const Vector x = A.fullPivLu().solve(rhs);
    const Vector z_hat = s.z_hat;
    const TrialReport r = ilc.step(s, y, edited ? &applied : nullptr);
    ASSERT_NEAR(*r.kappa, kappa, 1e-15);
    ILC_EXPECT_NEAR_REL(s.z_hat, x.head(n), 1e-10);
    ILC_EXPECT_NEAR_REL(s.u, x.tail(n), 1e-10);
    if (!edited) {  // (13) as printed
      ILC_EXPECT_NEAR_REL(s.z_hat, z_hat + d.S.lu().solve(kappa * (y - z_hat)), 1e-11);
    }
  }
}

TEST(Equation15, EqualsEquation13WithScalarGainAndTheIdentityBelowIt) {
  const Eigen::Index n = 50;
  const LqWeights w = paper_weights();
  const DenseDesign d(paper_model(), w, n);
  const Matrix I = Matrix::Identity(n, n);
  const Matrix IMG_inv = (I + d.M * d.G).inverse();
  const Matrix S_inv = d.S.inverse();
  // The identity stated under (15), for a scalar K_k = kappa I.
  for (double kappa : {1.0, 0.3, 0.01}) {
    ILC_EXPECT_NEAR_REL(d.M * S_inv * kappa, IMG_inv * kappa * d.M, 1e-10);
  }
  const KalmanIlc ilc(make_dense_lq(paper_model(), w, n), options(GainRule::adaptive));
  std::mt19937_64 rng(4);
  LearningState s = ilc.initial_state();
  Vector u15 = Vector::Zero(n);
  for (int k = 0; k < 8; ++k) {
    const Vector y = random_vector(rng, n, 0.1) + Vector::Constant(n, 0.5);
    const TrialReport r = ilc.step(s, y);
    const double kappa = *r.kappa;
    u15 = ((I - IMG_inv * kappa) * u15 - d.M * S_inv * kappa * y).eval();  // (15)
    ILC_EXPECT_NEAR_REL(s.u, u15, 1e-9);
  }
}

TEST(Equation16, IsApproachedAsZetaGrows) {
  // W_u = I, W_z = zeta I: u_{k+1} -> u_k - kappa G^-1 y_k as zeta -> infinity. G must be
  // invertible, so take a model with g(0) != 0.
  const TransferFunction g({0.4, 0.1}, {1.0, -0.9});
  const Eigen::Index n = 40;
  const Matrix G = g.lifted(n);
  std::mt19937_64 rng(8);
  const Vector y0 = random_vector(rng, n), y1 = random_vector(rng, n);
  double previous = INFINITY, ratio = 0.0;
  for (double zeta : {1e0, 1e2, 1e4, 1e6}) {
    LqWeights w;
    w.zeta = zeta;
    const KalmanIlc ilc(make_dense_lq(g, w, n), options(GainRule::kalman));
    LearningState s = ilc.initial_state();
    ilc.step(s, y0);
    const Vector u1 = s.u;
    const double kappa = *ilc.step(s, y1).kappa;
    const Vector approx = u1 - kappa * G.lu().solve(y1);
    const double err = testing::relative_error(s.u, approx);
    std::cout << "zeta " << zeta << " relative distance to (16) " << err << "\n";
    EXPECT_LT(err, previous) << zeta;
    ratio = err / previous;
    previous = err;
  }
  EXPECT_LT(ratio, 1.0 / 50.0);  // asymptotically the distance falls as 1/zeta
  EXPECT_LT(previous, 1e-4);
}

TEST(KalmanIlc, ScalarRecursionFollowsTheDesignFormulas) {
  const Eigen::Index n = 30;
  const KalmanIlc kalman(make_dense_lq(paper_model(), paper_weights(), n),
                         options(GainRule::kalman));
  LearningState s = kalman.initial_state();
  std::mt19937_64 rng(3);
  for (long k = 0; k < 40; ++k) {
    const TrialReport r = kalman.step(s, random_vector(rng, n));
    EXPECT_NEAR(*r.p, p_after(k, 1e4, 5e-5, 1e-6), 1e-12 * *r.p) << k;
    EXPECT_EQ(*r.r_delta, 1e-6);
    EXPECT_EQ(r.iteration, k);
  }
  EXPECT_NEAR(s.p, p_infinity(5e-5, 1e-6), 1e-3 * s.p);  // p_k -> p_inf
}

TEST(KalmanIlc, AdaptiveRDeltaIsTheQuadraticFormOfSectionIII) {
  const Eigen::Index n = 40;
  std::mt19937_64 rng(12);
  for (bool explicit_delta : {false, true}) {
    LqWeights w = paper_weights();
    Matrix Dg = 0.5 * Matrix::Identity(n, n);
    if (explicit_delta) {
      Dg = 0.3 * Matrix::Random(n, n);
      w.Delta_G = Dg;
    }
    const Matrix G = paper_model().lifted(n);
    const KalmanIlc ilc(make_dense_lq(paper_model(), w, n), options(GainRule::adaptive));
    LearningState s = ilc.initial_state();
    for (int k = 0; k < 6; ++k) {
      const Vector u = s.u;
      const double p = s.p;
      const TrialReport r = ilc.step(s, random_vector(rng, n, 0.2));
      const Vector du = s.u - u;
      const double expected = du.dot(Dg.transpose() * G.transpose() * G * Dg * du) / (n - 1) + 1e-6;
      EXPECT_NEAR(*r.r_delta, expected, 1e-12 * expected);
      EXPECT_NEAR(s.p, p * 5e-5 / (p + 5e-5) + expected, 1e-12 * s.p);
    }
  }
}

TEST(KalmanIlc, FixedGainUsesTheGivenKappa) {
  const Eigen::Index n = 20;
  KalmanOptions o = options(GainRule::fixed);
  o.kappa = 0.99;
  const KalmanIlc ilc(make_dense_lq(paper_model(), paper_weights(), n), o);
  const DenseDesign d(paper_model(), paper_weights(), n);
  LearningState s = ilc.initial_state();
  std::mt19937_64 rng(6);
  for (int k = 0; k < 4; ++k) {
    const Vector y = random_vector(rng, n), z = s.z_hat;
    const TrialReport r = ilc.step(s, y);
    EXPECT_EQ(*r.kappa, 0.99);
    EXPECT_FALSE(r.p.has_value());
    EXPECT_FALSE(r.r_delta.has_value());
    ILC_EXPECT_NEAR_REL(s.z_hat, z + d.S.lu().solve(0.99 * (y - z)), 1e-11);
    ILC_EXPECT_NEAR_REL(s.u, -d.M * s.z_hat, 1e-12);
  }
}

TEST(FullCovarianceIlc, EqualsTheScalarFilterForScaledIdentityCovariances) {
  const Eigen::Index n = 25;
  const auto lq = make_dense_lq(paper_model(), paper_weights(), n);
  const Matrix I = Matrix::Identity(n, n);
  const FullCovarianceIlc full(lq, 1e4 * I, 5e-5 * I, 1e-6 * I);
  const KalmanIlc scalar(lq, options(GainRule::kalman));
  LearningState a = full.initial_state(), b = scalar.initial_state();
  std::mt19937_64 rng(10);
  for (int k = 0; k < 12; ++k) {
    const Vector y = random_vector(rng, n, 0.3);
    const TrialReport ra = full.step(a, y), rb = scalar.step(b, y);
    EXPECT_NEAR(*ra.kappa, *rb.kappa, 1e-12);
    EXPECT_NEAR(*ra.p, *rb.p, 1e-12 * *rb.p);
    ILC_EXPECT_NEAR_REL(a.u, b.u, 1e-9);
    ILC_EXPECT_NEAR_REL(a.P, b.p * I, 1e-9);
  }
}

TEST(FullCovarianceIlc, GainAndCovarianceFollow6bAnd6c) {
  const Eigen::Index n = 12;
  std::mt19937_64 rng(13);
  const Matrix X = Matrix::Random(n, n), Y = Matrix::Random(n, n);
  const Matrix Rn = 1e-2 * (X * X.transpose() + Matrix::Identity(n, n));
  const Matrix Rd = 1e-3 * Y * Y.transpose();
  const Matrix P0 = Matrix::Identity(n, n);
  const auto lq = make_dense_lq(paper_model(), paper_weights(), n);
  const FullCovarianceIlc ilc(lq, P0, Rn, Rd);
  LearningState s = ilc.initial_state();
  const Vector y = random_vector(rng, n);
  const TrialReport r = ilc.step(s, y);
  const Matrix K = P0 * (P0 + Rn).inverse();
  EXPECT_NEAR(*r.kappa, K.trace() / n, 1e-12);
  ILC_EXPECT_NEAR_REL(s.P, P0 + Rd - P0 * (P0 + Rn).inverse() * P0, 1e-12);
  ILC_EXPECT_NEAR_REL(s.z_hat, lq->solve_S(K * y), 1e-12);
}

TEST(TraditionalIlc, EqualsTheLiftedUpdate14) {
  const Eigen::Index n = 80;
  const TransferFunction h = butterworth(2, 0.2);
  const TraditionalIlc filters(zero_phase_filter(h, n), shifted_filter(0.9, 4, n));
  // The reference Q = H H^T and L = 0.9 q^4 are built by loops from the definitions; the
  // `lifted` algorithm runs on the library's own lifted matrices.
  const TraditionalIlc lifted(matrix_operator(zero_phase_matrix(h, n)),
                              matrix_operator(shifted_matrix(0.9, 4, n)));
  const Matrix H = testing::toeplitz_by_loops(testing::impulse_response(h.num(), h.den(), n));
  const Matrix Q = H * H.transpose(), L = testing::shift_by_loops(0.9, 4, n);
  LearningState a = filters.initial_state(), b = lifted.initial_state();
  Vector u = Vector::Zero(n);
  std::mt19937_64 rng(14);
  for (int k = 0; k < 6; ++k) {
    const Vector y = random_vector(rng, n);
    const TrialReport r = filters.step(a, y);
    lifted.step(b, y);
    u = (Q * (u + L * (-y))).eval();  // e = -y
    ILC_EXPECT_NEAR_REL(a.u, u, 1e-13);
    ILC_EXPECT_NEAR_REL(b.u, u, 1e-13);
    EXPECT_FALSE(r.kappa || r.p || r.r_delta);
  }
}

// ------------------------------------------------------------------------------------------
// The between-trial contract, run for every algorithm.
struct Case {
  std::string label;
  std::function<std::shared_ptr<LearningAlgorithm>(Eigen::Index)> make;
};

std::vector<Case> cases() {
  auto lq = [](Eigen::Index n) { return make_dense_lq(paper_model(), paper_weights(), n); };
  auto structured = [](Eigen::Index n) {
    return make_structured_lq(paper_model(), paper_weights(), n);
  };
  return {
      {"adaptive",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(lq(n), options(GainRule::adaptive));
       }},
      {"fixed",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(lq(n), options(GainRule::fixed));
       }},
      {"kalman",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(lq(n), options(GainRule::kalman));
       }},
      {"adaptive_structured",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(structured(n), options(GainRule::adaptive));
       }},
      {"fixed_structured",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(structured(n), options(GainRule::fixed));
       }},
      {"kalman_structured",
       [=](Eigen::Index n) {
         return std::make_shared<KalmanIlc>(structured(n), options(GainRule::kalman));
       }},
      {"full",
       [=](Eigen::Index n) {
         const Matrix I = Matrix::Identity(n, n);
         return std::make_shared<FullCovarianceIlc>(lq(n), 1e4 * I, 5e-5 * I, 1e-6 * I);
       }},
      {"traditional",
       [](Eigen::Index n) {
         return std::make_shared<TraditionalIlc>(zero_phase_filter(butterworth(2, 0.2), n),
                                                 shifted_filter(0.9, 4, n));
       }},
  };
}

class Contract : public ::testing::TestWithParam<Case> {};

bool same(const LearningState& a, const LearningState& b) {
  return a.iteration == b.iteration && a.u == b.u && a.z_hat == b.z_hat &&
         (a.p == b.p || (std::isnan(a.p) && std::isnan(b.p))) && a.P == b.P;
}

TEST_P(Contract, StartsAtZeroAndLearnsADisturbance) {
  const Eigen::Index n = 120;
  const auto alg = GetParam().make(n);
  const LearningState s0 = alg->initial_state();
  EXPECT_EQ(s0.iteration, 0);
  EXPECT_TRUE(s0.u.isZero(0.0));
  Vector d(n);
  for (Eigen::Index t = 0; t < n; ++t) d[t] = std::sin(2.0 * 3.14159265358979 * t / n);
  SimulationOptions o;
  o.trials = 25;
  o.disturbance = d;
  const auto rec = simulate(*alg, paper_model(), o);
  EXPECT_LT(rec.back().true_norm_2, 0.1 * rec.front().true_norm_2) << GetParam().label;
  EXPECT_DOUBLE_EQ(rec.front().report.norm_2, d.norm());
  EXPECT_DOUBLE_EQ(rec.front().report.norm_inf, d.lpNorm<Eigen::Infinity>());
}

TEST_P(Contract, SavedStateContinuesExactly) {
  const Eigen::Index n = 40;
  const auto alg = GetParam().make(n);
  std::mt19937_64 rng(21);
  LearningState s = alg->initial_state();
  for (int k = 0; k < 3; ++k) alg->step(s, random_vector(rng, n));
  LearningState copy = s;  // what a store would write and read back
  const Vector y = random_vector(rng, n);
  const TrialReport a = alg->step(s, y), b = alg->step(copy, y);
  EXPECT_TRUE(same(s, copy));
  EXPECT_EQ(a.kappa, b.kappa);
  EXPECT_EQ(s.iteration, 4);
  // Passing the computed input as the applied one changes nothing.
  LearningState explicit_applied = copy;
  const Vector u = copy.u;
  alg->step(copy, y);
  alg->step(explicit_applied, y, &u);
  EXPECT_TRUE(same(copy, explicit_applied));
}

TEST_P(Contract, BadMeasurementThrowsAndLeavesTheStateUnchanged) {
  const Eigen::Index n = 16;
  const auto alg = GetParam().make(n);
  LearningState s = alg->initial_state();
  alg->step(s, Vector::Ones(n));
  const LearningState before = s;
  const auto expect_message = [&](const Vector& y, const Vector* applied, const std::string& msg) {
    try {
      alg->step(s, y, applied);
      ADD_FAILURE() << "no exception for " << msg;
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(std::string(e.what()), msg);
    }
    EXPECT_TRUE(same(s, before)) << msg;
  };
  expect_message(Vector::Ones(n + 1), nullptr, "measured signal has 17 samples, expected 16");
  Vector y = Vector::Ones(n);
  y[5] = NAN;
  expect_message(y, nullptr, "measured signal sample 5 is nan, expected a finite number");
  y[5] = -INFINITY;
  expect_message(y, nullptr, "measured signal sample 5 is -inf, expected a finite number");
  const Vector short_u = Vector::Zero(3);
  expect_message(Vector::Ones(n), &short_u, "applied input has 3 samples, expected 16");
  LearningState broken = s;
  broken.u.resize(5);
  EXPECT_THROW(alg->validate(broken), InvalidArgument);
  EXPECT_THROW(alg->step(broken, Vector::Ones(n)), InvalidArgument);
}

INSTANTIATE_TEST_SUITE_P(AllAlgorithms, Contract, ::testing::ValuesIn(cases()),
                         [](const auto& info) { return info.param.label; });

TEST(Validation, ConstructorsNameTheBadParameter) {
  const auto message = [](auto&& f) { return testing::error_message(f); };
  const auto lq = make_dense_lq(paper_model(), paper_weights(), 10);
  KalmanOptions o;
  o.r_n = -1.0;
  EXPECT_EQ(message([&] { KalmanIlc(lq, o); }), "r_n -1 must be a finite variance > 0");
  o = KalmanOptions{};
  o.r_n = 0.0;
  EXPECT_EQ(message([&] { KalmanIlc(lq, o); }), "r_n 0 must be a finite variance > 0");
  o = KalmanOptions{};
  o.p0 = NAN;
  EXPECT_EQ(message([&] { KalmanIlc(lq, o); }), "p0 nan must be a finite number > 0");
  o = KalmanOptions{};
  o.r_delta_d = -1e-9;
  EXPECT_EQ(message([&] { KalmanIlc(lq, o); }), "r_delta_d -1e-09 must be a finite variance >= 0");
  o = KalmanOptions{};
  o.rule = GainRule::fixed;
  o.kappa = 1.5;
  EXPECT_EQ(message([&] { KalmanIlc(lq, o); }), "kappa 1.5 must be in (0, 1]");
  LqWeights w = paper_weights();
  w.zeta = 0.0;
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), w, 10); }),
            "zeta 0 must be a finite number > 0");
  w.zeta = -3.0;
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), w, 10); }),
            "zeta -3 must be a finite number > 0");
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), paper_weights(), 1); }),
            "samples n 1 must be at least 2");
  w = paper_weights();
  w.delta_g = NAN;
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), w, 10); }),
            "delta_g nan must be a finite number >= 0");
  w = LqWeights{};
  w.W_z = Matrix::Identity(9, 9);
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), w, 10); }), "W_z is 9x9, expected 10x10");
  w = LqWeights{};
  w.W_u_inv = Matrix::Identity(10, 10);
  w.W_u_inv->coeffRef(2, 3) = INFINITY;
  EXPECT_EQ(message([&] { make_dense_lq(paper_model(), w, 10); }),
            "W_u^-1 entry (2, 3) is inf, expected a finite number");
  EXPECT_EQ(message([&] { make_dense_lq(Matrix::Identity(4, 5), LqWeights{}); }),
            "G is 4x5, expected 4x4");
  EXPECT_EQ(message([&] {
              TraditionalIlc(zero_phase_filter(butterworth(2, 0.2), 10),
                             shifted_filter(0.9, 4, 11));
            }),
            "Q has 10 samples but L has 11");
  const Matrix I = Matrix::Identity(10, 10);
  EXPECT_EQ(message([&] { FullCovarianceIlc(lq, I, Matrix::Zero(10, 10), I); }),
            "R_n must be positive definite");
  EXPECT_EQ(message([&] { FullCovarianceIlc(lq, Matrix::Identity(9, 9), I, I); }),
            "P0 is 9x9, expected 10x10");
}

}  // namespace
}  // namespace ilc

namespace ilc {
namespace {

TEST(DenseLq, ExplicitWeightMatricesGiveTheSameOperatorsAsFilterWeights) {
  // Cholesky path (zeta I, H H^T) against the general LU path with the same matrices given.
  const Eigen::Index n = 70;
  const LqWeights filters = testing::paper_weights();
  LqWeights matrices;
  matrices.W_z = 1e3 * Matrix::Identity(n, n);
  matrices.W_u_inv = zero_phase_matrix(butterworth(2, 0.2), n);
  matrices.Delta_G = 0.5 * Matrix::Identity(n, n);
  EXPECT_TRUE(filters.filter_based());
  EXPECT_FALSE(matrices.filter_based());
  const auto a = make_dense_lq(testing::paper_model(), filters, n);
  const auto b = make_lq(testing::paper_model(), matrices, n);  // automatic: dense for matrices
  EXPECT_EQ(b->backend(), Backend::dense);
  std::mt19937_64 rng(30);
  const Vector v = testing::random_vector(rng, n);
  ILC_EXPECT_NEAR_REL(a->apply_G(v), b->apply_G(v), 1e-14);
  ILC_EXPECT_NEAR_REL(a->control(v), b->control(v), 1e-12);
  ILC_EXPECT_NEAR_REL(a->solve_S(v), b->solve_S(v), 1e-10);
  EXPECT_NEAR(a->model_error_energy(v), b->model_error_energy(v), 1e-12 * b->model_error_energy(v));
}

}  // namespace
}  // namespace ilc
