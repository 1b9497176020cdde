// MIMO ARX identification of a group of coupled axes (issue 15): each output on all inputs,
// from one excitation of every input at once (excitation_group in ilc/excitation.hpp).
#pragma once

#include <vector>

#include "ilc/identification.hpp"
#include "ilc/mimo_system.hpp"

namespace ilc {

/// The orders of a MIMO ARX model with a diagonal A polynomial matrix (System Identification
/// Toolbox's `arx` with na = diag(na_i)): per output i
///   A_i(q^-1) y_i(t) = sum_j B_ij(q^-1) u_j(t - nk_ij) + e_i(t),
///   A_i = 1 + a_i1 q^-1 + ... + a_i,na_i q^-na_i,  B_ij = b_ij1 + ... + b_ij,nb_ij q^-(nb_ij - 1).
/// na holds 1 entry (the same for every output) or p; nb and nk hold 1 row of 1 entry (the same
/// for every pair) or p rows of m entries (row i: output i, column j: input j).
/// nb_ij = 0 leaves input j out of output i (G_ij = 0).
struct MimoArxOrders {
  std::vector<int> na{1};
  std::vector<std::vector<int>> nb{{1}};
  std::vector<std::vector<int>> nk{{1}};

  /// The same SISO orders for every output and every input-output pair.
  static MimoArxOrders uniform(const ArxOrders& orders);

  int na_of(int output) const;
  int nb_of(int output, int input) const;
  int nk_of(int output, int input) const;
  /// @throws InvalidArgument naming the order and its place ("ARX order nb(1, 0) -1 must be an
  ///         integer in 0 .. 100", "ARX na has 3 entries, expected 1 or 2 (one per output)",
  ///         "ARX output 1 has nb = 0 for every input, expected at least one input").
  void validate(int outputs, int inputs) const;
};

/// An identified MIMO ARX model and how well each output fits the data it came from.
struct MimoArxResult {
  /// G_ij = B_ij / A_i: num = [0 (nk_ij times), b_ij1 .. b_ij,nb_ij], den = [1, a_i1 .. a_i,na_i]
  /// (G_ij = 0 for nb_ij = 0). Row i shares A_i, so a realisation per row is minimal.
  TransferMatrix model;
  /// Per output i: [a_i1 .. a_i,na_i, b_i0 (nb_i0 entries), b_i1, ..., b_i,m-1], the
  /// least-squares solution of that output's regression.
  std::vector<Vector> theta;
  /// Per output: 100 (1 - |y_i - y_sim,i| / |y_i - mean(y_i)|), y_sim,i = sum_j G_ij u_j from
  /// rest (ArxResult::fit_percent).
  Vector fit_percent;
  /// Per output: the same fit of the one-step prediction phi_i(t)^T theta_i over the equations
  /// used (ArxResult::prediction_fit_percent).
  Vector prediction_fit_percent;
  /// Per output: |e_i|^2 / (N_eq,i - np_i), np_i = na_i + sum_j nb_ij (ArxResult).
  Vector residual_variance;
  /// p x p: sum_t e(t) e(t)^T / N_c over the samples t = max_i start_i .. N - 1 that every
  /// output's regression uses (N_c of them), e(t) the equation errors. Its diagonal differs from
  /// residual_variance in the samples and the normalisation (N_c, not N_eq,i - np_i).
  Matrix residual_covariance;
  /// Per output: N_eq,i = N - start_i, start_i = max(na_i, max_j (nk_ij + nb_ij - 1)).
  std::vector<Eigen::Index> equations;
};

/// MIMO ARX by linear least squares, one regression per output:
///   y_i(t) = phi_i(t)^T theta_i + e_i(t),
///   phi_i(t) = [-y_i(t-1) .. -y_i(t-na_i), u_0(t-nk_i0) .. u_0(t-nk_i0-nb_i0+1), ...,
///               u_{m-1}(t-nk_i,m-1) .. ],
/// over t = start_i .. N - 1 (the regressors inside the record), solved by column-pivoting QR as
/// identify_arx (a 1 x 1 group gives identify_arx's result bit for bit).
/// u is N x m (column j: input j), y is N x p (column i: output i), both from the same trial.
/// @throws InvalidArgument when the orders are invalid, u and y differ in rows or have no column,
///         a sample is not finite ("input 1 sample 7 is nan, expected a finite number"), an
///         output has fewer equations than 2 np_i, or an output's regressors are rank deficient
///         (naming the input that does not excite it, when one does not).
MimoArxResult identify_mimo_arx(const Matrix& u, const Matrix& y, const MimoArxOrders& orders);

}  // namespace ilc
