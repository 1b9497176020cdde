// Unit tests of the job parser: defaults equal the library's, every documented key is read.
#include <gtest/gtest.h>

#include <cmath>
#include <ilc/butterworth.hpp>
#include <ilc/families.hpp>
#include <ilc/mimo_algorithms.hpp>

#include "errors.hpp"
#include "job.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

TEST(Job, DefaultsAreTheLibrarys) {
  const Job job = parse_job("samples: 10\naxes:\n  - name: a\n    model: {num: [0.1]}\n", "j.yaml");
  ASSERT_EQ(job.axes.size(), 1u);
  const AxisSpec& a = job.axes[0];
  const ilc::KalmanOptions o;
  const ilc::LqWeights w;
  EXPECT_EQ(a.algorithm, AlgorithmKind::adaptive);
  EXPECT_EQ(a.p0, o.p0);
  EXPECT_EQ(a.r_n, o.r_n);
  EXPECT_EQ(a.r_delta_d, o.r_delta_d);
  EXPECT_EQ(a.kappa, o.kappa);
  EXPECT_EQ(a.zeta, w.zeta);
  EXPECT_EQ(a.delta_g, w.delta_g);
  EXPECT_EQ(a.den, std::vector<double>{1.0});
  EXPECT_EQ(a.backend, ilc::Backend::automatic);
  EXPECT_EQ(a.diverge_after, 3);
  EXPECT_FALSE(a.weight_filter);
  EXPECT_FALSE(a.u_max);
  EXPECT_FALSE(job.sample_time);
  EXPECT_FALSE(job.time_column);
}

TEST(Job, EveryKeyIsRead) {
  const Job job = parse_job(R"(samples: 500
sample_time: 0.004
diverge_after: 5
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: fixed_gain
    zeta: 1000
    weight_filter: {order: 3, cutoff: 0.25}
    p0: 2.0e4
    r_n: 6.0e-5
    r_delta_d: 2.0e-6
    delta_g: 0.5
    kappa: 0.7
    backend: dense
    u_max: 3
    du_max: 0.5
  - name: joint2
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.2}
    l_filter: {gain: 0.9, shift: -4}
    diverge_after: 2
)", "j.yaml");
  ASSERT_EQ(job.axes.size(), 2u);
  const AxisSpec& a = job.axes[0];
  EXPECT_EQ(job.samples, 500);
  EXPECT_EQ(job.sample_time, 0.004);
  EXPECT_EQ(a.reference, "ref.csv");
  EXPECT_EQ(a.num, (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(a.den, (std::vector<double>{1.0, -0.9}));
  EXPECT_EQ(a.algorithm, AlgorithmKind::fixed_gain);
  EXPECT_EQ(a.zeta, 1000);
  ASSERT_TRUE(a.weight_filter);
  EXPECT_EQ(a.weight_filter->order, 3);
  EXPECT_EQ(a.weight_filter->cutoff, 0.25);
  EXPECT_EQ(a.p0, 2e4);
  EXPECT_EQ(a.r_n, 6e-5);
  EXPECT_EQ(a.r_delta_d, 2e-6);
  EXPECT_EQ(a.delta_g, 0.5);
  EXPECT_EQ(a.kappa, 0.7);
  EXPECT_EQ(a.backend, ilc::Backend::dense);
  EXPECT_EQ(a.u_max, 3.0);
  EXPECT_EQ(a.du_max, 0.5);
  EXPECT_EQ(a.diverge_after, 5);
  EXPECT_EQ(a.key_lines.at("kappa"), 15);
  const AxisSpec& b = job.axes[1];
  EXPECT_EQ(b.algorithm, AlgorithmKind::traditional);
  ASSERT_TRUE(b.q_filter);
  EXPECT_EQ(b.q_filter->order, 2);
  EXPECT_EQ(b.l_gain, 0.9);
  EXPECT_EQ(b.l_shift, -4);
  EXPECT_EQ(b.diverge_after, 2);
  // Both designs build through the library.
  EXPECT_NO_THROW(make_algorithm(job, a));
  EXPECT_NO_THROW(make_algorithm(job, b));
}

TEST(Job, LibraryErrorsArePrefixedWithFileLineAndAxis) {
  // Whatever the library rejects comes back as an input error naming the job file, the line
  // of the axis and the axis (here a value the parser would have caught, set behind its back).
  Job job = parse_job("samples: 4\naxes:\n  - name: a\n    model: {num: [0.1]}\n", "j.yaml");
  job.axes[0].r_n = -1.0;
  try {
    make_algorithm(job, job.axes[0]);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("j.yaml:3: axes[0] (a): r_n -1", 0), 0u) << e.what();
  }
}

TEST(Job, DesignRangesAreTheLibrarysWithTheKeyPathPrefixed) {
  // One source of truth: each message carries the library's own check, behind file:line: key.
  struct Case {
    std::string key_line, expect;
  };
  const std::string head = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1]}\n";
  for (const Case& c : std::vector<Case>{
           {"    p0: 0\n", "j.yaml:5: axes[0].p0: value 0 is out of range (p0 0 must be a finite number > 0)"},
           {"    r_delta_d: -1\n",
            "j.yaml:5: axes[0].r_delta_d: value -1 is out of range (r_delta_d -1 must be a finite variance >= 0)"},
           {"    zeta: -2\n", "j.yaml:5: axes[0].zeta: value -2 is out of range (zeta -2 must be a finite number > 0)"},
           {"    delta_g: -0.5\n",
            "j.yaml:5: axes[0].delta_g: value -0.5 is out of range (delta_g -0.5 must be a finite number >= 0)"},
           {"    algorithm: fixed_gain\n    kappa: 1.5\n",
            "j.yaml:6: axes[0].kappa: value 1.5 is out of range (kappa 1.5 must be in (0, 1])"},
           {"    weight_filter: {order: 9, cutoff: 0.2}\n",
            "j.yaml:5: axes[0].weight_filter.order: value 9 is out of range (Butterworth order 9 must be an "
            "integer in 1..8)"},
       }) {
    try {
      parse_job(head + c.key_line, "j.yaml");
      ADD_FAILURE() << "no error for " << c.key_line;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), c.expect);
    }
  }
}

TEST(Job, PolesAreTheRootsOfTheDenominator) {
  // Manufactured: den = (1 - 0.3 q^-1)(1 + 1.02 q^-1)(1 - 2 rho cos(w) q^-1 + rho^2 q^-2), one
  // pole outside the unit circle (-1.02), the others inside.
  const double rho = 0.8, w = 2.0;
  const double c1 = -2.0 * rho * std::cos(w), c2 = rho * rho;
  // (1 - 0.3x)(1 + 1.02x) = 1 + 0.72x - 0.306x^2
  const std::vector<double> a = {1.0, 0.72, -0.306};
  std::vector<double> den(5, 0.0);
  for (int i = 0; i < 3; ++i) {
    den[i] += a[i];
    den[i + 1] += a[i] * c1;
    den[i + 2] += a[i] * c2;
  }
  std::string list;
  for (double d : den) list += (list.empty() ? "" : ", ") + format_number(d);
  const std::string job = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1], den: [" + list + "]}\n";
  try {
    parse_job(job, "j.yaml");
    FAIL() << "an unstable model was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("j.yaml:4: axes[0].model.den: pole -1.0", 0), 0u) << msg;
    const double pole = std::stod(msg.substr(msg.find("pole ") + 5));
    EXPECT_NEAR(pole, -1.02, 1e-12) << msg;
  }
  // Scaled by a0 = 2, and with the unstable factor replaced by (1 + 0.98 q^-1): accepted.
  const std::string stable = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1], den: [2, " +
                             format_number(2 * (0.68 + c1)) + ", " +
                             format_number(2 * (-0.294 + 0.68 * c1 + c2)) + ", " +
                             format_number(2 * (-0.294 * c1 + 0.68 * c2)) + ", " +
                             format_number(2 * (-0.294 * c2)) + "]}\n";
  EXPECT_NO_THROW(parse_job(stable, "j.yaml"));
}

// ---- groups: coupled axes (issue 15) ---------------------------------------------------------

// Lines: 1 samples, 3/5/7 the axes, 10 the group, 11 its axes, 13-14 the transfer rows.
const std::string group_job = R"(samples: 50
axes:
  - name: j1
    model: {num: [0, 0.1], den: [1, -0.9]}
  - name: j2
    u_max: 2
  - name: j3
    reference: r.csv
groups:
  - name: arm
    axes: [j3, j2]
    model:
      transfer: [[{num: [0, 0.5], den: [1, -0.5]}, {num: [0, 0.1], den: [1, -0.8]}],
                 [{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}]]
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& yaml) {
  try {
    parse_job(yaml, "job.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(JobGroups, DefaultsAreTheLibrarysAndTheAxesAreInTheModelsOrder) {
  const Job job = parse_job(group_job, "job.yaml");
  ASSERT_EQ(job.groups.size(), 1u);
  const GroupSpec& g = job.groups[0];
  const ilc::MimoKalmanOptions o;
  const ilc::MimoLqWeights w;
  EXPECT_EQ(g.name, "arm");
  EXPECT_EQ(g.label, "groups[0] (arm)");
  EXPECT_EQ(g.line, 10);
  EXPECT_EQ(g.axes, (std::vector<int>{2, 1}));
  EXPECT_EQ(g.design.algorithm, AlgorithmKind::adaptive);
  EXPECT_EQ(g.gain_structure, o.gain);
  EXPECT_EQ(g.r_n, o.r_n);
  EXPECT_EQ(g.design.p0, o.p0);
  EXPECT_EQ(g.design.r_delta_d, o.r_delta_d);
  EXPECT_EQ(g.design.kappa, o.kappa);
  EXPECT_EQ(g.design.zeta, w.zeta);
  EXPECT_EQ(g.design.delta_g, w.delta_g);
  EXPECT_FALSE(g.design.weight_filter);
  EXPECT_EQ(g.design.backend, ilc::Backend::automatic);
  ASSERT_TRUE(g.model);
  ASSERT_EQ(g.model->outputs(), 2);
  ASSERT_EQ(g.model->inputs(), 2);
  EXPECT_EQ((*g.model)(0, 1).num(), (std::vector<double>{0, 0.1}));
  EXPECT_EQ((*g.model)(0, 1).den(), (std::vector<double>{1, -0.8}));
  EXPECT_EQ((*g.model)(1, 0).den(), (std::vector<double>{1}));
  EXPECT_EQ(job.group_of(0), std::nullopt);
  EXPECT_EQ(job.group_of(1), 0u);
  EXPECT_EQ(job.group_of(2), 0u);
  // The grouped axes keep their own keys and report the group's algorithm.
  EXPECT_EQ(job.axes[1].u_max, 2.0);
  EXPECT_EQ(job.axes[2].reference, "r.csv");
  EXPECT_EQ(job.axes[2].algorithm, AlgorithmKind::adaptive);
  EXPECT_TRUE(job.axes[2].num.empty());
  const auto alg = make_group_algorithm(job, g);
  const auto* kalman = dynamic_cast<const ilc::MimoKalmanIlc*>(alg.get());
  ASSERT_NE(kalman, nullptr);
  EXPECT_EQ(kalman->samples(), 100);
  EXPECT_EQ(kalman->options().gain, ilc::GainStructure::per_output);
  EXPECT_EQ(kalman->options().rule, ilc::GainRule::adaptive);
}

TEST(JobGroups, EveryGroupKeyIsRead) {
  const std::string job_text = replaced(group_job, "    axes: [j3, j2]\n", R"(    axes: [j3, j2]
    algorithm: fixed_gain
    gain_structure: per_output
    r_n: [6e-5, 7e-5]
    zeta: 30
    weight_filter: {order: 3, cutoff: 0.25}
    p0: 2e4
    r_delta_d: 2e-6
    delta_g: 0.5
    kappa: 0.7
    backend: dense
)");
  const Job job = parse_job(job_text, "job.yaml");
  const GroupSpec& g = job.groups[0];
  EXPECT_EQ(g.design.algorithm, AlgorithmKind::fixed_gain);
  EXPECT_EQ(g.r_n, (std::vector<double>{6e-5, 7e-5}));
  EXPECT_EQ(g.design.zeta, 30);
  ASSERT_TRUE(g.design.weight_filter);
  EXPECT_EQ(g.design.weight_filter->order, 3);
  EXPECT_EQ(g.design.weight_filter->cutoff, 0.25);
  EXPECT_EQ(g.design.p0, 2e4);
  EXPECT_EQ(g.design.r_delta_d, 2e-6);
  EXPECT_EQ(g.design.delta_g, 0.5);
  EXPECT_EQ(g.design.kappa, 0.7);
  EXPECT_EQ(g.design.backend, ilc::Backend::dense);
  EXPECT_EQ(g.key_lines.at("kappa"), 20);
  EXPECT_EQ(job.axes[1].algorithm, AlgorithmKind::fixed_gain);
  const auto alg = make_group_algorithm(job, g);
  const auto* kalman = dynamic_cast<const ilc::MimoKalmanIlc*>(alg.get());
  ASSERT_NE(kalman, nullptr);
  EXPECT_EQ(kalman->options().rule, ilc::GainRule::fixed);
  EXPECT_EQ(kalman->options().kappa, 0.7);
  EXPECT_EQ(kalman->options().p0, 2e4);
  EXPECT_EQ(kalman->options().r_n, (std::vector<double>{6e-5, 7e-5}));
  EXPECT_EQ(kalman->options().r_delta_d, 2e-6);

  const Job scalar = parse_job(
      replaced(
          group_job, "    axes: [j3, j2]\n",
          "    axes: [j3, j2]\n    algorithm: kalman\n    gain_structure: scalar\n    r_n: 3e-5\n"),
      "job.yaml");
  EXPECT_EQ(scalar.groups[0].gain_structure, ilc::GainStructure::scalar);
  EXPECT_EQ(scalar.groups[0].r_n, std::vector<double>{3e-5});
  const auto s = make_group_algorithm(scalar, scalar.groups[0]);
  ASSERT_NE(dynamic_cast<const ilc::MimoKalmanIlc*>(s.get()), nullptr);
  EXPECT_EQ(dynamic_cast<const ilc::MimoKalmanIlc*>(s.get())->options().gain,
            ilc::GainStructure::scalar);

  const Job no = parse_job(replaced(group_job, "    axes: [j3, j2]\n", R"(    axes: [j3, j2]
    algorithm: norm_optimal
    error_weight: 2
    input_weight: 0.1
    change_weight: 0.5
)"),
                           "job.yaml");
  EXPECT_EQ(no.groups[0].design.error_weight, 2);
  EXPECT_EQ(no.groups[0].design.input_weight, 0.1);
  EXPECT_EQ(no.groups[0].design.change_weight, 0.5);
  EXPECT_NE(dynamic_cast<const ilc::NormOptimalIlc*>(make_group_algorithm(no, no.groups[0]).get()),
            nullptr);
}

/// h(t) of num/den by the difference equation (the test's own, not the library's filter).
std::vector<double> impulse_response(const std::vector<double>& num, const std::vector<double>& den,
                                     int n) {
  std::vector<double> h(static_cast<std::size_t>(n), 0.0);
  for (int t = 0; t < n; ++t) {
    double v = t < static_cast<int>(num.size()) ? num[static_cast<std::size_t>(t)] : 0.0;
    for (std::size_t i = 1; i < den.size(); ++i)
      if (t - static_cast<int>(i) >= 0) v -= den[i] * h[static_cast<std::size_t>(t) - i];
    h[static_cast<std::size_t>(t)] = v / den[0];
  }
  return h;
}

TEST(JobGroups, GradientGroupStepsByBetaGTransposeEOfTheBlockToeplitzModel) {
  // u_1 = beta G^T e_0 = -beta G^T z_0 from u_0 = 0 (no Q; the step takes z = y - r = -e), with
  // G_ij(t, s) = h_ij(t - s) built here from the job's coefficients.
  const int n = 50, m = 2;
  const Job job = parse_job(
      replaced(
          group_job, "    axes: [j3, j2]\n",
          "    axes: [j3, j2]\n    algorithm: gradient\n    step: 0.3\n    backend: structured\n"),
      "job.yaml");
  const auto alg = make_group_algorithm(job, job.groups[0]);
  ASSERT_NE(dynamic_cast<const ilc::GradientIlc*>(alg.get()), nullptr);
  const std::vector<std::vector<std::pair<std::vector<double>, std::vector<double>>>> G = {
      {{{0, 0.5}, {1, -0.5}}, {{0, 0.1}, {1, -0.8}}}, {{{0, 0.2}, {1}}, {{0, 0.4}, {1, -0.6}}}};
  Eigen::VectorXd e(m * n);
  for (int t = 0; t < m * n; ++t) e[t] = std::sin(0.37 * t) + 0.1 * t / n;
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(m * n);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      const auto h = impulse_response(G[i][j].first, G[i][j].second, n);
      for (int t = 0; t < n; ++t)
        for (int s = 0; s <= t; ++s)  // (G^T e)_j(s) += h_ij(t - s) e_i(t)
          expected[j * n + s] -= 0.3 * h[static_cast<std::size_t>(t - s)] * e[i * n + t];
    }
  ilc::LearningState state = alg->initial_state();
  alg->step(state, e);
  EXPECT_LE((state.u - expected).cwiseAbs().maxCoeff(), 1e-12);

  // With q_filter: Q = blockdiag(zero-phase Butterworth) on each channel.
  const Job q = parse_job(replaced(group_job, "    axes: [j3, j2]\n",
                                   "    axes: [j3, j2]\n    algorithm: gradient\n    step: 0.3\n"
                                   "    q_filter: {order: 2, cutoff: 0.3}\n"),
                          "job.yaml");
  const auto aq = make_group_algorithm(q, q.groups[0]);
  ilc::LearningState sq = aq->initial_state();
  aq->step(sq, e);
  const auto Qf = ilc::zero_phase_filter(ilc::butterworth(2, 0.3), n);
  Eigen::VectorXd filtered(m * n);
  for (int j = 0; j < m; ++j) {
    const Eigen::VectorXd part = expected.segment(j * n, n);
    filtered.segment(j * n, n) = Qf->apply(part);
  }
  EXPECT_LE((sq.u - filtered).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(JobGroups, StateSpaceModelFiltersAsTheStateRecursion) {
  // x(t+1) = A x + B u, y = C x + D u simulated here against the parsed transfer matrix.
  const std::string text = replaced(
      group_job,
      "      transfer: [[{num: [0, 0.5], den: [1, -0.5]}, {num: [0, 0.1], den: [1, -0.8]}],\n"
      "                 [{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}]]\n",
      "      A: [[0.5, 0.2, 0], [0, 0.7, 0.1], [0.05, 0, -0.3]]\n"
      "      B: [[1, 0], [0, 1], [0.5, 0.5]]\n"
      "      C: [[1, 0, 0.2], [0, 1, 0]]\n"
      "      D: [[0, 0.1], [0, 0]]\n");
  const Job job = parse_job(text, "job.yaml");
  const int n = 40;
  Eigen::MatrixXd A(3, 3), B(3, 2), C(2, 3), D(2, 2);
  A << 0.5, 0.2, 0, 0, 0.7, 0.1, 0.05, 0, -0.3;
  B << 1, 0, 0, 1, 0.5, 0.5;
  C << 1, 0, 0.2, 0, 1, 0;
  D << 0, 0.1, 0, 0;
  Eigen::VectorXd u(2 * n);
  for (int t = 0; t < 2 * n; ++t) u[t] = std::cos(0.21 * t * t);
  Eigen::VectorXd y(2 * n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3);
  for (int t = 0; t < n; ++t) {
    const Eigen::Vector2d ut(u[t], u[n + t]);
    const Eigen::Vector2d yt = C * x + D * ut;
    y[t] = yt[0];
    y[n + t] = yt[1];
    x = A * x + B * ut;
  }
  ASSERT_TRUE(job.groups[0].model);
  EXPECT_LE((job.groups[0].model->filter(u, n) - y).cwiseAbs().maxCoeff(), 1e-12);
  // D may be left out (zeros).
  const Job no_d = parse_job(replaced(text, "      D: [[0, 0.1], [0, 0]]\n", ""), "job.yaml");
  EXPECT_EQ((*no_d.groups[0].model)(0, 1).num().front(), 0.0);
}

TEST(JobGroups, EveryErrorNamesTheFileLineKeyValueAndWhatWasExpected) {
  struct Case {
    std::string from, to, expect;
  };
  const std::string rows =
      "      transfer: [[{num: [0, 0.5], den: [1, -0.5]}, {num: [0, 0.1], den: [1, -0.8]}],\n"
      "                 [{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}]]\n";
  const std::string ss =
      "      A: [[0.5, 0], [0, 0.7]]\n      B: [[1, 0], [0, 1]]\n"
      "      C: [[1, 0], [0, 1]]\n";
  for (
      const Case& c : std::vector<Case>{
          {"    u_max: 2\n", "    u_max: 2\n    zeta: 3\n",
           "job.yaml:7: axes[1] (j2): zeta: the axis is learned in group arm (groups[0]), expected "
           "the key on the group"},
          {"    reference: r.csv\n", "    reference: r.csv\n    algorithm: gradient\n",
           "job.yaml:9: axes[2] (j3): algorithm: the axis is learned in group arm (groups[0]), "
           "expected the key on the group"},
          {"    reference: r.csv\n", "    reference: r.csv\n    model: {num: [0.1]}\n",
           "job.yaml:9: axes[2] (j3): model: the axis is learned in group arm (groups[0]), "
           "expected the key on the group"},
          {"[j3, j2]", "[j3, j9]",
           "job.yaml:11: groups[0].axes[1]: unknown axis 'j9', expected one of: j1, j2, j3"},
          {"[j3, j2]", "[j3]",
           "job.yaml:11: groups[0].axes: got 1 axes, expected at least 2 (a group couples axes; "
           "an axis alone is learned outside every group)"},
          {"[j3, j2]", "[j3, j3]",
           "job.yaml:11: groups[0].axes[1]: axis j3 listed twice, expected each axis once"},
          {"                 [{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}]]\n",
           "                 [{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}]]\n"
           "  - name: hand\n    axes: [j2, j1]\n    model: {transfer: [[{num: [1]}, {num: [0]}], "
           "[{num: [0]}, {num: [1]}]]}\n",
           "job.yaml:16: groups[1].axes[0]: axis j2 is in group arm (groups[0]) already, expected "
           "each axis in at most one group"},
          {rows, "      transfer: [[{num: [0, 0.5]}, {num: [0, 0.1]}]]\n",
           "job.yaml:13: groups[0].model.transfer: got 1 rows, expected 2 rows (one per axis of "
           "the group; rows are outputs)"},
          {"{num: [0, 0.1], den: [1, -0.8]}],", "{num: [0, 0.1]}, {num: [1]}],",
           "job.yaml:13: groups[0].model.transfer[0]: got 3 entries, expected 2 entries (one per "
           "axis of the group; columns are inputs)"},
          {"{num: [0, 0.2]}", "{den: [1, -0.2]}",
           "job.yaml:14: groups[0].model.transfer[1][0].num: missing key, expected the numerator "
           "coefficients in powers of q^-1"},
          {"{num: [0, 0.2]}", "[0, 0.2]",
           "job.yaml:14: groups[0].model.transfer[1][0]: got a list, expected a mapping like "
           "{num: [0.0, 0.1], den: [1.0, -0.9]}"},
          {"den: [1, -0.8]", "den: [1, -1.25]",
           "job.yaml:13: groups[0].model.transfer[0][1].den: pole 1.25 (|pole| 1.25) is on or "
           "outside the unit circle, expected a stable model (every pole inside |q| < 1)"},
          {"num: [0, 0.4]", "num: [0, .nan]",
           // As on an axis: the job parser reads .nan and .inf as no number.
           "job.yaml:14: groups[0].model.transfer[1][1].num[1]: '.nan' is not a number, expected a "
           "number"},
          {"{num: [0, 0.2]}, {num: [0, 0.4], den: [1, -0.6]}", "{num: [0]}, {num: [0, 0]}",
           "job.yaml:14: groups[0].model.transfer[1]: every numerator of row 1 is 0, expected "
           "each output driven by at least one input"},
          {rows,
           "      A: [[0.5, 0], [0, 0.7]]\n      B: [[1, 0], [0, 1]]\n      C: [[1, 0], [0, 0]]\n",
           "job.yaml:13: groups[0].model: output 1 of the state space is 0 for every input (C row "
           "and D row give a zero transfer), expected each output driven by at least one input"},
          {rows,
           "      A: [[0.5, 0], [0, 1.2]]\n      B: [[1, 0], [0, 1]]\n      C: [[1, 0], [0, 1]]\n",
           "job.yaml:13: groups[0].model.A: eigenvalue 1.2 (|eigenvalue| 1.2) is on or outside the "
           "unit circle, expected a stable system (every eigenvalue of A inside |z| < 1)"},
          {rows,
           "      A: [[0.5, 0], [0, 0.7]]\n      B: [[1, 0, 0], [0, 1, 0]]\n      C: [[1, 0], [0, "
           "1]]\n",
           "job.yaml:14: groups[0].model.B: is 2 x 3, expected 2 x 2 (the states of A by one input "
           "per axis)"},
          {rows, ss + "      D: [[0, 0]]\n",
           "job.yaml:16: groups[0].model.D: is 1 x 2, expected 2 x 2 (one output per axis by one "
           "input per axis)"},
          {rows, "      A: [[0.5, 0], [0, 0.7]]\n      C: [[1, 0], [0, 1]]\n",
           "job.yaml:13: groups[0].model.B: missing key, expected the state-space matrix B "
           "(x(t+1) = A x(t) + B u(t), y(t) = C x(t) + D u(t))"},
          {rows, ss + rows,
           "job.yaml:13: groups[0].model: both transfer and a state space given, expected one of "
           "the two"},
          {rows,
           "      A: [[0.5, 0], [0, 0.7, 1]]\n      B: [[1, 0], [0, 1]]\n      C: [[1, 0], [0, "
           "1]]\n",
           "job.yaml:13: groups[0].model.A[1]: row 1 has 3 entries, expected 2 (as row 0)"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    algorithm: traditional\n",
           "job.yaml:12: groups[0].algorithm: 'traditional' is not available for a group, expected "
           "adaptive, fixed_gain, kalman, norm_optimal, gradient or inverse for a group"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    algorithm: model_free\n",
           "job.yaml:12: groups[0].algorithm: 'model_free' is not available for a group, expected "
           "adaptive, fixed_gain, kalman, norm_optimal, gradient or inverse for a group"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    r_n: [1e-4, 2e-4, 3e-4]\n",
           "job.yaml:12: groups[0].r_n: got 3 values, expected one value or 2 (one per output)"},
          {"    axes: [j3, j2]\n",
           "    axes: [j3, j2]\n    gain_structure: scalar\n    r_n: [1e-4, 2e-4]\n",
           "job.yaml:13: groups[0].r_n: a list with gain_structure scalar, expected one value (the "
           "scalar gain has one r_n; per_output takes one per output)"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    r_n: [1e-4, -2]\n",
           "job.yaml:12: groups[0].r_n[1]: value -2 is out of range (r_n -2 must be a finite "
           "variance > 0)"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    gain_structure: diagonal\n",
           "job.yaml:12: groups[0].gain_structure: unknown gain structure 'diagonal', expected "
           "per_output (one gain per output) or scalar (one gain for the group)"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    constraints: {u_max: 1}\n",
           "job.yaml:12: groups[0].constraints: a group takes no constraints yet, expected u_max / "
           "du_max on its axes (the safety clamp) or the group's axes learned alone"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    u_max: 1\n",
           "job.yaml:12: groups[0].u_max: a key of each axis, expected it on the group's axes "
           "(under axes:)"},
          {"    axes: [j3, j2]\n", "    axes: [j3, j2]\n    zetta: 1\n",
           "job.yaml:12: groups[0].zetta: unknown key 'zetta' (did you mean 'zeta'?), expected one "
           "of: name, axes, algorithm, model, zeta, weight_filter, p0, r_n, r_delta_d, delta_g, "
           "backend, gain_structure"},
          {"    model:\n", "    modell:\n",
           "job.yaml:12: groups[0].modell: unknown key 'modell' (did you mean 'model'?), expected "
           "one of: name, axes, algorithm, model, zeta, weight_filter, p0, r_n, r_delta_d, "
           "delta_g, backend, gain_structure"},
      }) {
    EXPECT_EQ(error_of(replaced(group_job, c.from, c.to)), c.expect) << c.to;
  }
  // A missing model (the key itself gone).
  const std::string no_model = group_job.substr(0, group_job.find("    model:\n"));
  EXPECT_EQ(error_of(no_model),
            "job.yaml:10: groups[0].model: missing key 'model', expected {transfer: [[{num, den}, "
            "...], ...]} (2 x 2, rows are outputs) or a state space {A, B, C, D}");
}

TEST(JobGroups, DenseBackendIsRefusedOverMaxDenseSamplesOnTheStackedLength) {
  // 2 axes x 1001 samples = 2002 > 2000; 2 x 1000 is accepted.
  const std::string text =
      replaced(replaced(group_job, "samples: 50", "samples: 1001"), "    axes: [j3, j2]\n",
               "    axes: [j3, j2]\n    backend: dense\n");
  const Job job = parse_job(text, "job.yaml");
  try {
    make_group_algorithm(job, job.groups[0]);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "job.yaml:10: groups[0] (arm): backend dense at 2 axes x 1001 samples = 2002 stacked "
              "samples, expected at most 2000 (its O((m n)^3) design of m n x m n matrices would "
              "be redone on every update); use backend: structured (or auto), the O(n) backend "
              "of the same learning");
  }
}

TEST(JobGroups, LibraryErrorsArePrefixedWithFileLineAndGroup) {
  Job job = parse_job(group_job, "job.yaml");
  job.groups[0].r_n = {1e-4, 2e-4, 3e-4};  // set behind the parser's back
  try {
    make_group_algorithm(job, job.groups[0]);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("job.yaml:10: groups[0] (arm): r_n has 3 values", 0), 0u)
        << e.what();
  }
}

}  // namespace
}  // namespace ilc::app
