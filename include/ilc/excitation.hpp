// Input signals for the identification trial (System Identification Toolbox's `idinput`
// conventions where they exist).
#pragma once

#include <cstdint>

#include "ilc/types.hpp"

namespace ilc {

enum class ExcitationKind {
  prbs,   ///< +-A, a maximum-length sequence (LFSR x^31 + x^28 + 1) held ceil(1/band) samples
  steps,  ///< levels uniform in [-A, A], each held a random ceil(1/band) .. 2 ceil(1/band) samples
  multisine,  ///< sum of sines at the DFT bins k = 1 .. floor(band n / 2), random phases, peak A
};

struct ExcitationOptions {
  Eigen::Index samples = 1000;  ///< n >= 2
  double amplitude = 1.0;       ///< A > 0: every sample lies in [-A, A]
  ExcitationKind kind = ExcitationKind::prbs;
  /// Upper edge of the band, a fraction of Nyquist in (0, 1]: the clock period 1/band of prbs and
  /// steps (idinput's band [0 B]), the highest frequency of a multisine.
  double band = 1.0;
  std::uint64_t seed = 1;
  /// @throws InvalidArgument naming the option (and, for multisine, when band n / 2 < 1: no
  ///         DFT bin inside the band).
  void validate() const;
};

/// The excitation of one channel (axis). Different channels of the same seed give different,
/// reproducible signals. A multisine is periodic in n: its DFT is zero outside the band.
Vector excitation(const ExcitationOptions& options, int channel = 0);

}  // namespace ilc
