// The divergence watchdog: flags an axis whose error keeps growing from trial to trial.
#pragma once

#include <optional>
#include <string_view>

#include "ilc/types.hpp"

namespace ilc {

/// What the watchdog does when it fires.
enum class WatchdogPolicy {
  warn,    ///< report the divergence, keep learning
  refuse,  ///< report it and refuse the trial (AxisLearner leaves the state unchanged)
};

/// "warn" / "refuse".
std::string_view to_string(WatchdogPolicy policy);

struct WatchdogOptions {
  int after = 3;            ///< consecutive growths that count as divergence (>= 1)
  double tolerance = 0.01;  ///< a trial grows only when |z_k|_2 > (1 + tolerance) |z_{k-1}|_2
  WatchdogPolicy policy = WatchdogPolicy::warn;

  /// @throws InvalidArgument "watchdog after 0 must be at least 1", "watchdog tolerance -1
  ///         must be a finite number >= 0".
  void validate() const;
};

/// The watchdog's memory between trials: a value, saved with the axis (state_io.hpp).
struct WatchdogState {
  int growth = 0;                     ///< consecutive trials up to the last one that grew
  std::optional<double> last_norm_2;  ///< |z|_2 of the last trial observed; none before trial 0

  friend bool operator==(const WatchdogState& a, const WatchdogState& b) {
    return a.growth == b.growth && a.last_norm_2 == b.last_norm_2;
  }
  friend bool operator!=(const WatchdogState& a, const WatchdogState& b) { return !(a == b); }
};

/// The watchdog's judgement of one trial.
struct WatchdogVerdict {
  bool growth = false;     ///< this trial's |z|_2 grew beyond the tolerance
  int growth_count = 0;    ///< consecutive growths including this trial
  bool diverging = false;  ///< growth_count >= after
  bool refuse = false;     ///< diverging and the policy is refuse
};

/// Counts consecutive trials whose |z|_2 grew by more than the relative tolerance:
///   growth_k = |z_k|_2 > (1 + tolerance) |z_{k-1}|_2,   count_k = growth_k ? count_{k-1} + 1 : 0,
/// and calls the axis diverging when count_k >= after. A plateau within the tolerance resets
/// the count, so +1 % per trial is not divergence at the default tolerance.
class DivergenceWatchdog {
 public:
  /// @throws InvalidArgument when the options are invalid.
  explicit DivergenceWatchdog(WatchdogOptions options = {});
  const WatchdogOptions& options() const { return options_; }

  /// The verdict for a trial with error norm |z_k|_2 = norm_2 after `state`; does not change
  /// the state.
  /// @throws InvalidArgument when norm_2 is negative or not finite.
  WatchdogVerdict judge(const WatchdogState& state, double norm_2) const;
  /// judge(), then moves `state` past this trial (strong guarantee).
  /// @throws InvalidArgument as judge().
  WatchdogVerdict observe(WatchdogState& state, double norm_2) const;

 private:
  WatchdogOptions options_;
};

}  // namespace ilc
