// The paper's robot experiment (Section V) in simulation: identification of the three motor
// models, then 2 experiments x 3 algorithms (plus an adaptive run with a too large r_Delta_d)
// x K iterations on the simulated arm, every trial from the same initial state.
//
// Runs: per experiment and design the four algorithms on all three motors at once, plus three
// runs of the fixed-gain design with one motor learning at a time; runs whose design values are
// the same in two designs are simulated once and reported under both.
//
// Units: the measured signal y_k of each motor is the motor-side position error
// (encoder - reference) in motor radians; the ILC correction u is in motor radians and is
// added to the motor position reference. Arm-side errors are N (q - q_ref), also in motor
// radians, so that both sides compare directly.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <ilc/mimo_identification.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ilc/robot/identification.hpp"
#include "ilc/robot/model.hpp"
#include "ilc/robot/servo.hpp"
#include "ilc/robot/true_loop.hpp"

namespace ilc::robot {

/// The two ways of choosing the design values (Section V-C and Algorithm 1, step 2).
///   paper:     the paper's numbers (ilc/paper.hpp), whatever the units of this plant;
///   procedure: the paper's procedure in this plant's units: r_n measured as the trial-to-trial
///              variance of repeated trials with the same input (ilc::estimate_noise_variance),
///              r_Delta_d from the fixed point for kappa_inf (ilc::r_delta_d_for_kappa); zeta,
///              Delta_G, p0 and the filter as in Section V-C.
enum class DesignKind { paper, procedure };
std::string design_name(DesignKind d);

/// The algorithms compared, in report order. fixed_gain_alone is the fixed-gain design with
/// only one motor learning at a time (the other two corrections stay zero): a diagnostic that
/// separates the single-axis robustness from the coupling between the axes.
/// adaptive_alone is the same for the adaptive design: what one motor reaches without the
/// others' learning, the reference of the coupling floor.
/// adaptive_mimo and fixed_gain_mimo go beyond the paper (issue 15): the same Kalman design
/// (zeta, H, Delta_G, p0, each motor's r_n) on the identified 3 x 3 motor-side model, the three
/// motors learned jointly by ilc::MimoKalmanIlc with one gain kappa_k^i per motor
/// (GainStructure::per_output) on ilc::make_mimo_lq (structured backend).
enum class Algorithm {
  adaptive,
  fixed_gain,
  traditional,
  adaptive_large_r_delta_d,
  fixed_gain_alone,
  adaptive_alone,
  adaptive_mimo,
  fixed_gain_mimo
};
std::string algorithm_name(Algorithm a);
/// Every algorithm, in report order.
std::vector<Algorithm> all_algorithms();
/// The algorithm named `name` (as algorithm_name prints it); throws InvalidArgument otherwise.
Algorithm algorithm_from_name(const std::string& name);

/// Design values set by the user; an empty value keeps the design's own (paper value, or the
/// procedure's measurement / fixed point).
struct DesignOverrides {
  std::optional<double> r_n;        ///< r_n (rad^2, motor)
  std::optional<double> r_delta_d;  ///< r_Delta_d
  std::optional<double> zeta;       ///< W_z = zeta I
  std::optional<double> cutoff;     ///< H: Butterworth cutoff, fraction of Nyquist in (0, 1)
  std::optional<double> delta_g;    ///< Delta_G
  std::optional<double> p0;         ///< p_0
  std::optional<double> kappa;      ///< the fixed gain of the fixed-gain design
  std::optional<double> kappa_inf;  ///< procedure: the target kappa_inf (Section V-C: 0.10)
  std::optional<double> l_gain;     ///< L = l_gain q^l_shift in (14)
  std::optional<int> l_shift;
  std::optional<double> q_cutoff;  ///< Q = H H^T in (14): cutoff of its Butterworth
};

/// How the motor models were identified.
struct IdentificationSettings {
  Eigen::Index samples = 1500;  ///< one trial per motor
  double amplitude = 0.2;       ///< rad (motor): random steps in [-amplitude, amplitude]
  int min_hold = 5;             ///< samples each level is held, at least ...
  int max_hold = 60;            ///< ... and at most
  int rest = 25;                ///< zero samples at both ends
};

struct ExperimentOptions {
  std::filesystem::path out_dir = "results/irb1400";
  std::filesystem::path robot_model;  ///< empty: the embedded default robot
  int iterations = 15;
  std::uint64_t seed = 1;
  bool paper_models = false;  ///< design with the paper's (19) instead of the identified models
  /// The MIMO runs on diag(G_ii) of the SISO design models instead of the identified 3 x 3 model:
  /// they must then reproduce the decentralised runs (a check of the MIMO runs, for tests).
  bool mimo_decoupled_model = false;
  /// The designs to run, each with every algorithm in `algorithms`.
  std::vector<DesignKind> designs = {DesignKind::paper, DesignKind::procedure};
  std::vector<Algorithm> algorithms = all_algorithms();
  DesignOverrides overrides;
  std::optional<double> encoder_noise;    ///< encoder noise std (rad, motor); empty: EncoderSpec's
  int noise_trials = 4;                   ///< procedure: repeated trials with u = 0 for r_n (>= 2)
  IdentificationSettings identification;  ///< how the motor models are identified
  TrueLoopSettings true_loop;  ///< how the true loop of each motor is measured for the check
  bool plots = true;           ///< draw the PNG figures (python3 with matplotlib)
  std::function<void(const std::string&)> progress;
  /// Throws InvalidArgument naming the bad option (iterations < 1 or > 1000, empty out_dir,
  /// no design or no algorithm, a design value or an identification setting out of range).
  void validate() const;
};

/// Runs the comparison and writes everything to options.out_dir (created if needed):
/// iterations.csv, path.csv, models.csv, designs.csv, results.json, report.md, the PNG figures
/// (unless options.plots is false; with the python3 CMake found to have matplotlib and numpy)
/// and plot_experiment.py.
/// Throws ilc::InvalidArgument for bad options, std::runtime_error otherwise.
void run_experiment(const ExperimentOptions& options);

// ---- The pieces, for tests and for callers who want the numbers without files. ----

/// One of the two experiments of Section V-B.
struct ExperimentCase {
  std::string name;  ///< "exp1", "exp2"
  double p1[3];      ///< start point (m), world frame
  double speed;      ///< programmed speed (m/s)
};
/// (1300, 100, 660) mm at 100 mm/s and (600, 250, 800) mm at 250 mm/s.
std::vector<ExperimentCase> paper_experiments();

/// The too large r_Delta_d of the extra adaptive run, as a multiple of the design's r_Delta_d.
inline constexpr double kLargeRDeltaDFactor = 10.0;

/// The Kalman variances of one motor's design in one experiment, and where they came from.
struct AxisDesign {
  std::string experiment;
  int motor = 0;  ///< 1..3
  double r_n = 0.0;
  double r_delta_d = 0.0;
  long noise_degrees = 0;  ///< procedure: degrees of freedom of the r_n estimate (0 otherwise)
  double noise_relative_std = 0.0;  ///< procedure: sqrt(2 / degrees)
};

/// The design one set of runs used: every value the algorithms were built from.
struct DesignValues {
  std::string name;  ///< "paper" / "procedure"
  double p0 = 0.0;
  double zeta = 0.0;
  int filter_order = 0;  ///< H (Butterworth)
  double cutoff = 0.0;   ///< H cutoff, fraction of Nyquist
  double delta_g = 0.0;
  double kappa = 0.0;  ///< the fixed gain
  double kappa_inf_target =
      0.0;  ///< procedure: the kappa_inf r_Delta_d was chosen for (NaN: paper)
  double large_r_delta_d_factor = kLargeRDeltaDFactor;
  double l_gain = 0.0;  ///< L of (14)
  int l_shift = 0;
  double q_cutoff = 0.0;   ///< Q of (14)
  std::string r_n_source;  ///< how r_n was chosen, for the report
  std::string r_delta_d_source;
  std::vector<AxisDesign> axes;  ///< per experiment and motor
  /// The axis design of (experiment, motor); throws std::out_of_range when there is none.
  const AxisDesign& axis(const std::string& experiment, int motor) const;
  /// The one r_Delta_d of the MIMO runs of an experiment (ilc::MimoKalmanOptions has one value
  /// for the group): the mean of its three motors' r_Delta_d (equal in the paper design).
  double group_r_delta_d(const std::string& experiment) const;
};

/// One candidate order of the 3 x 3 ARX model: na = nb = order on every output and pair, nk = 1.
struct GroupOrderCandidate {
  int order = 0;
  /// Identified, stable (every A_i with all poles strictly inside the unit circle) and
  /// simulated on the validation trial; false: skipped, `reason` says why.
  bool usable = false;
  std::string reason;
  std::array<double, 3> validation_fit{};  ///< per motor, % (NaN when not usable)
  double mean_validation_fit = 0.0;        ///< the mean over the three motors (NaN: not usable)
};
/// The candidate orders 1 .. kGroupMaxOrder, and the rule's tolerance in %-points.
inline constexpr int kGroupMaxOrder = 6;
inline constexpr double kGroupOrderTolerance = 0.5;

/// The order rule of the 3 x 3 model: the smallest usable order whose mean validation fit is
/// within `tolerance` %-points of the best usable one (the validation trial, not the ILC result,
/// decides). @throws InvalidArgument when no candidate is usable (naming each reason).
int choose_group_order(const std::vector<GroupOrderCandidate>& candidates,
                       double tolerance = kGroupOrderTolerance);

/// The 3 x 3 motor-side model of one experiment (issue 15, beyond the paper): one trial at the
/// start pose with all three motors excited at once by ilc::excitation_group (steps, levels
/// orthogonal between the motors), then ilc::identify_mimo_arx with na = nb = order, nk = 1 for
/// every output and input pair, the order chosen by choose_group_order among 1 .. kGroupMaxOrder
/// on a second trial with another excitation of all three motors (the validation trial):
///   A_i(q^-1) y_i(t) = sum_j B_ij(q^-1) u_j(t-1).
/// Row i shares A_i, so |G_ij(e^jw)| / |G_ii(e^jw)| = |B_ij(e^jw) / B_ii(e^jw)|; with order 1
/// that is |b_ij / b_ii| at every frequency. The validation trial also compares the fit with the
/// SISO models diag(G_ii) (identified one motor at a time).
struct IdentifiedGroup {
  std::string experiment;
  MimoArxResult fit;                        ///< at the chosen order
  int order = 1;                            ///< the chosen na = nb
  std::vector<GroupOrderCandidate> orders;  ///< every candidate, 1 .. kGroupMaxOrder
  /// peak_ratio(i, j) = sup_w |G_ij(e^jw)| / sup_w |G_ii(e^jw)| (a grid of kPeakGrid points on
  /// [0, pi]), the size of each coupling entry against output i's own loop.
  Eigen::Matrix3d peak_ratio = Eigen::Matrix3d::Zero();
  Matrix
      identification_u;  ///< n x 3, the identification trial's excitation (column j: motor j + 1)
  Matrix identification_y;  ///< n x 3, its measured y (encoder - reference)
  Matrix validation_u;      ///< n x 3, the validation trial's excitation
  Matrix validation_y;      ///< n x 3, its measured y (encoder - reference)
  /// Per motor, on the validation trial: 100 (1 - |y - y_sim| / |y - mean y|) with y_sim the
  /// simulated response from rest of the 3 x 3 model (mimo) and of diag(G_ii) of the SISO
  /// identification (siso); and the rms of the one-step prediction error of each.
  std::array<double, 3> mimo_fit{}, siso_fit{};
  std::array<double, 3> mimo_prediction_rms{}, siso_prediction_rms{};
};
/// The frequency grid of IdentifiedGroup::peak_ratio.
inline constexpr int kPeakGrid = 1024;

/// The one-step prediction of a model whose rows share a denominator (ARX form): per output i,
///   y_hat_i(t) = -sum_{l >= 1} a_il y_i(t-l) + sum_j sum_l b_ijl u_j(t-l),
/// with den_i = [1, a_i1, ...] from the entries of row i with a non-zero numerator (zero entries
/// are left out). u and y are n x m and n x p; the first max order samples of y_hat are y itself.
/// Throws InvalidArgument when the sizes do not fit, a row's non-zero entries have different
/// denominators, or an entry has a direct feedthrough (num[0] != 0).
Matrix one_step_prediction(const TransferMatrix& G, const Matrix& u, const Matrix& y);

struct IdentifiedModel {
  std::string experiment;
  int motor = 0;          ///< 1..3
  FirstOrderModel model;  ///< the least-squares fit
  FirstOrderModel paper;  ///< (19)
};

/// One motor, one iteration of one run.
struct IterationRecord {
  std::string design;  ///< DesignValues::name
  std::string experiment;
  std::string algorithm;
  int motor = 0;                ///< 1..3
  int iteration = 0;            ///< k = 0..K-1
  double kappa = 0.0;           ///< kappa_k (NaN for the traditional ILC)
  double p = 0.0;               ///< p_k (NaN for the traditional ILC)
  double r_delta = 0.0;         ///< r_Delta,k (NaN unless adaptive)
  double motor_inf = 0.0;       ///< |y_k|_inf, measured motor-side error (rad, motor)
  double motor_2 = 0.0;         ///< |y_k|_2 (Euclidean over the n samples)
  double motor_true_inf = 0.0;  ///< the same without the encoder error
  double motor_true_2 = 0.0;
  double arm_inf = 0.0;  ///< |N (q - q_ref)|_inf, arm-side error in motor radians
  double arm_2 = 0.0;
};

/// The wrist-centre path error of one trial.
struct PathRecord {
  std::string design;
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
  double duration = 0.0;                     ///< s
  std::array<double, 3> q0{};                ///< start link angles (rad)
  std::array<double, 3> link_inertia{};      ///< M(q0) diagonal of the links (kg m^2)
  std::array<double, 3> resonance_hz{};      ///< sqrt(k (1/J_link + 1/(N^2 J_m))) / 2 pi
  std::array<double, 3> antiresonance_hz{};  ///< sqrt(k / J_link) / 2 pi
  std::array<double, 3> max_motor_speed{};   ///< rad/s motor
  std::array<double, 3> max_ff_torque{};     ///< N m motor
};

/// `ilc check` of one motor's design on its simulated true loop: ilc::analyse_trial_map (the
/// frequency method: the trials are long, n = 980 and 2073, and the lifted one costs O(n^3),
/// seconds per map) of the design's map with the identified model, on the true-loop ARX fit as
/// the plant; beside it the same supremum of |T| with the spectral estimate as the plant.
struct CheckRecord {
  std::string design;
  std::string experiment;
  std::string algorithm;  ///< "adaptive", "fixed_gain" or "traditional"
  int motor = 0;          ///< 1..3
  Eigen::Index samples = 0;
  MapReport report;        ///< on the true-loop fit
  double kappa_min = 0.0;  ///< the kappa range checked (NaN for the traditional ILC)
  double kappa_max = 0.0;
  double hz_norm = 0.0;        ///< the frequency of report.norm (Hz)
  double spectral_norm = 0.0;  ///< sup over the spectral estimate's bins of |T(P_hat)|
  double spectral_hz = 0.0;    ///< where it is (Hz)
};

/// The trial-to-trial map that `ilc check` builds for one motor's design (the job file the
/// report writes says the same): Kalman family with the design model G, W_z = zeta I, H the
/// design's Butterworth and kappa in [kappa_inf, 1] (adaptive) or the fixed kappa; traditional
/// with Q = H H^T of the q cutoff and L = l_gain q^l_shift.
TrialMap check_map(const std::string& algorithm, const DesignValues& design, const AxisDesign& axis,
                   const TransferFunction& model);

struct ComparisonResult {
  std::string robot_source;
  ExperimentOptions options;
  ServoDesign servo;
  EncoderSpec encoder;
  std::array<ServoGains, 3> gains{};
  std::array<double, 3> gear_ratio{};  ///< N per axis, from the robot model
  IdentificationSettings identification;
  std::vector<DesignValues> designs;  ///< in the order run
  std::string backend;                ///< LQ backend used ("structured" / "dense")
  std::vector<CaseInfo> cases;
  std::vector<IdentifiedModel> models;
  std::vector<IdentifiedGroup> groups;  ///< per experiment: the 3 x 3 model (issue 15)
  std::vector<TrueLoop> true_loops;     ///< per experiment and motor
  std::vector<CheckRecord> checks;      ///< per design, experiment, algorithm and motor
  std::vector<IterationRecord> iterations;
  std::vector<PathRecord> paths;
  double seconds = 0.0;  ///< wall time of the simulation and learning
  int threads = 1;
};

/// Identification and comparison, no files.
ComparisonResult run_comparison(const ExperimentOptions& options);

}  // namespace ilc::robot
