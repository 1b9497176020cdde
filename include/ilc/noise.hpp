// The measurement-noise variance r_n of Algorithm 1, step 2, "from physical insight": estimated
// from repeated trials run with the same input. The repeating part of the output (the response
// to u and the disturbance d) is the same in every trial and cancels; what differs from trial to
// trial is the noise n_k of (1).
#pragma once

#include <vector>

#include "ilc/types.hpp"

namespace ilc {

struct NoiseEstimate {
  double r_n = 0.0;  ///< the estimated variance of n_k(t)
  long degrees = 0;  ///< degrees of freedom of the estimate, n (m - 1)
  /// Relative standard deviation of the estimate for white Gaussian noise, sqrt(2 / degrees).
  double relative_std = 0.0;
};

/// Given m >= 2 trials y_1..y_m of n >= 1 samples each, all with the same input:
///   r_n = sum_t sum_j (y_j(t) - ybar(t))^2 / (n (m - 1)),   ybar(t) = mean_j y_j(t),
/// the pooled unbiased variance across trials. For m = 2 it is the mean square of the
/// difference y_2 - y_1, halved (the difference of two trials carries the noise twice).
/// @throws InvalidArgument when fewer than two trials are given, the lengths differ or are
///         zero, or a sample is not finite.
NoiseEstimate estimate_noise_variance(const std::vector<Vector>& trials);

}  // namespace ilc
