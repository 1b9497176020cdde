// A short experiment: learning reduces the motor-side error, and the output folder is complete.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <ilc/design.hpp>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "ilc/robot/experiment.hpp"
#include "ilc/robot/report.hpp"

namespace ilc::robot {
namespace {

const ComparisonResult& short_run() {
  static const ComparisonResult result = [] {
    ExperimentOptions o;  // both designs, every algorithm
    o.iterations = 4;
    o.seed = 3;
    o.noise_trials = 2;
    o.true_loop.trials = 2;  // one trial fitted, one for the spectral estimate
    return run_comparison(o);
  }();
  return result;
}

std::vector<double> norms(const ComparisonResult& r, const std::string& e, const std::string& a,
                          int m, const std::string& design = "paper") {
  std::vector<double> v;
  for (const auto& x : r.iterations) {
    if (x.design == design && x.experiment == e && x.algorithm == a && x.motor == m)
      v.push_back(x.motor_2);
  }
  return v;
}

const DesignValues& design_of(const ComparisonResult& r, const std::string& name) {
  for (const auto& d : r.designs) {
    if (d.name == name) return d;
  }
  throw std::runtime_error("no design " + name);
}

// One short run serves several checks (ctest runs every TEST in its own process, and the run
// is the expensive part): the helpers below are called from ShortExperiment.
void identified_models_are_stable_first_order_with_unit_gain(const ComparisonResult& r) {
  ASSERT_EQ(r.models.size(), 6u);
  for (const auto& m : r.models) {
    EXPECT_GT(m.model.a, 0.8) << m.experiment << " motor " << m.motor;
    EXPECT_LT(m.model.a, 0.99) << m.experiment << " motor " << m.motor;
    EXPECT_NEAR(m.model.static_gain(), 1.0, 0.2) << m.experiment << " motor " << m.motor;
  }
}

void learning_reduces_the_motor_side_error(const ComparisonResult& r) {
  for (const std::string e : {"exp1", "exp2"}) {
    for (int m = 1; m <= 3; ++m) {
      // The paper expects all three algorithms to learn in the first iterations.
      for (const std::string a : {"adaptive", "fixed_gain", "traditional"}) {
        const auto y = norms(r, e, a, m);
        ASSERT_EQ(y.size(), 4u) << e << " " << a << " motor " << m;
        EXPECT_LT(y[1], 0.7 * y[0])
            << e << " " << a << " motor " << m << ": |y_1|_2 " << y[1] << " vs |y_0|_2 " << y[0];
      }
      // The adaptive ILC of the paper's design keeps reducing it.
      const auto y = norms(r, e, "adaptive", m);
      EXPECT_LT(y[3], 0.5 * y[0]) << e << " adaptive motor " << m;
      EXPECT_LE(y[3], y[1]) << e << " adaptive motor " << m;
      // The procedure design learns in the first iteration too (its kappa_k stays near 1
      // afterwards, and on most motors the error grows again: docs/robot-experiment.md).
      const auto yp = norms(r, e, "adaptive", m, "procedure");
      ASSERT_EQ(yp.size(), 4u);
      EXPECT_LT(yp[1], 0.7 * yp[0]) << e << " procedure adaptive motor " << m;
    }
  }
}

// kappa_0 = p0 / (p0 + r_n) of each motor's design (the recursion's first step only), the fixed
// gain at its kappa, no kappa for the traditional ILC.
void kappa_0_fixed_gain_and_traditional_kappa(const ComparisonResult& r) {
  for (const auto& x : r.iterations) {
    if (x.algorithm == "adaptive" && x.iteration == 0) {
      const AxisDesign& a = design_of(r, x.design).axis(x.experiment, x.motor);
      EXPECT_NEAR(x.kappa, 1e4 / (1e4 + a.r_n), 1e-12);
    }
    if (x.algorithm == "fixed_gain") {
      EXPECT_DOUBLE_EQ(x.kappa, 0.99);
    }
    if (x.algorithm == "traditional") {
      EXPECT_TRUE(std::isnan(x.kappa));
    }
  }
}

void writes_the_output_folder(const ComparisonResult& r);

// The true loop's ARX fit against the spectral estimate of other trials (TrueLoopSettings:
// median relative deviation below the tolerance 0.1 up to 0.2 of Nyquist, 25 Hz, which holds
// the link modes; the largest deviation, near an antiresonance where |P_hat| is small, below
// kTrueLoopMaxDeviation).
constexpr double kTrueLoopMaxDeviation = 1.0;
void true_loops_agree_with_their_spectral_estimates(const ComparisonResult& r) {
  ASSERT_EQ(r.true_loops.size(), 6u);
  for (const TrueLoop& t : r.true_loops) {
    EXPECT_GT(t.deviation.bins, 50) << t.experiment << " motor " << t.motor;
    EXPECT_LT(t.deviation.median, r.options.true_loop.tolerance)
        << t.experiment << " motor " << t.motor;
    EXPECT_LT(t.deviation.max, kTrueLoopMaxDeviation) << t.experiment << " motor " << t.motor;
    EXPECT_GT(t.fit_percent, 90.0) << t.experiment << " motor " << t.motor;
  }
  // One check per design, experiment, algorithm and motor.
  EXPECT_EQ(r.checks.size(), 2u * 2u * 3u * 3u);
}

// The procedure design: r_n measured, r_Delta_d such that the recursion p_{k+1} = p_next(p_k)
// settles at kappa_inf = 0.10. Iterating the recursion to its fixed point is independent of
// the closed form r_delta_d_for_kappa used to choose the value.
void procedure_design_reaches_kappa_inf_by_the_recursion(const ComparisonResult& r) {
  const DesignValues& d = design_of(r, "procedure");
  ASSERT_EQ(d.axes.size(), 6u);
  for (const AxisDesign& a : d.axes) {
    double p = d.p0;
    for (int k = 0; k < 100000; ++k) {
      const double next = p_next(p, a.r_n, a.r_delta_d);
      if (next == p) break;
      p = next;
    }
    EXPECT_NEAR(kappa_of(p, a.r_n), 0.10, 1e-12) << a.experiment << " motor " << a.motor;
    EXPECT_GT(a.noise_degrees, 0);
  }
  // The paper design keeps the paper's numbers.
  for (const AxisDesign& a : design_of(r, "paper").axes) {
    EXPECT_EQ(a.r_n, 5e-5);
    EXPECT_EQ(a.r_delta_d, 1e-6);
  }
}

// What the measured r_n is: with u = 0 every trial repeats but for the encoder noise w
// (variance sigma^2 + Delta^2/12), which reaches y through the loop's sensitivity S: y = S w
// plus the response to the torque noise the velocity loop makes of w. By Bode's sensitivity
// integral the mean of log|S| over frequency is >= 0, so by Jensen the mean of |S|^2 is >= 1:
// r_n is at least the encoder variance (less the estimate's own error). The upper bound is only
// a sanity check (an order of magnitude); the default run measures 2.2-3.8 times.
void measured_r_n_is_the_encoder_noise(const ComparisonResult& r) {
  const double var = r.encoder.error_variance();
  for (const AxisDesign& a : design_of(r, "procedure").axes) {
    EXPECT_GT(a.r_n, (1.0 - 4.0 * a.noise_relative_std) * var)
        << a.experiment << " motor " << a.motor;
    EXPECT_LT(a.r_n, 10.0 * var) << a.experiment << " motor " << a.motor;
  }
}

// Runs whose design values coincide are shared (the traditional ILC uses no Kalman variance);
// runs that depend on r_n, r_Delta_d are not.
void designs_share_only_identical_runs(const ComparisonResult& r) {
  for (const std::string e : {"exp1", "exp2"}) {
    for (int m = 1; m <= 3; ++m) {
      EXPECT_EQ(norms(r, e, "traditional", m, "paper"), norms(r, e, "traditional", m, "procedure"));
      EXPECT_EQ(norms(r, e, "fixed_gain", m, "paper"), norms(r, e, "fixed_gain", m, "procedure"));
      EXPECT_NE(norms(r, e, "adaptive", m, "paper")[1], norms(r, e, "adaptive", m, "procedure")[1]);
    }
  }
}

// The 3 x 3 models (issue 15): the fit's figures of merit recomputed from the stored validation
// trial with the ARX recursions written out (independent of TransferMatrix::filter and of
// one_step_prediction), the SISO models the same way; the coupled model reproduces each motor's
// response to an excitation it was not fitted to, and on its own trial it predicts one step
// better than the SISO model (least squares over a set that holds it); the peak ratio equals
// sup |B_ij / A_i| / sup |B_ii / A_i| evaluated here from the coefficients. The order is the
// one choose_group_order gives on the stored candidates, and the stored candidate of that order
// is the model's validation fit.
constexpr double kGroupValidationFit = 75.0;  // % (seed 1: 80.2 - 94.1 at order 1)
void group_models_reproduce_the_validation_trial(const ComparisonResult& r) {
  ASSERT_EQ(r.groups.size(), 2u);
  for (const IdentifiedGroup& g : r.groups) {
    ASSERT_EQ(g.orders.size(), static_cast<std::size_t>(kGroupMaxOrder));
    for (int o = 1; o <= kGroupMaxOrder; ++o) {
      const GroupOrderCandidate& c = g.orders[static_cast<std::size_t>(o - 1)];
      EXPECT_EQ(c.order, o);
      EXPECT_EQ(c.usable, c.reason.empty()) << "order " << o << ": " << c.reason;
    }
    EXPECT_EQ(g.order, choose_group_order(g.orders));
    const GroupOrderCandidate& chosen = g.orders[static_cast<std::size_t>(g.order - 1)];
    ASSERT_TRUE(chosen.usable);
    const TransferMatrix& G = g.fit.model;
    const Matrix& u = g.validation_u;
    const Matrix& y = g.validation_y;
    ASSERT_EQ(u.cols(), 3);
    ASSERT_EQ(y.cols(), 3);
    ASSERT_EQ(u.rows(), r.identification.samples);
    ASSERT_EQ(y.rows(), u.rows());
    const Eigen::Index n = u.rows();
    const int q = g.order;
    auto fit = [&](int i, const Vector& sim) {
      const Vector c = y.col(i).array() - y.col(i).mean();
      return 100.0 * (1.0 - (y.col(i) - sim).norm() / c.norm());
    };
    auto rms = [&](int i, const Vector& pred) {
      return std::sqrt((y.col(i) - pred).squaredNorm() / static_cast<double>(n));
    };
    for (int i = 0; i < 3; ++i) {
      SCOPED_TRACE(g.experiment + " output motor " + std::to_string(i + 1));
      const auto ii = static_cast<std::size_t>(i);
      const std::vector<double>& a = G(i, 0).den();
      ASSERT_EQ(a.size(), static_cast<std::size_t>(q + 1));
      EXPECT_EQ(a[0], 1.0);
      std::vector<double> b[3];
      for (int j = 0; j < 3; ++j) {
        ASSERT_EQ(G(i, j).den(), a);
        b[j] = G(i, j).num();
        ASSERT_EQ(b[j].size(), static_cast<std::size_t>(q + 1));
        EXPECT_EQ(b[j][0], 0.0);
      }
      // sum_j B_ij(q^-1) u_j(t) of a signal u, and the regression's A_i part on a signal v.
      auto drive = [&](const Matrix& uu, Eigen::Index t) {
        double v = 0.0;
        for (int j = 0; j < 3; ++j)
          for (int l = 1; l <= q && l <= t; ++l)
            v += b[j][static_cast<std::size_t>(l)] * uu(t - l, j);
        return v;
      };
      auto past = [&](const Vector& v, Eigen::Index t) {
        double s = 0.0;
        for (int l = 1; l <= q && l <= t; ++l) s -= a[static_cast<std::size_t>(l)] * v(t - l);
        return s;
      };
      Vector sim = Vector::Zero(n), pred = y.col(i);
      const Vector yc = y.col(i);
      for (Eigen::Index t = 1; t < n; ++t) sim(t) = past(sim, t) + drive(u, t);
      for (Eigen::Index t = q; t < n; ++t) pred(t) = past(yc, t) + drive(u, t);
      EXPECT_NEAR(g.mimo_fit[ii], fit(i, sim), 1e-9);
      EXPECT_NEAR(chosen.validation_fit[ii], g.mimo_fit[ii], 1e-12);
      EXPECT_NEAR(g.mimo_prediction_rms[ii], rms(i, pred), 1e-9 * rms(i, pred));
      const IdentifiedModel* siso = nullptr;
      for (const IdentifiedModel& m : r.models) {
        if (m.experiment == g.experiment && m.motor == i + 1) siso = &m;
      }
      ASSERT_NE(siso, nullptr);
      Vector sim_s = Vector::Zero(n), pred_s = y.col(i);
      for (Eigen::Index t = 1; t < n; ++t) {
        sim_s(t) = siso->model.a * sim_s(t - 1) + siso->model.b * u(t - 1, i);
        pred_s(t) = siso->model.a * y(t - 1, i) + siso->model.b * u(t - 1, i);
      }
      EXPECT_NEAR(g.siso_fit[ii], fit(i, sim_s), 1e-9);
      EXPECT_NEAR(g.siso_prediction_rms[ii], rms(i, pred_s), 1e-9 * rms(i, pred_s));
      // It reproduces the simulated response to an excitation it was not fitted to.
      EXPECT_GT(g.mimo_fit[ii], kGroupValidationFit);
      // On its own trial the least-squares fit has the smallest one-step prediction error of
      // every model of its structure, the SISO model (first order, b_ij = 0 for j != i) among
      // them, over the equations the regression uses (t >= order): a check that the regression
      // solved is that of the data stored.
      const Matrix& ui = g.identification_u;
      const Matrix& yi = g.identification_y;
      ASSERT_EQ(ui.rows(), yi.rows());
      const Vector yic = yi.col(i);
      double e_mimo = 0.0, e_siso = 0.0;
      for (Eigen::Index t = q; t < ui.rows(); ++t) {
        e_mimo += std::pow(yi(t, i) - past(yic, t) - drive(ui, t), 2);
        e_siso +=
            std::pow(yi(t, i) - siso->model.a * yi(t - 1, i) - siso->model.b * ui(t - 1, i), 2);
      }
      EXPECT_LT(e_mimo, e_siso);
      // The peak ratio from the coefficients on the same grid.
      auto poly = [](const std::vector<double>& c, double w) {
        std::complex<double> v = 0.0;
        for (std::size_t l = 0; l < c.size(); ++l)
          v += c[l] * std::polar(1.0, -w * static_cast<double>(l));
        return v;
      };
      double peak[3] = {0.0, 0.0, 0.0};
      for (int k = 0; k < kPeakGrid; ++k) {
        const double w = std::numbers::pi * k / (kPeakGrid - 1);
        const std::complex<double> den = poly(a, w);
        for (int j = 0; j < 3; ++j) peak[j] = std::max(peak[j], std::abs(poly(b[j], w) / den));
      }
      for (int j = 0; j < 3; ++j)
        EXPECT_NEAR(g.peak_ratio(i, j), peak[j] / peak[i], 1e-9 * std::max(1.0, peak[j] / peak[i]))
            << "input " << j + 1;
    }
  }
}

// The order rule of the 3 x 3 model on a table built here: the best usable mean validation fit
// is 84.0 (order 4); an unusable candidate (order 5, a higher number but unstable) does not
// count; 84.0 - 0.5 = 83.5 is reached first by order 3 (exactly at the tolerance); with a
// tolerance of 0.1 it is order 4, with 5 %-points order 1, and with nothing usable it throws.
TEST(Experiment, GroupOrderRule) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto candidate = [&](int order, double mean, bool usable) {
    GroupOrderCandidate c;
    c.order = order;
    c.usable = usable;
    c.reason = usable ? "" : "unstable: A_2 has a pole of modulus 1.01";
    c.mean_validation_fit = usable ? mean : nan;
    c.validation_fit = {mean, mean, mean};
    return c;
  };
  std::vector<GroupOrderCandidate> table = {candidate(1, 80.0, true),  candidate(2, 82.0, true),
                                            candidate(3, 83.5, true),  candidate(4, 84.0, true),
                                            candidate(5, 99.0, false), candidate(6, 83.9, true)};
  EXPECT_EQ(choose_group_order(table), 3);
  EXPECT_EQ(choose_group_order(table, 0.1), 4);
  EXPECT_EQ(choose_group_order(table, 5.0), 1);
  table[2].mean_validation_fit = 83.49;
  EXPECT_EQ(choose_group_order(table), 4);
  std::vector<GroupOrderCandidate> none = {candidate(1, 0.0, false), candidate(2, 0.0, false)};
  try {
    choose_group_order(none);
    FAIL() << "no usable order accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("order 1 unstable"), std::string::npos) << e.what();
  }
}

// The MIMO runs (issue 15) start from the same first trial as the decentralised ones (u_0 = 0,
// the same seeds), use kappa_0 = p0 / (p0 + r_n^i) of each motor (one gain per output) or the
// fixed kappa, and the fixed-gain MIMO run is shared between the designs.
void mimo_runs_use_the_same_trials_and_each_motors_gain(const ComparisonResult& r) {
  for (const std::string d : {"paper", "procedure"}) {
    for (const std::string e : {"exp1", "exp2"}) {
      for (int m = 1; m <= 3; ++m) {
        const auto y0 = norms(r, e, "adaptive", m, d);
        for (const std::string a : {"adaptive_mimo", "fixed_gain_mimo"}) {
          const auto y = norms(r, e, a, m, d);
          ASSERT_EQ(y.size(), 4u) << d << " " << e << " " << a << " motor " << m;
          EXPECT_EQ(y[0], y0[0]) << d << " " << e << " " << a << " motor " << m;
        }
      }
      for (int m = 1; m <= 3; ++m) {
        EXPECT_EQ(norms(r, e, "fixed_gain_mimo", m, "paper"),
                  norms(r, e, "fixed_gain_mimo", m, "procedure"));
      }
    }
  }
  for (const auto& x : r.iterations) {
    if (x.algorithm == "adaptive_mimo" && x.iteration == 0) {
      const AxisDesign& a = design_of(r, x.design).axis(x.experiment, x.motor);
      EXPECT_NEAR(x.kappa, 1e4 / (1e4 + a.r_n), 1e-12);
      EXPECT_DOUBLE_EQ(x.p, 1e4);
    }
    if (x.algorithm == "fixed_gain_mimo") {
      EXPECT_DOUBLE_EQ(x.kappa, 0.99);
    }
  }
}

TEST(Experiment, ShortExperiment) {
  const ComparisonResult& r = short_run();
  {
    SCOPED_TRACE("identified models");
    identified_models_are_stable_first_order_with_unit_gain(r);
  }
  {
    SCOPED_TRACE("learning reduces the motor-side error");
    learning_reduces_the_motor_side_error(r);
  }
  {
    SCOPED_TRACE("kappa");
    kappa_0_fixed_gain_and_traditional_kappa(r);
  }
  {
    SCOPED_TRACE("procedure design");
    procedure_design_reaches_kappa_inf_by_the_recursion(r);
    measured_r_n_is_the_encoder_noise(r);
    designs_share_only_identical_runs(r);
  }
  {
    SCOPED_TRACE("3 x 3 models and MIMO runs");
    group_models_reproduce_the_validation_trial(r);
    mimo_runs_use_the_same_trials_and_each_motors_gain(r);
  }
  {
    SCOPED_TRACE("true loops and checks");
    true_loops_agree_with_their_spectral_estimates(r);
  }
  {
    SCOPED_TRACE("output folder");
    writes_the_output_folder(r);
  }
}

// On diag(G_ii) of the SISO design models, the MIMO runs (one structured group LQ design, one
// stacked state, records split per motor) learn what the decentralised runs (three SISO
// KalmanIlc) learn: from the same first trial (same seeds) the same r_Delta,0, and from it the
// same kappa_1 and p_1, up to the rounding of the two LQ backends (library: a decoupled group
// equals SISO to 1e-12). The later trials are not compared: the simulated plant turns the
// rounding-level difference of u_1 into |y_1|_2 differences of up to 1 % on motors 2 and 3 of
// exp 1 (measured with this test's first version; exp 2 and motor 1 agree to 1e-9; a separate
// probe: adding 1e-12 rad to a correction changes |y|_2 of an exp-1 trial by 0.04-0.35 %, as
// the sticking friction and the encoder quantisation make the trial discontinuous in u), so
// that comparison would test the plant's sensitivity, not the MIMO runs.
TEST(Experiment, MimoRunsOnADecoupledModelLearnWhatTheDecentralisedRunsLearn) {
  ExperimentOptions o;
  o.iterations = 2;
  o.seed = 5;
  o.designs = {DesignKind::paper};
  o.algorithms = {Algorithm::adaptive, Algorithm::fixed_gain, Algorithm::adaptive_mimo,
                  Algorithm::fixed_gain_mimo};
  o.identification.samples = 400;
  o.true_loop.trials = 2;
  o.mimo_decoupled_model = true;
  const ComparisonResult r = run_comparison(o);
  for (const std::string e : {"exp1", "exp2"}) {
    for (int m = 1; m <= 3; ++m) {
      for (const auto& [siso, mimo] :
           {std::pair{"adaptive", "adaptive_mimo"}, std::pair{"fixed_gain", "fixed_gain_mimo"}}) {
        SCOPED_TRACE(e + " " + mimo + " motor " + std::to_string(m));
        const IterationRecord* s[2] = {};
        const IterationRecord* g[2] = {};
        for (const auto& x : r.iterations) {
          if (x.experiment != e || x.motor != m) continue;
          if (x.algorithm == siso) s[x.iteration] = &x;
          if (x.algorithm == mimo) g[x.iteration] = &x;
        }
        ASSERT_TRUE(s[0] && g[0] && s[1] && g[1]);
        EXPECT_EQ(g[0]->motor_2, s[0]->motor_2);
        EXPECT_EQ(g[0]->kappa, s[0]->kappa);
        EXPECT_NEAR(g[1]->kappa, s[1]->kappa, 1e-12);
        if (std::string(siso) == "adaptive") {
          EXPECT_NEAR(g[0]->r_delta, s[0]->r_delta, 1e-9 * s[0]->r_delta);
          EXPECT_NEAR(g[1]->p, s[1]->p, 1e-9 * s[1]->p);
        }
      }
    }
  }
}

TEST(Experiment, SameSeedSameNumbers) {
  ExperimentOptions o;
  o.iterations = 1;
  o.seed = 3;
  o.designs = {DesignKind::procedure};
  o.algorithms = {Algorithm::adaptive};
  o.noise_trials = 2;
  o.identification.samples = 400;  // what is compared is the run, not the model's quality
  const ComparisonResult again = run_comparison(o);
  const ComparisonResult r = run_comparison(o);
  ASSERT_EQ(again.iterations.size(), r.iterations.size());
  for (const auto& x : again.iterations) {
    for (const auto& y : r.iterations) {
      if (x.experiment == y.experiment && x.algorithm == y.algorithm && x.motor == y.motor &&
          x.iteration == y.iteration) {
        EXPECT_EQ(x.motor_2, y.motor_2);
      }
    }
  }
  ASSERT_EQ(again.designs.size(), 1u);
  for (std::size_t i = 0; i < again.designs[0].axes.size(); ++i) {
    EXPECT_EQ(again.designs[0].axes[i].r_n, r.designs[0].axes[i].r_n);
  }
}

void writes_the_output_folder(const ComparisonResult& r) {
  const auto dir = std::filesystem::temp_directory_path() / "ilc_robot_test_output";
  std::filesystem::remove_all(dir);
  ComparisonResult no_plots = r;  // the figures are the plotting script's, not this test's
  no_plots.options.plots = false;
  (void)write_outputs(no_plots, dir);
  for (const char* f :
       {"iterations.csv", "path.csv", "models.csv", "designs.csv", "results.json", "report.md",
        "plot_experiment.py", "check.sh", "check_exp1_paper_traditional.yaml"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  std::ifstream csv(dir / "iterations.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  // header + designs x experiments x (6 algorithms x 3 motors + 2 x 3 one-motor runs) x
  // iterations (the 6: adaptive, fixed_gain, traditional, adaptive_large_rdd, adaptive_mimo,
  // fixed_gain_mimo; one motor alone: fixed_gain_alone, adaptive_alone)
  EXPECT_EQ(lines, 1 + 2 * 2 * (6 * 3 + 2 * 3) * 4);
  EXPECT_TRUE(std::filesystem::exists(dir / "group_models.csv"));
  std::ifstream md(dir / "report.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_NE(text.str().find("## What the paper's procedure changes"), std::string::npos);
  EXPECT_NE(
      text.str().find(
          "| paper design: the simulation shows | verdict | procedure design: the simulation shows "
          "| verdict |"),
      std::string::npos);
  // Every check record is in the report's tables, as the run computed it.
  for (const CheckRecord& c : r.checks) {
    std::ostringstream row;
    row << "| " << c.experiment << " | " << c.motor << " | " << c.algorithm << " | ";
    const auto at = text.str().find(row.str());
    ASSERT_NE(at, std::string::npos) << row.str();
  }
  EXPECT_NE(text.str().find("--method frequency --plant motor1="), std::string::npos);
#ifdef ILC_TOOL_EXE
  // `ilc check` itself, on the job files and plants the report prints, computes the same rho and
  // norm: the tool builds its maps from the job file (its own parser), not from run_checks.
  for (const char* algorithm : {"adaptive", "fixed_gain", "traditional"}) {
    const std::string job = std::string("check_exp2_procedure_") + algorithm + ".yaml";
    std::string cmd;
    std::ifstream sh(dir / "check.sh");
    for (std::string l; std::getline(sh, l);) {
      if (l.rfind("ilc check " + job + " ", 0) == 0) cmd = l;
    }
    ASSERT_FALSE(cmd.empty()) << job;
    const auto json_file = dir / "check.json";
    const std::string run = "cd '" + dir.string() + "' && '" + ILC_TOOL_EXE + "'" + cmd.substr(3) +
                            " --json > check.json 2>/dev/null";
    ASSERT_EQ(std::system(run.c_str()), 0) << run;
    std::ifstream j(json_file);
    std::stringstream js;
    js << j.rdbuf();
    const std::string out = js.str();
    for (int m = 1; m <= 3; ++m) {
      const CheckRecord* c = nullptr;
      for (const CheckRecord& x : r.checks) {
        if (x.design == "procedure" && x.experiment == "exp2" && x.algorithm == algorithm &&
            x.motor == m)
          c = &x;
      }
      ASSERT_NE(c, nullptr);
      // The object of the true-loop plant: after {"axis": "motorM", "plant": "0,...
      const std::string key = "{\"axis\": \"motor" + std::to_string(m) + "\", \"plant\": \"0";
      const auto at = out.find(key);
      ASSERT_NE(at, std::string::npos) << out;
      const auto value = [&](const std::string& name) {
        const auto k = out.find("\"" + name + "\": ", at);
        return std::stod(out.substr(k + name.size() + 4));
      };
      EXPECT_NEAR(value("rho"), c->report.rho, 1e-12 * c->report.rho) << algorithm << " m" << m;
      EXPECT_NEAR(value("norm"), c->report.norm, 1e-12 * c->report.norm) << algorithm << " m" << m;
    }
  }
#endif
  std::filesystem::remove_all(dir);
}

TEST(Experiment, BadOptionsThrowInvalidArgument) {
  ExperimentOptions o;
  o.iterations = 0;
  EXPECT_THROW(run_experiment(o), InvalidArgument);
  o.iterations = 2;
  o.out_dir.clear();
  EXPECT_THROW(run_experiment(o), InvalidArgument);
  o.out_dir = "x";
  o.designs.clear();
  EXPECT_THROW(run_experiment(o), InvalidArgument);
  o.designs = {DesignKind::paper};
  o.overrides.cutoff = 1.0;
  try {
    o.validate();
    ADD_FAILURE() << "cutoff 1 accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "cutoff 1 must be in (0, 1) as a fraction of Nyquist");
  }
  o.overrides.cutoff.reset();
  o.overrides.kappa = 0.0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o.overrides.kappa.reset();
  o.noise_trials = 1;
  EXPECT_THROW(o.validate(), InvalidArgument);
  EXPECT_THROW(algorithm_from_name("adaptiv"), InvalidArgument);
  EXPECT_EQ(algorithm_from_name("adaptive_large_rdd"), Algorithm::adaptive_large_r_delta_d);
}

TEST(Experiment, MissingRobotFileIsARuntimeError) {
  ExperimentOptions o;
  o.iterations = 1;
  o.robot_model = "/nonexistent/robot.xml";
  EXPECT_THROW(run_comparison(o), std::runtime_error);
}

TEST(Model, FileAndEmbeddedDefaultAgree) {
  const RobotModel embedded = RobotModel::load_default();
  const RobotModel file = RobotModel::load_file(ILC_SOURCE_DIR "/models/irb1400.xml");
  for (int i = 0; i < kAxes; ++i) {
    EXPECT_DOUBLE_EQ(embedded.axis(i).gear_ratio, file.axis(i).gear_ratio);
    EXPECT_DOUBLE_EQ(embedded.axis(i).stiffness, file.axis(i).stiffness);
    EXPECT_NEAR(embedded.axis(i).gear_ratio, 118.0, 1e-9);
  }
}

TEST(Model, ModelWithoutTheConventionIsRejected) {
  EXPECT_THROW(
      RobotModel::load_xml("<mujoco><worldbody><body><joint name='axis1'/><geom size='0.1'/>"
                           "</body></worldbody></mujoco>",
                           "bad.xml"),
      std::runtime_error);
}

}  // namespace
}  // namespace ilc::robot
