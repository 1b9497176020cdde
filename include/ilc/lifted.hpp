// Lifted (n x n) matrices of the signal operators used in ILC.
#pragma once

#include "ilc/system.hpp"

namespace ilc {

/// Lower-triangular Toeplitz matrix with the given first column.
Matrix lower_toeplitz(const Vector& first_column);

// Names: a concept has one name, and the suffix says the representation: `*_matrix` the
// dense lifted matrix here, `*_filter` the O(n) SignalOperator of operators.hpp
// (zero_phase_matrix / zero_phase_filter, shifted_matrix / shifted_filter).

/// The zero-phase filter H H^T over n samples, H the lifted matrix of h.
Matrix zero_phase_matrix(const TransferFunction& h, Eigen::Index n);

/// The lifted shift-and-gain L = gain * q^shift: (L e)(t) = gain * e(t + shift), with
/// e(t) = 0 outside 0..n-1. shift may be negative (a delay).
/// @throws InvalidArgument "L gain inf must be a finite number".
Matrix shifted_matrix(double gain, int shift, Eigen::Index n);

}  // namespace ilc
