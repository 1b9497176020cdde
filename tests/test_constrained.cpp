// Constrained norm-optimal and LQ (Kalman) ILC: the QP optimum checked against its KKT
// conditions with dense matrices built here, against an active-set enumeration at n <= 8, and
// against the unconstrained closed forms when no bound is active.
#include <cmath>
#include <limits>
#include <numbers>

#include "ilc/butterworth.hpp"
#include "ilc/constrained.hpp"
#include "ilc/families.hpp"
#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;
using ilc::testing::random_stable;
using ilc::testing::random_vector;

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The lifted matrix of g by loops (independent of TransferFunction::lifted).
Matrix dense(const TransferFunction& g, Eigen::Index n) {
  return ilc::testing::toeplitz_by_loops(ilc::testing::impulse_response(g.num(), g.den(), n));
}

/// The convex QP  min 1/2 u^T Q u - b^T u  subject to lo <= u <= hi, densely.
struct DenseQp {
  Matrix Q;
  Vector b, lo, hi;
};

/// Norm-optimal: W|e - G(u - ua)|^2 + rho|u|^2 + lambda|u - ua|^2, halved.
DenseQp norm_optimal_qp(const Matrix& G, const NormOptimalWeights& w, const Vector& e,
                        const Vector& ua) {
  const Eigen::Index n = G.rows();
  DenseQp qp;
  qp.Q = w.error_weight * G.transpose() * G +
         (w.input_weight + w.change_weight) * Matrix::Identity(n, n);
  qp.b = w.error_weight * G.transpose() * (e + G * ua) + w.change_weight * ua;
  return qp;
}

/// Norm-optimal with frequency-shaped input weights: W|e - G(u - ua)|^2 + rho u^T W_u u +
/// lambda (u - ua)^T W_u (u - ua), W_u = (H H^T)^-1, halved.
DenseQp weighted_norm_optimal_qp(const Matrix& G, const NormOptimalWeights& w, const Matrix& H,
                                 const Vector& e, const Vector& ua) {
  const Eigen::Index n = G.rows();
  const Matrix HHt = H * H.transpose();
  const Matrix Wu = HHt.llt().solve(Matrix::Identity(n, n));
  DenseQp qp;
  qp.Q = w.error_weight * G.transpose() * G + (w.input_weight + w.change_weight) * Wu;
  qp.b = w.error_weight * G.transpose() * (e + G * ua) + w.change_weight * Wu * ua;
  return qp;
}

/// LQ: zeta |d + G u|^2 + u^T W_u u, W_u = (H H^T)^-1, halved.
DenseQp lq_qp(const Matrix& G, double zeta, const Matrix& H, const Vector& d) {
  DenseQp qp;
  const Matrix HHt = H * H.transpose();
  qp.Q = zeta * G.transpose() * G + HHt.llt().solve(Matrix::Identity(G.rows(), G.rows()));
  qp.b = -zeta * G.transpose() * d;
  return qp;
}

/// The box of InputConstraints by its definition, sample by sample.
void box_by_definition(const InputConstraints& c, const Vector& applied, Vector& lo, Vector& hi) {
  const Eigen::Index n = applied.size();
  lo = Vector::Constant(n, c.u_min.value_or(-kInf));
  hi = Vector::Constant(n, c.u_max.value_or(kInf));
  if (!c.du_max) return;
  const double a_min = c.u_min.value_or(-kInf), a_max = c.u_max.value_or(kInf);
  for (Eigen::Index t = 0; t < n; ++t) {
    if (applied[t] - *c.du_max > a_max) {  // the magnitude bound wins
      lo[t] = hi[t] = a_max;
    } else if (applied[t] + *c.du_max < a_min) {
      lo[t] = hi[t] = a_min;
    } else {
      lo[t] = std::max(lo[t], applied[t] - *c.du_max);
      hi[t] = std::min(hi[t], applied[t] + *c.du_max);
    }
  }
}

/// KKT of the QP at u, checked from the definition: feasible exactly; the gradient g = Q u - b
/// vanishes where lo < u < hi, g >= 0 where u = lo and g <= 0 where u = hi (the multipliers'
/// signs), each to tol |Q| |u|.
::testing::AssertionResult satisfies_kkt(const DenseQp& qp, const Vector& u, double tol) {
  const Vector g = qp.Q * u - qp.b;
  const double scale = qp.Q.norm() * std::max(u.lpNorm<Eigen::Infinity>(), 1e-300);
  for (Eigen::Index t = 0; t < u.size(); ++t) {
    if (!(qp.lo[t] <= u[t] && u[t] <= qp.hi[t]))
      return ::testing::AssertionFailure()
             << "u[" << t << "] = " << u[t] << " outside [" << qp.lo[t] << ", " << qp.hi[t] << "]";
    const bool at_lo = u[t] == qp.lo[t], at_hi = u[t] == qp.hi[t];
    const double bad = at_lo && at_hi ? 0.0
                       : at_lo        ? std::max(-g[t], 0.0)
                       : at_hi        ? std::max(g[t], 0.0)
                                      : std::abs(g[t]);
    if (bad > tol * scale)
      return ::testing::AssertionFailure()
             << "KKT violated at sample " << t << ": gradient " << g[t] << (at_lo ? " at lo" : "")
             << (at_hi ? " at hi" : "") << ", relative " << bad / scale;
  }
  return ::testing::AssertionSuccess();
}

/// The QP's optimum by enumerating every assignment free / at lo / at hi (3^n of them) and
/// keeping the one that satisfies the KKT conditions: independent of any iterative method.
Vector enumerate_active_sets(const DenseQp& qp) {
  const Eigen::Index n = qp.b.size();
  long total = 1;
  for (Eigen::Index i = 0; i < n; ++i) total *= 3;
  Vector best;
  for (long code = 0; code < total; ++code) {
    std::vector<int> a(static_cast<std::size_t>(n));
    long c = code;
    bool finite = true;
    Vector u = Vector::Zero(n);
    std::vector<Eigen::Index> free;
    for (Eigen::Index i = 0; i < n; ++i, c /= 3) {
      a[static_cast<std::size_t>(i)] = static_cast<int>(c % 3);
      if (c % 3 == 0) free.push_back(i);
      if (c % 3 == 1) u[i] = qp.lo[i];
      if (c % 3 == 2) u[i] = qp.hi[i];
      if (!std::isfinite(u[i])) finite = false;
    }
    if (!finite) continue;
    const auto F = static_cast<Eigen::Index>(free.size());
    if (F > 0) {
      Matrix QF(F, F);
      Vector rhs(F);
      for (Eigen::Index i = 0; i < F; ++i) {
        rhs[i] = qp.b[free[i]] - qp.Q.row(free[i]).dot(u);
        for (Eigen::Index j = 0; j < F; ++j) QF(i, j) = qp.Q(free[i], free[j]);
      }
      const Vector uF = QF.ldlt().solve(rhs);
      for (Eigen::Index i = 0; i < F; ++i) u[free[i]] = uF[i];
    }
    const Vector g = qp.Q * u - qp.b;
    const double tol = 1e-12 * (1.0 + qp.b.lpNorm<Eigen::Infinity>());
    bool ok = true;
    for (Eigen::Index i = 0; i < n && ok; ++i) {
      const int s = a[static_cast<std::size_t>(i)];
      if (s == 0) ok = u[i] >= qp.lo[i] - tol && u[i] <= qp.hi[i] + tol;
      if (s == 1) ok = g[i] >= -tol;
      if (s == 2) ok = g[i] <= tol;
    }
    if (ok) {
      EXPECT_EQ(best.size(), 0) << "two KKT points: the QP is strictly convex";
      best = u;
    }
  }
  return best;
}

/// A loop simulated with the model itself: z_k = G u_k + d.
struct Loop {
  Matrix G;
  Vector d;
  Vector z(const Vector& u) const { return G * u + d; }
};

Vector smooth_disturbance(Eigen::Index n, double amplitude) {
  Vector d(n);
  for (Eigen::Index t = 0; t < n; ++t)
    d[t] = amplitude *
           std::sin(2.0 * std::numbers::pi * static_cast<double>(t) / static_cast<double>(n) + 0.4);
  return d;
}

const Backend kBackends[] = {Backend::dense, Backend::structured};

TEST(ConstrainedNormOptimal, WithoutActiveBoundsItIsTheClosedForm) {
  std::mt19937_64 rng(21);
  for (int order = 1; order <= 4; ++order) {
    const Eigen::Index n = 30 + 5 * order;
    const TransferFunction g = random_stable(rng, order, true, 0.95);
    const Matrix G = dense(g, n);
    const NormOptimalWeights w{.error_weight = 2.0, .input_weight = 0.1, .change_weight = 0.5};
    const Loop loop{G, smooth_disturbance(n, 1.0)};
    for (Backend backend : kBackends) {
      for (const InputConstraints& c :
           {InputConstraints{}, InputConstraints{.u_min = -1e6, .u_max = 1e6, .du_max = 1e6}}) {
        const ConstrainedNormOptimalIlc alg(g, n, w, c, backend);
        LearningState s = alg.initial_state();
        for (int k = 0; k < 4; ++k) {
          const Vector u_k = s.u, e = -loop.z(s.u);
          const TrialReport rep = alg.step(s, loop.z(s.u));
          const Matrix A = w.error_weight * G.transpose() * G;
          const Vector expected =
              (A + (w.input_weight + w.change_weight) * Matrix::Identity(n, n))
                  .ldlt()
                  .solve(A * u_k + w.change_weight * u_k + w.error_weight * G.transpose() * e);
          ILC_EXPECT_NEAR_REL(s.u, expected, 1e-10) << "order " << order << " k " << k;
          EXPECT_EQ(rep.solver_iterations, 0);
          EXPECT_EQ(rep.active_constraints, 0);
          EXPECT_EQ(rep.solver_residual, 0.0);
        }
      }
    }
  }
}

TEST(ConstrainedNormOptimal, SatisfiesTheKktConditionsOnRandomModels) {
  std::mt19937_64 rng(3);
  for (int order = 1; order <= 4; ++order) {
    for (Backend backend : kBackends) {
      const Eigen::Index n = 60;
      const TransferFunction g = random_stable(rng, order, true, 0.9);
      const Matrix G = dense(g, n);
      const NormOptimalWeights w{.error_weight = 1.0, .input_weight = 0.05, .change_weight = 0.2};
      const Loop loop{G, smooth_disturbance(n, 2.0)};
      // Bounds that the unconstrained update would cross.
      const ConstrainedNormOptimalIlc free_alg(g, n, w, {}, backend);
      LearningState probe = free_alg.initial_state();
      free_alg.step(probe, loop.z(probe.u));
      const double peak = probe.u.lpNorm<Eigen::Infinity>();
      const InputConstraints c{.u_min = -0.6 * peak, .u_max = 0.5 * peak, .du_max = 0.3 * peak};
      const ConstrainedNormOptimalIlc alg(g, n, w, c, backend);
      LearningState s = alg.initial_state();
      for (int k = 0; k < 3; ++k) {
        const Vector ua = s.u, z = loop.z(s.u);
        const TrialReport rep = alg.step(s, z);
        DenseQp qp = norm_optimal_qp(G, w, -z, ua);
        box_by_definition(c, ua, qp.lo, qp.hi);
        EXPECT_TRUE(satisfies_kkt(qp, s.u, 1e-8)) << "order " << order << " k " << k;
        ASSERT_TRUE(rep.solver_residual.has_value());
        EXPECT_LE(*rep.solver_residual, 1e-9);
        EXPECT_GT(*rep.active_constraints, 0);
        long at_bound = 0;
        for (Eigen::Index t = 0; t < n; ++t) at_bound += s.u[t] == qp.lo[t] || s.u[t] == qp.hi[t];
        EXPECT_EQ(*rep.active_constraints, at_bound);
      }
    }
  }
}

TEST(ConstrainedNormOptimal, EqualsActiveSetEnumerationAtSmallN) {
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 6; ++trial) {
    const Eigen::Index n = 5 + trial % 3;
    const TransferFunction g = random_stable(rng, 1 + trial % 4, trial % 2 == 0, 0.9);
    const Matrix G = dense(g, n);
    const NormOptimalWeights w{
        .error_weight = 3.0, .input_weight = trial * 0.1, .change_weight = 0.3};
    const Vector ua = random_vector(rng, n, 0.3), z = random_vector(rng, n, 2.0);
    const InputConstraints c{.u_min = -0.4, .u_max = 0.5, .du_max = 0.35};
    for (Backend backend : kBackends) {
      const ConstrainedNormOptimalIlc alg(g, n, w, c, backend);
      LearningState s = alg.initial_state();
      alg.step(s, z, &ua);
      DenseQp qp = norm_optimal_qp(G, w, -z, ua);
      box_by_definition(c, ua, qp.lo, qp.hi);
      const Vector reference = enumerate_active_sets(qp);
      ASSERT_EQ(reference.size(), n);
      EXPECT_LT((s.u - reference).lpNorm<Eigen::Infinity>(),
                1e-8 * reference.lpNorm<Eigen::Infinity>())
          << "trial " << trial;
      EXPECT_TRUE(satisfies_kkt(qp, s.u, 1e-8)) << "trial " << trial;
    }
  }
}

// The weight filter on the constrained norm-optimal design: the criterion's weights on u and
// u - u_k are rho W_u and lambda W_u, W_u^-1 = H H^T. Against the active-set enumeration of
// the dense criterion at n <= 7, its KKT conditions at n = 50, and NormOptimalIlc (the closed
// form) when no bound is active.
TEST(ConstrainedNormOptimal, WithAWeightFilterMatchesEnumerationKktAndTheClosedForm) {
  std::mt19937_64 rng(23);
  const TransferFunction h = butterworth(2, 0.3);
  for (int trial = 0; trial < 8; ++trial) {
    const bool small = trial < 4;
    const Eigen::Index n = small ? 5 + trial % 3 : 50;
    const TransferFunction g = random_stable(rng, 1 + trial % 4, trial % 2 == 0, 0.9);
    const Matrix G = dense(g, n), H = dense(h, n);
    NormOptimalWeights w{.error_weight = 3.0, .input_weight = trial * 0.05, .change_weight = 0.3};
    w.weight_filter = h;
    const Vector ua = random_vector(rng, n, 0.3), z = random_vector(rng, n, 2.0);
    const InputConstraints c{.u_min = -0.4, .u_max = 0.5, .du_max = 0.35};
    for (Backend backend : kBackends) {
      const ConstrainedNormOptimalIlc alg(g, n, w, c, backend, {.tolerance = 1e-11});
      LearningState s = alg.initial_state();
      const TrialReport rep = alg.step(s, z, &ua);
      EXPECT_LE(*rep.solver_residual, 1e-11) << "trial " << trial;
      EXPECT_GT(*rep.active_constraints, 0) << "trial " << trial;
      DenseQp qp = weighted_norm_optimal_qp(G, w, H, -z, ua);
      box_by_definition(c, ua, qp.lo, qp.hi);
      EXPECT_TRUE(satisfies_kkt(qp, s.u, 1e-8)) << "trial " << trial;
      if (small) {
        const Vector reference = enumerate_active_sets(qp);
        ASSERT_EQ(reference.size(), n);
        EXPECT_LT((s.u - reference).lpNorm<Eigen::Infinity>(),
                  1e-8 * reference.lpNorm<Eigen::Infinity>())
            << "trial " << trial;
      }
      // No bound active: the closed form of NormOptimalIlc with the same weight filter.
      const ConstrainedNormOptimalIlc free_alg(g, n, w, {.u_min = -1e6, .u_max = 1e6}, backend);
      NormOptimalOptions o;
      o.error_weight = w.error_weight;
      o.input_weight = w.input_weight;
      o.change_weight = w.change_weight;
      o.weight_filter = h;
      const NormOptimalIlc closed(g, o, n, backend);
      LearningState a = free_alg.initial_state(), b = closed.initial_state();
      free_alg.step(a, z, &ua);
      closed.step(b, z, &ua);
      ILC_EXPECT_NEAR_REL(a.u, b.u, 1e-10);
    }
  }
}

TEST(ConstrainedKalman, WithoutActiveBoundsItIsKalmanIlc) {
  const Eigen::Index n = 80;
  const TransferFunction g = paper::motor_model(1);
  const Loop loop{dense(g, n), smooth_disturbance(n, 0.01)};
  for (Backend backend : kBackends) {
    for (GainRule rule : {GainRule::adaptive, GainRule::fixed, GainRule::kalman}) {
      const KalmanOptions o = paper::kalman_options(rule);
      const KalmanIlc reference(make_lq(g, paper::lq_weights(), n, backend), o);
      const ConstrainedKalmanIlc alg(g, paper::lq_weights(), n, o,
                                     {.u_min = -1e3, .u_max = 1e3, .du_max = 1e3}, backend);
      EXPECT_EQ(alg.name(), reference.name());
      LearningState s = alg.initial_state(), r = reference.initial_state();
      EXPECT_EQ(s, r);
      std::mt19937_64 rng(1);
      for (int k = 0; k < 5; ++k) {
        const Vector noise = random_vector(rng, n, 1e-4);
        const TrialReport a = alg.step(s, Vector(loop.z(s.u) + noise));
        const TrialReport b = reference.step(r, Vector(loop.z(r.u) + noise));
        ILC_EXPECT_NEAR_REL(s.u, r.u, 1e-10);
        ILC_EXPECT_NEAR_REL(s.z_hat, r.z_hat, 1e-10);
        EXPECT_NEAR(s.p, r.p, 1e-12 * r.p);
        EXPECT_EQ(a.kappa, b.kappa);
        EXPECT_EQ(a.solver_iterations, 0);
        EXPECT_FALSE(b.solver_iterations.has_value());
      }
    }
  }
}

TEST(ConstrainedKalman, SatisfiesKktAndMatchesEnumerationWithAFrequencyWeight) {
  std::mt19937_64 rng(9);
  const TransferFunction h({0.4}, {1.0, -0.6});  // a mild low-pass: W_u^-1 = H H^T
  for (int trial = 0; trial < 8; ++trial) {
    const bool small = trial < 4;
    const Eigen::Index n = small ? 6 : 50;
    const TransferFunction g = random_stable(rng, 1 + trial % 4, true, 0.9);
    const Matrix G = dense(g, n), H = dense(h, n);
    LqWeights w;
    w.zeta = 5.0;
    w.H = h;
    w.delta_g = 0.1;
    const KalmanOptions o = paper::kalman_options(GainRule::adaptive);
    const InputConstraints c{.u_min = -0.2, .u_max = 0.25, .du_max = 0.15};
    for (Backend backend : kBackends) {
      const ConstrainedKalmanIlc alg(g, w, n, o, c, backend);
      LearningState s = alg.initial_state();
      s.z_hat = random_vector(rng, n, 0.5);
      s.p = 0.3;
      const Vector ua = random_vector(rng, n, 0.1), z = random_vector(rng, n, 1.0);
      const LearningState before = s;
      const TrialReport rep = alg.step(s, z, &ua);
      const double kappa = before.p / (before.p + o.r_n);
      const Vector d_hat = before.z_hat + kappa * (z - before.z_hat) - G * ua;
      DenseQp qp = lq_qp(G, w.zeta, H, d_hat);
      box_by_definition(c, ua, qp.lo, qp.hi);
      EXPECT_TRUE(satisfies_kkt(qp, s.u, 1e-8)) << "trial " << trial;
      if (small) {
        const Vector reference = enumerate_active_sets(qp);
        ASSERT_EQ(reference.size(), n);
        EXPECT_LT((s.u - reference).lpNorm<Eigen::Infinity>(),
                  1e-8 * reference.lpNorm<Eigen::Infinity>());
      }
      // (5): z_hat_{k+1} = d_hat + G u_{k+1}; p as KalmanIlc with the constrained du.
      ILC_EXPECT_NEAR_REL(s.z_hat, Vector(d_hat + G * s.u), 1e-12);
      const double r_delta =
          (w.delta_g * G * (s.u - ua)).squaredNorm() / static_cast<double>(n - 1) + o.r_delta_d;
      EXPECT_NEAR(*rep.r_delta, r_delta, 1e-12 * r_delta);
      EXPECT_NEAR(s.p, before.p * o.r_n / (before.p + o.r_n) + r_delta, 1e-14);
      EXPECT_LE(*rep.solver_residual, 1e-9);
    }
  }
}

TEST(ConstrainedKalman, PaperDesignWithTightBoundsConverges) {
  const Eigen::Index n = 400;
  const TransferFunction g = paper::motor_model(1);
  const Loop loop{dense(g, n), smooth_disturbance(n, 0.02)};
  const KalmanOptions o = paper::kalman_options();
  const KalmanIlc free_alg(make_lq(g, paper::lq_weights(), n), o);
  LearningState probe = free_alg.initial_state();
  free_alg.step(probe, loop.z(probe.u));
  const double peak = probe.u.lpNorm<Eigen::Infinity>();
  const ConstrainedKalmanIlc alg(g, paper::lq_weights(), n, o,
                                 {.u_min = -0.7 * peak, .u_max = 0.7 * peak});
  LearningState s = alg.initial_state();
  for (int k = 0; k < 3; ++k) {
    const TrialReport rep = alg.step(s, loop.z(s.u));
    EXPECT_LE(*rep.solver_residual, 1e-9) << "k " << k << " after " << *rep.solver_iterations;
    EXPECT_LE(s.u.maxCoeff(), 0.7 * peak);
    EXPECT_GE(s.u.minCoeff(), -0.7 * peak);
  }
}

/// Q^-1 = W_u^-1 - W_u^-1 G^T (W_z^-1 + G W_u^-1 G^T)^-1 G W_u^-1 of the LQ QP with W_z = zeta I
/// and W_u^-1 = H H^T, densely (Woodbury; W_u itself is too badly conditioned to form).
Matrix dense_Q_inv(const Matrix& G, double zeta, const Matrix& H) {
  const Eigen::Index n = G.rows();
  const Matrix D = H * H.transpose();
  const Matrix C = Matrix::Identity(n, n) / zeta + G * D * G.transpose();
  return D - D * G.transpose() * C.ldlt().solve(G * D);
}

/// The KKT conditions of the LQ QP at (u, nu), from dense matrices: nu projected on the
/// multipliers' cone (nu >= 0 where u = hi, <= 0 where u = lo, 0 where u is free), then
/// stationarity u = u_0 - Q^-1 nu with u_0 = -Q^-1 zeta G^T d. Returns the stationarity residual
/// relative to |u|_inf; the bounds are checked exactly.
double lq_kkt_residual(const Matrix& G, double zeta, const Matrix& H, const Vector& d,
                       const Vector& lo, const Vector& hi, const Vector& u, const Vector& nu) {
  const Matrix Qi = dense_Q_inv(G, zeta, H);
  const Vector u0 = -Qi * (zeta * G.transpose() * d);
  Vector proj = Vector::Zero(u.size());
  for (Eigen::Index t = 0; t < u.size(); ++t) {
    EXPECT_TRUE(lo[t] <= u[t] && u[t] <= hi[t]) << "sample " << t;
    if (u[t] == hi[t] && u[t] > lo[t]) proj[t] = std::max(nu[t], 0.0);
    if (u[t] == lo[t] && u[t] < hi[t]) proj[t] = std::min(nu[t], 0.0);
    if (lo[t] == hi[t]) proj[t] = nu[t];
  }
  return (u - (u0 - Qi * proj)).lpNorm<Eigen::Infinity>() / u.lpNorm<Eigen::Infinity>();
}

// The paper's weights (zeta = 1e3, W_u^-1 = H H^T with the Butterworth H) make the dual badly
// conditioned; the solver must still reach the relative KKT residual 1e-9, on the paper's
// model and on random models with delay, and the KKT conditions must hold by the dense check.
TEST(ConstrainedKalman, PaperWeightsReachTheToleranceAndTheDenseKktConditionsHold) {
  std::mt19937_64 rng(44);
  const TransferFunction H = paper::weight_filter();
  std::vector<TransferFunction> models = {paper::motor_model(1)};
  for (int order = 1; order <= 4; ++order) models.push_back(random_stable(rng, order, true, 0.97));
  for (std::size_t m = 0; m < models.size(); ++m) {
    const TransferFunction& g = models[m];
    const Eigen::Index n = 240;
    LqWeights w = paper::lq_weights();
    const Matrix G = dense(g, n), Hl = dense(H, n);
    Vector d(n);
    for (Eigen::Index t = 0; t < n; ++t)
      d[t] = std::sin(10.0 * std::numbers::pi * static_cast<double>(t) / static_cast<double>(n)) +
             0.3 * std::sin(0.7 * static_cast<double>(t));
    for (Backend backend : kBackends) {
      if (backend == Backend::dense && m > 1) continue;  // O(n^2) per product: two models
      const BoxConstrainedLq qp = BoxConstrainedLq::from_weights(g, w, n, backend, {});
      Vector u, nu;
      const Vector none_lo = Vector::Constant(n, -kInf), none_hi = Vector::Constant(n, kInf);
      qp.solve(d, none_lo, none_hi, u);
      const double peak = u.lpNorm<Eigen::Infinity>();
      for (double fraction : {0.9, 0.5}) {
        const Vector lo = Vector::Constant(n, -fraction * peak),
                     hi = Vector::Constant(n, 0.8 * fraction * peak);
        const QpSummary s = qp.solve(d, lo, hi, u, nullptr, &nu);
        EXPECT_TRUE(s.converged) << "model " << m << " residual " << s.residual;
        EXPECT_LE(s.residual, 1e-9) << "model " << m;
        EXPECT_GT(s.active, 0);
        EXPECT_LE(lq_kkt_residual(G, w.zeta, Hl, d, lo, hi, u, nu), 2e-9)
            << "model " << m << " fraction " << fraction;
      }
    }
  }
}

// Long active runs: the paper's design with one period of a sine over n = 5e4 samples and the
// bound at half the unconstrained peak, so that each active run is about 1.7e4 samples long.
// Before, the preconditioner cut the runs into chunks of 1e4 samples and the solver stopped at
// its iteration limit with residual 2e-5 here. The KKT conditions are checked without the
// solver's operators (S^-1, M, Woodbury): with D = W_u^-1 = H H^T, stationarity
// W_u u + zeta G^T (d + G u) + nu = 0 is u + D (zeta G^T (d + G u) + nu) = 0, evaluated with the
// filters alone; the multipliers' signs and the box exactly.
TEST(ConstrainedKalman, PaperDesignWithLongActiveRunsReachesTheTolerance) {
  const Eigen::Index n = 50000;
  const TransferFunction g = paper::motor_model(1), H = paper::weight_filter();
  const LqWeights w = paper::lq_weights();
  Vector d(n);
  for (Eigen::Index t = 0; t < n; ++t)
    d[t] = std::sin(2.0 * std::numbers::pi * static_cast<double>(t) / static_cast<double>(n));
  const BoxConstrainedLq qp = BoxConstrainedLq::from_weights(g, w, n, Backend::structured, {});
  Vector u, nu;
  qp.solve(d, Vector::Constant(n, -kInf), Vector::Constant(n, kInf), u);
  const double bound = 0.5 * u.lpNorm<Eigen::Infinity>();
  const Vector lo = Vector::Constant(n, -bound), hi = Vector::Constant(n, bound);
  const QpSummary s = qp.solve(d, lo, hi, u, nullptr, &nu);
  EXPECT_TRUE(s.converged) << "residual " << s.residual << " after " << s.iterations;
  EXPECT_LE(s.residual, 1e-9);
  EXPECT_LT(s.iterations, 1000);
  EXPECT_GT(s.active, n / 2);
  Vector proj = Vector::Zero(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    ASSERT_TRUE(lo[t] <= u[t] && u[t] <= hi[t]) << "sample " << t;
    if (u[t] == hi[t]) proj[t] = std::max(nu[t], 0.0);
    if (u[t] == lo[t]) proj[t] = std::min(nu[t], 0.0);
  }
  const Vector grad = w.zeta * g.filter_adjoint(d + g.filter(u)) + proj;
  const Vector stationarity = u + H.filter(H.filter_adjoint(grad));
  EXPECT_LE(stationarity.lpNorm<Eigen::Infinity>(), 1e-8 * u.lpNorm<Eigen::Infinity>());
}

// Active runs of 3.3e4 samples, beyond what the active-set equations resolve in double (the
// eigenvalues of (Q^-1)_AA reach ~1e-18 of its norm): they are solved with the double-double
// passes and refinement (docs/algorithms.md), and the KKT conditions checked here with the
// filters themselves. Before, this problem stopped at a residual of 9.3e-6 after 802 products.
TEST(ConstrainedKalman, PaperDesignWithActiveRunsOfThirtyThousandSamplesReachesTheTolerance) {
  const Eigen::Index n = 100000;
  const TransferFunction g = paper::motor_model(1), H = paper::weight_filter();
  const LqWeights w = paper::lq_weights();
  Vector d(n);
  for (Eigen::Index t = 0; t < n; ++t)
    d[t] = std::sin(2.0 * std::numbers::pi * static_cast<double>(t) / static_cast<double>(n));
  const BoxConstrainedLq qp = BoxConstrainedLq::from_weights(g, w, n, Backend::structured, {});
  Vector u, nu;
  qp.solve(d, Vector::Constant(n, -kInf), Vector::Constant(n, kInf), u);
  const double bound = 0.5 * u.lpNorm<Eigen::Infinity>();
  const Vector lo = Vector::Constant(n, -bound), hi = Vector::Constant(n, bound);
  const QpSummary s = qp.solve(d, lo, hi, u, nullptr, &nu);
  EXPECT_TRUE(s.converged) << "residual " << s.residual << " after " << s.iterations;
  EXPECT_LE(s.residual, 1e-9);
  EXPECT_LT(s.iterations, 400);
  // Two runs (one at each bound) of about a third of the trial each.
  EXPECT_GT(s.active, 6 * n / 10);
  Eigen::Index longest = 0, run = 0;
  Vector proj = Vector::Zero(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    ASSERT_TRUE(lo[t] <= u[t] && u[t] <= hi[t]) << "sample " << t;
    const bool at_bound = u[t] == hi[t] || u[t] == lo[t];
    run = at_bound ? run + 1 : 0;
    longest = std::max(longest, run);
    // The multiplier's sign (complementarity) to the tolerance in u: |nu| moves u by <= 1.2 |nu|.
    const double slack = 1e-9 * bound;
    if (u[t] == hi[t]) {
      EXPECT_GE(nu[t], -slack) << "sample " << t;
      proj[t] = std::max(nu[t], 0.0);
    } else if (u[t] == lo[t]) {
      EXPECT_LE(nu[t], slack) << "sample " << t;
      proj[t] = std::min(nu[t], 0.0);
    } else {
      EXPECT_LE(std::abs(nu[t]), slack) << "sample " << t;
    }
  }
  EXPECT_GT(longest, 30000);
  // Stationarity u = -W_u^-1 (zeta G^T (d + G u) + nu), W_u^-1 = H H^T, by the filters.
  const Vector grad = w.zeta * g.filter_adjoint(d + g.filter(u)) + proj;
  const Vector stationarity = u + H.filter(H.filter_adjoint(grad));
  EXPECT_LE(stationarity.lpNorm<Eigen::Infinity>(), 1e-8 * u.lpNorm<Eigen::Infinity>());
}

// Dense and structured backends give the same constrained optimum on random models of orders
// 1-4, lightly damped (pole radius up to 0.99), with delays 0-2, for both designs.
TEST(Constrained, DenseAndStructuredAgreeOnRandomLightlyDampedDelayedModels) {
  std::mt19937_64 rng(123);
  for (int i = 0; i < 8; ++i) {
    const int order = 1 + i % 4, delay = i % 3;
    const TransferFunction base = random_stable(rng, order, false, 0.99);
    std::vector<double> num(static_cast<std::size_t>(delay), 0.0);
    num.insert(num.end(), base.num().begin(), base.num().end());
    const TransferFunction g(num, base.den());
    const Eigen::Index n = 60;
    const Vector z = smooth_disturbance(n, 1.0) + random_vector(rng, n, 0.1);
    const Vector ua = random_vector(rng, n, 0.05);
    const ConstrainedNormOptimalIlc free_alg(g, n, {.change_weight = 0.5}, {});
    LearningState probe = free_alg.initial_state();
    free_alg.step(probe, z, &ua);
    const double peak = probe.u.lpNorm<Eigen::Infinity>();
    const InputConstraints c{.u_min = -0.6 * peak, .u_max = 0.5 * peak};
    const QpOptions tight{.tolerance = 1e-12};
    LqWeights w;
    w.zeta = 10.0;
    w.H = TransferFunction({0.4}, {1.0, -0.6});
    std::vector<Vector> norm_optimal, lq;
    for (Backend backend : kBackends) {
      const ConstrainedNormOptimalIlc a(g, n, {.change_weight = 0.5}, c, backend, tight);
      LearningState s = a.initial_state();
      const TrialReport r = a.step(s, z, &ua);
      EXPECT_LE(*r.solver_residual, 1e-12) << "model " << i;
      EXPECT_GT(*r.active_constraints, 0);
      norm_optimal.push_back(s.u);
      const ConstrainedKalmanIlc k(g, w, n, paper::kalman_options(), c, backend, tight);
      LearningState t = k.initial_state();
      const TrialReport rk = k.step(t, z, &ua);
      EXPECT_LE(*rk.solver_residual, 1e-12) << "model " << i;
      lq.push_back(t.u);
    }
    ILC_EXPECT_NEAR_REL(norm_optimal[0], norm_optimal[1], 1e-9) << "model " << i;
    ILC_EXPECT_NEAR_REL(lq[0], lq[1], 1e-9) << "model " << i;
  }
}

TEST(InputConstraintsBox, ChangeAgainstTheAppliedInputAndTheMagnitudeWins) {
  const InputConstraints c{.u_min = -1.0, .u_max = 2.0, .du_max = 0.5};
  Vector applied(5);
  applied << 0.0, 1.8, -0.9, 3.0, -4.0;
  Vector lo, hi;
  c.box(applied, lo, hi);
  Vector elo(5), ehi(5);
  elo << -0.5, 1.3, -1.0, 2.0, -1.0;  // 3.0 and -4.0: more than du_max outside: u_max/u_min win
  ehi << 0.5, 2.0, -0.4, 2.0, -1.0;
  EXPECT_EQ(lo, elo);
  EXPECT_EQ(hi, ehi);
  const InputConstraints none;
  none.box(applied, lo, hi);
  EXPECT_TRUE((lo.array() == -kInf).all() && (hi.array() == kInf).all());
}

TEST(Constrained, BadParametersAreNamed) {
  const TransferFunction g = paper::motor_model(1);
  EXPECT_EQ(error_message([&] { InputConstraints{.u_min = 2.0, .u_max = 1.0}.validate(); }),
            "u_min 2 must be < u_max 1");
  EXPECT_EQ(error_message([&] { InputConstraints{.du_max = 0.0}.validate(); }),
            "du_max 0 must be a finite number > 0");
  EXPECT_EQ(error_message([&] { InputConstraints{.u_max = kInf}.validate(); }),
            "u_max inf must be a finite number");
  EXPECT_EQ(error_message([&] {
              ConstrainedNormOptimalIlc(g, 10, {.input_weight = 0.0, .change_weight = 0.0}, {});
            }),
            "input_weight + change_weight 0 must be > 0");
  EXPECT_EQ(error_message([&] { ConstrainedNormOptimalIlc(g, 10, {.error_weight = 0.0}, {}); }),
            "error_weight 0 must be a finite number > 0");
  EXPECT_EQ(error_message([&] {
              ConstrainedNormOptimalIlc(g, 10, {}, {}, Backend::automatic, {.tolerance = 0.0});
            }),
            "tolerance 0 must be a finite number > 0");
  LqWeights w = paper::lq_weights();
  w.H.reset();
  w.W_u_inv = -Matrix::Identity(10, 10);
  EXPECT_EQ(error_message([&] {
              ConstrainedKalmanIlc(g, w, 10, paper::kalman_options(), {}, Backend::dense);
            }),
            "W_u^-1 must be positive definite for the constrained LQ design");
}

TEST(Constrained, StrongGuaranteeAndStateRoundTrip) {
  const Eigen::Index n = 20;
  const TransferFunction g = paper::motor_model(2);
  const ConstrainedKalmanIlc kalman(g, paper::lq_weights(), n, paper::kalman_options(),
                                    {.u_min = -0.001, .u_max = 0.001, .du_max = 0.0005});
  const ConstrainedNormOptimalIlc norm_optimal(g, n, {}, {.u_min = -0.1, .u_max = 0.1});
  std::mt19937_64 rng(6);
  for (const LearningAlgorithm* alg : {static_cast<const LearningAlgorithm*>(&kalman),
                                       static_cast<const LearningAlgorithm*>(&norm_optimal)}) {
    LearningState s = alg->initial_state();
    alg->step(s, random_vector(rng, n, 0.01));
    const LearningState before = s;
    Vector bad = random_vector(rng, n);
    bad[4] = NAN;
    EXPECT_THROW(alg->step(s, bad), InvalidArgument);
    const Vector short_applied = Vector::Zero(n - 1);
    EXPECT_THROW(alg->step(s, random_vector(rng, n), &short_applied), InvalidArgument);
    EXPECT_EQ(s, before);
    LearningState back = restore_learning_state(flatten(s));
    alg->validate(back);
    const Vector z = random_vector(rng, n, 0.01);
    alg->step(s, z);
    alg->step(back, z);
    EXPECT_EQ(back, s) << alg->name();
  }
}

}  // namespace
}  // namespace ilc
