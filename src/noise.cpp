#include "ilc/noise.hpp"

#include <cmath>

namespace ilc {

NoiseEstimate estimate_noise_variance(const std::vector<Vector>& trials) {
  const auto m = static_cast<long>(trials.size());
  require(m >= 2, "number of trials", static_cast<double>(m), "at least 2 (repeated trials)");
  const Eigen::Index n = trials.front().size();
  require(n >= 1, "trial 0 length", static_cast<double>(n), "at least 1 sample");
  for (long j = 0; j < m; ++j)
    require_signal(trials[static_cast<std::size_t>(j)], n, "trial " + std::to_string(j));
  // Two passes per sample (mean, then squared deviations): no cancellation when the repeating
  // part is large against the noise.
  double sum = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    double mean = 0.0;
    for (const Vector& y : trials) mean += y[t];
    mean /= static_cast<double>(m);
    for (const Vector& y : trials) sum += (y[t] - mean) * (y[t] - mean);
  }
  NoiseEstimate e;
  e.degrees = static_cast<long>(n) * (m - 1);
  e.r_n = sum / static_cast<double>(e.degrees);
  e.relative_std = std::sqrt(2.0 / static_cast<double>(e.degrees));
  return e;
}

}  // namespace ilc
