// The simulated machine shared by examples 1 and 2.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ilc/ilc.hpp"

namespace example {

/// The true closed loop G0 = G R: the paper's model (19), G = 0.1 q^-1 / (1 - 0.9 q^-1), times
/// an unmodelled resonance R at 0.3 of Nyquist (pole radius 0.8, damping ratio ~0.23) with unit
/// static gain.
inline ilc::TransferFunction true_plant() {
  const double rho = 0.8, theta = 0.3 * std::numbers::pi;
  const double a1 = -2.0 * rho * std::cos(theta), a2 = rho * rho;
  return ilc::paper::motor_model(1).series(ilc::TransferFunction({1.0 + a1 + a2}, {1.0, a1, a2}));
}

/// A smooth move of 1 rad and back (raised cosine over 80 % of the trial, then rest).
inline ilc::Vector reference(Eigen::Index n) {
  ilc::Vector r(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const double s = static_cast<double>(t) / static_cast<double>(n - 1);
    r[t] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * std::min(1.0, 1.25 * s)));
  }
  return r;
}

}  // namespace example
