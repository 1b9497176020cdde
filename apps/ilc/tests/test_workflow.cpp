// End-to-end tests of the design workflow commands (excite, identify, noise, check, design
// JOB.yaml, plot): the numbers the tool prints equal the library's bit for bit, the library's
// against known truths (tests/test_identification.cpp, test_analysis.cpp), and every bad input
// is one line naming the option or file, exit status 2.
#include <gtest/gtest.h>

#include <ilc/ilc.hpp>
#include <random>

#include "numbers.hpp"
#include "tool.hpp"

namespace ilc::test {
namespace {

std::string json_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + app::json_number(v[i]);
  return s + "]";
}

Eigen::VectorXd noise(std::mt19937_64& rng, Eigen::Index n, double sd) {
  std::normal_distribution<double> N(0.0, sd);
  Eigen::VectorXd v(n);
  for (auto& x : v) x = N(rng);
  return v;
}

const TransferFunction G0({0.0, 0.1, 0.012}, {1.0, -0.9});  // the "true" loop

TEST(Workflow, ExciteWritesBoundedColumnsAndIdentifyMatchesTheLibrary) {
  ScratchDir dir;
  auto r = run_ilc({"excite", "--samples", "800", "--amplitude", "0.4", "--kind", "prbs", "--band",
                    "0.5", "--seed", "3", "--axes", "joint1,joint2", "--out", "u.csv"},
                   dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto u = read_csv(dir / "u.csv", {"joint1", "joint2"}, 800);
  for (const auto& c : u) EXPECT_LE(c.cwiseAbs().maxCoeff(), 0.4);
  EXPECT_TRUE(bit_equal(u[1], excitation({800, 0.4, ExcitationKind::prbs, 0.5, 3}, 1)));
  std::mt19937_64 rng(1);
  const std::vector<Eigen::VectorXd> y = {G0.filter(u[0]) + noise(rng, 800, 0.01),
                                          TransferFunction({0.0, 0.1}, {1.0, -0.9}).filter(u[1])};
  write_text(dir / "y.csv", csv({"joint1", "joint2"}, y));
  r = run_ilc({"identify", "--input", "u.csv", "--output", "y.csv", "--order", "1,2", "--json"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  std::string expected = "[";
  for (int a = 0; a < 2; ++a) {
    const ArxResult lib = identify_arx(u[a], y[a], {1, 2, 1});
    expected += std::string(a ? ", " : "") + "{\"axis\": \"joint" + std::to_string(a + 1) +
                "\", \"num\": " + json_list(lib.model.num()) +
                ", \"den\": " + json_list(lib.model.den()) +
                ", \"fit_percent\": " + app::json_number(lib.fit_percent) +
                ", \"residual_variance\": " + app::json_number(lib.residual_variance) + "}";
  }
  EXPECT_EQ(r.out, expected + "]\n");

  r = run_ilc({"identify", "--input", "u.csv", "--output", "y.csv", "--order", "1,1", "--delay",
               "1", "--axis", "joint2", "--band", "0.3"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const ArxResult lib = identify_arx(u[1], y[1], {1, 1, 1});
  EXPECT_EQ(r.out.find("joint1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  model: {num: [0, " + app::format_number(lib.model.num()[1]) +
                       "], den: [1, " + app::format_number(lib.model.den()[1]) + "]}\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("model_error: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("check_plant: joint2="), std::string::npos) << r.out;
}

TEST(Workflow, IdentifyBadInput) {
  ScratchDir dir;
  write_text(dir / "u.csv", "a\n1\n-1\n1\n1\n-1\n-1\n1\n-1\n1\n1\n");
  write_text(dir / "y.csv", "a\n0\n0.1\n-0.1\n");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--order", "1"}, "ilc: error: --order '1': expected NA,NB (two integers)\n"},
      {{"--order", "1,x"},
       "ilc: error: --order '1,x': NB 'x' is not valid, expected NA,NB with NA in 0..100 and NB in "
       "1..100\n"},
      {{"--order", "1,1", "--delay", "-1"},
       "ilc: error: --delay -1: out of range, expected an integer in 0..100\n"},
      {{"--order", "1,1", "--band", "2"},
       "ilc: error: --band 2: out of range, expected a fraction of Nyquist in (0, 1]\n"},
      {{"--order", "1,1"},
       "ilc: error: y.csv:4:1: 3 data rows, expected 10 (the rows of the first file)\n"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = {"identify", "--input", "u.csv", "--output", "y.csv"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto r = run_ilc(args, dir.path());
    EXPECT_EQ(r.status, 2) << c.message;
    EXPECT_EQ(r.err, c.message);
  }
  write_text(dir / "y.csv", "a\n0\n0\n0\n0\n0\n0\n0\n0\n0\n0\n");
  auto r = run_ilc(
      {"identify", "--input", "u.csv", "--output", "y.csv", "--order", "1,1", "--axis", "b"},
      dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "ilc: error: u.csv: no column 'b', expected one of a\n");
  write_text(dir / "u.csv", "a\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n");
  r = run_ilc({"identify", "--input", "u.csv", "--output", "y.csv", "--order", "1,2"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: u.csv, y.csv: axis a: ARX: the regressors have rank 1, expected 3 (the "
            "input does not "
            "excite a model of this order)\n");
}

TEST(Workflow, NoiseMatchesTheLibraryAndTheKnownVariance) {
  ScratchDir dir;
  std::mt19937_64 rng(4);
  const Eigen::Index n = 1500;
  const Eigen::VectorXd s = Eigen::VectorXd::LinSpaced(n, 0.0, 3.0).array().sin();
  std::vector<std::vector<Eigen::VectorXd>> trials;
  for (int j = 0; j < 3; ++j) {
    trials.push_back({s + noise(rng, n, 0.02), 2 * s + noise(rng, n, 0.1)});
    std::string name = "y";
    name += std::to_string(j);
    name += ".csv";
    write_text(dir / name, csv({"x", "y"}, trials.back()));
  }
  auto r = run_ilc({"noise", "--measured", "y0.csv", "y1.csv", "y2.csv", "--json"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  std::string expected = "[";
  for (int a = 0; a < 2; ++a) {
    const NoiseEstimate e = estimate_noise_variance({trials[0][a], trials[1][a], trials[2][a]});
    EXPECT_NEAR(e.r_n, a ? 0.01 : 4e-4, 4 * e.relative_std * (a ? 0.01 : 4e-4));
    expected += std::string(a ? ", " : "") + "{\"axis\": \"" + (a ? "y" : "x") +
                "\", \"r_n\": " + app::json_number(e.r_n) +
                ", \"degrees\": 3000, \"relative_std\": " + app::json_number(e.relative_std) + "}";
  }
  EXPECT_EQ(r.out, expected + "]\n");
  r = run_ilc({"noise", "--measured", "y0.csv"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(
      r.err,
      "ilc: error: --measured: 1 file given, expected at least 2 trials run with the same input\n");
  write_text(dir / "bad.csv", "x,y\n1,2\n");
  r = run_ilc({"noise", "--measured", "y0.csv", "bad.csv"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: bad.csv:2:1: 1 data rows, expected 1500 (the rows of the first file)\n");
}

TEST(Workflow, ExciteBadInput) {
  ScratchDir dir;
  const std::vector<std::string> base = {"excite", "--samples", "100", "--out", "u.csv"};
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--kind", "prbs", "--axes", "a", "--amplitude", "1", "--band", "0"},
       "ilc: error: --band 0: out of range, expected a fraction of Nyquist in (0, 1]\n"},
      {{"--kind", "prbs", "--axes", "a,a", "--amplitude", "1"},
       "ilc: error: --axes 'a,a': axis 'a' given twice\n"},
      {{"--kind", "prbs", "--axes", "a,", "--amplitude", "1"},
       "ilc: error: --axes 'a,': empty axis name, expected names separated by commas\n"},
      {{"--kind", "prbs", "--axes", "a", "--amplitude", "-1"},
       "ilc: error: --amplitude -1: out of range, expected a bound > 0 on |u|\n"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = base;
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto r = run_ilc(args, dir.path());
    EXPECT_EQ(r.status, 2) << c.message;
    EXPECT_EQ(r.err, c.message);
  }
  auto r = run_ilc({"excite", "--samples", "100", "--amplitude", "1", "--kind", "noise", "--axes",
                    "a", "--out", "u.csv"},
                   dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("ilc: error: --kind: noise not in {prbs,steps,multisine}"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "u.csv"));
}

const char* check_job = R"(samples: 60
axes:
  - name: joint1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
  - name: joint2
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.3}
    l_filter: {gain: 0.9, shift: 1}
)";

TEST(Workflow, CheckReportsTheMapOnTheModelAndOnPlantsAsTheLibraryDoes) {
  ScratchDir dir;
  write_text(dir / "job.yaml", check_job);
  auto r = run_ilc({"check", "job.yaml", "--plant", "joint1=0,0.25/1,-0.9", "--plant",
                    "joint2=0,0,0.1/1,-0.9", "--json", "--band", "0.25"},
                   dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const double kinf = kappa_infinity(5e-5, 1e-6);
  const KalmanMap k{TransferFunction({0.0, 0.1}, {1.0, -0.9}), 1000, butterworth(2, 0.2), kinf,
                    1.0};
  const TraditionalMap t{butterworth(2, 0.3), 0.9, 1};
  auto entry = [&](const std::string& axis, const std::string& plant, const TrialMap& map,
                   const TransferFunction& P, bool kalman) {
    const MapReport m = analyse_trial_map(map, P, 60);
    return "{\"axis\": \"" + axis + "\", \"plant\": \"" + plant +
           "\", \"method\": \"lifted\", \"rho\": " + app::json_number(m.rho) +
           ", \"norm\": " + app::json_number(m.norm) +
           ", \"converges\": " + (m.converges() ? "true" : "false") +
           ", \"monotonic\": " + (m.monotonic() ? "true" : "false") +
           ", \"kappa_min\": " + (kalman ? app::json_number(kinf) : "null") +
           ", \"kappa_max\": " + (kalman ? "1" : "null") + "}";
  };
  std::string expected = "[";
  expected += entry("joint1", "model", k, k.G, true);
  expected += ", ";
  expected += entry("joint1", "0,0.25/1,-0.9", k, TransferFunction({0, 0.25}, {1, -0.9}), true);
  expected += ", ";
  expected += entry("joint2", "0,0,0.1/1,-0.9", t, TransferFunction({0, 0, 0.1}, {1, -0.9}), false);
  expected += "]\n";
  EXPECT_EQ(r.out, expected);
  // On the model the Kalman map is (1 - kappa) I: rho = norm = 1 - kappa_inf.
  EXPECT_NE(r.out.find("\"rho\": " + app::json_number(analyse_trial_map(k, k.G, 60).rho)),
            std::string::npos);
  EXPECT_NEAR(analyse_trial_map(k, k.G, 60).rho, 1 - kinf, 1e-9);
  // The warnings: adaptive without delta_g, the shift shorter than the plant's delay, the
  // weight filter's cutoff above the identified band, monotonic on the model only.
  EXPECT_NE(r.err.find("warning: job.yaml:5: axes[0] (joint1): algorithm adaptive with delta_g 0 "
                       "is the kalman algorithm"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("warning: job.yaml:13: axes[1] (joint2): l_filter shift 1 is shorter than "
                       "the delay 2 of plant "
                       "0,0,0.1/1,-0.9"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("warning: job.yaml:12: axes[1] (joint2): cutoff 0.3 is above the band 0.25 "
                       "where the model was "
                       "identified"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("monotonic for the model but not for plant 0,0.25/1,-0.9"),
            std::string::npos)
      << r.err;

  r = run_ilc({"check", "job.yaml", "--method", "frequency"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("joint1 (adaptive):\n  model: {num: [0, 0.1], den: [1, -0.9]}\n  poles: 0.9 "
                       "(|0.9|), stable\n"
                       "  delay: 1 samples; static gain: 1\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  plant model: method frequency, rho "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("give --plant joint2=NUM/DEN"), std::string::npos) << r.out;
}

TEST(Workflow, CheckBadInput) {
  ScratchDir dir;
  write_text(dir / "job.yaml", check_job);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"joint9=1/1",
       "ilc: error: --plant 'joint9=1/1': unknown axis 'joint9', expected one of the job's axes "
       "(joint1, joint2)\n"},
      {"joint1=0,abc/1",
       "ilc: error: --plant 'joint1=0,abc/1': numerator coefficient 'abc' is not a finite number, "
       "expected comma-separated numbers in powers of q^-1\n"},
      {"joint1=0,1",
       "ilc: error: --plant 'joint1=0,1': expected AXIS=NUM/DEN, e.g. joint1=0,0.06,0.04/1,-0.9\n"},
      {"joint1=0,1/0,1",
       "ilc: error: --plant 'joint1=0,1/0,1': den[0] is 0, expected a nonzero leading "
       "coefficient\n"},
  };
  for (const auto& [plant, message] : cases) {
    const auto r = run_ilc({"check", "job.yaml", "--plant", plant}, dir.path());
    EXPECT_EQ(r.status, 2) << plant;
    EXPECT_EQ(r.err, message);
  }
  write_text(dir / "bad.yaml", std::string(check_job) + "    zetta: 3\n");
  auto r = run_ilc({"check", "bad.yaml"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind("ilc: error: bad.yaml:14: axes[1].zetta: unknown key 'zetta'", 0), 0u)
      << r.err;
}

TEST(Workflow, DesignGivenAJobFilePrintsTheSummaryAndKeepsTheFlagForm) {
  ScratchDir dir;
  write_text(dir / "job.yaml", check_job);
  auto r = run_ilc({"design", "job.yaml"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("  p_inf: " + app::format_number(p_infinity(5e-5, 1e-6)) +
                       "; kappa_inf: " + app::format_number(kappa_infinity(5e-5, 1e-6)) + "\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  data-free kappa_k, k = 0..9: 1, 0.50495,"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("plant model"), std::string::npos) << r.out;
  r = run_ilc({"design"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: design: --r-n is required (or give a job file: ilc design JOB.yaml)\n");
  r = run_ilc({"design", "job.yaml", "--r-n", "1"}, dir.path());
  EXPECT_EQ(r.status, 2);
  r = run_ilc({"design", "--r-n", "5e-5", "--r-delta-d", "1e-6"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "p_inf = " + app::format_number(p_infinity(5e-5, 1e-6)) +
                       "\nkappa_inf = " + app::format_number(kappa_infinity(5e-5, 1e-6)) + "\n");
}

bool is_png(const fs::path& p) {
  if (!fs::exists(p) || fs::file_size(p) < 1000) return false;
  return read_text(p).substr(1, 3) == "PNG";
}

TEST(Workflow, PlotDrawsTheLearningOfAStoreAndCheckDrawsTheMap) {
  ScratchDir dir;
  write_text(dir / "job.yaml", check_job);
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  std::mt19937_64 rng(2);
  const Eigen::VectorXd d = Eigen::VectorXd::LinSpaced(60, 0.0, 6.0).array().sin();
  for (int k = 0; k < 4; ++k) {
    const auto u = read_csv(dir / "u.csv", {"joint1", "joint2"}, 60);
    write_text(dir / "y.csv",
               csv({"joint1", "joint2"}, {G0.filter(u[0]) + d + noise(rng, 60, 0.007),
                                          G0.filter(u[1]) + d + noise(rng, 60, 0.007)}));
    r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
  }
  r = run_ilc({"plot", "--store", "s.db", "--out", "fig", "--trials", "1"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("fig/joint1-kappa.png\n"), std::string::npos) << r.out;
  EXPECT_TRUE(r.out.ends_with("figures: fig (trials 0,3,1 of 0..3)\n")) << r.out;
  for (const char* f :
       {"joint1-norms.png", "joint1-kappa.png", "joint1-error.png", "joint1-spectrum.png",
        "joint2-norms.png", "joint2-error.png", "joint2-spectrum.png"})
    EXPECT_TRUE(is_png(dir / "fig" / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "fig" / "joint2-kappa.png"));  // traditional: no kappa_k
  r = run_ilc({"plot", "--store", "s.db", "--out", "fig", "--trials", "7"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "ilc: error: --trials '7': trial '7' is not recorded, expected integers in 0..3\n");
  r = run_ilc({"plot", "--store", "none.db", "--out", "fig"}, dir.path());
  EXPECT_EQ(r.status, 2);
}

TEST(Workflow, CheckPlotDrawsTheMapPerAxisAndPlant) {
  ScratchDir dir;
  write_text(dir / "job.yaml", check_job);
  auto r = run_ilc({"check", "job.yaml", "--plot", "cfig2"}, dir.path(),
                   {"ILC_PYTHON=/nonexistent/python3"});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("ilc: error: plot: cannot run /nonexistent/python3"), std::string::npos)
      << r.err;

  r = run_ilc({"check", "job.yaml", "--plant", "joint1=0,0.25/1,-0.9", "--plant",
               "joint2=0,0.1/1,-0.9", "--plot", "cfig"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(is_png(dir / "cfig" / "joint1-check.png"));
  EXPECT_TRUE(is_png(dir / "cfig" / "joint2-check.png"));
}

}  // namespace
}  // namespace ilc::test
