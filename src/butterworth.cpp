#include "ilc/butterworth.hpp"

#include <cmath>
#include <complex>
#include <numbers>

namespace ilc {

TransferFunction butterworth(int order, double cutoff) {
  require(order >= 1 && order <= 8, "Butterworth order", order, "an integer in 1..8");
  require_in(cutoff, "Butterworth cutoff", open(0), open(1), "as a fraction of Nyquist");
  using C = std::complex<double>;
  // Pre-warped analogue cutoff for the bilinear map s = (1 - q^-1) / (1 + q^-1).
  const double omega = std::tan(std::numbers::pi * cutoff / 2.0);
  // Analogue prototype poles on the unit circle in the left half plane, scaled by omega, then
  // mapped to the z-plane: z = (1 + s) / (1 - s). All zeros land at z = -1.
  std::vector<C> poly{C(1.0)};  // A(q^-1) coefficients, built from prod (1 - z_k q^-1)
  C gain_den(1.0);
  for (int k = 0; k < order; ++k) {
    const double theta = std::numbers::pi * (2.0 * k + 1.0 + order) / (2.0 * order);
    const C s = omega * std::polar(1.0, theta);
    const C z = (1.0 + s) / (1.0 - s);
    gain_den *= (1.0 - s);
    std::vector<C> next(poly.size() + 1, C(0.0));
    for (std::size_t i = 0; i < poly.size(); ++i) {
      next[i] += poly[i];
      next[i + 1] -= z * poly[i];
    }
    poly = std::move(next);
  }
  // Numerator: gain * (1 + q^-1)^order with gain = omega^order / prod(1 - s_k).
  const double gain = (std::pow(omega, order) / gain_den).real();
  std::vector<double> num(order + 1), den(order + 1);
  double binom = 1.0;
  for (int i = 0; i <= order; ++i) {
    num[i] = gain * binom;
    binom = binom * (order - i) / (i + 1);
    den[i] = poly[i].real();
  }
  return TransferFunction(std::move(num), std::move(den));
}

}  // namespace ilc
