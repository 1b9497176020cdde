// Test helpers: one comparison for vectors and matrices that prints both sides on failure,
// and seeded random systems for sweeps.
#pragma once

#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "ilc/ilc.hpp"

namespace ilc::testing {

/// Relative difference |a - b|_max / max(|b|_max, floor).
inline double relative_error(const Matrix& a, const Matrix& b, double floor = 1e-300) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), floor);
}

inline ::testing::AssertionResult near_relative(const Matrix& actual, const Matrix& expected,
                                                double tol) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    return ::testing::AssertionFailure()
           << "sizes differ: " << actual.rows() << "x" << actual.cols() << " vs " << expected.rows()
           << "x" << expected.cols();
  }
  const double err = relative_error(actual, expected);
  if (err <= tol) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os.precision(17);
  const Eigen::Index show = std::min<Eigen::Index>(actual.size(), 8);
  os << "relative error " << err << " > " << tol << "\n  actual:   ";
  for (Eigen::Index i = 0; i < show; ++i) os << actual.reshaped()(i) << " ";
  os << "\n  expected: ";
  for (Eigen::Index i = 0; i < show; ++i) os << expected.reshaped()(i) << " ";
  return ::testing::AssertionFailure() << os.str();
}

#define ILC_EXPECT_NEAR_REL(actual, expected, tol) \
  EXPECT_TRUE(::ilc::testing::near_relative((actual), (expected), (tol)))

/// The message of the InvalidArgument that f throws, or "no exception".
template <class F>
std::string error_message(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "no exception";
}

/// A stable random transfer function of the given order: real or complex pole pairs with
/// radius in [0.1, max_radius], numerator random with b0 = 0 when strictly_proper.
inline TransferFunction random_stable(std::mt19937_64& rng, int order, bool strictly_proper,
                                      double max_radius = 0.95) {
  std::uniform_real_distribution<double> U(-1.0, 1.0), R(0.1, max_radius), A(0.05, 3.0);
  std::vector<double> den{1.0};
  auto multiply = [&](std::vector<double> f) {
    std::vector<double> out(den.size() + f.size() - 1, 0.0);
    for (std::size_t i = 0; i < den.size(); ++i)
      for (std::size_t j = 0; j < f.size(); ++j) out[i + j] += den[i] * f[j];
    den = out;
  };
  int left = order;
  while (left > 0) {
    if (left >= 2 && U(rng) > 0.0) {
      const double r = R(rng), th = A(rng);
      multiply({1.0, -2.0 * r * std::cos(th), r * r});
      left -= 2;
    } else {
      multiply({1.0, -R(rng) * (U(rng) > 0 ? 1.0 : -1.0)});
      left -= 1;
    }
  }
  std::vector<double> num(static_cast<std::size_t>(order) + 1);
  for (double& b : num) b = U(rng);
  if (strictly_proper) num[0] = 0.0;
  if (num.back() == 0.0) num.back() = 0.5;
  return TransferFunction(num, den);
}

inline Vector random_vector(std::mt19937_64& rng, Eigen::Index n, double scale = 1.0) {
  std::normal_distribution<double> N(0.0, scale);
  Vector v(n);
  for (Eigen::Index i = 0; i < n; ++i) v[i] = N(rng);
  return v;
}

/// The paper's model (19) for motors 1 and 2 (ilc/paper.hpp).
inline TransferFunction paper_model() { return paper::motor_model(1); }

/// The LQ weights of Section V-C (ilc/paper.hpp).
inline LqWeights paper_weights() { return paper::lq_weights(); }

// ---------------------------------------------------------------------------------------------
// Independent references: built by loops from the definitions, sharing no code with the
// library's lifting, filtering or Markov parameters.

/// The impulse response h(0..n-1) of sum_i b_i q^-i / sum_i a_i q^-i by running the difference
/// equation a_0 h(t) = b_t - sum_{i>=1} a_i h(t-i) on a unit impulse.
inline Vector impulse_response(const std::vector<double>& b, const std::vector<double>& a,
                               Eigen::Index n) {
  Vector h = Vector::Zero(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    long double acc = static_cast<std::size_t>(t) < b.size() ? b[static_cast<std::size_t>(t)] : 0.0;
    for (std::size_t i = 1; i < a.size() && static_cast<Eigen::Index>(i) <= t; ++i)
      acc -= static_cast<long double>(a[i]) * h[t - static_cast<Eigen::Index>(i)];
    h[t] = static_cast<double>(acc / a[0]);
  }
  return h;
}

/// The n x n lower-triangular Toeplitz matrix T(i, j) = h(i - j) for i >= j, by loops.
inline Matrix toeplitz_by_loops(const Vector& h) {
  const Eigen::Index n = h.size();
  Matrix T = Matrix::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j <= i; ++j) T(i, j) = h[i - j];
  return T;
}

/// The lifted L = gain q^shift: (L e)(t) = gain e(t + shift), zero outside 0..n-1, by loops.
inline Matrix shift_by_loops(double gain, int shift, Eigen::Index n) {
  Matrix L = Matrix::Zero(n, n);
  for (Eigen::Index t = 0; t < n; ++t)
    if (t + shift >= 0 && t + shift < n) L(t, t + shift) = gain;
  return L;
}

}  // namespace ilc::testing
