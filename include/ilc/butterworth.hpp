// Digital Butterworth low-pass filters.
#pragma once

#include "ilc/system.hpp"

namespace ilc {

/// Butterworth low-pass filter of the given order (1..8) with cutoff as a fraction of the
/// Nyquist frequency (0 < cutoff < 1): the analogue prototype with poles on the unit circle,
/// pre-warped to Omega_c = 2 tan(pi cutoff / 2), mapped by the bilinear transform s =
/// 2(1-q^-1)/(1+q^-1) and scaled to unit static gain. Equals scipy.signal.butter(order, cutoff).
/// @throws InvalidArgument "Butterworth order 9 must be an integer in 1..8", "Butterworth cutoff
///         1.3 must be in (0, 1) as a fraction of Nyquist".
TransferFunction butterworth(int order, double cutoff);

}  // namespace ilc
