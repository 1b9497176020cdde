// Linear operators on trial signals (R^n -> R^n), either as dense lifted matrices or as
// filters applied in O(n). Used for the Q and L filters of the traditional ILC (14).
#pragma once

#include <memory>

#include "ilc/system.hpp"

namespace ilc {

class SignalOperator {
 public:
  virtual ~SignalOperator() = default;
  /// Number of samples n of the signals it maps.
  virtual Eigen::Index samples() const = 0;
  /// out = Op x. Sizes are checked by the caller (the algorithms); a wrong length is undefined.
  virtual Vector apply(const Vector& x) const = 0;
  /// The lifted matrix of the operator (the dense reference).
  virtual Matrix matrix() const = 0;
};

using SignalOperatorPtr = std::shared_ptr<const SignalOperator>;

/// A given n x n matrix.
/// @throws InvalidArgument when it is not square with n >= 2 or has a non-finite entry.
SignalOperatorPtr matrix_operator(Matrix m);
/// Causal filtering with f over n samples: the lifted lower-triangular Toeplitz matrix.
/// The factories below throw InvalidArgument "samples n 1 must be at least 2" for n < 2, and
/// "L gain inf must be a finite number" for a non-finite gain.
SignalOperatorPtr causal_filter(TransferFunction f, Eigen::Index n);
/// The zero-phase filter H H^T: time-reversed filtering with h, then causal filtering with h.
SignalOperatorPtr zero_phase_filter(TransferFunction h, Eigen::Index n);
/// (L e)(t) = gain * (f e)(t + shift), e = 0 outside 0..n-1; f = 1 when omitted.
SignalOperatorPtr shifted_filter(double gain, int shift, Eigen::Index n);
SignalOperatorPtr shifted_filter(double gain, int shift, TransferFunction f, Eigen::Index n);

}  // namespace ilc
