// The designs the benchmarks measure.
#pragma once

#include <cmath>
#include <vector>

#include "ilc/ilc.hpp"

namespace bench {

struct Design {
  ilc::TransferFunction G;
  ilc::LqWeights w;
};

/// The paper's design (Section V-C): G = 0.1 q^-1 / (1 - 0.9 q^-1), zeta = 1e3, H a 2nd-order
/// Butterworth at 0.2, delta_g = 0.5; F = G H of order 3.
inline Design paper() { return Design{ilc::paper::motor_model(1), ilc::paper::lq_weights()}; }

/// A heavy design: G of order 4 with two lightly damped pole pairs (|p| = 0.99 and 0.95),
/// b0 = 0, zeta = 1e5, H a 4th-order Butterworth at 0.1; F of order 8.
inline Design heavy() {
  const double r1 = 0.99, r2 = 0.95;
  const std::vector<double> p1{1.0, -2.0 * r1 * std::cos(0.2), r1 * r1};
  const std::vector<double> p2{1.0, -2.0 * r2 * std::cos(0.7), r2 * r2};
  std::vector<double> den(5, 0.0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) den[i + j] += p1[i] * p2[j];
  Design d{ilc::TransferFunction({0.0, 0.02, 0.01, -0.005, 0.002}, den), {}};
  d.w.zeta = 1e5;
  d.w.H = ilc::butterworth(4, 0.1);
  d.w.delta_g = 0.3;
  return d;
}

}  // namespace bench
