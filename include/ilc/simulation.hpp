// Simulation harness: K trials of a learning algorithm against a true plant.
//
//   z_k = G0 (u_k + r) - r + d_k      (reference r; r = 0: z_k = G0 u_k + d_k, Fig. 1)
//   d_{k+1} = d_k + Delta_d,k,  Delta_d,k(t) ~ N(0, r_delta_d) white
//   y_k = z_k + n_k,            n_k(t) ~ N(0, r_n) white
#pragma once

#include <cstdint>
#include <vector>

#include "ilc/algorithms.hpp"

namespace ilc {

struct SimulationOptions {
  int trials = 10;
  Vector disturbance;      ///< d_0 (length n); zero when empty
  Vector reference;        ///< r (length n); none when empty
  double r_delta_d = 0.0;  ///< true variance of Delta_d,k(t)
  double r_n = 0.0;        ///< true variance of n_k(t)
  std::uint64_t seed = 1;
};

/// One trial of the harness.
struct TrialRecord {
  TrialReport report;    ///< what the algorithm reported (norms of the measured y_k)
  double true_norm_inf;  ///< |z_k|_inf without measurement noise
  double true_norm_2;
};

/// Runs options.trials trials from algorithm.initial_state() against the plant G0.
/// @throws InvalidArgument when trials < 0, a true variance is not a finite variance >= 0, the
///         disturbance or reference does not have n finite samples.
std::vector<TrialRecord> simulate(const LearningAlgorithm& algorithm, const TransferFunction& G0,
                                  const SimulationOptions& options);

}  // namespace ilc
