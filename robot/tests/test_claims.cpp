// The claims of the paper, one function each, on hand-built results (no simulation), and the
// report's numbers read from the result it reports.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <ilc/design.hpp>
#include <limits>
#include <sstream>

#include "ilc/robot/claims.hpp"
#include "ilc/robot/report.hpp"

namespace ilc::robot {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
const std::vector<std::string> kExps = {"exp1", "exp2"};

// A result with two experiments and one design, no records yet.
ComparisonResult skeleton(int K, double r_n, double r_delta_d, const std::string& design = "test") {
  ComparisonResult r;
  r.options.iterations = K;
  for (const auto& e : kExps) {
    CaseInfo c;
    c.name = e;
    c.samples = 100;
    r.cases.push_back(c);
  }
  DesignValues d;
  d.name = design;
  d.p0 = 1e4;
  d.kappa = 0.99;
  for (const auto& e : kExps) {
    for (int m = 1; m <= 3; ++m) d.axes.push_back({e, m, r_n, r_delta_d, 0, 0.0});
  }
  r.designs.push_back(d);
  r.gear_ratio = {118.0, 118.0, 118.0};
  return r;
}

// Appends a run: field values per iteration from f(experiment, motor, k).
void add(ComparisonResult& r, const std::string& alg, double IterationRecord::*field,
         const std::function<double(const std::string&, int, int)>& f,
         const std::string& design = "test") {
  for (const auto& e : kExps) {
    for (int m = 1; m <= 3; ++m) {
      for (int k = 0; k < r.options.iterations; ++k) {
        // Find or create the record.
        IterationRecord* rec = nullptr;
        for (auto& x : r.iterations) {
          if (x.design == design && x.experiment == e && x.algorithm == alg && x.motor == m &&
              x.iteration == k) {
            rec = &x;
          }
        }
        if (!rec) {
          IterationRecord x;
          x.design = design;
          x.experiment = e;
          x.algorithm = alg;
          x.motor = m;
          x.iteration = k;
          x.kappa = x.p = x.r_delta = kNan;
          r.iterations.push_back(x);
          rec = &r.iterations.back();
        }
        rec->*field = f(e, m, k);
      }
    }
  }
}

double geometric(int k, double q) { return std::pow(q, k); }

TEST(Claims, GrowthOfASeries) {
  Growth g = growth_of({1.0, 0.5, 0.4, 0.8});
  EXPECT_EQ(g.kmin, 2);
  EXPECT_DOUBLE_EQ(g.min, 0.4);
  EXPECT_DOUBLE_EQ(g.growth, 2.0);
  EXPECT_TRUE(g.grows);
  g = growth_of({1.0, 0.5, 0.4, 0.59});  // 1.475 <= kGrowthFactor
  EXPECT_FALSE(g.grows);
  g = growth_of({1.0, 0.5, 0.4});  // minimum at the end
  EXPECT_FALSE(g.grows);
}

// The data-free sequence by the recursion against the closed form p_after (eigenvalues of the
// Moebius map): two independent computations.
TEST(Claims, DataFreeKappaAgreesWithTheClosedForm) {
  for (const auto& [r_n, r_dd] :
       {std::pair{5e-5, 1e-6}, std::pair{3.3e-9, 4.1e-10}, std::pair{1.0, 10.0}}) {
    const auto k = data_free_kappa(30, 1e4, r_n, r_dd);
    ASSERT_EQ(k.size(), 30u);
    for (int i = 0; i < 30; ++i) {
      const double p = p_after(i, 1e4, r_n, r_dd);
      EXPECT_NEAR(k[static_cast<std::size_t>(i)], p / (p + r_n), 1e-12)
          << "k = " << i << ", r_n = " << r_n;
    }
  }
}

TEST(Claims, FixedGainGrowthOnlyForMotor1OfExp1AfterSixIterationsAgrees) {
  auto r = skeleton(12, 5e-5, 1e-6);
  const auto like_paper = [](const std::string& e, int m, int k) {
    if (e == "exp1" && m == 1)
      return k <= 6 ? geometric(k, 0.7) : geometric(6, 0.7) * geometric(k - 6, 1.3);
    return geometric(k, 0.8);
  };
  add(r, "fixed_gain", &IterationRecord::motor_2, like_paper);
  Claim c = claim_fixed_gain_not_robust(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "agrees") << c.observed;
  EXPECT_NE(c.observed.find("exp1 m1: min at k=6"), std::string::npos) << c.observed;

  auto early = skeleton(12, 5e-5, 1e-6);  // grows from k = 1: the right motor, too early
  add(early, "fixed_gain", &IterationRecord::motor_2, [](const std::string& e, int m, int k) {
    return e == "exp1" && m == 1 ? (k == 0 ? 1.0 : 0.5 * geometric(k - 1, 1.2)) : geometric(k, 0.8);
  });
  EXPECT_EQ(claim_fixed_gain_not_robust(DesignView(early, "test")).verdict, "partly");

  auto none = skeleton(12, 5e-5, 1e-6);
  add(none, "fixed_gain", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 0.8); });
  EXPECT_EQ(claim_fixed_gain_not_robust(DesignView(none, "test")).verdict, "does not agree");
}

TEST(Claims, FixedGainAloneDiagnostic) {
  auto r = skeleton(8, 5e-5, 1e-6);
  add(r, "fixed_gain_alone", &IterationRecord::motor_2, [](const std::string& e, int m, int k) {
    return e == "exp1" && m == 1 ? (k < 2 ? 1.0 - 0.5 * k : 0.5 * geometric(k - 1, 1.5))
                                 : geometric(k, 0.8);
  });
  EXPECT_EQ(claim_fixed_gain_alone(DesignView(r, "test")).verdict, "agrees");
}

TEST(Claims, KappaFollowingTheDataFreeSequenceIsOnlyPartlyAdaptive) {
  const double r_n = 5e-5, r_dd = 1e-6;
  auto r = skeleton(10, r_n, r_dd);
  const auto free = data_free_kappa(10, 1e4, r_n, r_dd);
  add(r, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return free[static_cast<std::size_t>(k)]; });
  Claim c = claim_kappa_large_then_decreasing(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "partly") << c.observed;
  EXPECT_NE(c.observed.find("data-free recursion"), std::string::npos);

  // Decreasing, but well above the data-free sequence (the data term active): agrees.
  auto active = skeleton(10, r_n, r_dd);
  add(active, "adaptive", &IterationRecord::kappa, [&](const std::string&, int, int k) {
    return k == 0 ? 1.0 : free[static_cast<std::size_t>(k)] + 0.2 / k;
  });
  EXPECT_EQ(claim_kappa_large_then_decreasing(DesignView(active, "test")).verdict, "agrees");

  auto small = skeleton(10, r_n, r_dd);  // kappa_0 not large
  add(small, "adaptive", &IterationRecord::kappa,
      [](const std::string&, int, int k) { return 0.5 / (k + 1); });
  EXPECT_EQ(claim_kappa_large_then_decreasing(DesignView(small, "test")).verdict, "does not agree");
}

TEST(Claims, KappaDiffersPerMotorBeyondTheDataFreeSpread) {
  auto r = skeleton(10, 5e-5, 1e-6);
  const auto free = data_free_kappa(10, 1e4, 5e-5, 1e-6);
  add(r, "adaptive", &IterationRecord::kappa, [&](const std::string&, int m, int k) {
    return free[static_cast<std::size_t>(k)] + 0.03 * (m - 1);
  });
  EXPECT_EQ(claim_kappa_differs_per_motor(DesignView(r, "test")).verdict, "agrees");
  auto same = skeleton(10, 5e-5, 1e-6);
  add(same, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return free[static_cast<std::size_t>(k)]; });
  EXPECT_EQ(claim_kappa_differs_per_motor(DesignView(same, "test")).verdict, "does not agree");
}

TEST(Claims, Motor1OfExp1SlowerWithHigherKappa) {
  auto r = skeleton(10, 5e-5, 1e-6);
  add(r, "adaptive", &IterationRecord::kappa,
      [](const std::string&, int m, int k) { return (m == 1 ? 0.3 : 0.15) + 1.0 / (k + 2); });
  add(r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int m, int k) { return geometric(k, m == 1 ? 0.9 : 0.6); });
  EXPECT_EQ(claim_motor1_slower_higher_kappa(DesignView(r, "test")).verdict, "agrees");
  add(r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int m, int k) { return geometric(k, m == 1 ? 0.5 : 0.6); });
  EXPECT_EQ(claim_motor1_slower_higher_kappa(DesignView(r, "test")).verdict, "partly");
}

TEST(Claims, KappaLowerLimitAgreesOnlyAtTheStatedKappaInf) {
  // r_Delta_d for kappa_inf = 0.10: the limit holds and is the stated one.
  const double r_n = 3.3e-9;
  const double r_dd = r_delta_d_for_kappa(r_n, 0.10);
  auto r = skeleton(40, r_n, r_dd);
  const auto free = data_free_kappa(40, 1e4, r_n, r_dd);
  add(r, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return free[static_cast<std::size_t>(k)]; });
  Claim c = claim_kappa_lower_limit(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "agrees") << c.observed;
  EXPECT_NE(c.observed.find("kappa_inf = 0.100"), std::string::npos) << c.observed;

  // The paper's values: kappa_inf = 0.132 by the fixed point, a lower limit but not 0.10.
  auto p = skeleton(40, 5e-5, 1e-6);
  const auto pf = data_free_kappa(40, 1e4, 5e-5, 1e-6);
  add(p, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return pf[static_cast<std::size_t>(k)]; });
  c = claim_kappa_lower_limit(DesignView(p, "test"));
  EXPECT_EQ(c.verdict, "partly") << c.observed;
  EXPECT_NE(c.observed.find("kappa_inf = 0.132"), std::string::npos) << c.observed;
  EXPECT_NE(c.observed.find("as printed would give kappa_inf = 0.100"), std::string::npos)
      << c.observed;

  // kappa below the limit.
  add(p, "adaptive", &IterationRecord::kappa, [](const std::string&, int, int) { return 0.05; });
  EXPECT_EQ(claim_kappa_lower_limit(DesignView(p, "test")).verdict, "does not agree");
}

TEST(Claims, TooLargeRDeltaD) {
  const double r_n = 5e-5, r_dd = 1e-6;
  auto r = skeleton(10, r_n, r_dd);
  const auto free = data_free_kappa(10, 1e4, r_n, r_dd);
  add(r, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return free[static_cast<std::size_t>(k)]; });
  add(r, "adaptive", &IterationRecord::r_delta,
      [&](const std::string&, int, int) { return 1.1 * r_dd; });
  add(r, "adaptive_large_rdd", &IterationRecord::kappa,
      [](const std::string&, int, int k) { return 1.0 / (k + 1); });
  Claim c = claim_large_r_delta_d(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "agrees") << c.observed;
  EXPECT_NE(c.observed.find("r_Delta_d = 1e-05 (10x"), std::string::npos) << c.observed;
  EXPECT_NE(c.observed.find("reaches at most 0.1 x r_Delta_d"), std::string::npos) << c.observed;

  const auto large = data_free_kappa(10, 1e4, r_n, kLargeRDeltaDFactor * r_dd);
  add(r, "adaptive_large_rdd", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return large[static_cast<std::size_t>(k)]; });
  EXPECT_EQ(claim_large_r_delta_d(DesignView(r, "test")).verdict, "partly");
}

TEST(Claims, TransientArmSideAndTraditional) {
  auto r = skeleton(6, 5e-5, 1e-6);
  add(r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 0.3); });
  add(r, "fixed_gain", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 0.5); });
  add(r, "traditional", &IterationRecord::motor_2, [](const std::string&, int m, int k) {
    return geometric(k, m == 2 ? 0.2 : 0.6);  // better than adaptive on motor 2
  });
  Claim t = claim_adaptive_transient(DesignView(r, "test"));
  EXPECT_EQ(t.verdict, "partly") << t.observed;
  EXPECT_NE(t.observed.find("adaptive best in 4 of 6"), std::string::npos) << t.observed;
  EXPECT_EQ(claim_adaptive_beats_traditional(DesignView(r, "test")).verdict, "partly");

  // Arm side: drops in the first iteration, then flat: partly; flat throughout: agrees.
  add(r, "adaptive", &IterationRecord::arm_2,
      [](const std::string&, int, int k) { return k == 0 ? 1.0 : 0.6; });
  EXPECT_EQ(claim_no_arm_side_improvement(DesignView(r, "test")).verdict, "partly");
  add(r, "adaptive", &IterationRecord::arm_2, [](const std::string&, int, int) { return 1.0; });
  EXPECT_EQ(claim_no_arm_side_improvement(DesignView(r, "test")).verdict, "agrees");
  add(r, "adaptive", &IterationRecord::arm_2,
      [](const std::string&, int, int k) { return geometric(k, 0.5); });
  EXPECT_EQ(claim_no_arm_side_improvement(DesignView(r, "test")).verdict, "does not agree");
  // Where the motor side itself does not improve, the claim cannot be judged.
  add(r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 1.2); });
  const Claim diverging = claim_no_arm_side_improvement(DesignView(r, "test"));
  EXPECT_EQ(diverging.verdict, "not evaluable") << diverging.observed;
  EXPECT_NE(diverging.observed.find("the motor side improves on 0 of 6"), std::string::npos);
}

TEST(Claims, MissingAlgorithmIsNotRunAndAnUnknownDesignThrows) {
  auto r = skeleton(5, 5e-5, 1e-6);
  add(r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 0.3); });
  const Claim c = claim_fixed_gain_not_robust(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "not run");
  EXPECT_NE(c.observed.find("fixed_gain"), std::string::npos);
  EXPECT_EQ(evaluate_claims(r, "test").size(), 10u);
  EXPECT_THROW(DesignView(r, "paper"), InvalidArgument);
}

// The report states the design, the gear ratio and the identification of the result it is
// given, not the paper's: a hand-built result with other values prints those values.
TEST(Report, DesignValuesComeFromTheRun) {
  const double r_n = 3.7e-9;
  const double r_dd = r_delta_d_for_kappa(r_n, 0.10);
  ComparisonResult r = skeleton(4, r_n, r_dd, "procedure");
  DesignValues& d = r.designs.front();
  d.p0 = 250.0;
  d.zeta = 77.0;
  d.cutoff = 0.31;
  d.filter_order = 3;
  d.kappa = 0.42;
  d.kappa_inf_target = 0.10;
  d.r_n_source = "measured (test)";
  d.r_delta_d_source = "fixed point (test)";
  r.gear_ratio = {100.0, 100.0, 100.0};
  r.identification.samples = 777;
  r.identification.amplitude = 0.05;
  r.options.plots = false;
  r.options.seed = 12345;
  r.robot_source = "hand-built.xml";
  r.backend = "structured";
  const auto kappa = data_free_kappa(4, 250.0, r_n, r_dd);
  add(
      r, "adaptive", &IterationRecord::kappa,
      [&](const std::string&, int, int k) { return kappa[static_cast<std::size_t>(k)]; },
      "procedure");
  add(
      r, "adaptive", &IterationRecord::motor_2,
      [](const std::string&, int, int k) { return geometric(k, 0.5); }, "procedure");
  add(
      r, "adaptive", &IterationRecord::motor_inf,
      [](const std::string&, int, int k) { return geometric(k, 0.5); }, "procedure");
  add(
      r, "adaptive", &IterationRecord::arm_2, [](const std::string&, int, int) { return 1.0; },
      "procedure");
  add(
      r, "adaptive", &IterationRecord::r_delta, [&](const std::string&, int, int) { return r_dd; },
      "procedure");

  const auto dir = std::filesystem::temp_directory_path() / "ilc_robot_report_test";
  std::filesystem::remove_all(dir);
  const std::string figures = write_outputs(r, dir);
  EXPECT_NE(figures.find("--no-plots"), std::string::npos);
  std::ifstream in(dir / "report.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string md = ss.str();
  for (const std::string& expected :
       {std::string("(N = 100 from the robot model)"),
        std::string("| r_n (rad^2, motor) | 3.7e-09 |"),
        std::string("| r_Delta_d | ") +
            [&] {
              std::ostringstream s;
              s << std::setprecision(3) << r_dd;
              return s.str();
            }() +
            " |",
        std::string("| kappa_inf (fixed point) | 0.1 |"), std::string("| p_0 | 250 |"),
        std::string("| zeta (W_z = zeta I) | 77 |"),
        std::string("Butterworth order 3, cutoff 0.31 of Nyquist"),
        std::string("| fixed gain kappa | 0.42 |"), std::string("measured (test)"),
        std::string("The fixed-gain design (kappa = 0.42)"), std::string("777 samples"),
        std::string("random steps of up to 0.05 rad"), std::string("Robot: hand-built.xml"),
        std::string("Seed: 12345"), std::string("Designs: procedure")}) {
    EXPECT_NE(md.find(expected), std::string::npos) << "report.md lacks: " << expected;
  }
  // The paper's values must not appear as this run's design.
  EXPECT_EQ(md.find("N = 118"), std::string::npos);
  EXPECT_EQ(md.find("| p_0 | 1e+04 |"), std::string::npos);
  std::ifstream designs(dir / "designs.csv");
  std::string header, first;
  std::getline(designs, header);
  std::getline(designs, first);
  EXPECT_EQ(header,
            "design,experiment,motor,p0,r_n,r_delta_d,large_r_delta_d,kappa_inf,noise_degrees");
  EXPECT_EQ(first.rfind("procedure,exp1,1,250,3.7e-09,", 0), 0u) << first;
  std::filesystem::remove_all(dir);
}

// A check record as run_checks writes one (frequency method: rho = norm).
CheckRecord check_record(const std::string& e, const std::string& alg, int m, double rho,
                         const std::string& design = "test") {
  CheckRecord c;
  c.design = design;
  c.experiment = e;
  c.algorithm = alg;
  c.motor = m;
  c.samples = 100;
  c.report.method = MapMethod::frequency;
  c.report.rho = c.report.norm = rho;
  c.kappa_min = c.kappa_max = alg == "traditional" ? kNan : 0.99;
  c.hz_norm = 9.25;
  c.spectral_norm = rho + 0.01;
  c.spectral_hz = 9.5;
  return c;
}

// |y_k|_2 that grows from k = 2 (last/min 1.5^5) on (exp, motor) = (e0, m0), falls elsewhere.
std::function<double(const std::string&, int, int)> grows_on(const std::string& e0, int m0) {
  return [=](const std::string& e, int m, int k) {
    if (e == e0 && m == m0) return k < 2 ? 1.0 - 0.5 * k : 0.5 * geometric(k - 1, 1.5);
    return geometric(k, 0.8);
  };
}

// Issue 15: the MIMO floor claim counts motors 2 and 3 of both experiments, with the named
// threshold kMimoFloorFalls on last |y|_2 (MIMO) / last |y|_2 (decentralised).
TEST(Claims, MimoLowersTheCouplingFloor) {
  using claim_thresholds::kMimoFloorFalls;
  auto with = [](const std::function<double(const std::string&, int)>& ratio) {
    ComparisonResult r = skeleton(3, 1e-8, 1e-10);
    add(r, "adaptive", &IterationRecord::motor_2,
        [](const std::string&, int, int k) { return 0.02 * geometric(k, 0.5); });
    add(r, "adaptive_alone", &IterationRecord::motor_2,
        [](const std::string&, int, int) { return 0.001; });
    add(r, "adaptive_mimo", &IterationRecord::motor_2, [&](const std::string& e, int m, int k) {
      return 0.02 * geometric(k, 0.5) * (k == 2 ? ratio(e, m) : 1.0);
    });
    return claim_mimo_lowers_coupling_floor(DesignView(r, "test"));
  };
  // Just below the threshold on all four coupled motors; motor 1 is not counted.
  Claim c = with([&](const std::string&, int m) { return m == 1 ? 5.0 : 0.999 * kMimoFloorFalls; });
  EXPECT_EQ(c.verdict, "agrees") << c.observed;
  EXPECT_NE(c.observed.find("exp1 m2: 0.0050 -> 0.0040 (x0.80; adaptive alone 0.0010)"),
            std::string::npos)
      << c.observed;
  EXPECT_NE(c.observed.find("below x0.8 on 4 of 4, above x1.25 on 0."), std::string::npos)
      << c.observed;
  // No change on three, one of four below the threshold: "partly".
  c = with([&](const std::string& e, int m) { return e == "exp2" && m == 3 ? 0.5 : 1.0; });
  EXPECT_EQ(c.verdict, "partly") << c.observed;
  EXPECT_NE(c.observed.find("below x0.8 on 1 of 4"), std::string::npos) << c.observed;
  // Lower at the end but growing (last/min 6 > kGrowthFactor): no floor, not counted.
  {
    ComparisonResult r = skeleton(3, 1e-8, 1e-10);
    add(r, "adaptive", &IterationRecord::motor_2,
        [](const std::string&, int, int k) { return 0.02 * geometric(k, 0.5); });
    add(r, "adaptive_mimo", &IterationRecord::motor_2, [](const std::string&, int, int k) {
      return k == 0 ? 0.02 : k == 1 ? 0.0005 : 0.003;
    });
    c = claim_mimo_lowers_coupling_floor(DesignView(r, "test"));
    EXPECT_EQ(c.verdict, "does not agree") << c.observed;
    EXPECT_NE(c.observed.find("exp2 m3: 0.0050 -> 0.0030 (x0.60, the MIMO run grows)"),
              std::string::npos)
        << c.observed;
  }
  // Rising everywhere.
  c = with([](const std::string&, int) { return 2.0; });
  EXPECT_EQ(c.verdict, "does not agree") << c.observed;
  EXPECT_NE(c.observed.find("above x1.25 on 4."), std::string::npos) << c.observed;
  // Without the MIMO run.
  ComparisonResult r = skeleton(3, 1e-8, 1e-10);
  add(r, "adaptive", &IterationRecord::motor_2, [](const std::string&, int, int) { return 1.0; });
  EXPECT_EQ(claim_mimo_lowers_coupling_floor(DesignView(r, "test")).verdict, "not run");
}

TEST(Claims, CheckPredictsDivergence) {
  auto r = skeleton(7, 5e-5, 1e-6);
  add(r, "fixed_gain", &IterationRecord::motor_2, grows_on("exp1", 1));
  add(r, "fixed_gain_alone", &IterationRecord::motor_2, grows_on("exp1", 1));
  add(r, "traditional", &IterationRecord::motor_2, grows_on("exp1", 2));
  EXPECT_EQ(claim_check_predicts_divergence(DesignView(r, "test")).verdict, "not run");
  for (const auto& e : kExps) {
    for (int m = 1; m <= 3; ++m) {
      r.checks.push_back(check_record(e, "fixed_gain", m, e == "exp1" && m == 1 ? 1.2 : 0.8));
      r.checks.push_back(check_record(e, "traditional", m, e == "exp1" && m == 2 ? 1.01 : 0.99));
    }
  }
  Claim c = claim_check_predicts_divergence(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "agrees") << c.observed;
  EXPECT_NE(c.observed.find("fixed_gain_alone: check says diverges on 1 of 6, the simulation's "
                            "error grows (last/min > 1.5) on 1, right on 6 of 6."),
            std::string::npos)
      << c.observed;
  EXPECT_NE(c.observed.find("Right on 18 of 18."), std::string::npos) << c.observed;
  // One wrong prediction: rho >= 1 where the error falls.
  for (auto& x : r.checks) {
    if (x.experiment == "exp2" && x.motor == 3 && x.algorithm == "fixed_gain") x.report.rho = 1.05;
  }
  c = claim_check_predicts_divergence(DesignView(r, "test"));
  EXPECT_EQ(c.verdict, "partly") << c.observed;
  EXPECT_NE(c.observed.find("wrong on exp2 m3 (rho 1.050, last/min 1.00)"), std::string::npos)
      << c.observed;
  EXPECT_NE(c.observed.find("Right on 16 of 18."), std::string::npos) << c.observed;
  // Every prediction wrong: the right rho of each, inverted.
  for (auto& x : r.checks) {
    const bool grows = (x.experiment == "exp1" && x.motor == 1 && x.algorithm == "fixed_gain") ||
                       (x.experiment == "exp1" && x.motor == 2 && x.algorithm == "traditional");
    x.report.rho = grows ? 0.5 : 1.5;
  }
  EXPECT_EQ(claim_check_predicts_divergence(DesignView(r, "test")).verdict, "does not agree");
}

// The check section of report.md, the job files and check.sh are written from the result's
// records, not from constants.
TEST(Claims, ReportCheckSectionComesFromTheRun) {
  ComparisonResult r = skeleton(4, 5e-5, 1e-6);
  r.options.plots = false;
  r.servo.sample_time = 0.004;
  add(r, "fixed_gain", &IterationRecord::motor_2, grows_on("exp1", 1));
  for (const auto& e : kExps) {
    for (int m = 1; m <= 3; ++m) {
      IdentifiedModel im;
      im.experiment = e;
      im.motor = m;
      im.model = {0.75, 0.25, 0.0};
      im.paper = paper_model(m);
      r.models.push_back(im);
      TrueLoop t;
      t.experiment = e;
      t.motor = m;
      t.fit = TransferFunction({0.0, 0.125, 0.0625}, {1.0, -0.8125});
      t.fit_percent = 97.25;
      t.deviation = {0.375, 0.0234, 77};
      r.true_loops.push_back(t);
      for (const char* a : {"adaptive", "fixed_gain", "traditional"})
        r.checks.push_back(check_record(e, a, m, e == "exp1" && m == 1 ? 1.2345 : 0.8765));
    }
  }
  const auto dir = std::filesystem::temp_directory_path() / "ilc_robot_check_report_test";
  std::filesystem::remove_all(dir);
  (void)write_outputs(r, dir);
  std::ifstream in(dir / "report.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string md = ss.str();
  for (const std::string& expected :
       {std::string("| exp1 | 1 | 97.2 | 0.023 | 0.375 | 77 | yes |"),
        std::string("| exp1 | 1 | fixed_gain | [0.99, 0.99] | frequency | 1.2345 | 1.2345 | 9.2 "
                    "| **no** | **no** | 1.2445 (9.5) | 2.25 | - |"),
        std::string("| exp2 | 3 | traditional | - | frequency | 0.8765 | 0.8765 |"),
        std::string("exp1 motor 1: sup |T| = 1.2345 at 9.2 Hz"),
        std::string("ilc check check_exp1_test_fixed_gain.yaml --method frequency --plant "
                    "motor1=0,0.125,0.0625/1,-0.8125 --plant motor2=")}) {
    EXPECT_NE(md.find(expected), std::string::npos) << "report.md lacks: " << expected;
  }
  std::ifstream job(dir / "check_exp2_test_fixed_gain.yaml");
  std::stringstream js;
  js << job.rdbuf();
  for (const std::string& expected :
       {std::string("samples: 100\n"), std::string("  - name: motor3\n"),
        std::string("    model: {num: [0,0.25], den: [1,-0.75]}\n"),
        std::string("    kappa: 0.99\n")}) {
    EXPECT_NE(js.str().find(expected), std::string::npos) << "job lacks: " << expected;
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "check.sh"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ilc::robot
