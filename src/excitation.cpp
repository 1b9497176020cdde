#include "ilc/excitation.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace ilc {
namespace {

/// splitmix64 (Steele, Lea, Flood 2014): well-mixed seeds per channel.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

Eigen::Index hold_samples(double band) {
  return static_cast<Eigen::Index>(std::ceil(1.0 / band - 1e-12));
}

}  // namespace

void ExcitationOptions::validate() const {
  if (samples < 2) {
    throw InvalidArgument("excitation samples " + std::to_string(samples) + " must be >= 2");
  }
  require(std::isfinite(amplitude) && amplitude > 0.0, "excitation amplitude", amplitude,
          "a finite number > 0");
  require(std::isfinite(band) && band > 0.0 && band <= 1.0, "excitation band", band,
          "a fraction of Nyquist in (0, 1]");
  if (kind == ExcitationKind::multisine &&
      std::floor(band * static_cast<double>(samples) / 2.0) < 1.0) {
    throw InvalidArgument("excitation band " + format_value(band) + " holds no frequency of a " +
                          std::to_string(samples) + "-sample multisine, expected band >= " +
                          format_value(2.0 / static_cast<double>(samples)));
  }
}

Vector excitation(const ExcitationOptions& o, int channel) {
  o.validate();
  const Eigen::Index n = o.samples;
  const std::uint64_t seed = mix(o.seed ^ mix(static_cast<std::uint64_t>(channel) + 1));
  Vector u(n);
  switch (o.kind) {
    case ExcitationKind::prbs: {
      constexpr std::uint32_t mask = 0x7FFFFFFFu;
      std::uint32_t state = static_cast<std::uint32_t>(seed) & mask;
      if (state == 0) state = 1;
      const Eigen::Index hold = hold_samples(o.band);
      double level = 0.0;
      for (Eigen::Index t = 0; t < n; ++t) {
        if (t % hold == 0) {
          const std::uint32_t bit = ((state >> 30) ^ (state >> 27)) & 1u;  // x^31 + x^28 + 1
          state = ((state << 1) | bit) & mask;
          level = bit ? o.amplitude : -o.amplitude;
        }
        u[t] = level;
      }
      break;
    }
    case ExcitationKind::steps: {
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> level(-o.amplitude, o.amplitude);
      const Eigen::Index h = hold_samples(o.band);
      std::uniform_int_distribution<Eigen::Index> hold(h, 2 * h);
      for (Eigen::Index t = 0; t < n;) {
        const double v = level(rng);
        const Eigen::Index end = std::min(n, t + hold(rng));
        for (; t < end; ++t) u[t] = v;
      }
      break;
    }
    case ExcitationKind::multisine: {
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
      const auto bins =
          static_cast<Eigen::Index>(std::floor(o.band * static_cast<double>(n) / 2.0));
      u.setZero();
      for (Eigen::Index k = 1; k <= bins; ++k) {
        const double phi = phase(rng), w = 2.0 * std::numbers::pi * static_cast<double>(k) / n;
        for (Eigen::Index t = 0; t < n; ++t) u[t] += std::cos(w * static_cast<double>(t) + phi);
      }
      u *= o.amplitude / u.cwiseAbs().maxCoeff();
      // Scaling can round one sample a hair above A; the promise is |u| <= A.
      u = u.cwiseMin(o.amplitude).cwiseMax(-o.amplitude);
      break;
    }
  }
  return u;
}

}  // namespace ilc
