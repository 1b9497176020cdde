#include "ilc/system.hpp"

#include "ilc/lifted.hpp"

#include <algorithm>
#include <cmath>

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

std::vector<double> convolve(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> c(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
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
  // Direct form II transposed: y(t) = b0 u(t) + s_1, s_i <- b_i u(t) - a_i y(t) + s_{i+1},
  // with s_{m+1} = 0. One pass, O(n m).
  const int m = order();
  std::vector<double> b(m + 2, 0.0), a(m + 2, 0.0), s(m + 2, 0.0);
  std::copy(num_.begin(), num_.end(), b.begin());
  std::copy(den_.begin(), den_.end(), a.begin());
  const Eigen::Index n = u.size();
  Vector y(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const double x = u[t];
    const double yt = b[0] * x + s[1];
    for (int i = 1; i <= m; ++i) s[i] = b[i] * x - a[i] * yt + s[i + 1];
    y[t] = yt;
  }
  return y;
}

Vector TransferFunction::filter_adjoint(const Vector& u) const {
  Vector r = u.reverse();
  return filter(r).reverse();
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
  return TransferFunction(convolve(num_, other.num_), convolve(den_, other.den_));
}

}  // namespace ilc
