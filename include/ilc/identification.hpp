// System identification for ILC design: the ARX model of the closed loop (the paper's (19) was
// found this way with System Identification Toolbox) and an estimate of its error over
// frequency by model error modelling (Ljung), which `check` turns into a robustness test.
#pragma once

#include "ilc/system.hpp"

namespace ilc {

/// ARX orders in System Identification Toolbox's `arx` convention:
///   y(t) + a_1 y(t-1) + ... + a_na y(t-na) = b_1 u(t-nk) + ... + b_nb u(t-nk-nb+1) + e(t).
struct ArxOrders {
  int na = 1;  ///< poles, >= 0
  int nb = 1;  ///< zeros + 1, >= 1
  int nk = 1;  ///< input delay in samples, >= 0
  /// @throws InvalidArgument naming the order (na < 0, nb < 1, nk < 0, any above 100).
  void validate() const;
};

/// An identified ARX model and how well it fits the data it came from.
struct ArxResult {
  /// G(q) = B(q^-1) / A(q^-1): num = [0 (nk times), b_1, ..., b_nb], den = [1, a_1, ..., a_na].
  TransferFunction model;
  Vector theta;  ///< [a_1 .. a_na, b_1 .. b_nb], the least-squares solution
  /// NRMSE fit of the simulated model output (System Identification Toolbox `compare` with an
  /// infinite prediction horizon and zero initial state):
  ///   100 (1 - |y - y_sim| / |y - mean(y)|),  y_sim = G u from rest.
  double fit_percent = 0.0;
  /// The same fit for the one-step-ahead prediction y_hat(t) = phi(t)^T theta (what `arx`
  /// reports as Report.Fit.FitPercent), over the equations used.
  double prediction_fit_percent = 0.0;
  /// Variance of the equation error e(t): |e|^2 / (N_eq - (na + nb)).
  double residual_variance = 0.0;
  Eigen::Index equations = 0;  ///< N_eq = N - max(na, nk + nb - 1), the rows of the regression
};

/// ARX by linear least squares: the regression y(t) = phi(t)^T theta + e(t),
///   phi(t) = [-y(t-1) .. -y(t-na), u(t-nk) .. u(t-nk-nb+1)],
/// over the samples t = max(na, nk + nb - 1) .. N - 1 whose regressors all lie inside the record
/// (no assumption about the signals before it), solved by column-pivoting QR.
/// @throws InvalidArgument when u and y differ in length or hold a non-finite sample, when there
///         are fewer equations than 2 (na + nb), or when the regressors are rank deficient (the
///         input does not excite the model: a constant input, u = 0, ...).
ArxResult identify_arx(const Vector& u, const Vector& y, const ArxOrders& orders);

/// 100 (1 - |y - y_model| / |y - mean(y)|), the NRMSE fit in percent (100 is a perfect fit; it
/// can be negative). @throws InvalidArgument when the sizes differ or y is constant.
double nrmse_fit_percent(const Vector& y, const Vector& y_model);

/// Model error modelling (L. Ljung, "Model validation and model error modeling", 1999): the
/// simulation residual eps = y - G u (from rest) is explained by a FIR model from the input,
///   eps(t) = sum_{j=0}^{order-1} g_e(j) u(t-j) + v(t),     u(t) = 0 for t < 0,
/// fitted by least squares over the whole record. Then G0 ~ G + G_e, and
///   |G0 - G| / |G| ~ |G_e(e^{iw})| / |G(e^{iw})|
/// with the covariance of the FIR estimate, sigma_v^2 (Phi^T Phi)^-1, giving a confidence
/// margin. Valid for open-loop data (u independent of the noise), as from `ilc excite`.
struct ModelErrorOptions {
  int order = 30;       ///< FIR length m, in 1 .. 1000 and at most N / 2
  double sigmas = 2.0;  ///< margin in standard deviations of |G_e| (>= 0; 2 ~ 95 %)
  /// @throws InvalidArgument naming the option.
  void validate() const;
};

struct ModelErrorModel {
  Vector fir;             ///< g_e(0) .. g_e(m-1)
  Matrix covariance;      ///< m x m covariance of fir
  double noise_variance;  ///< sigma_v^2 = |v|^2 / (N - m)
  double sigmas = 2.0;    ///< from the options
};

/// @throws InvalidArgument like identify_arx, and when the input does not excite order m.
ModelErrorModel model_error_model(const TransferFunction& G, const Vector& u, const Vector& y,
                                  const ModelErrorOptions& options = {});

/// The relative error over a frequency grid w_i = pi i / (points - 1), i = 0 .. points-1.
struct ModelErrorBound {
  Vector frequency;  ///< w_i / pi, as a fraction of Nyquist
  Vector relative;   ///< |G_e(e^{iw})| / |G(e^{iw})|
  /// (|G_e| + sigmas sd(G_e)) / |G|, sd^2 = c^T C c + s^T C s with c_j = cos(w j), s_j = sin(w j)
  /// (the variance of the real plus the imaginary part of G_e, C the FIR covariance).
  Vector upper;
};

/// @throws InvalidArgument when points < 2.
ModelErrorBound relative_error_bound(const ModelErrorModel& error, const TransferFunction& G,
                                     int points = 512);

/// max of bound.upper (with_margin) or bound.relative over the grid points with w / pi <= band.
/// @throws InvalidArgument when band is not in (0, 1].
double max_in_band(const ModelErrorBound& bound, double band, bool with_margin = true);

}  // namespace ilc
