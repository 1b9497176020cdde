// The LQ design of Section II-C for a square group of m coupled axes (issue 15): the operators
// of lq.hpp on stacked signals of m n samples (mimo_system.hpp), so that the Kalman-filter ILC
// algorithms of algorithms.hpp run on a group through the same LqOperator interface.
//
// With the lifted block model G ((m n) x (m n), block (i, j) = G_ij), W_z = zeta I,
// W_u^-1 = blockdiag(H_0 H_0^T, ..., H_{m-1} H_{m-1}^T) (H_j lifted; I without a filter) and
// Delta_G = delta_g I:
//   M = W_u^-1 G^T W_z,   S = I + G M,
//   u_{k+1} = -M z_hat_{k+1}                                      (12)
//   z_hat_{k+1} = z_hat_k + S^-1 (K_k (y_k - z_hat_k) - G (u_k^applied - u_k))   (13)
// docs/mimo.md has the derivation (the paper gives only the SISO case).
#pragma once

#include <memory>
#include <vector>

#include "ilc/lq.hpp"
#include "ilc/mimo_system.hpp"

namespace ilc {

/// Weights and model-error estimate of a group's LQ design.
struct MimoLqWeights {
  double zeta = 1.0;  ///< W_z = zeta I on every output
  /// W_u^-1 = blockdiag(H_j H_j^T): empty for I, one filter for the same H on every input, or
  /// one per input.
  std::vector<TransferFunction> H;
  double delta_g = 0.0;  ///< Delta_G = delta_g I
  /// H_j, or nullptr when W_u^-1 = I. Asserts 0 <= input < inputs of the design.
  const TransferFunction* filter(int input) const;
  /// @throws InvalidArgument naming the parameter: zeta <= 0 or not finite, delta_g < 0 or not
  ///         finite, "H has 2 filters, expected 0, 1 or 3 (one per input)".
  void validate(int inputs) const;
};

/// The precomputed operators of a group's LQ design: an LqOperator whose signals are stacked,
/// samples() = channels() trial_samples(), plus the model-error energy of each output that a
/// per-output gain K_k = diag(kappa_k^i I) needs.
class MimoLqOperator : public LqOperator {
 public:
  /// m, the axes of the group (outputs = inputs).
  virtual int channels() const = 0;
  /// n, the samples of one trial of one axis.
  virtual Eigen::Index trial_samples() const = 0;
  Eigen::Index samples() const final { return channels() * trial_samples(); }
  /// out(i) = |(G Delta_G du)_i|^2 = delta_g^2 |(G du)_i|^2 for each output i (m entries); their
  /// sum is model_error_energy(du).
  /// @throws InvalidArgument when du.size() != samples().
  void model_error_energies(const Vector& du, Vector& out) const;

 private:
  virtual void do_model_error_energies(const Vector& du, Vector& out) const = 0;
};

using MimoLqOperatorPtr = std::shared_ptr<const MimoLqOperator>;

/// Dense reference backend: the lifted block G, M and an LU factorisation of S formed once
/// (O(m^3 n^3)); each product or solve afterwards O(m^2 n^2).
/// @throws InvalidArgument when G is not square, the weights are invalid or n < 2.
MimoLqOperatorPtr make_dense_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                                     Eigen::Index n);

/// O(n) backend: a state-space realisation of F = G diag(H_j) and the MIMO Kalman innovations
/// factorisation of S = I + zeta F F^T (docs/mimo.md).
/// @throws InvalidArgument as make_dense_mimo_lq.
MimoLqOperatorPtr make_structured_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                                          Eigen::Index n);

/// automatic: structured (the weights of a group are always filters), dense when asked.
/// @throws InvalidArgument as the backend chosen.
MimoLqOperatorPtr make_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                               Eigen::Index n, Backend backend = Backend::automatic);

}  // namespace ilc
