// Identification of the closed-loop motor models, the form of the paper's (19):
//   G(q) = b q^-1 / (1 - a q^-1),  i.e.  y(t) = a y(t-1) + b u(t-1) + e(t),
// fitted by linear least squares (ARX) from one trial with an excitation on the motor's
// position reference.
#pragma once

#include <ilc/system.hpp>
#include <ilc/types.hpp>

#include <cstdint>

namespace ilc::robot {

struct FirstOrderModel {
  double a = 0.0;  ///< pole
  double b = 0.0;  ///< gain of the delayed input
  double residual_rms = 0.0;  ///< rms of the equation error of the fit
  /// b q^-1 / (1 - a q^-1) as num {0, b}, den {1, -a}.
  TransferFunction transfer_function() const;
  double static_gain() const { return b / (1.0 - a); }
};

/// Least-squares fit of y(t) = a y(t-1) + b u(t-1) over t = 1..n-1. Throws InvalidArgument
/// when u and y differ in length, have fewer than 3 samples or are not finite, and
/// std::runtime_error when the regressors are collinear (no excitation).
FirstOrderModel fit_first_order(const Vector& u, const Vector& y);

/// A piecewise-constant random excitation: levels uniform in [-amplitude, amplitude], each held
/// for a random number of samples in [min_hold, max_hold]; the first and last `rest` samples
/// are zero.
Vector random_steps(Eigen::Index n, double amplitude, int min_hold, int max_hold, int rest,
                    std::uint64_t seed);

/// The paper's identified models (19): G1 = G2 = 0.1 q^-1 / (1 - 0.9 q^-1),
/// G3 = 0.13 q^-1 / (1 - 0.87 q^-1).
FirstOrderModel paper_model(int motor);

}  // namespace ilc::robot
