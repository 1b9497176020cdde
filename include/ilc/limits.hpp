// Safety limits on the input sent to the machine: a bound on |u| and on the change of u from
// the input applied in the previous trial.
#pragma once

#include <optional>

#include "ilc/types.hpp"

namespace ilc {

/// What InputLimits::apply did to one input signal.
struct ClipReport {
  Eigen::Index du_clipped = 0;   ///< samples moved to satisfy |u[t] - applied[t]| <= du_max
  Eigen::Index u_clipped = 0;    ///< samples moved to satisfy |u[t]| <= u_max
  Eigen::Index du_violated = 0;  ///< samples where u_max won and |u[t] - applied[t]| > du_max
  double largest_u = 0.0;        ///< max_t |u[t]| before clipping
  double largest_change = 0.0;   ///< max_t |u[t] - applied[t]| before clipping
  std::optional<Eigen::Index> first_clipped;  ///< the first sample moved by either bound

  bool clipped() const { return du_clipped + u_clipped > 0; }
};

/// Bounds on the input u_{k+1} sent to the machine, given the input u_k^applied of trial k:
///   |u_{k+1}[t] - applied[t]| <= du_max   and   |u_{k+1}[t]| <= u_max   for every t.
/// Either bound may be absent. Both hold exactly as a controller checks them in double:
/// after apply, `std::abs(u[t] - applied[t]) <= du_max` and `std::abs(u[t]) <= u_max` are true.
///
/// Order: the change from `applied` is limited first, then |u|. When both cannot hold
/// (|applied[t]| > u_max + du_max, e.g. the applied input was edited beyond u_max), u_max wins:
/// u[t] = +-u_max and the sample is counted in ClipReport::du_violated.
struct InputLimits {
  std::optional<double> u_max;   ///< bound on |u| (> 0)
  std::optional<double> du_max;  ///< bound on |u - applied| (> 0)

  /// True when at least one bound is set.
  bool any() const { return u_max.has_value() || du_max.has_value(); }
  /// @throws InvalidArgument "u_max <v> must be a finite number > 0" (and du_max alike).
  void validate() const;
  /// Moves each sample of u to the nearest value (in the double grid, toward applied) that
  /// satisfies the bounds; returns what was clipped.
  /// @throws InvalidArgument when the limits are invalid, when u and applied differ in length
  ///         ("applied input has 3 samples, expected 4") or hold a non-finite sample.
  ClipReport apply(const Vector& applied, Vector& u) const;
};

}  // namespace ilc
