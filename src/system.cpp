#include "ilc/system.hpp"

#include <algorithm>
#include <cmath>

#include "filter_kernels.hpp"
#include "ilc/lifted.hpp"

namespace ilc {
namespace {

void check_coefficients(const std::vector<double>& c, const std::string& what) {
  if (c.empty()) throw InvalidArgument(what + " is empty, expected at least one coefficient");
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!std::isfinite(c[i])) {
      throw InvalidArgument(what + " coefficient " + std::to_string(i) + " is " +
                            format_value(c[i]) + ", expected a finite number");
    }
  }
}

void trim_trailing_zeros(std::vector<double>& c) {
  while (c.size() > 1 && c.back() == 0.0) c.pop_back();
}

}  // namespace

TransferFunction::TransferFunction(std::vector<double> num, std::vector<double> den)
    : num_(std::move(num)), den_(std::move(den)) {
  check_coefficients(num_, "numerator");
  check_coefficients(den_, "denominator");
  if (den_[0] == 0.0) {
    throw InvalidArgument("denominator coefficient a0 0 must be nonzero (it multiplies y(t))");
  }
  const double a0 = den_[0];
  for (double& b : num_) b /= a0;
  for (double& a : den_) a /= a0;
  trim_trailing_zeros(num_);
  trim_trailing_zeros(den_);
}

TransferFunction TransferFunction::gain(double g) { return TransferFunction({g}, {1.0}); }

int TransferFunction::order() const {
  return static_cast<int>(std::max(num_.size(), den_.size())) - 1;
}

double TransferFunction::dc_gain() const {
  double b = 0.0, a = 0.0;
  for (double c : num_) b += c;
  for (double c : den_) a += c;
  if (a == 0.0) throw InvalidArgument("dc gain: A(1) is 0, the system has a pole at q = 1");
  return b / a;
}

Vector TransferFunction::filter(const Vector& u) const {
  // Direct form II transposed (filter_kernels.hpp), one pass, O(n m).
  Vector y(u.size());
  detail::filter(detail::padded(num_, den_), u.data(), y.data(), u.size(), false);
  return y;
}

Vector TransferFunction::filter_adjoint(const Vector& u) const {
  // The same recursion run backwards in time: G^T = J G J.
  Vector y(u.size());
  detail::filter(detail::padded(num_, den_), u.data(), y.data(), u.size(), true);
  return y;
}

Vector TransferFunction::markov(Eigen::Index n) const {
  Vector impulse = Vector::Zero(n);
  if (n > 0) impulse[0] = 1.0;
  return filter(impulse);
}

Matrix TransferFunction::lifted(Eigen::Index n) const { return lower_toeplitz(markov(n)); }

StateSpace TransferFunction::state_space() const {
  // Observable canonical form (the state of direct form II transposed):
  //   y = x_1 + b0 u,  x_i(t+1) = -a_i x_1(t) + x_{i+1}(t) + (b_i - a_i b0) u(t).
  const int m = order();
  std::vector<double> b(m + 1, 0.0), a(m + 1, 0.0);
  std::copy(num_.begin(), num_.end(), b.begin());
  std::copy(den_.begin(), den_.end(), a.begin());
  StateSpace ss;
  ss.A = Matrix::Zero(m, m);
  ss.B = Vector::Zero(m);
  ss.C = Eigen::RowVectorXd::Zero(m);
  ss.D = b[0];
  for (int i = 0; i < m; ++i) {
    ss.A(i, 0) = -a[i + 1];
    if (i + 1 < m) ss.A(i, i + 1) = 1.0;
    ss.B[i] = b[i + 1] - a[i + 1] * b[0];
  }
  if (m > 0) ss.C[0] = 1.0;
  return ss;
}

TransferFunction TransferFunction::series(const TransferFunction& other) const {
  return TransferFunction(detail::convolve(num_, other.num_), detail::convolve(den_, other.den_));
}

}  // namespace ilc
