// The job file: what is learned on which axes, with which algorithm and design.
// docs/job-file.md is the reference of every key.
#pragma once

#include <filesystem>
#include <ilc/algorithms.hpp>
#include <ilc/constrained.hpp>
#include <ilc/lq.hpp>
#include <ilc/mimo_algorithms.hpp>
#include <ilc/mimo_system.hpp>
#include <ilc/watchdog.hpp>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ilc::app {

enum class AlgorithmKind {
  adaptive,
  fixed_gain,
  kalman,
  traditional,
  norm_optimal,
  gradient,
  inverse,
  pd,
  model_free
};

std::string_view to_string(AlgorithmKind kind);
/// adaptive, fixed_gain, kalman: the paper's Kalman-filter algorithms (zeta, p0, r_n, ...).
bool is_kalman(AlgorithmKind kind);
/// The algorithm needs the job's `model` (all but traditional, pd and model_free).
bool needs_model(AlgorithmKind kind);
/// The algorithm takes `constraints:` (norm_optimal and the Kalman-filter algorithms).
bool takes_constraints(AlgorithmKind kind);

struct FilterSpec {
  int order = 2;
  double cutoff = 0.2;  ///< fraction of Nyquist, in (0, 1)
};

/// One axis of the job, as written in the file (validated ranges, defaults filled in).
struct AxisSpec {
  std::string name;
  std::optional<std::string> reference;  ///< path relative to the job file
  std::vector<double> num, den;          ///< G(q) in powers of q^-1 (needs_model; empty when
                                         ///< an optional model is not given)
  AlgorithmKind algorithm = AlgorithmKind::adaptive;
  double zeta = 1.0;
  std::optional<FilterSpec> weight_filter;
  double p0 = 1e4;
  double r_n = 5e-5;
  double r_delta_d = 1e-6;
  double delta_g = 0.0;
  double kappa = 0.99;
  std::optional<FilterSpec> q_filter;
  double l_gain = 1.0;
  int l_shift = 0;
  // The families of docs/algorithms.md (norm_optimal, gradient, inverse, pd).
  double error_weight = 1.0;   ///< norm_optimal W
  double input_weight = 0.0;   ///< norm_optimal rho
  double change_weight = 1.0;  ///< norm_optimal lambda
  std::optional<double> step;  ///< gradient beta; none: steepest descent
  double gain = 0.5;           ///< inverse gamma
  double kp = 1.0, kd = 0.0;   ///< pd gains
  int shift = 1;               ///< pd shift s
  double alpha = 1.0;          ///< model_free alpha (the adjoint perturbation)
  double mf_step = 1.0;        ///< model_free step beta
  /// `constraints: {u_min, u_max, du_max}` (norm_optimal, Kalman family): u_{k+1} is the
  /// constrained optimum. Apart from the safety clamp u_max / du_max below.
  std::optional<ilc::InputConstraints> constraints;
  /// `constraints.max_iterations`: the QP's budget of products with Q^-1 (none: qp_options'
  /// default, scaled with n).
  std::optional<long> qp_max_iterations;
  ilc::Backend backend = ilc::Backend::automatic;
  std::optional<double> u_max;
  std::optional<double> du_max;
  int diverge_after = 3;
  ilc::WatchdogPolicy diverge_policy =
      ilc::WatchdogPolicy::warn;  ///< refuse: exit 1, nothing recorded
  /// "axes[i] (name)" and the line of the axis and of each key, for messages.
  std::string label;
  int line = 0;
  std::map<std::string, int> key_lines;
};

/// A group of coupled axes learned together (`groups:` in the job file, issue 15): one square
/// transfer matrix over the listed axes, whose order is the order of the model's rows (outputs)
/// and columns (inputs) and of the channels of the stacked signals (ilc/mimo_system.hpp).
///
/// The group carries the learning keys (algorithm, zeta, weight_filter, p0, r_n, r_delta_d,
/// delta_g, kappa, backend, error_weight, input_weight, change_weight, step, gain, q_filter,
/// gain_structure); its axes keep name, reference, u_max, du_max, diverge_after and
/// diverge_policy, and a learning key on a grouped axis is an error naming the group.
struct GroupSpec {
  std::string name;
  std::vector<int> axes;  ///< indices into Job::axes, in the model's order (at least 2, each axis
                          ///< in at most one group)
  /// The model: `model: {transfer: [[{num, den}, ...], ...]}`, or `model: {A, B, C, D}`
  /// converted by TransferMatrix::from_state_space. Always set after parse_job.
  std::optional<ilc::TransferMatrix> model;
  /// The learning keys as an axis would hold them (num and den empty; r_n unused: see r_n).
  AxisSpec design;
  /// `r_n`: one value for every output, or one per output (per_output gain only).
  std::vector<double> r_n{5e-5};
  /// `gain_structure: per_output | scalar` (Kalman family; default per_output).
  ilc::GainStructure gain_structure = ilc::GainStructure::per_output;
  /// "groups[i] (name)" and the line of the group and of each key, for messages.
  std::string label;
  int line = 0;
  std::map<std::string, int> key_lines;
};

struct Job {
  std::string source;  ///< the job file's name as given, for messages
  long samples = 0;    ///< n
  std::optional<double> sample_time;
  bool time_column = false;  ///< write a leading time column into output files
  std::vector<AxisSpec> axes;
  std::vector<GroupSpec> groups;  ///< `groups:`; axes outside every group are learned alone
  /// Keys that the axis's algorithm does not use (kept so that a job can switch algorithms):
  /// one message each, printed by `ilc init`.
  std::vector<std::string> warnings;
  std::vector<std::string> axis_names() const;
  /// The index into `groups` of the group axis `axis` belongs to; nullopt for a SISO axis.
  std::optional<std::size_t> group_of(std::size_t axis) const;
};

/// Parses and validates a job. Throws InputError "<source>:<line>: <key>: <problem>, expected
/// <what>" for YAML syntax errors, unknown or misspelled keys, wrong types and values out of
/// range.
Job parse_job(const std::string& yaml_text, const std::string& source);

/// The most samples `backend: dense` takes: its design forms n x n matrices in O(n^3) (0.69 s
/// CPU at 2000 samples on the development machine, 29 s wall at 5000) and is built again by
/// every update, so larger trials are refused with a message that names the structured backend.
inline constexpr Eigen::Index max_dense_samples = 2000;

/// Builds the library algorithm of one axis. Library InvalidArgument errors are rethrown as
/// InputError prefixed with the job file, the line and the axis; so is `backend: dense` above
/// max_dense_samples.
std::unique_ptr<ilc::LearningAlgorithm> make_algorithm(const Job& job, const AxisSpec& axis);

/// Builds the library algorithm of one group on stacked signals (m n samples): MimoKalmanIlc
/// (adaptive, fixed_gain, kalman), make_norm_optimal, GradientIlc on the group's model operator,
/// or the group inverse when the library has it. Errors as make_algorithm, naming the group.
std::unique_ptr<ilc::LearningAlgorithm> make_group_algorithm(const Job& job,
                                                            const GroupSpec& group);

}  // namespace ilc::app
