// End-to-end: `constraints: {u_min, u_max, du_max}` on norm_optimal and on the paper's LQ design
// (adaptive) through the `ilc` executable. The written u_{k+1} is the library's constrained
// optimum bit for bit, satisfies the KKT conditions of the criterion (checked densely here), is
// better than the clipped unconstrained optimum, and the solver's report is in `ilc history`.
#include <gtest/gtest.h>

#include <ilc/ilc.hpp>
#include <regex>
#include <sstream>

#include "tool.hpp"

namespace ilc::test {
namespace {

constexpr int n = 40;
const std::vector<std::string> names = {"a", "b"};

const char* job_yaml = R"(samples: 40
axes:
  - name: a
    algorithm: norm_optimal
    model: {num: [0, 0.1], den: [1, -0.9]}
    reference: r.csv
    change_weight: 0.1
    input_weight: 0.01
    constraints: {u_min: -0.8, u_max: 1.2, du_max: 0.5}
    u_max: 1.5
  - name: b
    algorithm: adaptive
    model: {num: [0, 0.2], den: [1, -0.7]}
    reference: r.csv
    zeta: 100
    constraints: {u_max: 1.0}
)";

const TransferFunction model_a({0.0, 0.1}, {1.0, -0.9});
const TransferFunction model_b({0.0, 0.2}, {1.0, -0.7});

Eigen::MatrixXd lifted(const TransferFunction& G) {
  Eigen::VectorXd impulse = Eigen::VectorXd::Zero(n);
  impulse[0] = 1.0;
  const Eigen::VectorXd h = G.filter(impulse);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) L(i, j) = h[i - j];
  return L;
}

/// The norm-optimal criterion W |e_k - G (u - u_k)|^2 + rho |u|^2 + lambda |u - u_k|^2 and its
/// gradient, dense.
struct Criterion {
  Eigen::MatrixXd G;
  double W, rho, lambda;
  Eigen::VectorXd e, uk;
  double value(const Eigen::VectorXd& u) const {
    return W * (e - G * (u - uk)).squaredNorm() + rho * u.squaredNorm() +
           lambda * (u - uk).squaredNorm();
  }
  Eigen::VectorXd gradient(const Eigen::VectorXd& u) const {
    return -2.0 * W * G.transpose() * (e - G * (u - uk)) + 2.0 * rho * u + 2.0 * lambda * (u - uk);
  }
};

std::optional<double> json_field(const std::string& line, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(line, m, std::regex("\"" + key + "\": ([^,}]+)"))) return std::nullopt;
  return std::stod(m[1]);
}

TEST(ConstraintsTool, TheWrittenInputIsTheLibrarysConstrainedOptimumWithTheSolverInHistory) {
  ScratchDir dir;
  write_text(dir / "job.yaml", job_yaml);
  Eigen::VectorXd r(n);
  for (int t = 0; t < n; ++t) r[t] = 2.0 * std::sin(0.15 * t) + 0.5;
  write_text(dir / "r.csv", csv(names, {r, r}));
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;

  const InputConstraints ca{-0.8, 1.2, 0.5}, cb{std::nullopt, 1.0, std::nullopt};
  const ConstrainedNormOptimalIlc lib_a(
      model_a, n, {.error_weight = 1.0, .input_weight = 0.01, .change_weight = 0.1}, ca);
  LqWeights wb;
  wb.zeta = 100;
  const ConstrainedKalmanIlc lib_b(model_b, wb, n, KalmanOptions{}, cb);
  LearningState sa = lib_a.initial_state(), sb = lib_b.initial_state();
  const Criterion crit{lifted(model_a), 1.0, 0.01, 0.1, {}, {}};
  Eigen::VectorXd d(n);
  for (int t = 0; t < n; ++t) d[t] = 0.2 * std::cos(0.4 * t);

  auto u = read_csv(dir / "u0.csv", names, n);
  std::vector<TrialReport> reports_a, reports_b;
  long active_total = 0;
  for (int k = 0; k < 5; ++k) {
    SCOPED_TRACE("trial " + std::to_string(k));
    const std::vector<Eigen::VectorXd> y = {model_a.filter(u[0]) + d, model_b.filter(u[1]) + d};
    write_text(dir / "y.csv", csv(names, y));
    res =
        run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(res.status, 0) << res.err;
    EXPECT_NE(res.out.find("; QP iterations "), std::string::npos) << res.out;
    const Eigen::VectorXd uk = sa.u;
    const auto next = read_csv(dir / "u.csv", names, n);
    const Eigen::VectorXd z = y[0] - r;
    // The unconstrained optimum from the same trial, clipped to the box.
    NormOptimalOptions free_options;
    free_options.input_weight = 0.01;
    free_options.change_weight = 0.1;
    LearningState free_state = sa;
    NormOptimalIlc(model_a, free_options, n).step(free_state, z);
    reports_a.push_back(lib_a.step(sa, z));
    reports_b.push_back(lib_b.step(sb, Eigen::VectorXd(y[1] - r)));
    ASSERT_TRUE(bit_equal(next[0], sa.u));
    ASSERT_TRUE(bit_equal(next[1], sb.u));
    active_total += *reports_a.back().active_constraints;

    // KKT of the criterion at the written u, densely: inside the box the gradient vanishes, at
    // the upper bound it is <= 0 and at the lower bound >= 0.
    Eigen::VectorXd lo, hi;
    ca.box(uk, lo, hi);
    Criterion c = crit;
    c.e = -z;
    c.uk = uk;
    const Eigen::VectorXd g = c.gradient(next[0]);
    const double scale = c.gradient(uk).cwiseAbs().maxCoeff() + 1.0;
    for (int t = 0; t < n; ++t) {
      ASSERT_GE(next[0][t], lo[t]);
      ASSERT_LE(next[0][t], hi[t]);
      if (next[0][t] == hi[t])
        EXPECT_LE(g[t], 1e-7 * scale) << t;
      else if (next[0][t] == lo[t])
        EXPECT_GE(g[t], -1e-7 * scale) << t;
      else
        EXPECT_LE(std::abs(g[t]), 1e-7 * scale) << t;
    }
    // Not the clipped unconstrained optimum, and no worse than it.
    const Eigen::VectorXd clipped = free_state.u.cwiseMax(lo).cwiseMin(hi);
    if (*reports_a.back().active_constraints > 0) {
      EXPECT_GT((clipped - next[0]).cwiseAbs().maxCoeff(), 1e-6);
      EXPECT_LT(c.value(next[0]), c.value(clipped));
    }
    for (int t = 0; t < n; ++t) EXPECT_LE(next[1][t], 1.0);
    u = next;
  }
  EXPECT_GT(active_total, 0) << "the test must make the bounds active";

  // history: the solver's iterations, KKT residual and active bounds of every trial, as the
  // library reported them.
  res = run_ilc({"history", "--store", "s.db", "--json"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  std::istringstream lines(res.out);
  int seen = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.find("\"iteration\"") == std::string::npos) continue;
    const auto k = static_cast<std::size_t>(*json_field(line, "iteration"));
    const bool is_a = line.find("\"axis\": \"a\"") != std::string::npos;
    const TrialReport& rep = (is_a ? reports_a : reports_b).at(k);
    EXPECT_EQ(json_field(line, "solver_iterations"), static_cast<double>(*rep.solver_iterations))
        << line;
    EXPECT_EQ(json_field(line, "kkt_residual"), *rep.solver_residual) << line;
    EXPECT_EQ(json_field(line, "active_constraints"), static_cast<double>(*rep.active_constraints))
        << line;
    EXPECT_LE(*rep.solver_residual, 1e-9);
    ++seen;
  }
  EXPECT_EQ(seen, 10) << res.out;
  res = run_ilc({"history", "--store", "s.db"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  EXPECT_NE(res.out.find("qp_iterations  kkt_residual"), std::string::npos) << res.out;
  EXPECT_NE(res.out.find("active_bounds"), std::string::npos) << res.out;
  // check names the constraints and analyses the unconstrained law.
  res = run_ilc({"check", "job.yaml"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  EXPECT_NE(res.out.find("  constraints: u_min -0.8, u_max 1.2, du_max 0.5; u_{k+1} is the "
                         "constrained optimum"),
            std::string::npos)
      << res.out;
  EXPECT_NE(res.out.find("  constraints: u_min none, u_max 1, du_max none"), std::string::npos)
      << res.out;
}

// constraints.max_iterations bounds the QP: the paper's LQ design (zeta 1e3, the Butterworth
// weight filter) needs more than 40 products here, so with the budget 40 the update stops early
// and writes what the library writes with QpOptions{.max_iterations = 40}: a feasible input, with
// the iterations and the residual above 1e-9 in history.
// norm_optimal with weight_filter and constraints: the constrained optimum of the
// frequency-weighted criterion (once refused), equal to the library's bit for bit over three
// updates, inside the box, and different from the same job without the weight filter.
TEST(ConstraintsTool, NormOptimalWithAWeightFilterIsTheLibrarysConstrainedOptimum) {
  constexpr int m = 120;
  ScratchDir dir;
  const std::string job = R"(samples: 120
axes:
  - name: a
    algorithm: norm_optimal
    model: {num: [0, 0.1], den: [1, -0.9]}
    reference: r.csv
    change_weight: 0.1
    weight_filter: {order: 2, cutoff: 0.3}
    constraints: {u_min: -0.6, u_max: 0.6, du_max: 0.4}
)";
  write_text(dir / "job.yaml", job);
  Eigen::VectorXd r(m);
  for (int t = 0; t < m; ++t) r[t] = 1.5 * std::sin(2.0 * 3.141592653589793 * t / m);
  write_text(dir / "r.csv", csv({"a"}, {r}));
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  NormOptimalWeights w{.error_weight = 1.0, .input_weight = 0.0, .change_weight = 0.1};
  w.weight_filter = butterworth(2, 0.3);
  const InputConstraints c{-0.6, 0.6, 0.4};
  const ConstrainedNormOptimalIlc lib(model_a, m, w, c);  // the job's model
  const ConstrainedNormOptimalIlc plain(
      model_a, m, {.error_weight = 1.0, .input_weight = 0.0, .change_weight = 0.1}, c);
  LearningState s = lib.initial_state(), p = plain.initial_state();
  auto u = read_csv(dir / "u0.csv", {"a"}, m);
  long active = 0;
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("trial " + std::to_string(k));
    const Eigen::VectorXd y = model_a.filter(u[0]);
    write_text(dir / "y.csv", csv({"a"}, {y}));
    res =
        run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(res.status, 0) << res.err;
    const Eigen::VectorXd z = y - r;
    const TrialReport rep = lib.step(s, z);
    plain.step(p, z);
    u = read_csv(dir / "u.csv", {"a"}, m);
    ASSERT_TRUE(bit_equal(u[0], s.u));
    EXPECT_LE(*rep.solver_residual, 1e-9);
    active += *rep.active_constraints;
    EXPECT_LE(u[0].maxCoeff(), 0.6);
    EXPECT_GE(u[0].minCoeff(), -0.6);
    EXPECT_GT((s.u - p.u).cwiseAbs().maxCoeff(), 1e-3);  // the weight filter is used
    p = s;
  }
  EXPECT_GT(active, 0);
}

TEST(ConstraintsTool, TheBudgetStopsTheSolverAndTheFeasibleInputIsWritten) {
  constexpr int m = 200;
  ScratchDir dir;
  write_text(dir / "job.yaml", R"(samples: 200
axes:
  - name: a
    algorithm: adaptive
    model: {num: [0, 0.1], den: [1, -0.9]}
    reference: r.csv
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    constraints: {u_min: -0.5, u_max: 0.5, max_iterations: 40}
)");
  Eigen::VectorXd r(m);
  for (int t = 0; t < m; ++t) r[t] = std::sin(2.0 * 3.141592653589793 * t / m);
  write_text(dir / "r.csv", csv({"a"}, {r}));
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const TransferFunction G({0.0, 0.1}, {1.0, -0.9});
  write_text(dir / "y.csv", csv({"a"}, {Eigen::VectorXd::Zero(m)}));
  res = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const auto next = read_csv(dir / "u.csv", {"a"}, m);

  LqWeights w;
  w.zeta = 1000;
  w.H = butterworth(2, 0.2);
  const InputConstraints c{-0.5, 0.5, std::nullopt};
  const ConstrainedKalmanIlc lib(G, w, m, KalmanOptions{}, c, Backend::automatic,
                                 {.max_iterations = 40});
  LearningState s = lib.initial_state();
  const TrialReport rep = lib.step(s, Eigen::VectorXd(-r));
  EXPECT_TRUE(bit_equal(next[0], s.u));
  EXPECT_GE(*rep.solver_iterations, 40);
  EXPECT_GT(*rep.solver_residual, 1e-9);
  EXPECT_LE(next[0].maxCoeff(), 0.5);
  EXPECT_GE(next[0].minCoeff(), -0.5);
  // The same problem without the budget needs more: the test would not show the budget otherwise.
  const ConstrainedKalmanIlc unbounded(G, w, m, KalmanOptions{}, c);
  LearningState t = unbounded.initial_state();
  EXPECT_GT(*unbounded.step(t, Eigen::VectorXd(-r)).solver_iterations, 40);

  res = run_ilc({"history", "--store", "s.db", "--json"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  std::istringstream lines(res.out);
  int seen = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.find("\"solver_iterations\"") == std::string::npos) continue;
    EXPECT_EQ(json_field(line, "solver_iterations"), static_cast<double>(*rep.solver_iterations));
    EXPECT_EQ(json_field(line, "kkt_residual"), *rep.solver_residual);
    ++seen;
  }
  EXPECT_EQ(seen, 1) << res.out;
}

}  // namespace
}  // namespace ilc::test
