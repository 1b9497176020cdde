// The supremum of a frequency function over [0, pi]: the one search behind the frequency
// versions of analyse_trial_map (analysis.cpp) and analyse_mimo_trial_map (mimo_analysis.cpp).
// Private to the library.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace ilc::detail {

struct Supremum {
  double value = -1.0;  ///< sup f (-1 before any point)
  double omega = 0.0;   ///< where it is reached, rad/sample
};

/// sup over w in [0, pi] of f(w): f on a grid of `points` (>= 2) equally spaced frequencies,
/// then 60 golden-section steps on [w_{i-1}, w_{i+1}] around each of the 8 largest local maxima
/// of the grid (lightly damped poles make narrow peaks between grid points). The value is the
/// largest of the grid value and the two final bracket values; omega is the grid point when the
/// grid value wins.
template <class F>
Supremum frequency_supremum(const F& f, int points) {
  const double step = std::numbers::pi / (points - 1);
  std::vector<double> v(points);
  for (int i = 0; i < points; ++i) v[i] = f(step * i);
  std::vector<int> peaks;
  for (int i = 0; i < points; ++i) {
    const bool left = i == 0 || v[i] >= v[i - 1];
    const bool right = i == points - 1 || v[i] >= v[i + 1];
    if (left && right) peaks.push_back(i);
  }
  std::sort(peaks.begin(), peaks.end(), [&](int a, int b) { return v[a] > v[b]; });
  if (peaks.size() > 8) peaks.resize(8);
  Supremum best;
  for (int i : peaks) {
    double lo = step * std::max(0, i - 1), hi = step * std::min(points - 1, i + 1);
    const double g = (std::sqrt(5.0) - 1.0) / 2.0;
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = f(x1), f2 = f(x2);
    for (int it = 0; it < 60; ++it) {
      if (f1 > f2) {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - g * (hi - lo);
        f1 = f(x1);
      } else {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + g * (hi - lo);
        f2 = f(x2);
      }
    }
    const double value = std::max({f1, f2, v[i]});
    if (value > best.value) {
      best.value = value;
      best.omega = value == v[i] ? step * i : (f1 > f2 ? x1 : x2);
    }
  }
  return best;
}

}  // namespace ilc::detail
