// Discrete-time SISO LTI systems G(q) = B(q^-1) / A(q^-1).
#pragma once

#include <vector>

#include "ilc/types.hpp"

namespace ilc {

/// State-space realisation x(t+1) = A x(t) + B u(t), y(t) = C x(t) + D u(t), x(0) = 0.
/// Dimensions: A m x m, B m x 1, C 1 x m, D scalar (m = order of the system).
struct StateSpace {
  Matrix A;
  Vector B;
  Eigen::RowVectorXd C;
  double D = 0.0;
  Eigen::Index order() const { return A.rows(); }
};

/// G(q) = (b0 + b1 q^-1 + ... + bnb q^-nb) / (a0 + a1 q^-1 + ... + ana q^-na).
///
/// Coefficients are given in powers of q^-1 and normalised so that a0 = 1. Trailing zeros are
/// kept out of the order. The lifted (n x n) matrix of G is lower-triangular Toeplitz with the
/// first n Markov parameters g(0), ..., g(n-1) in its first column: (G u)(t) = sum_j g(t-j) u(j).
class TransferFunction {
 public:
  /// @throws InvalidArgument when num or den is empty, a coefficient is not finite, or a0 = 0.
  TransferFunction(std::vector<double> num, std::vector<double> den);

  /// G(q) = gain (a static gain).
  /// @throws InvalidArgument when g is not finite.
  static TransferFunction gain(double g);

  const std::vector<double>& num() const { return num_; }
  const std::vector<double>& den() const { return den_; }
  /// max(nb, na): the dimension of the state-space realisation.
  int order() const;
  /// G(1), the static gain.
  /// @throws InvalidArgument when A(1) = 0 (a pole at q = 1).
  double dc_gain() const;

  /// y = G u over the trial, zero initial state: the product with the lifted matrix, in O(n).
  Vector filter(const Vector& u) const;
  /// y = G^T u: the adjoint (time-reversed, anti-causal) filter, y = J G J u with J the
  /// exchange matrix, in O(n).
  Vector filter_adjoint(const Vector& u) const;
  /// g(0), ..., g(n-1). None of the functions below throws (n >= 0).
  Vector markov(Eigen::Index n) const;
  /// The lifted lower-triangular Toeplitz matrix over n samples.
  Matrix lifted(Eigen::Index n) const;
  /// Observable canonical realisation with the same input-output map.
  StateSpace state_space() const;
  /// The series connection this * other.
  TransferFunction series(const TransferFunction& other) const;

 private:
  std::vector<double> num_;
  std::vector<double> den_;
};

}  // namespace ilc
