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

/// The excitation of a group of m axes at once, n x m (column j: input j), with channels that
/// are uncorrelated by construction, so that the regression of each output on all inputs
/// (identify_mimo_arx) is well conditioned. Independent channels (excitation(options, j)) are
/// uncorrelated only on average: over a record their cross-correlation is of the order
/// 1 / sqrt(clocks) (measured in docs/mimo-identification.md, e.g. 0.07 at lag 0 and 0.31 at the
/// worst lag for a prbs of 200 clocks). The normalised circular cross-correlation over a period
/// of P samples is r_ab(tau) = sum_t u_a(t) u_b((t + tau) mod P) / (P A_a A_b), A the peaks.
///   multisine: channel j takes the DFT bins k = 1 .. floor(band n / 2) with (k - 1) mod m = j
///              (random phases, peak A): disjoint spectra, r_ab(tau) = 0 for every lag tau over
///              the period P = n (to rounding). Needs at least m bins in the band.
///   prbs:      one maximum-length sequence of degree d (period L = 2^d - 1 clocks, the largest
///              with L h <= n, h = ceil(1/band) samples a clock), channel j shifted circularly by
///              j S clocks, S = floor(L / m), and repeated to fill n: over one period P = L h,
///              |r_ab(tau)| = 1 / L exactly for |tau| <= (S - 1) h, and every sample is +-A.
///              Needs L >= m.
///   steps:     the same random hold lengths for every channel; the levels of the segments are
///              made orthogonal to each other and to the constant (Gram-Schmidt weighted by the
///              segment lengths) and scaled to peak A: over the record (P = n), r_ab(0) = 0 and
///              each channel has zero mean (to rounding); r_ab(tau != 0) is not bounded.
///              Needs at least m + 1 segments.
/// Every sample lies in [-A, A]; with m = 1 a multisine equals excitation(options, 0).
/// @throws InvalidArgument for invalid options, channels < 1, or too few bins, clocks or
///         segments for m channels (naming the number and what m needs).
Matrix excitation_group(const ExcitationOptions& options, int channels);

/// P, the samples over which excitation_group's bound holds: L h for prbs, n otherwise. A record
/// of whole periods (samples = a multiple of P for prbs) has the bound over the record.
/// @throws InvalidArgument as excitation_group.
Eigen::Index excitation_group_period(const ExcitationOptions& options, int channels);

}  // namespace ilc
