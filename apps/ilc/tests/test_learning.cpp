// End-to-end: a multi-axis job learned over many trials through the `ilc` executable against
// a simulated plant, compared bit for bit with the library driven directly.
#include <algorithm>
#include <gtest/gtest.h>

#include "tool.hpp"

#include "numbers.hpp"

#include <ilc/ilc.hpp>

#include <charconv>
#include <random>
#include <regex>

namespace ilc::test {
namespace {

constexpr int n = 60;
const std::vector<std::string> names = {"joint1", "joint2", "joint3", "joint4"};

const char* job_yaml = R"(# four axes, one per algorithm
samples: 60
sample_time: 0.004
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    p0: 1.0e4
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5
    backend: dense
  - name: joint2
    model: {num: [0.0, 0.05, 0.03], den: [1.0, -1.2, 0.4]}
    algorithm: kalman
    zeta: 100
    p0: 10
    r_n: 1.0e-4
    r_delta_d: 1.0e-5
  - name: joint3
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: fixed_gain
    zeta: 1000
    weight_filter: {order: 1, cutoff: 0.3}
    kappa: 0.5
  - name: joint4
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.3}
    l_filter: {gain: 0.9, shift: 1}
)";

/// The library algorithms built directly, as docs/job-file.md says the keys map.
std::vector<std::unique_ptr<LearningAlgorithm>> library_algorithms() {
  std::vector<std::unique_ptr<LearningAlgorithm>> algs;
  {
    LqWeights w;
    w.zeta = 1000;
    w.H = butterworth(2, 0.2);
    w.delta_g = 0.5;
    algs.push_back(std::make_unique<KalmanIlc>(
        make_lq(TransferFunction({0.0, 0.1}, {1.0, -0.9}), w, n, Backend::dense),
        KalmanOptions{GainRule::adaptive, 1e4, 5e-5, 1e-6, 0.99}));
  }
  {
    LqWeights w;
    w.zeta = 100;
    algs.push_back(std::make_unique<KalmanIlc>(
        make_lq(TransferFunction({0.0, 0.05, 0.03}, {1.0, -1.2, 0.4}), w, n, Backend::automatic),
        KalmanOptions{GainRule::kalman, 10, 1e-4, 1e-5, 0.99}));
  }
  {
    LqWeights w;
    w.zeta = 1000;
    w.H = butterworth(1, 0.3);
    algs.push_back(std::make_unique<KalmanIlc>(
        make_lq(TransferFunction({0.0, 0.1}, {1.0, -0.9}), w, n, Backend::automatic),
        KalmanOptions{GainRule::fixed, 1e4, 5e-5, 1e-6, 0.5}));
  }
  algs.push_back(std::make_unique<TraditionalIlc>(zero_phase_filter(butterworth(2, 0.3), n),
                                                  shifted_filter(0.9, 1, n)));
  return algs;
}

/// The "machine": true plants differing from the models, a disturbance that drifts from trial
/// to trial and measurement noise, all from a fixed seed.
struct Plant {
  std::vector<TransferFunction> G0 = {TransferFunction({0.0, 0.11}, {1.0, -0.88}),
                                      TransferFunction({0.0, 0.055, 0.028}, {1.0, -1.18, 0.39}),
                                      TransferFunction({0.0, 0.09}, {1.0, -0.91}),
                                      TransferFunction({0.0, 0.1}, {1.0, -0.9})};
  std::vector<Eigen::VectorXd> d;
  Eigen::VectorXd r;
  std::mt19937_64 rng{42};
  Plant() {
    r.resize(n);
    for (int t = 0; t < n; ++t) r[t] = std::sin(0.1 * t);
    for (int a = 0; a < 4; ++a) {
      Eigen::VectorXd v(n);
      for (int t = 0; t < n; ++t) v[t] = std::exp(-0.5 * std::pow((t - 20.0 - 5 * a) / 6.0, 2));
      d.push_back(v);
    }
  }
  /// The measured outputs of one trial with inputs u (y, with the reference on joint1).
  std::vector<Eigen::VectorXd> trial(const std::vector<Eigen::VectorXd>& u) {
    std::normal_distribution<double> noise(0.0, 0.005), drift(0.0, 0.002);
    std::vector<Eigen::VectorXd> y(4);
    for (int a = 0; a < 4; ++a) {
      Eigen::VectorXd z = a == 0 ? Eigen::VectorXd(G0[0].filter(u[0] + r) - r + d[0]) : Eigen::VectorXd(G0[a].filter(u[a]) + d[a]);
      y[a].resize(n);
      for (int t = 0; t < n; ++t) y[a][t] = z[t] + noise(rng);
      if (a == 0) y[a] += r;  // joint1 measures the position, z = y - r
      for (int t = 0; t < n; ++t) d[a][t] += drift(rng);
    }
    return y;
  }
};

/// The values of one key in the JSON history, in order ("null" as NaN).
std::vector<double> json_values(const std::string& json, const std::string& key) {
  std::vector<double> out;
  std::regex re("\"" + key + "\": ([^,}]+)");
  for (auto it = std::sregex_iterator(json.begin(), json.end(), re); it != std::sregex_iterator(); ++it) {
    std::string v = (*it)[1];
    if (v == "null") {
      out.push_back(std::nan(""));
    } else {
      double x = 0;
      std::from_chars(v.data(), v.data() + v.size(), x);
      out.push_back(x);
    }
  }
  return out;
}

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0; }

TEST(Learning, FourAxesOverManyTrialsReproduceTheLibraryBitForBit) {
  ScratchDir dir;
  Plant plant;
  write_text(dir / "job.yaml", job_yaml);
  write_text(dir / "ref.csv", csv({"joint1"}, {plant.r}));
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;

  auto algs = library_algorithms();
  std::vector<LearningState> states;
  for (auto& a : algs) states.push_back(a->initial_state());
  std::vector<TrialReport> reports;

  auto u = read_csv(dir / "u0.csv", names, n);
  for (int a = 0; a < 4; ++a) ASSERT_TRUE(bit_equal(u[a], states[a].u)) << names[a];

  constexpr int trials = 25;
  for (int k = 0; k < trials; ++k) {
    auto y = plant.trial(u);
    write_text(dir / "y.csv", csv(names, y));
    r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(r.err.find("clipped"), std::string::npos) << "trial " << k << ": " << r.err;
    u = read_csv(dir / "u.csv", names, n);
    for (int a = 0; a < 4; ++a) {
      Eigen::VectorXd z = a == 0 ? Eigen::VectorXd(y[0] - plant.r) : y[a];
      reports.push_back(algs[a]->step(states[a], z));
      ASSERT_TRUE(bit_equal(u[a], states[a].u)) << "trial " << k << " axis " << names[a];
    }
  }
  // The learning worked: joint1's error is much smaller than at the start.
  EXPECT_LT(reports[4 * (trials - 1)].norm_2, 0.2 * reports[0].norm_2);

  r = run_ilc({"history", "--store", "s.db", "--json"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto iteration = json_values(r.out, "iteration");
  ASSERT_EQ(iteration.size(), reports.size());
  const std::vector<std::pair<std::string, std::function<double(const TrialReport&)>>> fields = {
      {"kappa", [](const TrialReport& t) { return t.kappa.value_or(std::nan("")); }},
      {"p", [](const TrialReport& t) { return t.p.value_or(std::nan("")); }},
      {"r_delta", [](const TrialReport& t) { return t.r_delta.value_or(std::nan("")); }},
      {"norm_inf", [](const TrialReport& t) { return t.norm_inf; }},
      {"norm_2", [](const TrialReport& t) { return t.norm_2; }}};
  for (const auto& [key, get] : fields) {
    const auto values = json_values(r.out, key);
    ASSERT_EQ(values.size(), reports.size()) << key;
    for (std::size_t i = 0; i < reports.size(); ++i) {
      EXPECT_EQ(iteration[i], static_cast<double>(i / 4));
      EXPECT_TRUE(same(values[i], get(reports[i]))) << key << " row " << i << ": " << values[i] << " vs " << get(reports[i]);
    }
  }
  // Each object has exactly the documented keys.
  EXPECT_NE(r.out.find("{\"iteration\": 0, \"axis\": \"joint1\", \"kappa\": "), std::string::npos);
  // ... ending with the safety status: norm_2, clipped, diverging and nothing after them.
  EXPECT_EQ(std::regex_search(r.out, std::regex("\"diverging\": [^}]*,")), false);
  EXPECT_EQ(std::regex_search(r.out, std::regex("\"norm_2\": [^,}]*, \"clipped\": (true|false), "
                                                "\"diverging\": (true|false)\\}")),
            true)
      << r.out;

  // Export gives back the trial's signals bit for bit.
  r = run_ilc({"export", "--store", "s.db", "--iteration", "24", "--out", "exp"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto un = read_csv(dir / "exp" / "u_next.csv", names, n);
  for (int a = 0; a < 4; ++a) EXPECT_TRUE(bit_equal(un[a], states[a].u));
}

const char* clip_job = R"(samples: 40
axes:
  - name: x
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    zeta: 1000
    u_max: 0.5
    du_max: 0.3
)";

TEST(Learning, ClippedInputIsWrittenAndBecomesTheAppliedInput) {
  ScratchDir dir;
  write_text(dir / "job.yaml", clip_job);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status, 0);
  LqWeights w;
  w.zeta = 1000;
  KalmanIlc alg(make_lq(TransferFunction({0.0, 0.1}, {1.0, -0.9}), w, 40), KalmanOptions{});
  LearningState s = alg.initial_state();
  Eigen::VectorXd applied = s.u;
  for (int k = 0; k < 4; ++k) {
    Eigen::VectorXd y = Eigen::VectorXd::Constant(40, 1.0) + 0.1 * applied;  // a crude plant
    write_text(dir / "y.csv", csv({"x"}, {y}));
    auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    alg.step(s, y, bit_equal(applied, s.u) ? nullptr : &applied);
    Eigen::VectorXd expect = s.u;
    for (int t = 0; t < 40; ++t) expect[t] = std::clamp(std::clamp(s.u[t], applied[t] - 0.3, applied[t] + 0.3), -0.5, 0.5);
    const auto u = read_csv(dir / "u.csv", {"x"}, 40);
    ASSERT_TRUE(bit_equal(u[0], expect)) << "trial " << k;
    if (k == 0) {
      EXPECT_NE(r.err.find("ilc: warning: clipped: axis x"), std::string::npos) << r.err;
    }
    applied = expect;
  }
  auto h = run_ilc({"history", "--store", "s.db"}, dir.path());
  EXPECT_NE(h.out.find("clipped"), std::string::npos) << h.out;

  // --strict refuses and records nothing.
  Eigen::VectorXd y = Eigen::VectorXd::Constant(40, 50.0);
  write_text(dir / "y.csv", csv({"x"}, {y}));
  auto before = read_text(dir / "s.db");
  auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv", "--strict"}, dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("refused under --strict"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
}

TEST(Learning, DuplicatesForceRollbackAndWatchdog) {
  ScratchDir dir;
  write_text(dir / "job.yaml", "samples: 20\ndiverge_after: 2\naxes:\n  - name: a\n    algorithm: traditional\n"
                                "    l_filter: {gain: -1.5, shift: 0}\n");
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status, 0);
  // u_{k+1} = u_k + 1.5 y_k; a plant y = 1 + u makes |z| grow every trial.
  Eigen::VectorXd u = Eigen::VectorXd::Zero(20);
  std::vector<Eigen::VectorXd> outputs;
  std::string last_err;
  for (int k = 0; k < 4; ++k) {
    write_text(dir / "y.csv", csv({"a"}, {Eigen::VectorXd(u.array() + 1.0)}));
    auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    last_err = r.err;
    if (k == 1) {
      EXPECT_EQ(r.err, "");
    }
    u = read_csv(dir / "u.csv", {"a"}, 20)[0];
    outputs.push_back(u);
  }
  EXPECT_NE(last_err.find("has grown for 3 consecutive trials"), std::string::npos) << last_err;
  EXPECT_NE(run_ilc({"history", "--store", "s.db"}, dir.path()).out.find("diverging"), std::string::npos);
  // history --json carries the watchdog's status per trial: trials 0 and 1 are not diverging,
  // trial 3 (growth for 3 trials >= diverge_after 2) is.
  {
    const std::string json = run_ilc({"history", "--store", "s.db", "--json"}, dir.path()).out;
    const auto row = [&](int k) {
      const auto at = json.find("{\"iteration\": " + std::to_string(k) + ",");
      return at == std::string::npos ? std::string() : json.substr(at, json.find('}', at) - at);
    };
    EXPECT_NE(row(0).find("\"clipped\": false, \"diverging\": false"), std::string::npos) << json;
    EXPECT_NE(row(3).find("\"diverging\": true"), std::string::npos) << json;
  }

  // The same data again: not recorded, the same u written again.
  auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "again.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("recorded already"), std::string::npos) << r.err;
  EXPECT_TRUE(bit_equal(read_csv(dir / "again.csv", {"a"}, 20)[0], outputs[3]));
  r = run_ilc({"history", "--store", "s.db", "--json"}, dir.path());
  EXPECT_EQ(json_values(r.out, "iteration").size(), 4u);
  // --force records it as trial 4.
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "forced.csv", "--force"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 4"), std::string::npos) << r.out;

  // Roll back to trial 1: trials 2..4 abandoned, the next update is trial 2 again from u_2.
  r = run_ilc({"rollback", "--store", "s.db", "--to", "1", "--out", "u2.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(bit_equal(read_csv(dir / "u2.csv", {"a"}, 20)[0], outputs[1]));
  write_text(dir / "y.csv", csv({"a"}, {Eigen::VectorXd(outputs[1].array() + 1.0)}));
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 2"), std::string::npos) << r.out;
  EXPECT_TRUE(bit_equal(read_csv(dir / "u.csv", {"a"}, 20)[0], outputs[2]));
  r = run_ilc({"history", "--store", "s.db", "--json"}, dir.path());
  EXPECT_EQ(json_values(r.out, "iteration"), (std::vector<double>{0, 1, 2}));
  r = run_ilc({"history", "--store", "s.db"}, dir.path());
  EXPECT_NE(r.out.find("abandoned"), std::string::npos) << r.out;
}

TEST(Learning, DataOfAnEarlierTrialAreRefusedNamingThatTrial) {
  ScratchDir dir;
  write_text(dir / "job.yaml",
             "samples: 6\naxes:\n  - name: a\n    algorithm: traditional\n"
             "    l_filter: {gain: 0.5, shift: 0}\n");
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path()).status,
            0);
  std::vector<std::string> logs;
  for (int k = 0; k < 3; ++k) {
    logs.push_back(csv({"a"}, {Eigen::VectorXd::Constant(6, 1.0 + k)}));
    write_text(dir / "y.csv", logs.back());
    const auto r =
        run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
  }
  // Trial 0's log again, after trials 1 and 2: a mistake, refused before anything is recorded.
  const std::string store_before = read_text(dir / "s.db");
  const std::string u_before = read_text(dir / "u.csv");
  write_text(dir / "y.csv", logs[0]);
  auto r =
      run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("ilc: error: y.csv: the measured data equal those of trial 0"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(read_text(dir / "s.db"), store_before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
  // --force records them as trial 3.
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv", "--force"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 3"), std::string::npos) << r.out;
}

TEST(Learning, DesignCommand) {
  ScratchDir dir;
  auto r = run_ilc({"design", "--r-n", "5e-5", "--r-delta-d", "1e-6", "--json"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "{\"r_n\": 5e-05, \"r_delta_d\": 1e-06, \"p_inf\": " + app::json_number(p_infinity(5e-5, 1e-6)) +
                       ", \"kappa_inf\": " + app::json_number(kappa_infinity(5e-5, 1e-6)) + "}\n");
  r = run_ilc({"design", "--r-n", "5e-5", "--kappa-inf", "0.5"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "r_delta_d = " + app::format_number(r_delta_d_for_kappa(5e-5, 0.5)) + "\n");
  r = run_ilc({"design", "--r-n", "5e-5", "--kappa-inf", "1.5"}, dir.path());
  EXPECT_EQ(r.status, 2);
  r = run_ilc({"--help"}, dir.path());
  EXPECT_EQ(r.status, 0);
  for (const char* cmd : {"init", "update", "history", "export", "rollback", "design"})
    EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
  r = run_ilc({"update", "--help"}, dir.path());
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--applied"), std::string::npos);
}

}  // namespace
}  // namespace ilc::test

namespace ilc::test {
namespace {

const char* one_axis_job = R"(samples: 30
axes:
  - name: x
    model: {num: [0.0, 0.2], den: [1.0, -0.8]}
    zeta: 500
    delta_g: 0.3
)";

KalmanIlc one_axis_algorithm() {
  LqWeights w;
  w.zeta = 500;
  w.delta_g = 0.3;
  return KalmanIlc(make_lq(TransferFunction({0.0, 0.2}, {1.0, -0.8}), w, 30), KalmanOptions{});
}

TEST(Learning, ExplicitAppliedInputReachesTheLibraryAndTheExport) {
  ScratchDir dir;
  write_text(dir / "job.yaml", one_axis_job);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path()).status, 0);
  const KalmanIlc alg = one_axis_algorithm();
  LearningState s = alg.initial_state();
  for (int k = 0; k < 5; ++k) {
    Eigen::VectorXd y(30), applied(30);
    for (int t = 0; t < 30; ++t) y[t] = std::cos(0.2 * t + k), applied[t] = 0.9 * s.u[t] + 0.001 * t;
    write_text(dir / "y.csv", csv({"x"}, {y}));
    write_text(dir / "a.csv", csv({"x"}, {applied}));
    auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--applied", "a.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    alg.step(s, y, &applied);
    ASSERT_TRUE(bit_equal(read_csv(dir / "u.csv", {"x"}, 30)[0], s.u)) << "trial " << k;
    if (k == 2) {
      ASSERT_EQ(run_ilc({"export", "--store", "s.db", "--iteration", "2", "--out", "e"}, dir.path()).status, 0);
      EXPECT_TRUE(bit_equal(read_csv(dir / "e" / "measured.csv", {"x"}, 30)[0], y));
      EXPECT_TRUE(bit_equal(read_csv(dir / "e" / "applied.csv", {"x"}, 30)[0], applied));
      EXPECT_TRUE(bit_equal(read_csv(dir / "e" / "z_hat_next.csv", {"x"}, 30)[0], s.z_hat));
    }
  }
}

TEST(Learning, InitAgainWithTheSameJobRewritesU0AndRollbackToMinusOneRestarts) {
  ScratchDir dir;
  write_text(dir / "job.yaml", one_axis_job);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status, 0);
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0b.csv"}, dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("wrote u0"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(dir / "u0.csv"), read_text(dir / "u0b.csv"));

  write_text(dir / "y.csv", csv({"x"}, {Eigen::VectorXd::LinSpaced(30, 0.0, 1.0)}));
  ASSERT_EQ(run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u1.csv"}, dir.path()).status, 0);
  // A different job for an existing store, or the same once trials exist: refused.
  r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0c.csv"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("has trials recorded"), std::string::npos) << r.err;

  r = run_ilc({"rollback", "--store", "s.db", "--to", "-1", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_text(dir / "u.csv"), read_text(dir / "u0.csv"));
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u1b.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 0"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(dir / "u1.csv"), read_text(dir / "u1b.csv"));
  r = run_ilc({"rollback", "--store", "s.db", "--to", "5"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--to 5: no such active trial"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ilc::test

namespace ilc::test {
namespace {

TEST(Learning, TheIssuesExampleJobInitialisesAndNamesTheKeysItIgnores) {
  // The job-file example of the specification lists every key on one adaptive axis: the keys
  // of the other algorithms are accepted (so that a job can switch `algorithm:`) with a
  // warning each.
  ScratchDir dir;
  write_text(dir / "job.yaml", R"(samples: 500            # n, samples per trial
sample_time: 0.004      # seconds
axes:
  - name: joint1        # the CSV column of this axis
    reference: ref.csv  # optional, relative to the job file; without it z = y (disturbance rejection)
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}   # G(q) in powers of q^-1
    algorithm: adaptive # adaptive | fixed_gain | kalman | traditional
    zeta: 1000                          # W_z = zeta * I
    weight_filter: {order: 2, cutoff: 0.2}   # W_u^-1 = H H^T, H Butterworth, cutoff / Nyquist
    p0: 1.0e4
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5                        # Delta_G = delta_g * I
    kappa: 0.99                         # fixed_gain only
    q_filter: {order: 2, cutoff: 0.2}   # traditional only: lifted Q = H H^T
    l_filter: {gain: 0.9, shift: 4}     # traditional only: (L e)(t) = gain * e(t + shift)
)");
  write_text(dir / "ref.csv", csv({"joint1"}, {Eigen::VectorXd::LinSpaced(500, 0.0, 1.0)}));
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("ilc: warning: job.yaml:14: axes[0].kappa: ignored, it applies only to algorithm fixed_gain and this axis uses adaptive\n"),
            std::string::npos) << r.err;
  EXPECT_NE(r.err.find("job.yaml:15: axes[0].q_filter: ignored"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("job.yaml:16: axes[0].l_filter: ignored"), std::string::npos) << r.err;
  // Updates do not repeat the warnings.
  write_text(dir / "y.csv", csv({"joint1"}, {Eigen::VectorXd::Constant(500, 0.5)}));
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u1.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
}

TEST(Learning, TimeColumnIsWrittenOnRequestAndIgnoredOnInput) {
  ScratchDir dir;
  write_text(dir / "job.yaml", "samples: 3\nsample_time: 0.5\ntime_column: true\naxes:\n  - name: x\n"
                                "    algorithm: traditional\n    l_filter: {gain: 1.0}\n");
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status, 0);
  EXPECT_EQ(read_text(dir / "u0.csv"), "time,x\n0,0\n0.5,0\n1,0\n");
  write_text(dir / "y.csv", "time,x\n0,1\n0.5,2\n1,3\n");
  auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u1.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  // u_1 = u_0 + L e_0 with e = -y: the output file is itself a valid input file.
  EXPECT_EQ(read_text(dir / "u1.csv"), "time,x\n0,-1\n0.5,-2\n1,-3\n");
  r = run_ilc({"update", "--store", "s.db", "--measured", "u1.csv", "--out", "u2.csv"}, dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
}

}  // namespace
}  // namespace ilc::test
