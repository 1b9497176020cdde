// One axis of a machine as a front end drives it: the algorithm contract z = y - r, the
// decision which input was applied, the safety limits and the divergence watchdog, in one place
// for the command-line tool, the Python binding and any controller integration.
#pragma once

#include <memory>
#include <optional>

#include "ilc/algorithms.hpp"
#include "ilc/limits.hpp"
#include "ilc/watchdog.hpp"

namespace ilc {

/// Everything an axis carries from one trial to the next. A value with exact `==`, saved by
/// state_io.hpp.
struct AxisState {
  LearningState learning;  ///< the algorithm's state before trial k (learning.u = u_k computed)
  Vector output;           ///< u_k as sent in trial k (after the limits): the default applied input
  WatchdogState watchdog;  ///< the watchdog's memory

  friend bool operator==(const AxisState& a, const AxisState& b);
  friend bool operator!=(const AxisState& a, const AxisState& b) { return !(a == b); }
};

/// Scratch memory of AxisLearner::update, reused across trials (see StepWorkspace).
struct AxisWorkspace {
  StepWorkspace step;  ///< the algorithm's workspace
  Vector z;            ///< z_k = y_k - r (with a reference only; without one z_k is y_k)
  LearningState next;  ///< the candidate state, swapped in on success
  Vector output;       ///< u_{k+1} after the limits, swapped in on success
};

/// What one update of an axis did.
struct AxisUpdate {
  TrialReport report;            ///< the algorithm's report of trial k (norms of z_k = y_k - r)
  Vector output;                 ///< u_{k+1} as sent: the algorithm's u_{k+1} after the limits
  ClipReport clip;               ///< what the limits changed
  WatchdogVerdict watchdog;      ///< the watchdog on |z_k|_2
  bool applied_differs = false;  ///< the applied input differed (bitwise) from u_k computed
  bool committed = false;        ///< the state moved to trial k+1 (false only when refused)
};

/// One SISO axis: an algorithm, an optional reference r, input limits and a watchdog.
///
/// | symbol     | size | meaning                                                        |
/// |------------|------|----------------------------------------------------------------|
/// | y_measured | n    | y_k, the raw measured output of trial k                        |
/// | reference  | n    | r; z_k = y_k - r (z_k = y_k when there is none)                 |
/// | applied    | n    | u_k^applied; nullptr means state.output, the input sent         |
/// | output     | n    | u_{k+1} after the limits, relative to u_k^applied               |
///
/// Immutable once built; one learner may serve many axis states and threads (each with its own
/// workspace).
class AxisLearner {
 public:
  struct Options {
    std::optional<Vector> reference;  ///< r (n samples, finite); none: z = y
    InputLimits limits;               ///< bounds on u_{k+1}
    WatchdogOptions watchdog;         ///< divergence watchdog
  };

  /// @throws InvalidArgument when algorithm is null, the reference does not have n finite
  ///         samples, or the limits or watchdog options are invalid.
  explicit AxisLearner(std::shared_ptr<const LearningAlgorithm> algorithm, Options options = {});

  const LearningAlgorithm& algorithm() const { return *algorithm_; }
  const std::shared_ptr<const LearningAlgorithm>& algorithm_ptr() const { return algorithm_; }
  const std::optional<Vector>& reference() const { return options_.reference; }
  const InputLimits& limits() const { return options_.limits; }
  const DivergenceWatchdog& watchdog() const { return watchdog_; }
  Eigen::Index samples() const { return algorithm_->samples(); }

  /// k = 0: the algorithm's initial state, output = u_0 bounded by u_max (there is no applied
  /// input to limit the change against), a fresh watchdog.
  AxisState initial_state() const;
  /// @throws InvalidArgument when the learning state does not fit the algorithm, the output
  ///         does not have n finite samples or the watchdog state is impossible (growth < 0).
  void validate(const AxisState& state) const;

  /// Learns from trial k:
  ///  1. z_k = y_measured - r;
  ///  2. u_k^applied = *applied, or state.output when applied is null; it is passed to the
  ///     algorithm only when it differs bitwise from state.learning.u;
  ///  3. the algorithm's step gives u_{k+1};
  ///  4. the limits bound u_{k+1} against u_k^applied (InputLimits::apply);
  ///  5. the watchdog judges |z_k|_2.
  /// When the watchdog refuses (policy refuse and diverging), the result says so and `state`
  /// is left unchanged (committed = false); otherwise state moves to trial k+1 with
  /// output = the limited u_{k+1}. Strong guarantee: on any exception `state` is unchanged.
  /// @throws InvalidArgument when state is invalid, or y_measured or *applied does not have n
  ///         finite samples ("measured signal sample 3 is nan, expected a finite number").
  AxisUpdate update(AxisState& state, const Vector& y_measured, const Vector* applied,
                    AxisWorkspace& workspace) const;
  /// The same with a workspace of its own.
  AxisUpdate update(AxisState& state, const Vector& y_measured,
                    const Vector* applied = nullptr) const;

 private:
  std::shared_ptr<const LearningAlgorithm> algorithm_;
  Options options_;
  DivergenceWatchdog watchdog_;
};

}  // namespace ilc
