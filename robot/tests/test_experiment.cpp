// A short experiment: learning reduces the motor-side error, and the output folder is complete.
#include "ilc/robot/experiment.hpp"
#include "ilc/robot/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

namespace ilc::robot {
namespace {

const ComparisonResult& short_run() {
  static const ComparisonResult result = [] {
    ExperimentOptions o;
    o.iterations = 4;
    o.seed = 3;
    return run_comparison(o);
  }();
  return result;
}

std::vector<double> norms(const ComparisonResult& r, const std::string& e, const std::string& a, int m) {
  std::vector<double> v;
  for (const auto& x : r.iterations) {
    if (x.experiment == e && x.algorithm == a && x.motor == m) v.push_back(x.motor_2);
  }
  return v;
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
        EXPECT_LT(y[1], 0.7 * y[0]) << e << " " << a << " motor " << m << ": |y_1|_2 " << y[1]
                                    << " vs |y_0|_2 " << y[0];
      }
      // The adaptive ILC keeps reducing it.
      const auto y = norms(r, e, "adaptive", m);
      EXPECT_LT(y[3], 0.5 * y[0]) << e << " adaptive motor " << m;
      EXPECT_LE(y[3], y[1]) << e << " adaptive motor " << m;
    }
  }
}

void kappa_follows_the_scalar_recursion(const ComparisonResult& r) {
  for (const auto& x : r.iterations) {
    if (x.algorithm == "adaptive" && x.iteration == 0) {
      EXPECT_NEAR(x.kappa, 1e4 / (1e4 + 5e-5), 1e-12);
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
    kappa_follows_the_scalar_recursion(r);
  }
  {
    SCOPED_TRACE("output folder");
    writes_the_output_folder(r);
  }
}

TEST(Experiment, SameSeedSameNumbers) {
  ExperimentOptions o;
  o.iterations = 1;
  o.seed = 3;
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
}

void writes_the_output_folder(const ComparisonResult& r) {
  const auto dir = std::filesystem::temp_directory_path() / "ilc_robot_test_output";
  std::filesystem::remove_all(dir);
  (void)write_outputs(r, dir);
  for (const char* f : {"iterations.csv", "path.csv", "models.csv", "results.json", "report.md",
                        "plot_experiment.py"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  std::ifstream csv(dir / "iterations.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  // header + experiments x (4 algorithms x 3 motors + 3 one-motor runs) x iterations
  EXPECT_EQ(lines, 1 + 2 * (4 * 3 + 3) * 4);
  std::filesystem::remove_all(dir);
}

TEST(Experiment, BadOptionsThrowInvalidArgument) {
  ExperimentOptions o;
  o.iterations = 0;
  EXPECT_THROW(run_experiment(o), InvalidArgument);
  o.iterations = 2;
  o.out_dir.clear();
  EXPECT_THROW(run_experiment(o), InvalidArgument);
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
  EXPECT_THROW(RobotModel::load_xml("<mujoco><worldbody><body><joint name='axis1'/><geom size='0.1'/>"
                                    "</body></worldbody></mujoco>",
                                    "bad.xml"),
               std::runtime_error);
}

}  // namespace
}  // namespace ilc::robot
