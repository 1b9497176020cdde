// Discrete-time MIMO LTI systems: a p x m transfer matrix of SISO transfer functions, and the
// stacked signals that MIMO algorithms take (issue 15).
//
// A group of m axes is learned as one signal of m n samples, each channel contiguous:
//   x = [x_0(0) .. x_0(n-1), x_1(0) .. x_1(n-1), ..., x_{m-1}(0) .. x_{m-1}(n-1)],
// so that stacked(x, n) is the n x m matrix whose column j is channel j (Eigen's column-major
// storage), and the lifted matrix of a p x m system is the (p n) x (m n) block matrix whose block
// (i, j) is the lifted n x n lower-triangular Toeplitz matrix of G_ij. The SISO algorithms whose
// operators are abstract (GradientIlc on a ModelOperator, KalmanIlc on an LqOperator) then run on
// a square group unchanged, through operators of length m n.
#pragma once

#include <vector>

#include "ilc/families.hpp"
#include "ilc/operators.hpp"
#include "ilc/system.hpp"

namespace ilc {

/// The n x (x.size() / n) view of a stacked signal (column j = channel j).
/// Asserts that n > 0 and x.size() is a multiple of n.
Eigen::Map<const Matrix> stacked(const Vector& x, Eigen::Index n);
Eigen::Map<Matrix> stacked(Vector& x, Eigen::Index n);

/// G(q) = [G_ij(q)]: rows are outputs, columns are inputs; y_i = sum_j G_ij u_j.
class TransferMatrix {
 public:
  /// entries[i][j] = G_ij.
  /// @throws InvalidArgument when there are no rows, a row is empty, or the rows differ in
  ///         length ("transfer row 1 has 3 entries, expected 2 (as row 0)").
  explicit TransferMatrix(std::vector<std::vector<TransferFunction>> entries);
  /// diag(G_0, ..., G_{m-1}): the decentralised (SISO per axis) system.
  /// @throws InvalidArgument when diagonal is empty.
  static TransferMatrix diagonal(const std::vector<TransferFunction>& diagonal);
  /// The transfer matrix of x(t+1) = A x(t) + B u(t), y(t) = C x(t) + D u(t), x(0) = 0:
  ///   G_ij(q) = (C_i adj(qI - A) B_j + D_ij det(qI - A)) / det(qI - A),
  /// every entry over the characteristic polynomial of A. In powers of q^-1 with
  /// a(q^-1) = det(I - A q^-1) = 1 + a_1 q^-1 + ... + a_r q^-r, the numerator is the product
  /// a(q^-1) G_ij(q^-1) truncated after q^-r: b_k = sum_{l <= k} a_l g_ij(k - l), k = 0 .. r,
  /// with the Markov parameters g_ij(0) = D_ij, g_ij(t) = C_i A^(t-1) B_j (exact: the product
  /// is a polynomial of degree r).
  /// @throws InvalidArgument naming the matrix ("state space: B has 2 rows, expected 3 (the rows
  ///         of A)") for inconsistent sizes, a non-square or empty A, or non-finite entries.
  static TransferMatrix from_state_space(const Matrix& A, const Matrix& B, const Matrix& C,
                                         const Matrix& D);

  int outputs() const { return static_cast<int>(entries_.size()); }
  int inputs() const { return static_cast<int>(entries_.front().size()); }
  bool square() const { return outputs() == inputs(); }
  /// G_ij.  Asserts 0 <= i < outputs(), 0 <= j < inputs().
  const TransferFunction& operator()(int i, int j) const;
  const std::vector<std::vector<TransferFunction>>& entries() const { return entries_; }
  /// Every off-diagonal entry has an all-zero numerator.
  bool decoupled() const;

  /// y = G u over trials of n samples: u stacked with inputs() channels, y with outputs(),
  /// O(n) per entry. @throws InvalidArgument when n < 1 or u.size() != inputs() n.
  Vector filter(const Vector& u, Eigen::Index n) const;
  /// y = G^T u (block (j, i) of the adjoint is G_ij^T = J G_ij J): u stacked with outputs()
  /// channels, y with inputs(). @throws InvalidArgument when n < 1 or u.size() != outputs() n.
  Vector filter_adjoint(const Vector& u, Eigen::Index n) const;
  /// The (outputs() n) x (inputs() n) lifted block matrix, block (i, j) = G_ij.lifted(n).
  Matrix lifted(Eigen::Index n) const;
  /// G(e^{i w}) for w in rad/sample, outputs() x inputs().
  Eigen::MatrixXcd frequency_response(double omega) const;

 private:
  std::vector<std::vector<TransferFunction>> entries_;
};

/// G as a ModelOperator on stacked signals (families.hpp): apply and apply_adjoint of length
/// m n, so that GradientIlc runs on a square group unchanged. Dense: the lifted block matrix
/// (O(m^2 n^2) per product); structured (automatic): the entries' filters, O(m^2 n).
/// @throws InvalidArgument when G is not square ("model is 2 x 3, expected a square transfer
///         matrix (one output per input)") or n < 2.
ModelOperatorPtr make_model_operator(const TransferMatrix& G, Eigen::Index n,
                                     Backend backend = Backend::automatic);

/// The same operator on every channel of a stacked signal: blockdiag(op, ..., op), m n samples
/// (a group's Q filter). apply is O(op) per channel; matrix() is the dense block matrix.
/// @throws InvalidArgument when op is null or channels < 1.
SignalOperatorPtr channelwise(SignalOperatorPtr op, int channels);

}  // namespace ilc
