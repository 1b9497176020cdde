// The structured (O(n)) LQ backend against the dense lifted reference and against an
// independent extended-precision solve (docs/structured-backend.md).
#include <cmath>
#include <cstdio>
#include <string>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::near_relative;
using ilc::testing::random_stable;
using ilc::testing::random_vector;
using ilc::testing::relative_error;

/// One randomised design of the sweeps.
struct Case {
  TransferFunction G = TransferFunction::gain(1.0);
  LqWeights w;
  Eigen::Index n = 2;
  std::string text;
};

/// Orders 1-4, b0 = 0 and b0 != 0, every third model lightly damped (poles up to |p| = 0.99),
/// Butterworth H of orders 1-4 with random cutoffs (none for every fourth case), zeta in
/// [1e-2, 1e6] log-uniform, delta_g in [0, 1].
Case random_case(std::mt19937_64& rng, int i, Eigen::Index n) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Case c;
  const int order = 1 + i % 4;
  const bool strictly_proper = (i / 4) % 2 == 0;
  const double max_radius = i % 3 == 0 ? 0.99 : 0.9;
  c.G = random_stable(rng, order, strictly_proper, max_radius);
  int h_order = 0;
  double cutoff = 0.0;
  if (i % 4 != 3) {
    h_order = 1 + static_cast<int>(U(rng) * 4.0) % 4;
    cutoff = 0.05 + 0.9 * U(rng);
    c.w.H = butterworth(h_order, cutoff);
  }
  c.w.zeta = std::pow(10.0, -2.0 + 8.0 * U(rng));
  c.w.delta_g = U(rng);
  c.n = n;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "case %d: G order %d%s (max |pole| %.2f), H %s order %d cutoff %.3f, zeta %.4g, "
                "delta_g %.3f, n %ld",
                i, order, strictly_proper ? " b0 = 0" : " b0 != 0", max_radius,
                h_order ? "Butterworth" : "none", h_order, cutoff, c.w.zeta, c.w.delta_g,
                static_cast<long>(n));
  c.text = buf;
  return c;
}

/// S^-1 v in long double from the exact Markov parameters of F = G H: the reference that
/// neither backend's double rounding touches.
Vector reference_solve(const Case& c, const Vector& v) {
  using LD = long double;
  using MatrixL = Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorL = Eigen::Matrix<LD, Eigen::Dynamic, 1>;
  const TransferFunction F = c.w.H ? c.G.series(*c.w.H) : c.G;
  const Eigen::Index n = c.n;
  VectorL g(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    LD s = static_cast<std::size_t>(t) < F.num().size() ? F.num()[t] : 0.0L;
    for (std::size_t i = 1; i < F.den().size() && static_cast<Eigen::Index>(i) <= t; ++i)
      s -= static_cast<LD>(F.den()[i]) * g[t - static_cast<Eigen::Index>(i)];
    g[t] = s;
  }
  MatrixL Fl = MatrixL::Zero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) Fl.col(j).tail(n - j) = g.head(n - j);
  MatrixL S = MatrixL::Identity(n, n);
  S.selfadjointView<Eigen::Lower>().rankUpdate(Fl, static_cast<LD>(c.w.zeta));
  const VectorL x = S.llt().solve(v.cast<LD>());
  return x.cast<double>();
}

/// An upper bound of the condition number of S = I + zeta F F^T: 1 + zeta |F|_1 |F|_inf
/// (both norms are the l1 norm of the Markov parameters for lower-triangular Toeplitz F).
double condition_bound(const Case& c) {
  const TransferFunction F = c.w.H ? c.G.series(*c.w.H) : c.G;
  const double l1 = F.markov(c.n).cwiseAbs().sum();
  return 1.0 + c.w.zeta * l1 * l1;
}

constexpr double kTol = 1e-9;
constexpr double kEps = 2.220446049250313e-16;

TEST(StructuredLq, ReportsItsBackendAndSize) {
  LqWeights w;
  w.zeta = 10.0;
  w.H = butterworth(2, 0.2);
  const auto lq = make_structured_lq(ilc::testing::paper_model(), w, 100);
  EXPECT_EQ(lq->backend(), Backend::structured);
  EXPECT_EQ(lq->samples(), 100);
  EXPECT_EQ(make_lq(ilc::testing::paper_model(), w, 100)->backend(), Backend::structured);
}

/// |S x| formed by filtering (x + zeta F F^T x) for manufactured solutions at large n.
Vector apply_S(const Case& c, const Vector& x) {
  const TransferFunction F = c.w.H ? c.G.series(*c.w.H) : c.G;
  return x + c.w.zeta * F.filter(F.filter_adjoint(x));
}

// Every operation against the dense lifted backend over the seeded sweep. The products
// (apply_G, control, model_error_energy) are exact filtering. For solve_S both backends are
// backward stable, so each is within a small multiple of eps cond(S) of the exact solution; the
// structured one is additionally checked against a long-double reference (n <= 250), which shows
// that the remaining difference to dense is the dense solve's rounding.
TEST(StructuredLq, OperationsMatchDenseOnRandomDesigns) {
  std::mt19937_64 rng(20260102);
  const Eigen::Index sizes[] = {2, 3, 17, 250, 2000};
  int i = 0, cases = 0;
  double worst_products = 0.0, worst_solve = 0.0, worst_reference = 0.0, worst_dense_ref = 0.0;
  for (const Eigen::Index n : sizes) {
    for (int rep = 0; rep < (n > 1000 ? 4 : 24); ++rep, ++i, ++cases) {
      const Case c = random_case(rng, i, n);
      SCOPED_TRACE(c.text);
      const auto s = make_structured_lq(c.G, c.w, n);
      const auto d = make_dense_lq(c.G, c.w, n);
      const Vector x = random_vector(rng, n);
      Vector e_s(1), e_d(1);
      e_s[0] = s->model_error_energy(x);
      e_d[0] = d->model_error_energy(x);
      EXPECT_TRUE(near_relative(s->apply_G(x), d->apply_G(x), kTol));
      EXPECT_TRUE(near_relative(s->control(x), d->control(x), kTol));
      EXPECT_TRUE(near_relative(e_s, e_d, kTol));
      worst_products =
          std::max({worst_products, relative_error(s->apply_G(x), d->apply_G(x)),
                    relative_error(s->control(x), d->control(x)), relative_error(e_s, e_d)});

      const Vector ys = s->solve_S(x);
      const Vector yd = d->solve_S(x);
      EXPECT_TRUE(near_relative(ys, yd, kTol));
      worst_solve = std::max(worst_solve, relative_error(ys, yd));
      if (n <= 250) {
        const Vector yr = reference_solve(c, x);
        const double err = relative_error(ys, yr);
        worst_reference = std::max(worst_reference, err);
        worst_dense_ref = std::max(worst_dense_ref, relative_error(yd, yr));
        EXPECT_LE(err, std::max(1e-13, 100.0 * kEps * condition_bound(c)));
      }
    }
  }
  std::printf(
      "[ structured ] %d designs: products vs dense worst %.3g; solve_S vs dense worst %.3g; "
      "vs long-double reference (n <= 250): structured %.3g, dense %.3g\n",
      cases, worst_products, worst_solve, worst_reference, worst_dense_ref);
}

/// One run of KalmanIlc with both backends fed the same measurements: the plant is the model
/// with a 20 % gain error, the disturbance a low-pass filtered random signal that drifts a little
/// from trial to trial, and the measurement noise white. The measured data come from the dense
/// run's input, so both algorithms see identical y_k.
struct RunErrors {
  double u = 0.0, kappa = 0.0, p = 0.0;
};

RunErrors compare_runs(const Case& c, GainRule rule, int trials, std::uint64_t seed,
                       bool print = false) {
  std::mt19937_64 rng(seed);
  KalmanOptions o;
  o.rule = rule;
  o.p0 = 1e4;
  o.r_n = 1e-4;
  o.r_delta_d = 1e-6;
  o.kappa = 0.7;
  const KalmanIlc dense(make_dense_lq(c.G, c.w, c.n), o);
  const KalmanIlc structured(make_structured_lq(c.G, c.w, c.n), o);
  LearningState sd = dense.initial_state(), ss = structured.initial_state();
  const TransferFunction smooth = butterworth(2, 0.1);
  Vector d = smooth.filter(random_vector(rng, c.n));
  RunErrors worst;
  for (int k = 0; k < trials; ++k) {
    const Vector y = 1.2 * c.G.filter(sd.u) + d + random_vector(rng, c.n, 1e-2);
    const TrialReport rd = dense.step(sd, y);
    const TrialReport rs = structured.step(ss, y);
    const double eu = relative_error(ss.u, sd.u);
    const double ek = std::abs(*rs.kappa - *rd.kappa) / std::abs(*rd.kappa);
    const double ep = rule == GainRule::fixed ? 0.0 : std::abs(ss.p - sd.p) / std::abs(sd.p);
    worst.u = std::max(worst.u, eu);
    worst.kappa = std::max(worst.kappa, ek);
    worst.p = std::max(worst.p, ep);
    if (print) std::printf("  k %2d: u %.3g kappa %.3g p %.3g\n", k, eu, ek, ep);
    d += smooth.filter(random_vector(rng, c.n, 1e-3));
  }
  return worst;
}

// Whole runs of the three gain rules: u_{k+1}, kappa_k and p_k agree to 1e-9 relative over 25
// iterations.
TEST(StructuredLq, KalmanIlcRunsMatchDense) {
  std::mt19937_64 rng(20260103);
  const Eigen::Index sizes[] = {2, 3, 17, 250, 2000};
  const GainRule rules[] = {GainRule::adaptive, GainRule::fixed, GainRule::kalman};
  const char* rule_names[] = {"adaptive", "fixed", "kalman"};
  int i = 0;
  RunErrors worst;
  for (const Eigen::Index n : sizes) {
    for (int rep = 0; rep < (n > 1000 ? 2 : 6); ++rep, ++i) {
      const Case c = random_case(rng, i, n);
      const int r = i % 3;
      SCOPED_TRACE(c.text + ", rule " + rule_names[r]);
      const RunErrors e = compare_runs(c, rules[r], 25, 1000 + i);
      EXPECT_LE(e.u, kTol);
      EXPECT_LE(e.kappa, kTol);
      EXPECT_LE(e.p, kTol);
      worst.u = std::max(worst.u, e.u);
      worst.kappa = std::max(worst.kappa, e.kappa);
      worst.p = std::max(worst.p, e.p);
    }
  }
  std::printf("[ structured ] KalmanIlc, 25 trials, %d runs: worst u %.3g, kappa %.3g, p %.3g\n", i,
              worst.u, worst.kappa, worst.p);
}

// The paper's design (Section V-C) with the adaptive rule, the case the CLI runs by default.
TEST(StructuredLq, PaperDesignRunMatchesDense) {
  Case c;
  c.G = ilc::testing::paper_model();
  c.w = ilc::testing::paper_weights();
  c.n = 1000;
  const RunErrors e = compare_runs(c, GainRule::adaptive, 30, 7);
  EXPECT_LE(e.u, kTol);
  EXPECT_LE(e.kappa, kTol);
  EXPECT_LE(e.p, kTol);
}

// The agreement does not degrade with the horizon: for the same lightly damped design, the
// difference to dense at n = 2000 is within 10x of that at n = 250, and the structured solve of
// a manufactured problem (x given, v = S x by filtering) is as accurate at n = 200000 as at
// n = 2000.
TEST(StructuredLq, AgreementDoesNotDegradeWithHorizon) {
  Case c;
  c.G = TransferFunction({0.0, 0.05, 0.03}, {1.0, -2.0 * 0.99 * std::cos(0.1), 0.99 * 0.99});
  c.w.zeta = 1e4;
  c.w.H = butterworth(2, 0.2);
  c.w.delta_g = 0.5;
  std::mt19937_64 rng(20260104);
  double solve_err[2], run_err[2];
  const Eigen::Index sizes[] = {250, 2000};
  for (int j = 0; j < 2; ++j) {
    c.n = sizes[j];
    const Vector v = random_vector(rng, c.n);
    solve_err[j] = relative_error(make_structured_lq(c.G, c.w, c.n)->solve_S(v),
                                  make_dense_lq(c.G, c.w, c.n)->solve_S(v));
    run_err[j] = compare_runs(c, GainRule::adaptive, 20, 11).u;
  }
  std::printf(
      "[ structured ] lightly damped, zeta 1e4: solve_S vs dense %.3g (n 250) %.3g (n 2000);"
      " run u %.3g (n 250) %.3g (n 2000)\n",
      solve_err[0], solve_err[1], run_err[0], run_err[1]);
  EXPECT_LE(solve_err[1], 10.0 * std::max(solve_err[0], 1e-15));
  EXPECT_LE(run_err[1], 10.0 * std::max(run_err[0], 1e-15));

  double manufactured[2];
  const Eigen::Index long_sizes[] = {2000, 200000};
  for (int j = 0; j < 2; ++j) {
    c.n = long_sizes[j];
    const Vector x = random_vector(rng, c.n);
    const Vector y = make_structured_lq(c.G, c.w, c.n)->solve_S(apply_S(c, x));
    manufactured[j] = (y - x).norm() / x.norm();
  }
  std::printf("[ structured ] manufactured solution |y - x| / |x|: %.3g (n 2000) %.3g (n 200000)\n",
              manufactured[0], manufactured[1]);
  EXPECT_LE(manufactured[1], 10.0 * std::max(manufactured[0], 1e-15));
}

// Large zeta (up to 1e8) with lightly damped poles: the solve stays at the accuracy the problem's
// conditioning allows, checked against the long-double reference.
TEST(StructuredLq, LargeZetaStaysAccurate) {
  std::mt19937_64 rng(20260105);
  for (const double zeta : {1e3, 1e5, 1e6, 1e8}) {
    Case c;
    c.G = random_stable(rng, 3, true, 0.99);
    c.w.zeta = zeta;
    c.w.H = butterworth(4, 0.3);
    c.n = 200;
    SCOPED_TRACE("zeta " + std::to_string(zeta));
    const Vector v = random_vector(rng, c.n);
    const Vector yr = reference_solve(c, v);
    const double err = relative_error(make_structured_lq(c.G, c.w, c.n)->solve_S(v), yr);
    EXPECT_LE(err, std::max(1e-13, 100.0 * kEps * condition_bound(c)));
    std::printf("[ structured ] zeta %.0e: solve_S vs long double %.3g (cond bound %.3g)\n", zeta,
                err, condition_bound(c));
  }
}

// A low cutoff clusters the poles of H near 1 (4th-order Butterworth at 0.02 of Nyquist): the
// companion coordinates are then badly conditioned and the Riccati recursion needs its extended
// precision. Both backends are compared with the long-double reference; both lose about the same
// (~1e-12) to filtering in these coordinates, so the structured error is asserted to be within
// 10x of the dense one.
TEST(StructuredLq, LowCutoffButterworthStaysAccurate) {
  std::mt19937_64 rng(20260107);
  for (const double zeta : {1e-2, 1.0, 1e4}) {
    Case c;
    c.G = TransferFunction({0.0, 0.01}, {1.0, -0.99});
    c.w.zeta = zeta;
    c.w.H = butterworth(4, 0.02);
    c.n = 250;
    SCOPED_TRACE("zeta " + std::to_string(zeta));
    const Vector v = random_vector(rng, c.n);
    const Vector yr = reference_solve(c, v);
    const Vector ys = make_structured_lq(c.G, c.w, c.n)->solve_S(v);
    const Vector yd = make_dense_lq(c.G, c.w, c.n)->solve_S(v);
    std::printf(
        "[ structured ] Butterworth(4, 0.02), zeta %.0e: vs long double structured %.3g,"
        " dense %.3g\n",
        zeta, relative_error(ys, yr), relative_error(yd, yr));
    EXPECT_LE(relative_error(ys, yr), std::max(1e-13, 10.0 * relative_error(yd, yr)));
    EXPECT_TRUE(near_relative(ys, yd, kTol));
  }
}

// The kernels are unrolled for orders up to 12; F of order 14 takes the generic loops, static
// gains (order 0) the scalar path, and a static G with a dynamic H the mixed one.
TEST(StructuredLq, GenericAndStaticOrdersMatchDense) {
  std::mt19937_64 rng(20260106);
  Case cases[3];
  cases[0].G = random_stable(rng, 6, true, 0.95);
  cases[0].w.H = butterworth(8, 0.3);
  cases[1].G = TransferFunction::gain(2.0);
  cases[2].G = TransferFunction::gain(-0.5);
  cases[2].w.H = butterworth(3, 0.4);
  for (Case& c : cases) {
    c.w.zeta = 1e2;
    c.w.delta_g = 0.25;
    c.n = 300;
    const auto s = make_structured_lq(c.G, c.w, c.n);
    const auto d = make_dense_lq(c.G, c.w, c.n);
    const Vector x = random_vector(rng, c.n);
    EXPECT_TRUE(near_relative(s->apply_G(x), d->apply_G(x), kTol));
    EXPECT_TRUE(near_relative(s->control(x), d->control(x), kTol));
    EXPECT_TRUE(near_relative(s->solve_S(x), d->solve_S(x), kTol));
    EXPECT_NEAR(s->model_error_energy(x), d->model_error_energy(x),
                kTol * d->model_error_energy(x));
  }
}

TEST(StructuredLq, RejectsExplicitMatricesAndBadSizes) {
  const TransferFunction G = ilc::testing::paper_model();
  const Eigen::Index n = 10;
  const auto expect_message = [&](const LqWeights& w, Eigen::Index samples,
                                  const std::string& part) {
    try {
      make_structured_lq(G, w, samples);
      ADD_FAILURE() << "no exception, expected one naming " << part;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  LqWeights w;
  w.W_z = Matrix::Identity(n, n);
  expect_message(w, n, "W_z");
  w = LqWeights{};
  w.W_u_inv = Matrix::Identity(n, n);
  expect_message(w, n, "W_u_inv");
  w = LqWeights{};
  w.Delta_G = Matrix::Identity(n, n);
  expect_message(w, n, "Delta_G");
  expect_message(LqWeights{}, 1, "n 1");
  w = LqWeights{};
  w.zeta = -1.0;
  expect_message(w, n, "zeta");
  w = LqWeights{};
  w.delta_g = std::nan("");
  expect_message(w, n, "delta_g");
  // Wrong signal length.
  const auto lq = make_structured_lq(G, LqWeights{}, n);
  EXPECT_THROW(lq->solve_S(Vector::Zero(n + 1)), InvalidArgument);
  EXPECT_THROW(lq->control(Vector::Zero(n - 1)), InvalidArgument);
}

// Sizes are checked once, at the LqOperator boundary, the same way for both backends (the
// dense backend used to read out of bounds on a short vector).
TEST(LqOperatorBoundary, BothBackendsRejectWrongLengthsWithTheSameMessage) {
  const Eigen::Index n = 10;
  for (const Backend b : {Backend::dense, Backend::structured}) {
    const auto lq = make_lq(ilc::testing::paper_model(), ilc::testing::paper_weights(), n, b);
    Vector out;
    EXPECT_EQ(ilc::testing::error_message([&] { lq->apply_G(Vector::Zero(n - 1), out); }),
              "apply_G: x has 9 samples, expected 10");
    EXPECT_EQ(ilc::testing::error_message([&] { lq->control(Vector::Zero(n + 1)); }),
              "control: z_hat has 11 samples, expected 10");
    EXPECT_EQ(ilc::testing::error_message([&] { lq->solve_S(Vector::Zero(0)); }),
              "solve_S: v has 0 samples, expected 10");
    EXPECT_EQ(ilc::testing::error_message([&] { lq->model_error_energy(Vector::Zero(3)); }),
              "model_error_energy: du has 3 samples, expected 10");
    // out of another size is resized, not rejected.
    out = Vector::Zero(2);
    lq->apply_G(Vector::Ones(n), out);
    EXPECT_EQ(out.size(), n);
  }
}

}  // namespace
}  // namespace ilc
