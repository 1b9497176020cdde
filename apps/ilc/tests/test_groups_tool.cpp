// End-to-end: a group of coupled axes (`groups:` in the job file, issue 15) through the `ilc`
// executable. A decoupled group equals its axes learned alone; a coupled group equals
// ilc::GroupLearner driven here on the same files, bit for bit, through a rollback, --applied
// and the export; bad input exits 2 with the store unchanged.
#include <gtest/gtest.h>

#include <functional>
#include <ilc/ilc.hpp>

#include "job.hpp"
#include "numbers.hpp"
#include "tool.hpp"

namespace ilc::test {
namespace {

constexpr int n = 60;
const std::vector<std::string> names = {"j1", "j2", "j3"};

/// A smooth reference and a bump disturbance whose size changes with the trial (so that no two
/// trials' data are equal).
Eigen::VectorXd reference_signal() {
  Eigen::VectorXd r(n);
  for (int t = 0; t < n; ++t) r[t] = 0.5 * (1.0 - std::cos(2.0 * M_PI * t / n));
  return r;
}
Eigen::VectorXd disturbance(int run, double scale) {
  Eigen::VectorXd d(n);
  for (int t = 0; t < n; ++t)
    d[t] = scale * (1.0 + 0.01 * run) * std::exp(-0.5 * std::pow((t - 30.0) / 6.0, 2));
  return d;
}

Result update(const ScratchDir& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"update", "--store", "s.db", "--measured",
                                   "y.csv",  "--out",   "u.csv"};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_ilc(args, dir.path());
}

// ---- a decoupled group equals its axes learned alone ------------------------------------------

const char* decoupled_group = R"(samples: 60
axes:
  - name: j1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
  - name: j2
    u_max: 0.9
  - name: j3
    reference: r.csv
groups:
  - name: arm
    axes: [j2, j3]
    zeta: 20
    weight_filter: {order: 2, cutoff: 0.4}
    delta_g: 0.3
    r_n: [5e-5, 8e-5]
    model:
      transfer: [[{num: [0.0, 0.2], den: [1.0, -0.8]}, {num: [0]}],
                 [{num: [0.0, 0.0]}, {num: [0.0, 0.15, 0.05], den: [1.0, -0.7]}]]
)";

const char* alone = R"(samples: 60
axes:
  - name: j1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
  - name: j2
    u_max: 0.9
    zeta: 20
    weight_filter: {order: 2, cutoff: 0.4}
    delta_g: 0.3
    r_n: 5e-5
    model: {num: [0.0, 0.2], den: [1.0, -0.8]}
  - name: j3
    reference: r.csv
    zeta: 20
    weight_filter: {order: 2, cutoff: 0.4}
    delta_g: 0.3
    r_n: 8e-5
    model: {num: [0.0, 0.15, 0.05], den: [1.0, -0.7]}
)";

TEST(GroupsTool, DecoupledGroupEqualsItsAxesLearnedAlone) {
  ScratchDir g, s;
  const Eigen::VectorXd r = reference_signal();
  for (const ScratchDir* d : {&g, &s}) {
    write_text(*d / "r.csv", csv({"j3"}, {r}));
  }
  write_text(g / "job.yaml", decoupled_group);
  write_text(s / "job.yaml", alone);
  for (const ScratchDir* d : {&g, &s}) {
    const auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, d->path());
    ASSERT_EQ(res.status, 0) << res.err;
  }
  // The machine (driven by the group's inputs; both stores get the same logs): each axis its
  // model with a 20 % gain error and a disturbance.
  const std::vector<TransferFunction> plants = {TransferFunction({0.0, 0.12}, {1.0, -0.9}),
                                                TransferFunction({0.0, 0.24}, {1.0, -0.8}),
                                                TransferFunction({0.0, 0.18, 0.06}, {1.0, -0.7})};
  bool clipped = false;
  double worst = 0.0;
  for (int k = 0; k < 5; ++k) {
    const auto u = read_csv(g / "u.csv", names, n);
    std::vector<Eigen::VectorXd> y;
    for (int a = 0; a < 3; ++a) y.push_back(plants[a].filter(u[a]) + disturbance(k, 0.4 + a));
    for (const ScratchDir* d : {&g, &s}) write_text(*d / "y.csv", csv(names, y));
    const auto rg = update(g), rs = update(s);
    ASSERT_EQ(rg.status, 0) << rg.err;
    ASSERT_EQ(rs.status, 0) << rs.err;
    const bool clipped_g = rg.err.find("clipped: axis j2") != std::string::npos;
    EXPECT_EQ(clipped_g, rs.err.find("clipped: axis j2") != std::string::npos) << rg.err << rs.err;
    clipped = clipped || clipped_g;
    const auto ug = read_csv(g / "u.csv", names, n), us = read_csv(s / "u.csv", names, n);
    EXPECT_TRUE(bit_equal(ug[0], us[0])) << "the SISO axis j1, trial " << k;
    for (int a = 1; a < 3; ++a) {
      const double diff = (ug[a] - us[a]).cwiseAbs().maxCoeff();
      worst = std::max(worst, diff);
      EXPECT_LE(diff, 1e-12 * std::max(1.0, us[a].cwiseAbs().maxCoeff()))
          << names[a] << ", trial " << k;
    }
  }
  EXPECT_TRUE(clipped) << "the case must clip axis j2 at least once";
  std::cout << "decoupled group against axes alone: largest |u difference| " << worst << "\n";
  // The history: the same p, kappa per axis (one recursion per output).
  const auto hg = run_ilc({"history", "--store", "s.db", "--json"}, g.path());
  const auto hs = run_ilc({"history", "--store", "s.db", "--json"}, s.path());
  ASSERT_EQ(hg.status, 0) << hg.err;
  EXPECT_NE(hg.out.find("\"axis\": \"j3\""), std::string::npos) << hg.out;
  EXPECT_EQ(std::count(hg.out.begin(), hg.out.end(), '\n'),
            std::count(hs.out.begin(), hs.out.end(), '\n'));
}

// ---- a coupled group equals ilc::GroupLearner -------------------------------------------------

// The group lists its axes as [j3, j2]: the model's rows and columns are in that order.
const char* coupled = R"(samples: 60
axes:
  - name: j1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
  - name: j2
    du_max: 0.05
    diverge_after: 2
  - name: j3
    reference: r.csv
    u_max: 3
groups:
  - name: arm
    axes: [j3, j2]
    zeta: 30
    weight_filter: {order: 2, cutoff: 0.3}
    delta_g: 0.2
    r_n: [5e-5, 9e-5]
    p0: 2e3
    model:
      transfer: [[{num: [0.0, 0.2], den: [1.0, -0.8]}, {num: [0.0, 0.08], den: [1.0, -0.5]}],
                 [{num: [0.0, 0.0, 0.05]}, {num: [0.0, 0.15, 0.05], den: [1.0, -0.7]}]]
)";

TransferMatrix coupled_model() {
  return TransferMatrix(
      {{TransferFunction({0.0, 0.2}, {1.0, -0.8}), TransferFunction({0.0, 0.08}, {1.0, -0.5})},
       {TransferFunction({0.0, 0.0, 0.05}, {1.0}),
        TransferFunction({0.0, 0.15, 0.05}, {1.0, -0.7})}});
}

/// The group's learner as the test builds it from the job's values (not through the tool).
GroupLearner library_group(const Eigen::VectorXd& r3) {
  MimoLqWeights w;
  w.zeta = 30;
  w.H = {butterworth(2, 0.3)};
  w.delta_g = 0.2;
  MimoKalmanOptions o;
  o.rule = GainRule::adaptive;
  o.gain = GainStructure::per_output;
  o.p0 = 2e3;
  o.r_n = {5e-5, 9e-5};
  GroupLearner::Options opt;
  Eigen::VectorXd r = Eigen::VectorXd::Zero(2 * n);
  r.head(n) = r3;  // channel 0 is j3, channel 1 is j2 (no reference: r = 0)
  opt.reference = r;
  opt.limits = {InputLimits{3.0, std::nullopt}, InputLimits{std::nullopt, 0.05}};
  WatchdogOptions w3, w2;
  w2.after = 2;
  opt.watchdog = {w3, w2};
  return GroupLearner(std::make_shared<MimoKalmanIlc>(make_mimo_lq(coupled_model(), w, n), o), 2,
                      opt);
}

AxisLearner library_axis() {
  return AxisLearner(std::make_shared<KalmanIlc>(
      make_lq(TransferFunction({0.0, 0.1}, {1.0, -0.9}), LqWeights{}, n), KalmanOptions{}));
}

Eigen::VectorXd stack(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  Eigen::VectorXd s(a.size() + b.size());
  s << a, b;
  return s;
}

TEST(GroupsTool, CoupledGroupEqualsGroupLearnerBitForBitThroughRollbackAppliedAndExport) {
  ScratchDir dir;
  const Eigen::VectorXd r3 = reference_signal();
  write_text(dir / "r.csv", csv({"j3"}, {r3}));
  write_text(dir / "job.yaml", coupled);
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const GroupLearner group = library_group(r3);
  const AxisLearner axis = library_axis();
  GroupState gs = group.initial_state();
  AxisState as = axis.initial_state();
  auto u = read_csv(dir / "u.csv", names, n);
  EXPECT_TRUE(bit_equal(u[2], gs.output.head(n)));
  EXPECT_TRUE(bit_equal(u[1], gs.output.tail(n)));
  // The machine: the model with its couplings 30 % stronger.
  const TransferMatrix plant(
      {{TransferFunction({0.0, 0.2}, {1.0, -0.8}), TransferFunction({0.0, 0.104}, {1.0, -0.5})},
       {TransferFunction({0.0, 0.0, 0.065}, {1.0}),
        TransferFunction({0.0, 0.15, 0.05}, {1.0, -0.7})}});
  const TransferFunction plant1({0.0, 0.11}, {1.0, -0.9});
  GroupState after_1;
  AxisState axis_after_1;
  int run = 0;
  double first_norm = 0.0, last_norm = 0.0;
  // Trials 0, 1, 2; rollback --to 1; trials 2 (again, with --applied), 3, 4.
  for (int step = 0; step < 6; ++step, ++run) {
    if (step == 3) {
      res = run_ilc({"rollback", "--store", "s.db", "--to", "1", "--out", "u.csv"}, dir.path());
      ASSERT_EQ(res.status, 0) << res.err;
      gs = after_1;
      as = axis_after_1;
      u = read_csv(dir / "u.csv", names, n);
      EXPECT_TRUE(bit_equal(u[2], gs.output.head(n))) << "rollback's u_2 of j3";
      EXPECT_TRUE(bit_equal(u[1], gs.output.tail(n))) << "rollback's u_2 of j2";
      EXPECT_TRUE(bit_equal(u[0], as.output));
    }
    // The input the machine applied: as written, except in the retaken trial 2, where the
    // operator scaled it (given with --applied).
    const bool scaled = step == 3;
    std::vector<Eigen::VectorXd> applied = u;
    if (scaled)
      for (auto& v : applied) v *= 0.97;
    const Eigen::VectorXd ug = stack(applied[2], applied[1]);
    const Eigen::VectorXd yg =
        plant.filter(ug, n) + stack(disturbance(run, 0.3), disturbance(run, 0.5));
    const Eigen::VectorXd y1 = plant1.filter(applied[0]) + disturbance(run, 0.2);
    write_text(dir / "y.csv", csv(names, {y1, yg.tail(n), yg.head(n)}));
    std::vector<std::string> extra;
    if (scaled) {
      write_text(dir / "applied.csv", csv(names, applied));
      extra = {"--applied", "applied.csv"};
    }
    res = update(dir, extra);
    ASSERT_EQ(res.status, 0) << res.err;
    // The library on the same numbers (the CSV files hold them exactly).
    const auto yr = read_csv(dir / "y.csv", names, n);
    const Eigen::VectorXd applied_g = stack(applied[2], applied[1]);
    const GroupUpdate up = group.update(gs, stack(yr[2], yr[1]), scaled ? &applied_g : nullptr);
    ASSERT_TRUE(up.committed);
    axis.update(as, yr[0], scaled ? &applied[0] : nullptr);
    u = read_csv(dir / "u.csv", names, n);
    EXPECT_TRUE(bit_equal(u[2], gs.output.head(n))) << "j3 after step " << step;
    EXPECT_TRUE(bit_equal(u[1], gs.output.tail(n))) << "j2 after step " << step;
    EXPECT_TRUE(bit_equal(u[0], as.output)) << "j1 after step " << step;
    // The printed report is the group's per output (channel 0 is j3).
    EXPECT_NE(res.out.find("  j3: kappa " + app::format_number(*up.axes[0].kappa) + ", p " +
                           app::format_number(*up.axes[0].p)),
              std::string::npos)
        << res.out;
    EXPECT_NE(res.out.find("  j2: kappa " + app::format_number(*up.axes[1].kappa)),
              std::string::npos)
        << res.out;
    if (step == 0) first_norm = up.report.norm_2;
    last_norm = up.report.norm_2;
    if (step == 1) {
      after_1 = gs;
      axis_after_1 = as;
    }
  }
  std::cout << "coupled group: stacked |z|_2 " << first_norm << " at trial 0, " << last_norm
            << " at trial 4\n";
  EXPECT_LT(last_norm, first_norm);
  // The export of trial 4: every file one column per axis, equal to the library's.
  const auto per_axis = group.split(gs);
  for (const std::string out : {"ex", "ex.npy", "ex.mat"}) {
    res = run_ilc({"export", "--store", "s.db", "--iteration", "4", "--out", out}, dir.path());
    ASSERT_EQ(res.status, 0) << res.err;
    const std::string ext = out == "ex" ? ".csv" : out.substr(2);
    const auto u_next = read_csv(dir / out / ("u_next" + ext), names, n);
    const auto z_hat = read_csv(dir / out / ("z_hat_next" + ext), names, n);
    EXPECT_TRUE(bit_equal(u_next[2], per_axis[0].output)) << out;
    EXPECT_TRUE(bit_equal(u_next[1], per_axis[1].output)) << out;
    EXPECT_TRUE(bit_equal(z_hat[2], per_axis[0].learning.z_hat)) << out;
    EXPECT_TRUE(bit_equal(z_hat[1], per_axis[1].learning.z_hat)) << out;
    EXPECT_TRUE(bit_equal(z_hat[0], as.learning.z_hat)) << out;
  }
  // History: trials 0..4 active (the first trial 2 abandoned), one row per axis.
  res = run_ilc({"history", "--store", "s.db"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  EXPECT_EQ(std::count(res.out.begin(), res.out.end(), '\n'), 1 + 6 * 3) << res.out;
  EXPECT_NE(res.out.find("abandoned"), std::string::npos) << res.out;
  // rollback --to -1 writes u_0 of the group per axis; prune keeps what rollback reaches.
  res = run_ilc({"prune", "--store", "s.db", "--keep-signals", "2"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  res = run_ilc({"rollback", "--store", "s.db", "--to", "-1", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const auto u0 = read_csv(dir / "u0.csv", names, n);
  const GroupState fresh = group.initial_state();
  EXPECT_TRUE(bit_equal(u0[2], fresh.output.head(n)));
  EXPECT_TRUE(bit_equal(u0[1], fresh.output.tail(n)));
}

TEST(GroupsTool, RepeatedDataStrictAndTheWatchdogActOnTheWholeGroup) {
  ScratchDir dir;
  write_text(dir / "r.csv", csv({"j3"}, {reference_signal()}));
  write_text(dir / "job.yaml", coupled);
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const TransferMatrix plant = coupled_model();
  const TransferFunction plant1({0.0, 0.1}, {1.0, -0.9});
  auto write_logs = [&](int run, double scale) {
    const auto u = read_csv(dir / "u.csv", names, n);
    const Eigen::VectorXd yg = plant.filter(stack(u[2], u[1]), n) +
                               stack(disturbance(run, scale), disturbance(run, 2 * scale));
    write_text(dir / "y.csv", csv(names, {plant1.filter(u[0]), yg.tail(n), yg.head(n)}));
  };
  write_logs(0, 0.5);
  res = update(dir);
  ASSERT_EQ(res.status, 0) << res.err;
  const std::string u1 = read_text(dir / "u.csv");
  // The same data again: its u_1 again, nothing recorded.
  res = update(dir);
  ASSERT_EQ(res.status, 0) << res.err;
  EXPECT_NE(res.err.find("recorded already"), std::string::npos) << res.err;
  EXPECT_EQ(read_text(dir / "u.csv"), u1);
  const std::string y0 = read_text(dir / "y.csv");
  write_logs(1, 0.5);
  res = update(dir);
  ASSERT_EQ(res.status, 0) << res.err;
  // Data of an earlier trial: refused, store unchanged.
  write_text(dir / "y.csv", y0);
  std::string before = read_text(dir / "s.db");
  res = update(dir);
  EXPECT_EQ(res.status, 2) << res.err;
  EXPECT_NE(res.err.find("equal those of trial 0"), std::string::npos) << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  // j2 has du_max 0.05: a large error makes its u_3 change by more, and --strict refuses.
  write_logs(2, 40.0);
  before = read_text(dir / "s.db");
  const std::string u_before = read_text(dir / "u.csv");
  res = update(dir, {"--strict"});
  EXPECT_EQ(res.status, 1) << res.err;
  EXPECT_NE(res.err.find("refused under --strict, nothing recorded: axis j2: u_3 changes by "
                         "more than du_max 0.05"),
            std::string::npos)
      << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
}

TEST(GroupsTool, AWatchdogThatRefusesRefusesTheWholeGroup) {
  ScratchDir dir;
  write_text(dir / "r.csv", csv({"j3"}, {reference_signal()}));
  std::string job = coupled;
  job.replace(job.find("    diverge_after: 2\n"), 21,
              "    diverge_after: 1\n    diverge_policy: refuse\n");
  write_text(dir / "job.yaml", job);
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  // Logs whose error on j2 grows tenfold from trial 0 to trial 1 (j3's does not).
  auto logs = [&](double j2) {
    Eigen::VectorXd y2 = Eigen::VectorXd::Constant(n, j2), y3 = reference_signal();
    write_text(dir / "y.csv", csv(names, {Eigen::VectorXd::Zero(n), y2, y3}));
  };
  logs(0.01);
  res = update(dir);
  ASSERT_EQ(res.status, 0) << res.err;
  const std::string before = read_text(dir / "s.db"), u_before = read_text(dir / "u.csv");
  logs(0.1);
  res = update(dir);
  EXPECT_EQ(res.status, 1) << res.err;
  EXPECT_NE(res.err.find("group arm: axis j2: |z|_2 has grown for 1 consecutive trials (now "),
            std::string::npos)
      << res.err;
  EXPECT_NE(res.err.find("refused under diverge_policy: refuse, the whole group's update with it, "
                         "nothing recorded, the output file is unchanged"),
            std::string::npos)
      << res.err;
  EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
}

TEST(GroupsTool, BadInputExits2WithTheStoreUnchanged) {
  ScratchDir dir;
  write_text(dir / "r.csv", csv({"j3"}, {reference_signal()}));
  // Job errors at init: one line, exit 2, no store created.
  struct Case {
    std::string from, to, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"    u_max: 3\n", "    u_max: 3\n    zeta: 2\n",
            "job.yaml:11: axes[2] (j3): zeta: the axis is learned in group arm (groups[0]), "
            "expected the key on the group"},
           {"[j3, j2]", "[j3, j4]",
            "job.yaml:13: groups[0].axes[1]: unknown axis 'j4', expected one of: j1, j2, j3"},
           {"    zeta: 30\n", "    zeta: 30\n    algorithm: pd\n",
            "job.yaml:15: groups[0].algorithm: 'pd' is not available for a group, expected "
            "adaptive, fixed_gain, kalman, norm_optimal, gradient or inverse for a group"},
           {"den: [1.0, -0.5]", "den: [1.0, -1.25]",
            "job.yaml:20: groups[0].model.transfer[0][1].den: pole 1.25 (|pole| 1.25) is on or "
            "outside the unit circle, expected a stable model (every pole inside |q| < 1)"},
       }) {
    std::string job = coupled;
    job.replace(job.find(c.from), c.from.size(), c.to);
    write_text(dir / "job.yaml", job);
    const auto res =
        run_ilc({"init", "job.yaml", "--store", "bad.db", "--out", "u.csv"}, dir.path());
    EXPECT_EQ(res.status, 2) << c.to << ": " << res.err;
    EXPECT_NE(res.err.find(c.expect), std::string::npos) << res.err;
    EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
    EXPECT_FALSE(fs::exists(dir / "bad.db"));
  }
  // A measured file without a grouped axis's column: exit 2, store and output unchanged.
  write_text(dir / "job.yaml", coupled);
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const Eigen::VectorXd z = Eigen::VectorXd::Constant(n, 0.1);
  write_text(dir / "y.csv", csv({"j1", "j2"}, {z, z}));
  const std::string before = read_text(dir / "s.db"), u_before = read_text(dir / "u.csv");
  res = update(dir);
  EXPECT_EQ(res.status, 2) << res.err;
  EXPECT_NE(res.err.find("y.csv"), std::string::npos) << res.err;
  EXPECT_NE(res.err.find("j3"), std::string::npos) << res.err;
  EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
  // --applied without it: the same.
  write_text(dir / "y.csv", csv(names, {z, z, z}));
  write_text(dir / "a.csv", csv({"j1", "j3"}, {z, z}));
  res = update(dir, {"--applied", "a.csv"});
  EXPECT_EQ(res.status, 2) << res.err;
  EXPECT_NE(res.err.find("a.csv"), std::string::npos) << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
}

TEST(GroupsTool, HugeMeasuredValuesAreRefusedWithStatus1NamingTheGroupAndTheData) {
  ScratchDir dir;
  write_text(dir / "r.csv", csv({"j3"}, {reference_signal()}));
  write_text(dir / "job.yaml", coupled);
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  Eigen::VectorXd y2 = Eigen::VectorXd::Constant(n, 0.5);
  y2[7] = 1.7e308;
  const Eigen::VectorXd z = Eigen::VectorXd::Constant(n, 0.25);
  write_text(dir / "y.csv", csv(names, {z, y2, z}));
  const std::string before = read_text(dir / "s.db"), u_before = read_text(dir / "u.csv");
  res = update(dir);
  EXPECT_EQ(res.status, 1) << res.err;
  EXPECT_NE(res.err.find("(group arm): the learning step gave a non-finite"), std::string::npos)
      << res.err;
  EXPECT_NE(res.err.find("(largest |y| 1.7e+308 at sample 7 of y.csv, axis j2)"), std::string::npos)
      << res.err;
  EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
}

// ---- every group algorithm and model form through the tool ------------------------------------

struct GroupCase {
  std::string name, keys;  ///< the group's keys besides name, axes and model
  std::string model;       ///< the model: mapping
  std::function<std::shared_ptr<const LearningAlgorithm>(const TransferMatrix&)> library;
};

const char* transfer_model =
    "{transfer: [[{num: [0.0, 0.2], den: [1.0, -0.8]}, {num: [0.0, 0.08], den: [1.0, -0.5]}], "
    "[{num: [0.0, 0.0, 0.05]}, {num: [0.0, 0.15, 0.05], den: [1.0, -0.7]}]]}";
const char* state_space_model =
    "{A: [[0.5, 0.2, 0], [0, 0.7, 0.1], [0.05, 0, -0.3]], B: [[1, 0], [0, 1], [0.5, 0.5]], "
    "C: [[0.2, 0, 0.04], [0, 0.15, 0]], D: [[0, 0.02], [0, 0]]}";

// The case's name in test listings (ctest's names), not a dump of its bytes.
void PrintTo(const GroupCase& c, std::ostream* os) { *os << c.name; }

class GroupAlgorithmsTool : public ::testing::TestWithParam<GroupCase> {};

TEST_P(GroupAlgorithmsTool, UpdatesEqualGroupLearnerBitForBit) {
  const GroupCase& c = GetParam();
  ScratchDir dir;
  write_text(dir / "job.yaml",
             "samples: 60\naxes:\n  - name: a\n  - name: b\ngroups:\n  - name: g\n"
             "    axes: [b, a]\n" +
                 c.keys + "    model: " + c.model + "\n");
  auto res = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(res.status, 0) << res.err;
  const app::Job job = app::parse_job(read_text(dir / "job.yaml"), "job.yaml");
  const TransferMatrix& G = *job.groups[0].model;  // checked against its source in test_job.cpp
  const GroupLearner learner(c.library(G), 2);
  GroupState state = learner.initial_state();
  const std::vector<std::string> ab = {"a", "b"};
  for (int k = 0; k < 4; ++k) {
    const auto u = read_csv(dir / "u.csv", ab, n);
    ASSERT_TRUE(bit_equal(stack(u[1], u[0]), state.output)) << c.name << ", before trial " << k;
    const Eigen::VectorXd y =
        G.filter(stack(u[1], u[0]), n) + stack(disturbance(k, 0.3), disturbance(k, -0.2));
    write_text(dir / "y.csv", csv(ab, {y.tail(n), y.head(n)}));
    res = update(dir);
    ASSERT_EQ(res.status, 0) << res.err;
    learner.update(state, y);
  }
  const auto u = read_csv(dir / "u.csv", ab, n);
  EXPECT_TRUE(bit_equal(stack(u[1], u[0]), state.output)) << c.name;
}

INSTANTIATE_TEST_SUITE_P(
    , GroupAlgorithmsTool,
    ::testing::Values(
        GroupCase{"kalman_scalar_state_space",
                  "    algorithm: kalman\n    gain_structure: scalar\n    r_n: 6e-5\n",
                  state_space_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    MimoKalmanOptions o;
                    o.rule = GainRule::kalman;
                    o.gain = GainStructure::scalar;
                    o.r_n = {6e-5};
                    return std::make_shared<MimoKalmanIlc>(make_mimo_lq(G, MimoLqWeights{}, n), o);
                  }},
        GroupCase{"fixed_gain_per_output",
                  "    algorithm: fixed_gain\n    kappa: 0.6\n    zeta: 4\n", transfer_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    MimoKalmanOptions o;
                    o.rule = GainRule::fixed;
                    o.kappa = 0.6;
                    MimoLqWeights w;
                    w.zeta = 4;
                    return std::make_shared<MimoKalmanIlc>(make_mimo_lq(G, w, n), o);
                  }},
        GroupCase{"norm_optimal",
                  "    algorithm: norm_optimal\n    error_weight: 2\n    input_weight: 0.01\n"
                  "    change_weight: 0.5\n    weight_filter: {order: 2, cutoff: 0.3}\n",
                  transfer_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    return std::make_shared<NormOptimalIlc>(make_norm_optimal(
                        G, NormOptimalOptions{2.0, 0.01, 0.5, butterworth(2, 0.3)}, n));
                  }},
        GroupCase{"gradient_q_filter_state_space",
                  "    algorithm: gradient\n    step: 0.5\n    q_filter: {order: 2, cutoff: 0.4}\n",
                  state_space_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    return std::make_shared<GradientIlc>(
                        make_model_operator(G, n), GradientOptions{StepRule::fixed, 0.5},
                        channelwise(zero_phase_filter(butterworth(2, 0.4), n), 2));
                  }},
        GroupCase{"inverse_q_filter",
                  "    algorithm: inverse\n    gain: 0.5\n    q_filter: {order: 2, cutoff: 0.4}\n",
                  transfer_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    return std::make_shared<InverseIlc>(
                        make_stable_inverse(G, n), 0.5,
                        channelwise(zero_phase_filter(butterworth(2, 0.4), n), 2));
                  }},
        GroupCase{"inverse_state_space", "    algorithm: inverse\n    gain: 0.8\n",
                  state_space_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    return std::make_shared<InverseIlc>(make_stable_inverse(G, n), 0.8);
                  }},
        GroupCase{"gradient_steepest", "    algorithm: gradient\n", transfer_model,
                  [](const TransferMatrix& G) -> std::shared_ptr<const LearningAlgorithm> {
                    return std::make_shared<GradientIlc>(make_model_operator(G, n),
                                                         GradientOptions{StepRule::steepest, 1.0});
                  }}),
    [](const ::testing::TestParamInfo<GroupCase>& info) { return info.param.name; });

}  // namespace
}  // namespace ilc::test
