// A group of m coupled axes as a front end drives it (issue 15): the AxisLearner of axis.hpp on
// the stacked signals of mimo_system.hpp (m n samples, axis j at [j n, (j+1) n)), with the
// input limits and the divergence watchdog kept per axis, and the per-axis view of the state
// that a store keeping one record per axis needs.
//
// The group's algorithm is any LearningAlgorithm of m n samples whose operators are the group's
// (MimoKalmanIlc, make_norm_optimal, GradientIlc on make_model_operator(TransferMatrix, n), ...).
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "ilc/algorithms.hpp"
#include "ilc/axis.hpp"
#include "ilc/limits.hpp"
#include "ilc/watchdog.hpp"

namespace ilc {

/// Everything a group carries from one trial to the next. A value with exact `==`.
struct GroupState {
  LearningState learning;               ///< the algorithm's state before trial k (stacked)
  Vector output;                        ///< u_k as sent in trial k (after the limits), stacked
  std::vector<WatchdogState> watchdog;  ///< one per axis

  friend bool operator==(const GroupState& a, const GroupState& b);
  friend bool operator!=(const GroupState& a, const GroupState& b) { return !(a == b); }
};

/// Scratch memory of GroupLearner::update, reused across trials.
struct GroupWorkspace {
  StepWorkspace step;
  Vector z;
  LearningState next;
  Vector output;
};

/// What one update of a group did.
struct GroupUpdate {
  TrialReport report;  ///< the algorithm's report (norms of the stacked z_k)
  /// One per axis j: kappa, p and r_delta of output j (kappa_outputs[j], ... with a per-output
  /// gain; the group's values otherwise), the norms of z_k's channel j, and the group's solver
  /// fields. Its *_outputs vectors are empty.
  std::vector<TrialReport> axes;
  Vector output;                          ///< u_{k+1} as sent (after each axis's limits), stacked
  std::vector<ClipReport> clip;           ///< per axis
  std::vector<WatchdogVerdict> watchdog;  ///< per axis, on |z_k|_2 of its channel
  bool applied_differs = false;           ///< the applied input differed (bitwise) from u_k
  bool committed = false;                 ///< false only when a watchdog refused
};

/// One square group of m axes.
///
/// | symbol     | size | meaning                                                     |
/// |------------|------|-------------------------------------------------------------|
/// | y_measured | m n  | y_k of every axis, stacked                                  |
/// | reference  | m n  | r, stacked; z_k = y_k - r (z_k = y_k when there is none)     |
/// | applied    | m n  | u_k^applied, stacked; nullptr means state.output             |
/// | output     | m n  | u_{k+1} after axis j's limits on channel j                   |
///
/// Immutable once built; one learner may serve many states and threads (each with its own
/// workspace). A group of one axis behaves exactly as AxisLearner.
class GroupLearner {
 public:
  struct Options {
    std::optional<Vector> reference;        ///< r (m n samples, finite); none: z = y
    std::vector<InputLimits> limits;        ///< none (no limits) or one per axis
    std::vector<WatchdogOptions> watchdog;  ///< none (the defaults) or one per axis
  };

  /// @throws InvalidArgument when algorithm is null, axes < 1, the algorithm's samples are not
  ///         a multiple of axes, the reference does not have m n finite samples, limits or
  ///         watchdog has neither 0 nor m entries ("limits has 2 entries, expected 0 or 3 (one
  ///         per axis)"), or an entry is invalid.
  GroupLearner(std::shared_ptr<const LearningAlgorithm> algorithm, int axes, Options options = {});

  const LearningAlgorithm& algorithm() const { return *algorithm_; }
  const std::shared_ptr<const LearningAlgorithm>& algorithm_ptr() const { return algorithm_; }
  int axes() const { return axes_; }
  /// n, the samples of one axis's trial.
  Eigen::Index trial_samples() const { return algorithm_->samples() / axes_; }
  /// m n.
  Eigen::Index samples() const { return algorithm_->samples(); }
  const Options& options() const { return options_; }

  /// k = 0: the algorithm's initial state, output = u_0 with each channel bounded by its axis's
  /// u_max, fresh watchdogs.
  GroupState initial_state() const;
  /// @throws InvalidArgument when the learning state does not fit the algorithm, the output
  ///         does not have m n finite samples, or there is not one possible watchdog state per
  ///         axis.
  void validate(const GroupState& state) const;

  /// Learns from trial k, as AxisLearner::update on the stacked signals, except that
  /// step 4 bounds channel j by limits[j] and step 5 judges |z_k|_2 of channel j by
  /// watchdog[j]. When any axis's watchdog refuses, the whole group refuses and `state` is left
  /// unchanged (committed = false). Strong guarantee: on any exception `state` is unchanged.
  /// @throws InvalidArgument when state is invalid, or y_measured or *applied does not have
  ///         m n finite samples.
  GroupUpdate update(GroupState& state, const Vector& y_measured, const Vector* applied,
                     GroupWorkspace& workspace) const;
  GroupUpdate update(GroupState& state, const Vector& y_measured,
                     const Vector* applied = nullptr) const;

  /// The per-axis view of a group state, one AxisState per axis (for a store that keeps one
  /// record per axis): learning.iteration of the group; u, z_hat, nominal_u, nominal_z and
  /// output sliced to channel j (empty stays empty); p = p_outputs[j] when the state has
  /// p_outputs, the group's p otherwise; p_outputs empty; watchdog[j].
  /// @throws InvalidArgument when the state is invalid or holds a full covariance P (which
  ///         has no per-axis view).
  std::vector<AxisState> split(const GroupState& state) const;
  /// The inverse of split: the channels stacked, p_outputs from the axes' p when the
  /// algorithm's initial state has p_outputs; otherwise the axes' p must be equal ("axis 1 p 2
  /// differs from axis 0 p 3; expected one p for the group's one gain"). join(split(s)) == s.
  /// @throws InvalidArgument when there are not m states, their iterations or member sizes
  ///         differ, or the result is invalid for the algorithm.
  GroupState join(const std::vector<AxisState>& axes) const;

 private:
  std::shared_ptr<const LearningAlgorithm> algorithm_;
  int axes_;
  Options options_;
  std::vector<DivergenceWatchdog> watchdogs_;
};

}  // namespace ilc
