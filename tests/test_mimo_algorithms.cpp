// The group algorithms (mimo_algorithms.hpp) against independent computations: the SISO
// KalmanIlc per axis on decoupled groups, the MIMO (12)-(13) and p recursions written here with
// dense matrices from loops, and the dense closed forms of norm-optimal and gradient ILC on the
// lifted block G. Plus the coupled plant on which decentralised learning stalls.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "ilc/mimo_algorithms.hpp"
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

/// G scaled by `gain` on every entry: a plant with a relative model error.
TransferMatrix scaled(const TransferMatrix& G, double gain) {
  std::vector<std::vector<TransferFunction>> rows;
  for (const auto& row : G.entries()) {
    std::vector<TransferFunction> r;
    for (const auto& g : row) {
      std::vector<double> num = g.num();
      for (double& b : num) b *= gain;
      r.emplace_back(num, g.den());
    }
    rows.push_back(std::move(r));
  }
  return TransferMatrix(std::move(rows));
}

/// A smooth disturbance per channel that is 0 at t = 0 (the delayed plants cannot reach it).
Vector smooth_disturbance(int m, Eigen::Index n) {
  Vector d(m * n);
  for (int i = 0; i < m; ++i)
    for (Eigen::Index t = 0; t < n; ++t)
      d[i * n + t] =
          (1.0 + 0.5 * i) * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(t) /
                                            static_cast<double>(n)));
  return d;
}

MimoLqWeights group_weights(std::mt19937_64& rng, int filters) {
  MimoLqWeights w;
  w.zeta = 20.0;
  w.delta_g = 0.3;
  for (int j = 0; j < filters; ++j) w.H.push_back(random_stable(rng, 2, false, 0.8));
  return w;
}

// (a) A decoupled group with the per-output gain is the SISO KalmanIlc on each axis.
TEST(MimoKalmanIlc, DecoupledPerOutputEqualsSisoKalmanIlcPerAxis) {
  std::mt19937_64 rng(1511);
  const Eigen::Index n = 36;
  const int m = 3;
  std::vector<TransferFunction> diagonal;
  for (int i = 0; i < m; ++i) diagonal.push_back(random_stable(rng, 1 + i, true, 0.95));
  const TransferMatrix G = TransferMatrix::diagonal(diagonal);
  const MimoLqWeights w = group_weights(rng, m);
  const auto lq = make_dense_mimo_lq(G, w, n);
  const TransferMatrix plant = scaled(G, 1.1);
  const Vector d = smooth_disturbance(m, n);
  for (GainRule rule : {GainRule::adaptive, GainRule::fixed, GainRule::kalman}) {
    MimoKalmanOptions o;
    o.rule = rule;
    o.r_n = {5e-5, 2e-4, 1e-3};
    o.r_delta_d = 1e-6;
    o.kappa = 0.6;
    const MimoKalmanIlc group(lq, o);
    std::vector<KalmanIlc> siso;
    for (int i = 0; i < m; ++i) {
      LqWeights sw;
      sw.zeta = w.zeta;
      sw.delta_g = w.delta_g;
      sw.H = w.H[static_cast<std::size_t>(i)];
      KalmanOptions so;
      so.rule = rule;
      so.p0 = o.p0;
      so.r_n = o.r_n[static_cast<std::size_t>(i)];
      so.r_delta_d = o.r_delta_d;
      so.kappa = o.kappa;
      siso.emplace_back(make_dense_lq(diagonal[static_cast<std::size_t>(i)], sw, n), so);
    }
    LearningState gs = group.initial_state();
    std::vector<LearningState> ss;
    for (const auto& a : siso) ss.push_back(a.initial_state());
    for (int k = 0; k < 10; ++k) {
      // Every third trial the applied input differs from the computed one (clipped).
      Vector applied = gs.u;
      if (k % 3 == 2) applied = applied.cwiseMax(-0.5).cwiseMin(0.5);
      const Vector z = plant.filter(applied, n) + d + random_vector(rng, m * n, 0.01);
      const TrialReport gr = group.step(gs, z, k % 3 == 2 ? &applied : nullptr);
      ASSERT_EQ(gr.kappa_outputs.size(), m);
      for (int i = 0; i < m; ++i) {
        const auto seg = [&](const Vector& v) { return Vector(v.segment(i * n, n)); };
        const Vector ai = seg(applied);
        const TrialReport sr = siso[static_cast<std::size_t>(i)].step(
            ss[static_cast<std::size_t>(i)], seg(z), k % 3 == 2 ? &ai : nullptr);
        const LearningState& s = ss[static_cast<std::size_t>(i)];
        ILC_EXPECT_NEAR_REL(seg(gs.u), s.u, 1e-12);
        ILC_EXPECT_NEAR_REL(seg(gs.z_hat), s.z_hat, 1e-12);
        EXPECT_NEAR(gs.p_outputs[i], s.p, 1e-12 * s.p) << "rule " << static_cast<int>(rule);
        EXPECT_NEAR(gr.kappa_outputs[i], *sr.kappa, 1e-12);
        if (rule != GainRule::fixed) {
          // r_Delta comes from du = u_{k+1} - u_k, a difference of nearly equal vectors whose
          // rounding is relative to |u|, not |du|: 1e-11.
          EXPECT_NEAR(gr.r_delta_outputs[i], *sr.r_delta, 1e-11 * *sr.r_delta);
          EXPECT_NEAR(gr.p_outputs[i], *sr.p, 1e-12 * *sr.p);
        }
      }
      EXPECT_EQ(gs.p, 0.0);
      EXPECT_NEAR(*gr.kappa, gr.kappa_outputs.mean(), 1e-15);
    }
  }
}

// (b) The scalar gain on a group of identical axes with identical signals is the SISO
// KalmanIlc on each axis: the pooled r_Delta (divisor m (n-1)) is the SISO one.
TEST(MimoKalmanIlc, ScalarGainOnIdenticalAxesEqualsSiso) {
  std::mt19937_64 rng(1512);
  const Eigen::Index n = 30;
  const int m = 2;
  const TransferFunction g = random_stable(rng, 2, true, 0.95);
  const TransferFunction h = random_stable(rng, 2, false, 0.8);
  MimoLqWeights w;
  w.zeta = 15.0;
  w.delta_g = 0.4;
  w.H = {h};
  LqWeights sw;
  sw.zeta = w.zeta;
  sw.delta_g = w.delta_g;
  sw.H = h;
  const auto group_lq = make_dense_mimo_lq(TransferMatrix::diagonal({g, g}), w, n);
  const auto siso_lq = make_dense_lq(g, sw, n);
  for (GainRule rule : {GainRule::adaptive, GainRule::fixed, GainRule::kalman}) {
    MimoKalmanOptions o;
    o.rule = rule;
    o.gain = GainStructure::scalar;
    o.kappa = 0.7;
    KalmanOptions so;
    so.rule = rule;
    so.kappa = 0.7;
    const MimoKalmanIlc group(group_lq, o);
    const KalmanIlc siso(siso_lq, so);
    // KalmanIlc itself on the group: the same except the adaptive divisor, m n - 1.
    const KalmanIlc stacked_siso(group_lq, so);
    LearningState gs = group.initial_state(), ss = siso.initial_state(),
                  ks = stacked_siso.initial_state();
    EXPECT_EQ(gs.p_outputs.size(), 0);
    for (int k = 0; k < 10; ++k) {
      const Vector z1 =
          g.filter(1.05 * ss.u) + Vector::Constant(n, 0.3) + random_vector(rng, n, 0.01);
      Vector z(m * n);
      z << z1, z1;
      const TrialReport gr = group.step(gs, z);
      const TrialReport kr = stacked_siso.step(ks, z);
      const TrialReport sr = siso.step(ss, z1);
      for (int i = 0; i < m; ++i) {
        ILC_EXPECT_NEAR_REL(Vector(gs.u.segment(i * n, n)), ss.u, 1e-12);
        ILC_EXPECT_NEAR_REL(Vector(gs.z_hat.segment(i * n, n)), ss.z_hat, 1e-12);
      }
      EXPECT_NEAR(gs.p, ss.p, 1e-12 * ss.p);
      EXPECT_NEAR(*gr.kappa, *sr.kappa, 1e-12);
      EXPECT_EQ(gr.kappa_outputs.size(), 0);
      if (rule == GainRule::adaptive && k == 0) {
        // Same data on the first trial: KalmanIlc's model-error term is m (n-1) / (m n - 1)
        // times the pooled one.
        const double pooled = *gr.r_delta - o.r_delta_d, stacked = *kr.r_delta - so.r_delta_d;
        EXPECT_GT(pooled, 0.0);
        EXPECT_NEAR(stacked / pooled, double(m * (n - 1)) / double(m * n - 1), 1e-12);
      }
      if (rule != GainRule::adaptive) {
        ILC_EXPECT_NEAR_REL(ks.u, gs.u, 1e-12);
        EXPECT_NEAR(ks.p, gs.p, 1e-12 * gs.p);
      }
    }
  }
}

// (c) A coupled group against (5), (12), (13) and the p recursions written with dense matrices.
TEST(MimoKalmanIlc, CoupledGroupAgainstDenseFormulas) {
  std::mt19937_64 rng(1513);
  const Eigen::Index n = 24;
  int cases = 0;
  for (int m : {2, 3}) {
    for (GainStructure gain : {GainStructure::per_output, GainStructure::scalar}) {
      for (GainRule rule : {GainRule::adaptive, GainRule::kalman, GainRule::fixed}) {
        const TransferMatrix G = random_coupled(rng, m, 3);
        const MimoLqWeights w = group_weights(rng, 1);
        MimoKalmanOptions o;
        o.rule = rule;
        o.gain = gain;
        o.kappa = 0.8;
        if (gain == GainStructure::per_output) {
          o.r_n.clear();
          for (int i = 0; i < m; ++i) o.r_n.push_back(1e-4 * (1 + i));
        }
        const MimoKalmanIlc alg(make_dense_mimo_lq(G, w, n), o);

        const Eigen::Index N = m * n;
        const Matrix Gl = lifted_by_loops(G, n);
        Matrix Wu_inv = Matrix::Identity(N, N);
        for (int j = 0; j < m; ++j) Wu_inv.block(j * n, j * n, n, n) = zero_phase_matrix(w.H[0], n);
        const Matrix M = Wu_inv * Gl.transpose() * w.zeta;
        const Eigen::FullPivLU<Matrix> S(Matrix::Identity(N, N) + Gl * M);
        const int recursions = gain == GainStructure::per_output ? m : 1;
        Vector p = Vector::Constant(recursions, o.p0);
        Vector z_hat = Vector::Zero(N), u = Vector::Zero(N);

        LearningState s = alg.initial_state();
        const TransferMatrix plant = scaled(G, 0.9);
        const Vector d = smooth_disturbance(m, n);
        for (int k = 0; k < 10; ++k) {
          Vector applied = u;
          if (k == 4) applied *= 0.8;
          const Vector y = plant.filter(applied, n) + d + random_vector(rng, N, 0.01);
          alg.step(s, y, k == 4 ? &applied : nullptr);

          // K_k = diag(kappa^i I_n), rows of output i; r_n^i per recursion.
          Vector K(N);
          Vector kappa(recursions);
          for (int r = 0; r < recursions; ++r) {
            const double rn = recursions == 1 ? o.r_n[0] : o.r_n[static_cast<std::size_t>(r)];
            kappa[r] = rule == GainRule::fixed ? o.kappa : p[r] / (p[r] + rn);
          }
          for (int i = 0; i < m; ++i)
            K.segment(i * n, n).setConstant(kappa[recursions == 1 ? 0 : i]);
          const Vector z_next =
              z_hat + S.solve(Vector(K.asDiagonal() * (y - z_hat) - Gl * (applied - u)));
          const Vector u_next = -M * z_next;
          if (rule != GainRule::fixed) {
            const Vector Delta = w.delta_g * Gl * (u_next - applied);
            for (int r = 0; r < recursions; ++r) {
              const double rn = recursions == 1 ? o.r_n[0] : o.r_n[static_cast<std::size_t>(r)];
              double r_delta = o.r_delta_d;
              if (rule == GainRule::adaptive) {
                r_delta += recursions == 1 ? Delta.squaredNorm() / double(m * (n - 1))
                                           : Delta.segment(r * n, n).squaredNorm() / double(n - 1);
              }
              p[r] = p[r] * rn / (p[r] + rn) + r_delta;
            }
          }
          z_hat = z_next;
          u = u_next;
          ILC_EXPECT_NEAR_REL(s.z_hat, z_hat, 1e-9);
          ILC_EXPECT_NEAR_REL(s.u, u, 1e-9);
          if (recursions == 1) {
            EXPECT_NEAR(s.p, p[0], 1e-9 * p[0]);
          } else {
            ILC_EXPECT_NEAR_REL(s.p_outputs, p, 1e-9);
          }
        }
        ++cases;
      }
    }
  }
  EXPECT_EQ(cases, 12);
}

// (d) Two axes with strong coupling: decentralised learning (SISO KalmanIlc per axis on the
// diagonal model) stalls, the group's learns. Plant y_i = g (u_i + a u_j), a = 0.8, both with
// the paper's adaptive rule and defaults (p0 = 1e4, r_n = 5e-5, r_delta_d = 1e-6), zeta = 1e5,
// delta_g = 0.1, no noise. With near-inverse learning the decentralised error map has the
// factor 1 - kappa_k (1 - a) = 1 - 0.2 kappa_k on the direction z_1 - z_2 (and 1 - 1.8 kappa_k
// on z_1 + z_2), and kappa_k falls from 1 towards kappa_inf = 0.13: that direction crawls.
struct CouplingRun {
  std::vector<double> decentralised, group;  // |z_k|_2 of the stacked error, k = 0 .. 50
};

CouplingRun run_coupling() {
  const Eigen::Index n = 100;
  const double a = 0.8;
  const TransferFunction g({0.0, 0.5}, {1.0, -0.6});
  const TransferFunction ga({0.0, 0.5 * a}, {1.0, -0.6});
  const TransferMatrix plant({{g, ga}, {ga, g}});
  Vector d(2 * n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const double s =
        1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(t) / static_cast<double>(n));
    d[t] = s;
    d[n + t] = -0.5 * s;
  }
  MimoLqWeights w;
  w.zeta = 1e5;
  w.delta_g = 0.1;
  MimoKalmanOptions o;  // adaptive, p0 = 1e4, r_n = 5e-5, r_delta_d = 1e-6, per output
  const MimoKalmanIlc group(make_dense_mimo_lq(plant, w, n), o);
  LqWeights sw;
  sw.zeta = w.zeta;
  sw.delta_g = w.delta_g;
  const KalmanIlc axis(make_dense_lq(g, sw, n), KalmanOptions{});

  CouplingRun run;
  LearningState gs = group.initial_state();
  LearningState s1 = axis.initial_state(), s2 = axis.initial_state();
  for (int k = 0; k <= 50; ++k) {
    const Vector zg = plant.filter(gs.u, n) + d;
    Vector u(2 * n);
    u << s1.u, s2.u;
    const Vector zd = plant.filter(u, n) + d;
    run.group.push_back(zg.norm());
    run.decentralised.push_back(zd.norm());
    group.step(gs, zg);
    axis.step(s1, Vector(zd.head(n)));
    axis.step(s2, Vector(zd.tail(n)));
  }
  return run;
}

TEST(MimoKalmanIlc, CoupledPlantDecentralisedStallsGroupConverges) {
  const CouplingRun run = run_coupling();
  for (int k : {0, 1, 5, 10, 20, 50})
    std::printf("k = %2d  |z_k|_2 decentralised %.4e  group %.4e\n", k, run.decentralised[k],
                run.group[k]);
  // Same start.
  EXPECT_EQ(run.decentralised[0], run.group[0]);
  // Printed: decentralised 13.69, 10.95, 4.43, 1.59, 0.597, 0.234; group 13.69, then 2.09e-3
  // from k = 1 on (the floor of zeta = 1e5 on the weak direction u_1 - u_2).
  // The group removes the error in its first trial, to the regularisation floor, and stays.
  EXPECT_LT(run.group[1], 2e-4 * run.group[0]);
  for (int k = 1; k <= 50; ++k) EXPECT_LT(run.group[k], 2e-4 * run.group[0]) << k;
  // Decentralised learning crawls: after 20 trials 4 % of the start, after 50 still 1.7 %, over
  // 100 times the group's error.
  EXPECT_GT(run.decentralised[1], 0.75 * run.decentralised[0]);
  EXPECT_GT(run.decentralised[20], 0.03 * run.decentralised[0]);
  EXPECT_GT(run.decentralised[50], 0.01 * run.decentralised[0]);
  EXPECT_GT(run.decentralised[20], 250.0 * run.group[20]);
  EXPECT_GT(run.decentralised[50], 100.0 * run.group[50]);
}

// (e) Strong guarantee and one-line errors.
TEST(MimoKalmanIlc, RefusesBadInputsAndLeavesTheStateUnchanged) {
  std::mt19937_64 rng(1514);
  const Eigen::Index n = 12;
  const TransferMatrix G = random_coupled(rng, 2, 2);
  const auto lq = make_dense_mimo_lq(G, {}, n);
  const MimoKalmanIlc alg(lq, MimoKalmanOptions{});
  LearningState s = alg.initial_state();
  alg.step(s, random_vector(rng, 2 * n));
  const LearningState before = s;
  EXPECT_EQ(error_message([&] { alg.step(s, random_vector(rng, n)); }),
            "measured signal has 12 samples, expected 24");
  Vector bad = random_vector(rng, 2 * n);
  bad[3] = std::nan("");
  EXPECT_NE(error_message([&] { alg.step(s, bad); }).find("measured signal sample 3"),
            std::string::npos);
  const Vector short_applied = random_vector(rng, 5);
  EXPECT_EQ(error_message([&] { alg.step(s, random_vector(rng, 2 * n), &short_applied); }),
            "applied input has 5 samples, expected 24");
  EXPECT_EQ(s, before);
  EXPECT_TRUE(same_values(s.p_outputs, before.p_outputs));

  LearningState wrong = s;
  wrong.p_outputs = Vector::Constant(3, 1.0);
  EXPECT_EQ(error_message([&] { alg.step(wrong, random_vector(rng, 2 * n)); }),
            "learning state p_outputs has 3 entries, expected 2 (one per output)");
  wrong.p_outputs = Vector::Constant(2, 1.0);
  wrong.p_outputs[1] = -1.0;
  EXPECT_EQ(error_message([&] { alg.validate(wrong); }),
            "learning state p_outputs[1] -1 must be a finite number > 0");
  wrong = s;
  wrong.p = 2.0;
  EXPECT_EQ(error_message([&] { alg.validate(wrong); }),
            "learning state p 2 must be 0 for the per-output gain (p_outputs holds p_k^i)");
  MimoKalmanOptions scalar;
  scalar.gain = GainStructure::scalar;
  const MimoKalmanIlc scalar_alg(lq, scalar);
  EXPECT_EQ(error_message([&] { scalar_alg.validate(s); }),
            "learning state p 0 must be a finite number > 0");
  LearningState scalar_state = scalar_alg.initial_state();
  scalar_state.p_outputs = Vector::Ones(2);
  EXPECT_EQ(error_message([&] { scalar_alg.validate(scalar_state); }),
            "learning state p_outputs must be empty for the scalar gain, has 2 entries");

  MimoKalmanOptions o;
  o.r_n = {1e-4, 1e-4, 1e-4};
  EXPECT_EQ(error_message([&] { MimoKalmanIlc(lq, o); }),
            "r_n has 3 values, expected 1 or 2 (one per output)");
  o.r_n = {1e-4, 0.0};
  EXPECT_EQ(error_message([&] { MimoKalmanIlc(lq, o); }), "r_n[1] 0 must be a finite variance > 0");
  o.gain = GainStructure::scalar;
  EXPECT_EQ(error_message([&] { MimoKalmanIlc(lq, o); }),
            "r_n has 2 values, expected 1 for the scalar gain");
  o = MimoKalmanOptions{};
  o.rule = GainRule::fixed;
  o.kappa = 1.5;
  EXPECT_NE(error_message([&] { MimoKalmanIlc(lq, o); }).find("kappa 1.5"), std::string::npos);
  EXPECT_EQ(error_message([&] { MimoKalmanIlc(nullptr, MimoKalmanOptions{}); }),
            "MimoKalmanIlc needs a group LQ design, got none");
}

TEST(MimoKalmanIlc, StateRoundTripsThroughStateIoAndContinuesIdentically) {
  std::mt19937_64 rng(1515);
  const Eigen::Index n = 16;
  const MimoKalmanIlc alg(make_dense_mimo_lq(random_coupled(rng, 3, 2), {}, n),
                          MimoKalmanOptions{});
  LearningState s = alg.initial_state();
  for (int k = 0; k < 3; ++k) alg.step(s, random_vector(rng, 3 * n));
  const auto fields = flatten(s);
  ASSERT_EQ(fields.back().name, "p_outputs");
  LearningState back = restore_learning_state(fields);
  EXPECT_EQ(back, s);
  EXPECT_TRUE(same_values(back.p_outputs, s.p_outputs));
  alg.validate(back);
  const Vector y = random_vector(rng, 3 * n);
  alg.step(s, y);
  alg.step(back, y);
  EXPECT_TRUE(same_values(back.u, s.u));
  EXPECT_TRUE(same_values(back.p_outputs, s.p_outputs));
}

// ---------------------------------------------------------------------------------------------
// Norm-optimal and gradient ILC on a coupled group against the dense formulas on the block G.

TEST(MimoFamilies, NormOptimalOnACoupledGroupIsTheDenseClosedForm) {
  std::mt19937_64 rng(1516);
  const Eigen::Index n = 25;
  for (int m : {2, 3}) {
    const TransferMatrix G = random_coupled(rng, m, 3);
    const Matrix Gl = lifted_by_loops(G, n);
    const Eigen::Index N = m * n;
    for (double rho : {0.0, 0.3})
      for (Backend backend : {Backend::dense, Backend::structured}) {
        NormOptimalOptions o;
        o.error_weight = 4.0;
        o.input_weight = rho;
        o.change_weight = 0.5;
        const NormOptimalIlc alg = make_norm_optimal(G, o, n, backend);
        EXPECT_EQ(alg.lq().backend(), backend);
        EXPECT_EQ(alg.samples(), N);
        const Vector u = random_vector(rng, N), z = random_vector(rng, N), e = -z;
        LearningState s = alg.initial_state();
        s.u = u;
        alg.step(s, z);
        const double W = o.error_weight, lambda = o.change_weight;
        const Matrix GtG = Gl.transpose() * Gl;
        const Matrix A = W * GtG + (rho + lambda) * Matrix::Identity(N, N);
        const Vector rhs = (lambda * Matrix::Identity(N, N) + W * GtG) * u + W * Gl.transpose() * e;
        ILC_EXPECT_NEAR_REL(s.u, Vector(A.fullPivLu().solve(rhs)), 1e-9);
      }
    // With a weight filter: W_u = (H H^T)^-1 on every input.
    NormOptimalOptions o;
    o.error_weight = 2.0;
    o.input_weight = 0.1;
    o.change_weight = 1.0;
    o.weight_filter = random_stable(rng, 2, false, 0.7);
    const NormOptimalIlc alg = make_norm_optimal(G, o, n, Backend::dense);
    const Vector u = random_vector(rng, N), z = random_vector(rng, N);
    LearningState s = alg.initial_state();
    s.u = u;
    alg.step(s, z);
    const NormOptimalIlc structured = make_norm_optimal(G, o, n);
    LearningState s_structured = structured.initial_state();
    s_structured.u = u;
    structured.step(s_structured, z);
    ILC_EXPECT_NEAR_REL(s_structured.u, s.u, 1e-9);
    // The closed form multiplied through by W_u^-1 = blockdiag(H H^T), so that the test never
    // forms W_u, the inverse of the ill-conditioned H H^T:
    //   (W W_u^-1 G^T G + (rho + lambda) I) u_{k+1} = (lambda I + W W_u^-1 G^T G) u_k
    //                                                 + W W_u^-1 G^T e_k.
    Matrix Wu_inv = Matrix::Identity(N, N);
    for (int j = 0; j < m; ++j)
      Wu_inv.block(j * n, j * n, n, n) = zero_phase_matrix(*o.weight_filter, n);
    const Matrix WGtG = o.error_weight * Wu_inv * Gl.transpose() * Gl;
    const Matrix A = WGtG + (o.input_weight + o.change_weight) * Matrix::Identity(N, N);
    const Vector rhs = (o.change_weight * Matrix::Identity(N, N) + WGtG) * u -
                       o.error_weight * Wu_inv * Gl.transpose() * z;
    ILC_EXPECT_NEAR_REL(s.u, Vector(A.fullPivLu().solve(rhs)), 1e-9);
  }
  NormOptimalOptions bad;
  bad.error_weight = 0.0;
  std::mt19937_64 rng2(1);
  EXPECT_EQ(error_message([&] { make_norm_optimal(random_coupled(rng2, 2, 1), bad, 10); }),
            "error_weight 0 must be a finite number > 0");
  EXPECT_EQ(error_message([&] { NormOptimalIlc(LqOperatorPtr(), NormOptimalOptions{}); }),
            "NormOptimalIlc needs an LQ design, got none");
}

TEST(MimoFamilies, GradientOnACoupledGroupIsTheDenseFormulaWithTheBlockStepBound) {
  std::mt19937_64 rng(1517);
  const Eigen::Index n = 30;
  const int m = 2;
  const Eigen::Index N = m * n;
  const TransferMatrix G = random_coupled(rng, m, 3);
  const Matrix Gl = lifted_by_loops(G, n);
  const double sigma = Eigen::JacobiSVD<Matrix>(Gl).singularValues()[0];
  for (Backend backend : {Backend::dense, Backend::structured}) {
    const auto op = make_model_operator(G, n, backend);
    // One step: u_{k+1} = u_k + beta G^T e_k.
    GradientOptions fixed;
    fixed.beta = 0.7;
    const GradientIlc alg(op, fixed);
    const Vector u = random_vector(rng, N), z = random_vector(rng, N);
    LearningState s = alg.initial_state();
    s.u = u;
    alg.step(s, z);
    ILC_EXPECT_NEAR_REL(s.u, Vector(u + 0.7 * Gl.transpose() * (-z)), 1e-12);
    // Steepest descent: beta_k = |G^T e|^2 / |G G^T e|^2.
    GradientOptions steep;
    steep.rule = StepRule::steepest;
    const GradientIlc sd(op, steep);
    LearningState t = sd.initial_state();
    t.u = u;
    sd.step(t, z);
    const Vector g = Gl.transpose() * (-z);
    const double beta = g.squaredNorm() / (Gl * g).squaredNorm();
    ILC_EXPECT_NEAR_REL(t.u, Vector(u + beta * g), 1e-11);

    // On the true plant, e_{k+1} = (I - beta G G^T) e_k: monotonic below 2 / |G|^2 (and the
    // steepest step), growing above it.
    const Vector r = random_vector(rng, N);
    auto run = [&](const GradientIlc& a, int trials) {
      std::vector<double> norms;
      LearningState st = a.initial_state();
      for (int k = 0; k < trials; ++k) {
        const Vector zk = Gl * st.u - r;
        norms.push_back(zk.norm());
        a.step(st, zk);
      }
      return norms;
    };
    GradientOptions below;
    below.beta = 1.9 / (sigma * sigma);
    GradientOptions above;
    above.beta = 2.1 / (sigma * sigma);
    for (const auto& norms : {run(GradientIlc(op, below), 60), run(sd, 60)})
      for (std::size_t k = 1; k < norms.size(); ++k)
        EXPECT_LE(norms[k], norms[k - 1] * (1 + 1e-12));
    const auto grows = run(GradientIlc(op, above), 200);
    EXPECT_GT(grows.back(), 10.0 * grows.front());
  }
}

// p_outputs belongs to MimoKalmanIlc's per-output gain: == compares it, and every other
// algorithm refuses a state that carries it instead of ignoring it.
TEST(MimoKalmanIlc, PerOutputStateIsComparedAndRefusedByTheSisoAlgorithms) {
  const TransferFunction g({0.0, 0.1}, {1.0, -0.9});
  const Eigen::Index n = 20;
  LearningState a;
  a.u = Vector::Zero(n);
  LearningState b = a;
  b.p_outputs = Vector::Constant(2, 1.0);
  EXPECT_NE(a, b);
  const KalmanIlc kalman(make_lq(g, LqWeights{}, n), KalmanOptions{});
  LearningState k = kalman.initial_state();
  k.p_outputs = Vector::Constant(1, 1.0);
  EXPECT_EQ(::ilc::testing::error_message([&] { kalman.validate(k); }),
            "learning state p_outputs must be empty for adaptive (it belongs to a group's "
            "per-output gain)");
  GradientOptions go;
  const GradientIlc gradient(make_model_operator(g, n), go);
  LearningState s = gradient.initial_state();
  s.p_outputs = Vector::Constant(1, 1.0);
  EXPECT_EQ(::ilc::testing::error_message([&] { gradient.validate(s); }),
            "learning state p_outputs must be empty for gradient (it belongs to a group's "
            "per-output gain)");
}

TEST(MimoLq, MakeMimoLqChoosesTheBackend) {
  const TransferMatrix G(
      {{TransferFunction({0.0, 0.1}, {1.0, -0.9}), TransferFunction::gain(0.0)},
       {TransferFunction({0.0, 0.05}, {1.0, -0.5}), TransferFunction({0.0, 0.2}, {1.0, -0.8})}});
  MimoLqWeights w;
  w.zeta = 10.0;
  const Eigen::Index n = 30;
  const MimoLqOperatorPtr automatic = make_mimo_lq(G, w, n);
  const MimoLqOperatorPtr dense = make_mimo_lq(G, w, n, Backend::dense);
  EXPECT_EQ(automatic->backend(), Backend::structured);
  EXPECT_EQ(dense->backend(), Backend::dense);
  const Vector v = Vector::LinSpaced(2 * n, -1.0, 1.0);
  ILC_EXPECT_NEAR_REL(automatic->solve_S(v), dense->solve_S(v), 1e-12);
}

}  // namespace
}  // namespace ilc
