// End-to-end tests of the design workflow for groups of coupled axes (issue 15): `ilc excite
// --group`, `ilc identify --group`, and `ilc check` / `ilc design` on a job with `groups:`.
// Each number the tool prints is checked against an independent computation done here: the
// sample cross-correlation of the columns, a least-squares solve of a regression built by loops,
// and the eigenvalues of the lifted block trial-to-trial map.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <ilc/ilc.hpp>
#include <numbers>
#include <random>
#include <sstream>

#include "numbers.hpp"
#include "tool.hpp"

namespace ilc::test {
namespace {

/// r_ab(tau) = sum_{t < P} u_a(t) u_b((t + tau) mod P) / (P A_a A_b): the normalised circular
/// sample cross-correlation over the first P samples (ilc/excitation.hpp's definition).
double cross_correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b, Eigen::Index P,
                         Eigen::Index tau) {
  const double Aa = a.head(P).cwiseAbs().maxCoeff(), Ab = b.head(P).cwiseAbs().maxCoeff();
  long double s = 0;
  for (Eigen::Index t = 0; t < P; ++t) s += a[t] * b[((t + tau) % P + P) % P];
  return static_cast<double>(s / (static_cast<long double>(P) * Aa * Ab));
}

Result excite(const ScratchDir& dir, const std::string& kind, long samples, const std::string& band,
              const std::string& axes, bool group = true) {
  std::vector<std::string> args = {"excite",      "--samples", std::to_string(samples),
                                   "--amplitude", "0.5",       "--kind",
                                   kind,          "--band",    band,
                                   "--seed",      "7",         "--axes",
                                   axes,          "--out",     "u.csv"};
  if (group) args.push_back("--group");
  return run_ilc(args, dir.path());
}

TEST(GroupsWorkflow, ExciteGroupPrbsColumnsAreShiftedSequencesWithCrossCorrelationOneOverL) {
  ScratchDir dir;
  const int m = 3;
  ExcitationOptions e{2044, 0.5, ExcitationKind::prbs, 0.5, 7};
  const Eigen::Index P = excitation_group_period(e, m);  // 511 clocks of 2 samples
  ASSERT_EQ(P, 511 * 2);
  e.samples = 2 * P;  // two whole periods
  const auto r = excite(dir, "prbs", 2 * P, "0.5", "a,b,c");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("; one group: shifted m-sequences, period 1022 samples"), std::string::npos)
      << r.out;
  const auto u = read_csv(dir / "u.csv", {"a", "b", "c"}, 2 * P);
  const Matrix lib = excitation_group(e, m);
  for (int j = 0; j < m; ++j) {
    EXPECT_TRUE(bit_equal(u[j], lib.col(j))) << "column " << j;
    EXPECT_EQ(u[j].cwiseAbs().minCoeff(), 0.5);  // every sample is +-A
    EXPECT_EQ(u[j].cwiseAbs().maxCoeff(), 0.5);
    EXPECT_TRUE(bit_equal(u[j].head(P), u[j].tail(P))) << "periodic, column " << j;
  }
  // The promise: |r_ab(tau)| = 1 / L for |tau| <= (S - 1) h, L = 511, h = 2, S = floor(L / m).
  const Eigen::Index L = 511, h = 2, S = L / m;
  double worst = 0.0;
  for (int a = 0; a < m; ++a) {
    EXPECT_NEAR(cross_correlation(u[a], u[a], P, 0), 1.0, 1e-15);
    for (int b = 0; b < m; ++b) {
      if (a == b) continue;
      for (Eigen::Index tau = -(S - 1) * h; tau <= (S - 1) * h; ++tau) {
        const double rab = cross_correlation(u[a], u[b], P, tau);
        worst = std::max(worst, std::abs(std::abs(rab) - 1.0 / L));
      }
    }
  }
  EXPECT_LT(worst, 1e-14) << "largest deviation of |r_ab| from 1/L";

  // Without --group the columns are the independent excitation(e, j), as before the groups, and
  // their cross-correlation is far above 1/L at some lag of the same window.
  ASSERT_EQ(excite(dir, "prbs", 2 * P, "0.5", "a,b,c", false).status, 0);
  const auto v = read_csv(dir / "u.csv", {"a", "b", "c"}, 2 * P);
  double largest = 0.0;
  for (int j = 0; j < m; ++j) EXPECT_TRUE(bit_equal(v[j], excitation(e, j)));
  for (Eigen::Index tau = -(S - 1) * h; tau <= (S - 1) * h; ++tau)
    largest = std::max(largest, std::abs(cross_correlation(v[0], v[1], P, tau)));
  EXPECT_GT(largest, 10.0 / L);
}

TEST(GroupsWorkflow, ExciteGroupMultisineHasZeroCrossCorrelationAtEveryLag) {
  ScratchDir dir;
  const long n = 300;
  const auto r = excite(dir, "multisine", n, "0.6", "joint2,joint3");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("; one group: disjoint DFT bins, cross-correlation 0 at every lag"),
            std::string::npos)
      << r.out;
  const auto u = read_csv(dir / "u.csv", {"joint2", "joint3"}, n);
  const Matrix lib = excitation_group({n, 0.5, ExcitationKind::multisine, 0.6, 7}, 2);
  double worst = 0.0;
  for (Eigen::Index tau = 0; tau < n; ++tau)
    worst = std::max(worst, std::abs(cross_correlation(u[0], u[1], n, tau)));
  EXPECT_LT(worst, 1e-13);
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE(bit_equal(u[j], lib.col(j)));
    EXPECT_LE(u[j].cwiseAbs().maxCoeff(), 0.5);
  }
  // Zero-lag only for steps: orthogonal levels, zero means.
  ASSERT_EQ(excite(dir, "steps", n, "0.2", "joint2,joint3").status, 0);
  const auto s = read_csv(dir / "u.csv", {"joint2", "joint3"}, n);
  EXPECT_LT(std::abs(cross_correlation(s[0], s[1], n, 0)), 1e-13);
  EXPECT_LT(std::abs(s[0].mean()) / 0.5, 1e-13);
  EXPECT_LT(std::abs(s[1].mean()) / 0.5, 1e-13);
}

TEST(GroupsWorkflow, ExciteGroupBadInputNamesTheNearestWholePeriods) {
  ScratchDir dir;
  // 1000 samples at band 1: L = 511, P = 511. The counts of whole periods nearest to 1000,
  // found by a scan with the library's period.
  ExcitationOptions e{1000, 0.5, ExcitationKind::prbs, 1.0, 7};
  auto valid = [&](long t) {
    e.samples = t;
    return t % excitation_group_period(e, 2) == 0;
  };
  long below = 1000, above = 1000;
  while (!valid(below)) --below;
  while (!valid(above)) ++above;
  EXPECT_EQ(below, 511);
  EXPECT_EQ(above, 1022);
  auto r = excite(dir, "prbs", 1000, "1", "a,b");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: --samples 1000: not a whole number of the group's prbs periods (511 "
            "samples), expected a multiple such as 511 or 1022\n");
  EXPECT_FALSE(fs::exists(dir / "u.csv"));
  // Just below a longer sequence: 2046 holds L = 1023 twice; 2047 is one period of L = 2047.
  r = excite(dir, "prbs", 2047, "1", "a,b");
  EXPECT_EQ(r.status, 0) << r.err;
  r = excite(dir, "prbs", 2045, "1", "a,b");
  EXPECT_EQ(r.err,
            "ilc: error: --samples 2045: not a whole number of the group's prbs periods (1023 "
            "samples), expected a multiple such as 1023 or 2046\n");
  r = excite(dir, "prbs", 1022, "1", "a");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: --group: --axes 'a' names 1 axis, expected at least 2 (the axes of the "
            "group)\n");
  // Too few clocks for the channels: the library's message, after the command.
  r = excite(dir, "prbs", 3, "1", "a,b,c,d");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: excite --group: excitation samples 3 hold a prbs period of 3 clocks of 1 "
            "samples, expected at least 4 clocks for 4 channels\n");
}

// A coupled 2 x 2 ARX plant (row i over its own A_i): y_i(t) = -a_i1 y_i(t-1) - a_i2 y_i(t-2)
// + sum_j (b_ij1 u_j(t-1) + b_ij2 u_j(t-2)) + e_i(t).
struct CoupledArx {
  double a[2][2] = {{-1.5, 0.7}, {-1.2, 0.5}};
  double b[2][2][2] = {{{0.10, 0.05}, {0.04, -0.02}}, {{-0.03, 0.06}, {0.08, 0.03}}};
};

std::vector<Eigen::VectorXd> simulate(const CoupledArx& g, const std::vector<Eigen::VectorXd>& u,
                                      double noise_sd, std::uint64_t seed) {
  const Eigen::Index n = u[0].size();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0.0, noise_sd);
  std::vector<Eigen::VectorXd> y(2, Eigen::VectorXd::Zero(n));
  for (Eigen::Index t = 0; t < n; ++t)
    for (int i = 0; i < 2; ++i) {
      double v = N(rng);
      for (int k = 1; k <= 2; ++k) {
        if (t - k < 0) continue;
        v -= g.a[i][k - 1] * y[i][t - k];
        for (int j = 0; j < 2; ++j) v += g.b[i][j][k - 1] * u[j][t - k];
      }
      y[i][t] = v;
    }
  return y;
}

std::vector<double> numbers(const YAML::Node& list) {
  std::vector<double> v;
  for (const auto& x : list) v.push_back(x.as<double>());
  return v;
}

TEST(GroupsWorkflow, IdentifyGroupEqualsADirectLeastSquaresSolveOfTheRegressionByLoops) {
  ScratchDir dir;
  const long n = 1022;  // two periods of L = 511
  ASSERT_EQ(excite(dir, "prbs", n, "1", "joint2,joint3").status, 0);
  const auto u = read_csv(dir / "u.csv", {"joint2", "joint3"}, n);
  const CoupledArx plant;
  const auto y = simulate(plant, u, 0.01, 5);
  write_text(dir / "y.csv", csv({"joint2", "joint3"}, y));

  auto r = run_ilc({"identify", "--input", "u.csv", "--output", "y.csv", "--order", "2,2",
                    "--delay", "1", "--group", "joint2,joint3", "--name", "arm", "--json"},
                   dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const YAML::Node json = YAML::Load(r.out);  // JSON is YAML's flow style
  EXPECT_EQ(json["group"].as<std::string>(), "arm");
  ASSERT_EQ(json["axes"].size(), 2u);
  EXPECT_EQ(json["axes"][0].as<std::string>(), "joint2");
  EXPECT_EQ(json["axes"][1].as<std::string>(), "joint3");
  ASSERT_EQ(json["transfer"].size(), 2u);

  // The direct solve: per output i the rows t = 2 .. n-1 of
  //   [-y_i(t-1), -y_i(t-2), u_0(t-1), u_0(t-2), u_1(t-1), u_1(t-2)] theta_i = y_i(t).
  for (int i = 0; i < 2; ++i) {
    Eigen::MatrixXd Phi(n - 2, 6);
    Eigen::VectorXd rhs(n - 2);
    for (Eigen::Index t = 2; t < n; ++t) {
      Phi(t - 2, 0) = -y[i][t - 1];
      Phi(t - 2, 1) = -y[i][t - 2];
      for (int j = 0; j < 2; ++j) {
        Phi(t - 2, 2 + 2 * j) = u[j][t - 1];
        Phi(t - 2, 3 + 2 * j) = u[j][t - 2];
      }
      rhs[t - 2] = y[i][t];
    }
    const Eigen::VectorXd theta = Phi.colPivHouseholderQr().solve(rhs);
    const YAML::Node row = json["transfer"][i];
    ASSERT_EQ(row.size(), 2u);
    for (int j = 0; j < 2; ++j) {
      const std::vector<double> num = numbers(row[j]["num"]), den = numbers(row[j]["den"]);
      ASSERT_EQ(den.size(), 3u);
      ASSERT_EQ(num.size(), 3u);
      EXPECT_EQ(den[0], 1.0);
      EXPECT_EQ(num[0], 0.0);  // the delay
      EXPECT_NEAR(den[1], theta[0], 1e-9);
      EXPECT_NEAR(den[2], theta[1], 1e-9);
      EXPECT_NEAR(num[1], theta[2 + 2 * j], 1e-9) << "G" << i << j;
      EXPECT_NEAR(num[2], theta[3 + 2 * j], 1e-9) << "G" << i << j;
      // And the estimate is near the plant (noise sd 0.01 against outputs of about 0.5).
      EXPECT_NEAR(num[1], plant.b[i][j][0], 5e-3) << "G" << i << j;
      EXPECT_NEAR(den[1], plant.a[i][0], 5e-3);
    }
    // fit_percent: the identified model simulated from rest, by loops.
    Eigen::VectorXd ysim = Eigen::VectorXd::Zero(n);
    for (Eigen::Index t = 0; t < n; ++t)
      for (int k = 1; k <= 2; ++k) {
        if (t - k < 0) continue;
        ysim[t] -= theta[k - 1] * ysim[t - k];
        for (int j = 0; j < 2; ++j) ysim[t] += theta[2 + 2 * j + k - 1] * u[j][t - k];
      }
    const double fit =
        100.0 * (1.0 - (y[i] - ysim).norm() / (y[i].array() - y[i].mean()).matrix().norm());
    EXPECT_NEAR(json["fit_percent"][i].as<double>(), fit, 1e-7);
    EXPECT_GT(fit, 75.0);  // equation noise through 1 / A_i (pole moduli 0.84, 0.71)
    // residual_variance = |rhs - Phi theta|^2 / (N_eq - np).
    EXPECT_NEAR(json["residual_variance"][i].as<double>() /
                    ((rhs - Phi * theta).squaredNorm() / (n - 2 - 6)),
                1.0, 1e-9);
  }

  // The text form: the fit per output and a groups: entry that is YAML with the same numbers.
  r = run_ilc({"identify", "--input", "u.csv", "--output", "y.csv", "--order", "2,2", "--group",
               "joint2,joint3", "--name", "arm"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("group arm (joint2, joint3): MIMO ARX, each output on all inputs, na 2, "
                        "nb 2, nk 1\n  joint2: fit_percent ",
                        0),
            0u)
      << r.out;
  const auto at = r.out.find("\ngroups:\n");
  ASSERT_NE(at, std::string::npos) << r.out;
  const YAML::Node entry = YAML::Load(r.out.substr(at + 1))["groups"];
  ASSERT_EQ(entry.size(), 1u);
  EXPECT_EQ(entry[0]["name"].as<std::string>(), "arm");
  EXPECT_EQ(entry[0]["axes"][1].as<std::string>(), "joint3");
  const YAML::Node transfer = entry[0]["model"]["transfer"];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      EXPECT_EQ(numbers(transfer[i][j]["num"]), numbers(json["transfer"][i][j]["num"]));
      EXPECT_EQ(numbers(transfer[i][j]["den"]), numbers(json["transfer"][i][j]["den"]));
    }
}

TEST(GroupsWorkflow, IdentifyGroupBadInput) {
  ScratchDir dir;
  ASSERT_EQ(excite(dir, "prbs", 62, "1", "a,b").status, 0);
  const auto u = read_csv(dir / "u.csv", {"a", "b"}, 62);
  write_text(dir / "y.csv", csv({"a", "b"}, simulate(CoupledArx{}, u, 0.0, 1)));
  write_text(dir / "zero.csv", csv({"a", "b"}, {u[0], Eigen::VectorXd::Zero(62)}));
  const std::vector<std::string> base = {"identify", "--input", "u.csv", "--output",
                                         "y.csv",    "--order", "1,1"};
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--group", "a"}, "--group 'a': 1 axis, expected at least 2 axes separated by commas"},
      {{"--group", "a,a"}, "--group 'a,a': axis 'a' given twice"},
      {{"--group", "a,c"}, "u.csv: no column 'c', expected one of a, b"},
      {{"--group", "a,b", "--axis", "a"},
       "--group 'a,b' and --axis 'a': give one, expected --axis for one SISO model or --group "
       "for a MIMO one"},
      {{"--name", "arm"}, "--name 'arm': names a group, expected it with --group A,B"},
      {{"--group", "a,b", "--name", "my arm"},
       "--name 'my arm': not a plain name, expected letters, digits, '_' or '-' (no spaces or "
       "YAML punctuation)"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = base;
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto r = run_ilc(args, dir.path());
    EXPECT_EQ(r.status, 2) << c.message;
    EXPECT_EQ(r.err, "ilc: error: " + c.message + "\n");
  }
  // An input that excites nothing: the library's message after the files and the group.
  const auto r = run_ilc(
      {"identify", "--input", "zero.csv", "--output", "y.csv", "--order", "1,1", "--group", "a,b"},
      dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind("ilc: error: zero.csv, y.csv: group group (a, b): ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("input 1"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// ---- ilc check and ilc design on a job with groups: -----------------------------------------

// joint1 alone (SISO), joint2 and joint3 coupled; the group lists them as [joint3, joint2], so
// its model's row 0 and column 0 are joint3.
const std::string group_job = R"(samples: 40
axes:
  - name: joint1
    model: {num: [0, 0.1], den: [1, -0.9]}
    zeta: 1000
    r_n: 5.0e-5
    delta_g: 0.1
  - name: joint2
  - name: joint3
groups:
  - name: arm
    axes: [joint3, joint2]
    model:
      transfer: [[{num: [0, 0.5], den: [1, -0.5]}, {num: [0, 0.2], den: [1, -0.8]}],
                 [{num: [0, 0.3], den: [1, -0.6]}, {num: [0, 0.4], den: [1, -0.6]}]]
    algorithm: adaptive
    zeta: 100
    weight_filter: {order: 2, cutoff: 0.3}
    r_n: [5.0e-5, 2.0e-4]
    r_delta_d: 1.0e-6
    delta_g: 0.1
)";

TransferMatrix arm_model() {
  return TransferMatrix(
      {{TransferFunction({0, 0.5}, {1, -0.5}), TransferFunction({0, 0.2}, {1, -0.8})},
       {TransferFunction({0, 0.3}, {1, -0.6}), TransferFunction({0, 0.4}, {1, -0.6})}});
}

/// The stationary point of p = p r_n / (p + r_n) + r_d: p^2 - r_d p - r_d r_n = 0.
double p_inf_closed_form(double r_n, double r_d) {
  return (r_d + std::sqrt(r_d * r_d + 4.0 * r_d * r_n)) / 2.0;
}
double kappa_inf_closed_form(double r_n, double r_d) {
  const double p = p_inf_closed_form(r_n, r_d);
  return p / (p + r_n);
}

struct RhoNorm {
  double rho = 0.0, norm = 0.0;
  Vector kappa_norm;  ///< the gains of the largest norm
};

/// rho and norm of the lifted map, the largest over the given gains, by Eigen's eigenvalues and
/// singular values of lifted_mimo_trial_map.
RhoNorm lifted_rho_norm(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n,
                        const std::vector<Vector>& gains) {
  RhoNorm out;
  for (const Vector& k : gains) {
    const Matrix T = lifted_mimo_trial_map(map, P, n, k);
    out.rho = std::max(out.rho, T.eigenvalues().cwiseAbs().maxCoeff());
    const double norm = Eigen::JacobiSVD<Matrix>(T).singularValues()[0];
    if (norm > out.norm) {
      out.norm = norm;
      out.kappa_norm = k;
    }
  }
  return out;
}

std::string six_digits(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

std::vector<YAML::Node> elements(const YAML::Node& list) {
  std::vector<YAML::Node> v;
  for (std::size_t i = 0; i < list.size(); ++i) v.push_back(list[i]);
  return v;
}

const YAML::Node& entry_of(const std::vector<YAML::Node>& entries, const std::string& plant) {
  for (const auto& e : entries)
    if (e["group"] && e["plant"].as<std::string>() == plant) return e;
  ADD_FAILURE() << "no group entry for plant " << plant;
  return entries.front();
}

TEST(GroupsWorkflow, CheckReportsTheBlockMapOfAGroupAsTheLiftedEigenvalues) {
  ScratchDir dir;
  write_text(dir / "job.yaml", group_job);
  const std::string plant = "joint2=0,0.25/1,-0.7";
  auto r = run_ilc({"check", "job.yaml", "--json", "--plant", plant}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const YAML::Node list = YAML::Load(r.out);
  ASSERT_EQ(list.size(), 3u) << r.out;  // joint1's model, the group's model and its plant
  EXPECT_EQ(list[0]["axis"].as<std::string>(), "joint1");
  std::vector<YAML::Node> entries = elements(list);

  // The independent computation: the corners of the per-output gain box, [min kappa_inf, 1].
  const double kmin =
      std::min(kappa_inf_closed_form(5e-5, 1e-6), kappa_inf_closed_form(2e-4, 1e-6));
  const MimoKalmanMap map{arm_model(), MimoLqWeights{100.0, {butterworth(2, 0.3)}, 0.0}, kmin, 1.0,
                          true};
  std::vector<Vector> corners;
  for (double a : {kmin, 1.0})
    for (double b : {kmin, 1.0}) corners.push_back((Vector(2) << a, b).finished());
  // --plant joint2 replaces joint2's diagonal entry: G_11 (the group's second axis).
  std::vector<std::vector<TransferFunction>> e = arm_model().entries();
  e[1][1] = TransferFunction({0, 0.25}, {1, -0.7});
  const TransferMatrix P(e);
  for (const auto& [name, plant_model] :
       std::vector<std::pair<std::string, TransferMatrix>>{{"model", arm_model()}, {plant, P}}) {
    const YAML::Node& j = entry_of(entries, name);
    const RhoNorm want = lifted_rho_norm(map, plant_model, 40, corners);
    EXPECT_EQ(j["group"].as<std::string>(), "arm");
    EXPECT_EQ(j["axes"][0].as<std::string>(), "joint3");
    EXPECT_EQ(j["method"].as<std::string>(), "lifted");
    EXPECT_NEAR(j["rho"].as<double>(), want.rho, 1e-9 * want.rho) << name;
    EXPECT_NEAR(j["norm"].as<double>(), want.norm, 1e-9 * want.norm) << name;
    EXPECT_NEAR(j["kappa_min"].as<double>(), kmin, 1e-12 * kmin);
    EXPECT_EQ(j["kappa_max"].as<double>(), 1.0);
    EXPECT_EQ(j["converges"].as<bool>(), want.rho < 1.0);
    EXPECT_EQ(j["monotonic"].as<bool>(), want.norm < 1.0);
    EXPECT_EQ(j["kappa_norm"].size(), 2u);
  }
  // On the model (P = G) with kappa = 1 on every output, T = I - S^-1 S = 0; the worst corner is
  // kappa_min on both: T = (1 - kappa_min) I, rho = norm = 1 - kappa_min.
  EXPECT_NEAR(entry_of(entries, "model")["rho"].as<double>(), 1.0 - kmin, 1e-9);

  // The text: the SISO axis first, then the group in the SISO lines' form.
  r = run_ilc({"check", "job.yaml", "--plant", plant}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const RhoNorm want = lifted_rho_norm(map, arm_model(), 40, corners);
  EXPECT_EQ(r.out.rfind("joint1 (adaptive):\n", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("\ngroup arm (joint3, joint2) (adaptive, gain per_output):\n"
                       "  model (rows: outputs, columns: inputs joint3, joint2):\n"
                       "    joint3: [{num: [0, 0.5], den: [1, -0.5]}, {num: [0, 0.2], den: [1, "
                       "-0.8]}]\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  poles: largest |0.8|, stable; coupled\n"), std::string::npos) << r.out;
  const std::string head = "  plant model: method lifted, rho " + six_digits(want.rho) + ", norm " +
                           six_digits(want.norm) + " (at kappa [";
  const auto at = r.out.find(head);
  ASSERT_NE(at, std::string::npos) << r.out;
  // The corner of the largest norm: T at (kmin, 1) and at (1, kmin) are complementary oblique
  // projections times 1 - kmin, of equal norm (|P| = |I - P|), so either may be printed; the
  // test checks that the printed corner has the largest norm.
  const std::string rest = r.out.substr(at + head.size(), r.out.find('\n', at) - at - head.size());
  const Vector printed =
      (Vector(2) << std::stod(rest), std::stod(rest.substr(rest.find(", ") + 2))).finished();
  Vector corner(2);
  for (int i = 0; i < 2; ++i) corner[i] = std::abs(printed[i] - 1.0) < 1e-5 ? 1.0 : kmin;
  EXPECT_NEAR(lifted_rho_norm(map, arm_model(), 40, {corner}).norm, want.norm, 1e-9 * want.norm);
  EXPECT_EQ(rest.substr(rest.find("]")), "]): converges, not monotonic") << rest;
  EXPECT_GT(want.norm, 1.0);  // the per-output gain's mixed corners: not monotonic
  EXPECT_NE(r.out.find("  plant " + plant + ": method lifted, rho "), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "");
}

/// T(e^{iw}) of the group's Kalman law, I - S^-1 K (I + P M) with M = zeta |H|^2 G^H and
/// S = I + G M, from the entries' own frequency responses.
Eigen::MatrixXcd kalman_block_response(const TransferMatrix& G, const TransferMatrix& P,
                                       double zeta, const TransferFunction& H, double w,
                                       const Vector& kappa) {
  const int m = G.outputs();
  Eigen::MatrixXcd Gw(m, m), Pw(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) {
      Gw(a, b) = frequency_response(G(a, b), w);
      Pw(a, b) = frequency_response(P(a, b), w);
    }
  const Eigen::MatrixXcd M = zeta * std::norm(frequency_response(H, w)) * Gw.adjoint();
  const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(m, m), S = I + Gw * M;
  const Eigen::MatrixXcd K = kappa.cast<std::complex<double>>().asDiagonal();
  return I - S.inverse() * K * (I + Pw * M);
}

double largest_singular_value(const Eigen::MatrixXcd& A) {
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(A).singularValues()[0];
}

TEST(GroupsWorkflow, CheckFrequencyMethodBoundsTheGridOfTheBlockResponse) {
  ScratchDir dir;
  write_text(dir / "job.yaml", group_job);
  const auto r = run_ilc({"check", "job.yaml", "--json", "--method", "frequency"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const YAML::Node list = YAML::Load(r.out);
  const std::vector<YAML::Node> entries = elements(list);
  const YAML::Node& j = entry_of(entries, "model");
  EXPECT_EQ(j["method"].as<std::string>(), "frequency");
  // T(e^{iw}) = I - S^-1 K (I + P M), M = zeta |H|^2 G^H, S = I + G M, here with P = G, from
  // the entries' own frequency responses, on a grid, at the corners of the gains.
  const double kmin =
      std::min(kappa_inf_closed_form(5e-5, 1e-6), kappa_inf_closed_form(2e-4, 1e-6));
  const TransferMatrix G = arm_model();
  const TransferFunction H = butterworth(2, 0.3);
  double grid = 0.0;
  for (int i = 0; i <= 2000; ++i) {
    const double w = std::numbers::pi * i / 2000;
    for (double k0 : {kmin, 1.0})
      for (double k1 : {kmin, 1.0}) {
        const Eigen::MatrixXcd T =
            kalman_block_response(G, G, 100.0, H, w, (Vector(2) << k0, k1).finished());
        grid = std::max(grid, T.eigenvalues().cwiseAbs().maxCoeff());
      }
  }
  EXPECT_GE(j["rho"].as<double>(), grid - 1e-12);
  EXPECT_LE(j["rho"].as<double>(), grid + 1e-6);
}

TEST(GroupsWorkflow, CheckNormOptimalAndGradientGroupsAgainstTheLiftedMaps) {
  ScratchDir dir;
  std::string job = group_job;
  const auto at = job.find("    algorithm: adaptive");
  job = job.substr(0, at) +
        "    algorithm: norm_optimal\n    error_weight: 2\n    input_weight: 0.1\n"
        "    change_weight: 0.5\n";
  write_text(dir / "no.yaml", job);
  auto r = run_ilc({"check", "no.yaml", "--json"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  YAML::Node list = YAML::Load(r.out);
  std::vector<YAML::Node> entries = elements(list);
  const MimoNormOptimalMap no{arm_model(), 2.0, 0.1, 0.5, {}};
  RhoNorm want = lifted_rho_norm(no, arm_model(), 40, {Vector::Ones(1)});
  EXPECT_NEAR(entry_of(entries, "model")["rho"].as<double>(), want.rho, 1e-9 * want.rho);
  EXPECT_NEAR(entry_of(entries, "model")["norm"].as<double>(), want.norm, 1e-9 * want.norm);

  job = job.substr(0, job.find("    algorithm: norm_optimal")) +
        "    algorithm: gradient\n    step: 0.8\n    q_filter: {order: 1, cutoff: 0.5}\n";
  write_text(dir / "gr.yaml", job);
  r = run_ilc({"check", "gr.yaml", "--json"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  list = YAML::Load(r.out);
  entries = elements(list);
  const MimoGradientMap gr{arm_model(), 0.8, {butterworth(1, 0.5)}};
  want = lifted_rho_norm(gr, arm_model(), 40, {Vector::Ones(1)});
  EXPECT_NEAR(entry_of(entries, "model")["rho"].as<double>(), want.rho, 1e-9 * want.rho);
  EXPECT_NEAR(entry_of(entries, "model")["norm"].as<double>(), want.norm, 1e-9 * want.norm);
  EXPECT_FALSE(entry_of(entries, "model")["kappa_rho"]);
}

TEST(GroupsWorkflow, CheckPlotDrawsTheLargestSingularValueOfTheGroupsBlockResponse) {
  ScratchDir dir;
  write_text(dir / "job.yaml", group_job);
  const std::string plant = "joint2=0,0.25/1,-0.7";
  const auto r = run_ilc({"check", "job.yaml", "--plant", plant, "--plot", "cfig"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "") << "no group is left out of the figures";
  for (const char* f : {"joint1-check.png", "group-arm-check.png"}) {
    const std::string png = read_text(dir / "cfig" / f);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << f;
  }
  const YAML::Node data = YAML::LoadFile((dir / "cfig" / "check-data.json").string());
  ASSERT_EQ(data["groups"].size(), 1u);
  const YAML::Node g = data["groups"][0];
  EXPECT_EQ(g["group"].as<std::string>(), "arm");
  EXPECT_EQ(g["axes"][0].as<std::string>(), "joint3");
  EXPECT_TRUE(g["kalman"].as<bool>());
  const double kmin =
      std::min(kappa_inf_closed_form(5e-5, 1e-6), kappa_inf_closed_form(2e-4, 1e-6));
  EXPECT_NEAR(g["kappa_min"].as<double>(), kmin, 1e-12 * kmin);
  EXPECT_EQ(g["cutoff"].as<double>(), 0.3);
  ASSERT_EQ(g["plants"].size(), 2u);
  // --plant joint2 replaces joint2's diagonal entry: G_11 (the group's second axis).
  std::vector<std::vector<TransferFunction>> e = arm_model().entries();
  e[1][1] = TransferFunction({0, 0.25}, {1, -0.7});
  const TransferMatrix cases[2] = {arm_model(), TransferMatrix(e)};
  const TransferFunction H = butterworth(2, 0.3);
  for (int c = 0; c < 2; ++c) {
    const YAML::Node p = g["plants"][c];
    EXPECT_EQ(p["plant"].as<std::string>(), c == 0 ? "model" : plant);
    const std::size_t points = p["frequency"].size();
    ASSERT_EQ(points, 512u);
    for (std::size_t i = 0; i < points; i += 17) {
      const double w = std::numbers::pi * p["frequency"][i].as<double>();
      auto at = [&](double k0, double k1) {
        return largest_singular_value(kalman_block_response(arm_model(), cases[c], 100.0, H, w,
                                                            (Vector(2) << k0, k1).finished()));
      };
      const double lo = at(kmin, kmin), hi = at(1.0, 1.0);
      const double box = std::max({lo, hi, at(kmin, 1.0), at(1.0, kmin)});
      EXPECT_NEAR(p["t_kappa_min"][i].as<double>(), lo, 1e-9 * lo + 1e-12) << c << " w " << w;
      EXPECT_NEAR(p["t_kappa_max"][i].as<double>(), hi, 1e-9 * hi + 1e-12) << c << " w " << w;
      EXPECT_NEAR(p["t_box"][i].as<double>(), box, 1e-9 * box + 1e-12) << c << " w " << w;
      // sigma(P - G) / sigma(G): zero on the model, joint2's entry alone on the plant.
      Eigen::MatrixXcd Gw(2, 2), D = Eigen::MatrixXcd::Zero(2, 2);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) Gw(a, b) = frequency_response(arm_model()(a, b), w);
      D(1, 1) = frequency_response(e[1][1], w) - Gw(1, 1);
      const double rel = c == 0 ? 0.0 : std::abs(D(1, 1)) / largest_singular_value(Gw);
      EXPECT_NEAR(p["relative_error"][i].as<double>(), rel, 1e-12 * rel + 1e-15) << c;
    }
  }
  // The mixed corners of the per-output gain make the block map non-monotonic (the check's
  // text says so): somewhere the box curve is above 1 while both uniform gains stay below it.
  double box_max = 0.0, uniform_max = 0.0;
  const YAML::Node model = g["plants"][0];
  for (std::size_t i = 0; i < model["t_box"].size(); ++i) {
    box_max = std::max(box_max, model["t_box"][i].as<double>());
    uniform_max = std::max(
        {uniform_max, model["t_kappa_min"][i].as<double>(), model["t_kappa_max"][i].as<double>()});
  }
  EXPECT_GT(box_max, 1.0);
  EXPECT_LT(uniform_max, 1.0);

  // A group the library has no map of is said to be left out.
  std::string job = group_job;
  const auto from = job.find("    algorithm: adaptive");
  job = job.substr(0, from) + "    algorithm: inverse\n";
  write_text(dir / "inverse.yaml", job);
  const auto inv = run_ilc({"check", "inverse.yaml", "--plot", "ifig"}, dir.path());
  ASSERT_EQ(inv.status, 0) << inv.err;
  EXPECT_NE(inv.err.find("--plot: group arm (inverse) has no trial-to-trial map in the library: "
                         "not drawn"),
            std::string::npos)
      << inv.err;
  EXPECT_FALSE(fs::exists(dir / "ifig" / "group-arm-check.png"));
}

/// The number after `key` in line.
double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos) << key << " in " << text;
  return at == std::string::npos ? NAN : std::stod(text.substr(at + key.size()));
}

TEST(GroupsWorkflow, DesignPrintsPInfAndKappaInfPerOutput) {
  ScratchDir dir;
  write_text(dir / "job.yaml", group_job);
  auto r = run_ilc({"design", "job.yaml"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.find("plant model"), std::string::npos) << r.out;  // no maps in design
  // One line per output, in the group's order: joint3 has r_n[0], joint2 r_n[1].
  const double r_n[2] = {5e-5, 2e-4};
  const char* names[2] = {"joint3", "joint2"};
  for (int i = 0; i < 2; ++i) {
    const std::string head = "\n  output " + std::string(names[i]) + ": ";
    const auto at = r.out.find(head);
    ASSERT_NE(at, std::string::npos) << r.out;
    const std::string line = r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1);
    const double p = p_inf_closed_form(r_n[i], 1e-6), k = kappa_inf_closed_form(r_n[i], 1e-6);
    EXPECT_NEAR(number_after(line, "p_inf "), p, 1e-12 * p) << line;
    EXPECT_NEAR(number_after(line, "kappa_inf "), k, 1e-12 * k) << line;
    EXPECT_EQ(number_after(line, "r_n "), r_n[i]) << line;
    EXPECT_NEAR(number_after(line, "sqrt(n r_n): "), std::sqrt(40 * r_n[i]), 1e-5) << line;
  }
  EXPECT_NE(r.out.find("  kappa range: [" +
                       six_digits(std::min(kappa_inf_closed_form(5e-5, 1e-6),
                                           kappa_inf_closed_form(2e-4, 1e-6))) +
                       ", 1] for each output\n"),
            std::string::npos)
      << r.out;
  // The scalar gain: one recursion for the group, one line.
  std::string job = group_job;
  job.replace(job.find("    r_n: [5.0e-5, 2.0e-4]"), 25,
              "    gain_structure: scalar\n    r_n: 1.0e-4");
  write_text(dir / "scalar.yaml", job);
  r = run_ilc({"design", "scalar.yaml"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.find("  output "), std::string::npos) << r.out;
  const auto at = r.out.find("  gain scalar (one kappa_k for the group): p_inf ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(number_after(r.out.substr(at), "p_inf "), p_inf_closed_form(1e-4, 1e-6),
              1e-12 * p_inf_closed_form(1e-4, 1e-6));
  EXPECT_NEAR(number_after(r.out.substr(at), "kappa_inf "), kappa_inf_closed_form(1e-4, 1e-6),
              1e-12);
}

}  // namespace
}  // namespace ilc::test
