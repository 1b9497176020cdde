#include "ilc/robot/true_loop.hpp"

#include <algorithm>
#include <cmath>
#include <ilc/excitation.hpp>
#include <numbers>

namespace ilc::robot {

void TrueLoopSettings::validate() const {
  require(trials >= 2 && trials <= 100, "true-loop trials", trials, "in 2..100");
  require_positive(amplitude, "true-loop amplitude");
  require_in(band, "true-loop band", open(0.0), closed(1.0), "as a fraction of Nyquist");
  require_in(tail, "true-loop tail", closed(0.0), open(1.0), "as a fraction of the trial");
  orders.validate();
  require(smoothing >= 0 && smoothing <= 100, "true-loop smoothing", smoothing, "in 0..100");
  require_in(validation_band, "true-loop validation band", open(0.0), closed(1.0),
             "as a fraction of Nyquist");
  require_positive(tolerance, "true-loop tolerance");
}

namespace {

// X(k) = sum_t x(t) e^{-i 2 pi k t / n}, k = 0 .. floor(n / 2), by a direct sum (O(n^2), a few
// ms at these n) with the twiddle factor advanced by multiplication and evaluated afresh every 64
// samples so that rounding does not accumulate.
std::vector<std::complex<double>> dft_half(const Vector& x) {
  const Eigen::Index n = x.size();
  const Eigen::Index bins = n / 2 + 1;
  std::vector<std::complex<double>> X(static_cast<std::size_t>(bins));
  for (Eigen::Index k = 0; k < bins; ++k) {
    const double w = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
    const std::complex<double> step = std::polar(1.0, -w);
    std::complex<double> acc = 0.0, twiddle = 1.0;
    for (Eigen::Index t = 0; t < n; ++t) {
      acc += x[t] * twiddle;
      twiddle *= step;
      if (t % 64 == 63) twiddle = std::polar(1.0, -w * static_cast<double>(t + 1));  // no drift
    }
    X[static_cast<std::size_t>(k)] = acc;
  }
  return X;
}

}  // namespace

SpectralEstimate spectral_estimate(const std::vector<Vector>& u, const std::vector<Vector>& y,
                                   int half_width) {
  if (u.empty() || u.size() != y.size())
    throw InvalidArgument("spectral estimate: " + std::to_string(u.size()) + " inputs and " +
                          std::to_string(y.size()) +
                          " outputs, expected the same number, at least one");
  require(half_width >= 0, "spectral estimate half width", half_width, ">= 0");
  const Eigen::Index n = u.front().size();
  for (std::size_t j = 0; j < u.size(); ++j) {
    if (u[j].size() != n || y[j].size() != n || n < 4)
      throw InvalidArgument("spectral estimate: record " + std::to_string(j) + " has lengths " +
                            std::to_string(u[j].size()) + " and " + std::to_string(y[j].size()) +
                            ", expected " + std::to_string(n) + " each (at least 4)");
  }
  const std::size_t bins = static_cast<std::size_t>(n / 2 + 1);
  std::vector<std::complex<double>> cross(bins, 0.0);
  std::vector<double> power(bins, 0.0);
  for (std::size_t j = 0; j < u.size(); ++j) {
    const auto U = dft_half(u[j]);
    const auto Y = dft_half(y[j]);
    for (std::size_t k = 0; k < bins; ++k) {
      cross[k] += Y[k] * std::conj(U[k]);
      power[k] += std::norm(U[k]);
    }
  }
  SpectralEstimate e;
  const auto m = static_cast<std::size_t>(half_width);
  for (std::size_t k = 1; k < bins; ++k) {
    std::complex<double> c = 0.0;
    double p = 0.0;
    for (std::size_t l = k > m ? k - m : 1; l <= std::min(bins - 1, k + m); ++l) {
      c += cross[l];
      p += power[l];
    }
    if (p <= 0.0) continue;  // no excitation in these bins
    e.omega.push_back(2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n));
    e.response.push_back(c / p);
  }
  return e;
}

Deviation deviation_from(const TransferFunction& G, const SpectralEstimate& estimate, double band) {
  std::vector<double> d;
  for (std::size_t i = 0; i < estimate.omega.size(); ++i) {
    if (estimate.omega[i] > band * std::numbers::pi) continue;
    const std::complex<double> p = estimate.response[i];
    d.push_back(std::abs(frequency_response(G, estimate.omega[i]) - p) / std::abs(p));
  }
  Deviation r;
  r.bins = static_cast<int>(d.size());
  if (d.empty()) return r;
  r.max = *std::max_element(d.begin(), d.end());
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  r.median = d[d.size() / 2];
  return r;
}

TrueLoop fit_true_loop(const std::vector<Vector>& u, const std::vector<Vector>& y,
                       const TrueLoopSettings& settings) {
  settings.validate();
  if (u.size() < 2 || u.size() != y.size())
    throw InvalidArgument("true loop: " + std::to_string(u.size()) + " inputs and " +
                          std::to_string(y.size()) +
                          " outputs, expected the same number, at least 2");
  TrueLoop t;
  const ArxResult arx = identify_arx(u.front(), y.front(), settings.orders);
  t.fit = arx.model;
  t.fit_percent = arx.fit_percent;
  t.spectral = spectral_estimate(std::vector<Vector>(u.begin() + 1, u.end()),
                                 std::vector<Vector>(y.begin() + 1, y.end()), settings.smoothing);
  t.deviation = deviation_from(t.fit, t.spectral, settings.validation_band);
  return t;
}

Vector true_loop_excitation(Eigen::Index n, const TrueLoopSettings& settings, std::uint64_t seed) {
  ExcitationOptions o;
  o.samples = n;
  o.amplitude = settings.amplitude;
  o.kind = ExcitationKind::prbs;
  o.band = settings.band;
  o.seed = seed;
  Vector u = excitation(o);
  const auto zero = static_cast<Eigen::Index>(settings.tail * static_cast<double>(n));
  u.tail(zero).setZero();
  return u;
}

std::complex<double> trial_map_response_at(const TrialMap& map, std::complex<double> p,
                                           double omega, double kappa) {
  const std::complex<double> t0 =
      trial_map_response(map, TransferFunction::gain(0.0), omega, kappa);
  const std::complex<double> t1 =
      trial_map_response(map, TransferFunction::gain(1.0), omega, kappa);
  return t0 + p * (t1 - t0);
}

double spectral_map_norm(const TrialMap& map, const SpectralEstimate& estimate, double kappa_lo,
                         double kappa_hi, double* omega_at) {
  double best = -1.0;
  for (double kappa : {kappa_lo, kappa_hi}) {
    for (std::size_t i = 0; i < estimate.omega.size(); ++i) {
      const double v =
          std::abs(trial_map_response_at(map, estimate.response[i], estimate.omega[i], kappa));
      if (v > best) {
        best = v;
        if (omega_at) *omega_at = estimate.omega[i];
      }
    }
  }
  return best;
}

}  // namespace ilc::robot
