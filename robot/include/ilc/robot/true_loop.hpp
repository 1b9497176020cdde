// The simulated true closed loop of one motor, as `ilc check --plant` wants it (issue 10): the
// response of the motor-side error to the ILC correction u along the experiment's own path,
// measured by differencing trials with the same noise seed (so that the noise cancels), fitted by
// a high-order ARX model and checked against a nonparametric spectral estimate from other trials.
#pragma once

#include <complex>
#include <cstdint>
#include <ilc/analysis.hpp>
#include <ilc/identification.hpp>
#include <ilc/system.hpp>
#include <ilc/types.hpp>
#include <string>
#include <vector>

namespace ilc::robot {

/// How the true loop of each motor is measured and fitted.
struct TrueLoopSettings {
  int trials = 3;  ///< excited trials per motor (>= 2): the first is fitted, the rest
                   ///< give the spectral estimate
  /// rad (motor): the PRBS level of u. Large against the ILC's corrections on purpose: the
  /// motors' Coulomb friction makes the loop nonlinear at small amplitudes (at 5e-3 rad the
  /// ARX fit reaches 56-86 % and its |T| misses the spectral estimate's by up to 5x; at 0.1 rad,
  /// 93-95 % and within 0.15, measured on the default robot).
  double amplitude = 0.1;
  double band = 0.25;  ///< PRBS clock: one level per 1 / band samples (ilc::ExcitationOptions)
  double tail = 0.25;  ///< fraction of the trial at the end with u = 0 (the response decays)
  ArxOrders orders{16, 16, 1};
  int smoothing = 3;             ///< spectral estimate: bins averaged on each side
  double validation_band = 0.2;  ///< w / pi up to which the fit is compared with the estimate
  /// Median relative deviation |P_fit - P_hat| / |P_hat| over the validation band that the
  /// report calls "within tolerance" (it prints the deviation either way; the tests require it).
  double tolerance = 0.1;
  void validate() const;
};

/// A nonparametric frequency-response estimate (ETFE averaged over trials and 2m + 1 bins):
///   P_hat(w_k) = sum_j sum_{|l-k|<=m} Y_j(l) conj(U_j(l)) / sum_j sum_{|l-k|<=m} |U_j(l)|^2,
/// at the DFT frequencies w_k = 2 pi k / n, k = 1 .. floor(n / 2) (Y, U the DFTs of the records).
/// Exact for y = P u when the response of P to u lies inside the record (u zero at the end long
/// enough) and m = 0.
struct SpectralEstimate {
  std::vector<double> omega;                   ///< w_k, rad/sample
  std::vector<std::complex<double>> response;  ///< P_hat(e^{i w_k})
};
/// @throws InvalidArgument when the lists are empty, differ in size or a record pair differs in
///         length, or m < 0.
SpectralEstimate spectral_estimate(const std::vector<Vector>& u, const std::vector<Vector>& y,
                                   int half_width);

/// How far a transfer function is from a spectral estimate for w / pi <= band:
/// the largest and the median of |G(e^{iw}) - P_hat| / |P_hat| over those bins.
struct Deviation {
  double max = 0.0;
  double median = 0.0;
  int bins = 0;
};
Deviation deviation_from(const TransferFunction& G, const SpectralEstimate& estimate, double band);

/// The true loop of one motor in one experiment.
struct TrueLoop {
  std::string experiment;
  int motor = 0;                                       ///< 1..3
  TransferFunction fit = TransferFunction::gain(1.0);  ///< ARX fit to the first excited trial
  double fit_percent = 0.0;                            ///< NRMSE fit on that trial
  SpectralEstimate spectral;                           ///< from the other excited trials
  Deviation deviation;                                 ///< of the fit from the estimate, in band
};

/// Fits the first record pair and estimates the spectrum from the others.
/// @throws InvalidArgument from identify_arx / spectral_estimate (fewer than 2 pairs, ...).
TrueLoop fit_true_loop(const std::vector<Vector>& u, const std::vector<Vector>& y,
                       const TrueLoopSettings& settings);

/// The excitation of one excited trial: PRBS of +-amplitude (ilc::excitation, the band) with the
/// last tail * n samples zero.
Vector true_loop_excitation(Eigen::Index n, const TrueLoopSettings& settings, std::uint64_t seed);

/// T(e^{iw}) of `map` for a true plant whose value at w is p (a spectral estimate), from
/// ilc::trial_map_response: T is affine in the plant's value (analysis.hpp), so
/// T(p) = T(0) + p (T(1) - T(0)).
std::complex<double> trial_map_response_at(const TrialMap& map, std::complex<double> p,
                                           double omega, double kappa);

/// sup over the estimate's bins of |T(P_hat)|, the larger over kappa_lo and kappa_hi; the bin's
/// w in `omega_at`.
double spectral_map_norm(const TrialMap& map, const SpectralEstimate& estimate, double kappa_lo,
                         double kappa_hi, double* omega_at = nullptr);

}  // namespace ilc::robot
