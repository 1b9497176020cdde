#include "ilc/excitation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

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

// ---------------------------------------------------------------------------------------------
// Groups of uncorrelated channels (issue 15).
namespace ilc {
namespace {

/// Feedback taps of a maximum-length Fibonacci LFSR of each degree 2 .. 31 (the primitive
/// trinomials and pentanomials of Xilinx XAPP052); the tests check the period 2^d - 1 for
/// d <= 22.
const std::vector<int>& lfsr_taps(int degree) {
  static const std::vector<std::vector<int>> taps{{},
                                                  {},
                                                  {2, 1},
                                                  {3, 2},
                                                  {4, 3},
                                                  {5, 3},
                                                  {6, 5},
                                                  {7, 6},
                                                  {8, 6, 5, 4},
                                                  {9, 5},
                                                  {10, 7},
                                                  {11, 9},
                                                  {12, 6, 4, 1},
                                                  {13, 4, 3, 1},
                                                  {14, 5, 3, 1},
                                                  {15, 14},
                                                  {16, 15, 13, 4},
                                                  {17, 14},
                                                  {18, 11},
                                                  {19, 6, 2, 1},
                                                  {20, 17},
                                                  {21, 19},
                                                  {22, 21},
                                                  {23, 18},
                                                  {24, 23, 22, 17},
                                                  {25, 22},
                                                  {26, 6, 2, 1},
                                                  {27, 5, 2, 1},
                                                  {28, 25},
                                                  {29, 27},
                                                  {30, 6, 4, 1},
                                                  {31, 28}};
  return taps[degree];
}

struct Mls {
  int degree = 0;
  Eigen::Index period = 0;  ///< L = 2^d - 1 clocks
};

Mls group_mls(const ExcitationOptions& o, int channels) {
  const Eigen::Index h = hold_samples(o.band);
  Mls best;
  for (int d = 2; d <= 31; ++d) {
    const Eigen::Index L = (Eigen::Index{1} << d) - 1;
    if (L * h > o.samples) break;
    best = {d, L};
  }
  if (best.degree == 0 || best.period < channels) {
    throw InvalidArgument("excitation samples " + std::to_string(o.samples) +
                          " hold a prbs period of " + std::to_string(best.period) + " clocks of " +
                          std::to_string(h) + " samples, expected at least " +
                          std::to_string(std::max(3, channels)) + " clocks for " +
                          std::to_string(channels) + " channels");
  }
  return best;
}

/// The ends of the segments of a steps group, drawn from rng.
std::vector<Eigen::Index> group_steps(const ExcitationOptions& o, int channels,
                                      std::mt19937_64& rng) {
  const Eigen::Index n = o.samples, h = hold_samples(o.band);
  std::uniform_int_distribution<Eigen::Index> hold(h, 2 * h);
  std::vector<Eigen::Index> ends;
  for (Eigen::Index t = 0; t < n;) {
    t = std::min(n, t + hold(rng));
    ends.push_back(t);
  }
  if (static_cast<Eigen::Index>(ends.size()) < channels + 1) {
    throw InvalidArgument("excitation steps: " + std::to_string(n) + " samples hold " +
                          std::to_string(ends.size()) + " steps, expected at least " +
                          std::to_string(channels + 1) + " for " + std::to_string(channels) +
                          " channels (a larger band)");
  }
  return ends;
}

Eigen::Index multisine_bins(const ExcitationOptions& o, int channels) {
  const auto bins =
      static_cast<Eigen::Index>(std::floor(o.band * static_cast<double>(o.samples) / 2.0));
  if (bins < channels) {
    throw InvalidArgument("excitation band " + format_value(o.band) + " holds " +
                          std::to_string(bins) + " frequencies of a " + std::to_string(o.samples) +
                          "-sample multisine, expected at least " + std::to_string(channels) +
                          " (one per channel)");
  }
  return bins;
}

void require_channels(int channels) {
  if (channels < 1) {
    throw InvalidArgument("excitation channels " + std::to_string(channels) + " must be >= 1");
  }
}

}  // namespace

Eigen::Index excitation_group_period(const ExcitationOptions& o, int channels) {
  o.validate();
  require_channels(channels);
  if (o.kind == ExcitationKind::prbs) return group_mls(o, channels).period * hold_samples(o.band);
  if (o.kind == ExcitationKind::multisine) {
    multisine_bins(o, channels);
  } else {
    std::mt19937_64 rng(mix(o.seed ^ mix(0)));
    group_steps(o, channels, rng);
  }
  return o.samples;
}

Matrix excitation_group(const ExcitationOptions& o, int channels) {
  o.validate();
  require_channels(channels);
  const Eigen::Index n = o.samples, m = channels;
  Matrix u = Matrix::Zero(n, m);
  switch (o.kind) {
    case ExcitationKind::multisine: {
      const Eigen::Index bins = multisine_bins(o, channels);
      for (Eigen::Index j = 0; j < m; ++j) {
        // The phases drawn as excitation(o, j) draws them, so that m = 1 gives excitation(o, 0).
        std::mt19937_64 rng(mix(o.seed ^ mix(static_cast<std::uint64_t>(j) + 1)));
        std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
        auto col = u.col(j);
        for (Eigen::Index k = j + 1; k <= bins; k += m) {
          const double phi = phase(rng), w = 2.0 * std::numbers::pi * static_cast<double>(k) / n;
          for (Eigen::Index t = 0; t < n; ++t) col[t] += std::cos(w * static_cast<double>(t) + phi);
        }
        col *= o.amplitude / col.cwiseAbs().maxCoeff();
        col = col.cwiseMin(o.amplitude).cwiseMax(-o.amplitude);
      }
      break;
    }
    case ExcitationKind::prbs: {
      const Mls mls = group_mls(o, channels);
      const int d = mls.degree;
      const Eigen::Index L = mls.period, h = hold_samples(o.band), S = L / m;
      const std::uint64_t mask = (std::uint64_t{1} << d) - 1;
      std::uint64_t state = mix(o.seed ^ mix(0)) & mask;
      if (state == 0) state = 1;
      std::vector<double> s(static_cast<std::size_t>(L));
      for (Eigen::Index c = 0; c < L; ++c) {
        std::uint64_t bit = 0;
        for (int tap : lfsr_taps(d)) bit ^= state >> (tap - 1);
        bit &= 1u;
        state = ((state << 1) | bit) & mask;
        s[c] = bit ? o.amplitude : -o.amplitude;
      }
      for (Eigen::Index j = 0; j < m; ++j)
        for (Eigen::Index t = 0; t < n; ++t) u(t, j) = s[((t / h) + j * S) % L];
      break;
    }
    case ExcitationKind::steps: {
      std::mt19937_64 rng(mix(o.seed ^ mix(0)));
      const std::vector<Eigen::Index> ends = group_steps(o, channels, rng);
      const auto segments = static_cast<Eigen::Index>(ends.size());
      std::uniform_real_distribution<double> level(-1.0, 1.0);
      // Levels x (segments x (m + 1)), weighted by sqrt(length): column 0 the constant, then
      // random levels; modified Gram-Schmidt makes columns 1 .. m orthonormal to it and to each
      // other, so the held signals are zero-mean and orthogonal at lag 0.
      Vector w(segments);
      for (Eigen::Index k = 0; k < segments; ++k)
        w[k] = std::sqrt(static_cast<double>(ends[k] - (k ? ends[k - 1] : 0)));
      Matrix X(segments, m + 1);
      X.col(0) = w;
      for (Eigen::Index j = 1; j <= m; ++j)
        for (Eigen::Index k = 0; k < segments; ++k) X(k, j) = w[k] * level(rng);
      for (Eigen::Index j = 0; j <= m; ++j) {
        for (int pass = 0; pass < 2; ++pass)  // twice is enough (Giraud et al.)
          for (Eigen::Index i = 0; i < j; ++i) X.col(j) -= X.col(i).dot(X.col(j)) * X.col(i);
        X.col(j).normalize();
      }
      for (Eigen::Index j = 0; j < m; ++j) {
        const Vector levels = X.col(j + 1).cwiseQuotient(w);
        const double scale = o.amplitude / levels.cwiseAbs().maxCoeff();
        for (Eigen::Index k = 0, t = 0; k < segments; ++k)
          for (; t < ends[k]; ++t) u(t, j) = scale * levels[k];
        u.col(j) = u.col(j).cwiseMin(o.amplitude).cwiseMax(-o.amplitude);
      }
      break;
    }
  }
  return u;
}

}  // namespace ilc
