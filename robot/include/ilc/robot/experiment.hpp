// The paper's robot experiment (Section V) in simulation: identification of the three motor
// models, then 2 experiments x 3 algorithms (plus an adaptive run with a too large r_Delta_d)
// x K iterations on the simulated arm, every trial from the same initial state.
//
// Runs: per experiment the four algorithms on all three motors at once, plus three runs of the
// fixed-gain design with one motor learning at a time.
//
// Units: the measured signal y_k of each motor is the motor-side position error
// (encoder - reference) in motor radians; the ILC correction u is in motor radians and is
// added to the motor position reference. Arm-side errors are N (q - q_ref), also in motor
// radians, so that both sides compare directly.
#pragma once

#include "ilc/robot/identification.hpp"
#include "ilc/robot/model.hpp"
#include "ilc/robot/servo.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace ilc::robot {

struct ExperimentOptions {
  std::filesystem::path out_dir = "results/irb1400";
  std::filesystem::path robot_model;  ///< empty: the embedded default robot
  int iterations = 15;
  std::uint64_t seed = 1;
  bool paper_models = false;  ///< design with the paper's (19) instead of the identified models
  std::function<void(const std::string&)> progress;
  /// Throws InvalidArgument naming the bad option (iterations < 1 or > 1000, empty out_dir).
  void validate() const;
};

/// Runs the comparison and writes everything to options.out_dir (created if needed):
/// iterations.csv, path.csv, models.csv, results.json, report.md, the PNG figures (with
/// /usr/bin/python3 and matplotlib when available) and plot_experiment.py.
/// Throws ilc::InvalidArgument for bad options, std::runtime_error otherwise.
void run_experiment(const ExperimentOptions& options);

// ---- The pieces, for tests and for callers who want the numbers without files. ----

/// One of the two experiments of Section V-B.
struct ExperimentCase {
  std::string name;   ///< "exp1", "exp2"
  double p1[3];       ///< start point (m), world frame
  double speed;       ///< programmed speed (m/s)
};
/// (1300, 100, 660) mm at 100 mm/s and (600, 250, 800) mm at 250 mm/s.
std::vector<ExperimentCase> paper_experiments();

/// The algorithms compared, in report order. fixed_gain_alone is the fixed-gain design with
/// only one motor learning at a time (the other two corrections stay zero): a diagnostic that
/// separates the single-axis robustness from the coupling between the axes.
enum class Algorithm { adaptive, fixed_gain, traditional, adaptive_large_r_delta_d, fixed_gain_alone };
std::string algorithm_name(Algorithm a);
/// The too large r_Delta_d of the extra adaptive run: 10 x the design value 1e-6.
inline constexpr double kLargeRDeltaD = 1e-5;

struct IdentifiedModel {
  std::string experiment;
  int motor = 0;           ///< 1..3
  FirstOrderModel model;   ///< the least-squares fit
  FirstOrderModel paper;   ///< (19)
};

/// One motor, one iteration of one run.
struct IterationRecord {
  std::string experiment;
  std::string algorithm;
  int motor = 0;           ///< 1..3
  int iteration = 0;       ///< k = 0..K-1
  double kappa = 0.0;      ///< kappa_k (NaN for the traditional ILC)
  double p = 0.0;          ///< p_k (NaN for the traditional ILC)
  double r_delta = 0.0;    ///< r_Delta,k (NaN unless adaptive)
  double motor_inf = 0.0;  ///< |y_k|_inf, measured motor-side error (rad, motor)
  double motor_2 = 0.0;    ///< |y_k|_2 (Euclidean over the n samples)
  double motor_true_inf = 0.0;  ///< the same without the encoder error
  double motor_true_2 = 0.0;
  double arm_inf = 0.0;    ///< |N (q - q_ref)|_inf, arm-side error in motor radians
  double arm_2 = 0.0;
};

/// The wrist-centre path error of one trial.
struct PathRecord {
  std::string experiment;
  std::string algorithm;
  int iteration = 0;
  double max_mm = 0.0;
  double rms_mm = 0.0;
  long saturated_ticks = 0;
};

/// Facts about one experiment's setup.
struct CaseInfo {
  std::string name;
  Eigen::Index samples = 0;
  double duration = 0.0;            ///< s
  std::array<double, 3> q0{};       ///< start link angles (rad)
  std::array<double, 3> link_inertia{};     ///< M(q0) diagonal of the links (kg m^2)
  std::array<double, 3> resonance_hz{};     ///< sqrt(k (1/J_link + 1/(N^2 J_m))) / 2 pi
  std::array<double, 3> antiresonance_hz{}; ///< sqrt(k / J_link) / 2 pi
  std::array<double, 3> max_motor_speed{};  ///< rad/s motor
  std::array<double, 3> max_ff_torque{};    ///< N m motor
};

struct ComparisonResult {
  std::string robot_source;
  ExperimentOptions options;
  ServoDesign servo;
  EncoderSpec encoder;
  std::array<ServoGains, 3> gains{};
  std::string backend;  ///< LQ backend used ("structured" / "dense")
  std::vector<CaseInfo> cases;
  std::vector<IdentifiedModel> models;
  std::vector<IterationRecord> iterations;
  std::vector<PathRecord> paths;
  double seconds = 0.0;  ///< wall time of the simulation and learning
  int threads = 1;
};

/// Identification and comparison, no files.
ComparisonResult run_comparison(const ExperimentOptions& options);

}  // namespace ilc::robot
