// Lifted (n x n) matrices of the signal operators used in ILC.
#pragma once

#include "ilc/system.hpp"

namespace ilc {

/// Lower-triangular Toeplitz matrix with the given first column.
Matrix lower_toeplitz(const Vector& first_column);

/// The zero-phase filter H H^T over n samples, H the lifted matrix of h.
Matrix zero_phase(const TransferFunction& h, Eigen::Index n);

/// The lifted shift-and-gain L = gain * q^shift: (L e)(t) = gain * e(t + shift), with
/// e(t) = 0 outside 0..n-1. shift may be negative (a delay).
Matrix shift_gain(double gain, int shift, Eigen::Index n);

}  // namespace ilc
