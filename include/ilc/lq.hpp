// The LQ design of Section II-C: the operators that the Kalman-filter ILC algorithms need.
//
// With the model G (n x n, lifted), the weights W_z (n x n) and W_u (n x n) of the criterion (7)
// and the model-error estimate Delta_G (n x n), write M = W_u^-1 G^T W_z and S = I + G M.
// Then
//   u_{k+1}  = -M z_hat_{k+1}                                   (12)
//   z_hat_{k+1} = z_hat_k + S^-1 K_k (y_k - z_hat_k)            (13)
//   r_Delta,k = |G Delta_G (u_{k+1} - u_k)|^2 / (n-1) + r_Delta_d   (Section III)
#pragma once

#include <memory>
#include <optional>

#include "ilc/system.hpp"

namespace ilc {

/// Weights and model-error estimate of the LQ design.
///   W_z      = zeta * I           unless W_z is given
///   W_u^-1   = H H^T (H lifted)   unless W_u_inv is given; I when neither is given
///   Delta_G  = delta_g * I        unless Delta_G is given
struct LqWeights {
  double zeta = 1.0;
  std::optional<Matrix> W_z;
  std::optional<TransferFunction> H;
  std::optional<Matrix> W_u_inv;
  double delta_g = 0.0;
  std::optional<Matrix> Delta_G;

  /// Filter-based: no explicit matrix given, so the O(n) backend applies.
  bool filter_based() const { return !W_z && !W_u_inv && !Delta_G; }
  /// Throws InvalidArgument naming the bad parameter (zeta <= 0, non-finite, wrong size, ...).
  void validate(Eigen::Index n) const;
};

enum class Backend { automatic, dense, structured };

/// The precomputed operators of one LQ design over n samples. Immutable once built; safe to
/// share between threads.
///
/// | operation            | in          | out  | cost (dense / structured) |
/// |----------------------|-------------|------|---------------------------|
/// | apply_G              | x (n)       | n    | O(n^2) / O(n)             |
/// | control              | z_hat (n)   | n    | O(n^2) / O(n)             |
/// | solve_S              | v (n)       | n    | O(n^2) / O(n)             |
/// | model_error_energy   | du (n)      | 1    | O(n^2) / O(n)             |
///
/// Sizes are checked here, once, for every backend (the backends' do_* functions see only
/// vectors of length n). Each operation writes into `out`, which is resized to n when it has
/// another size, so that a caller reusing its vectors allocates nothing; `out` must not be the
/// input vector (asserted). The value-returning forms are for convenience.
class LqOperator {
 public:
  virtual ~LqOperator() = default;
  /// n.
  virtual Eigen::Index samples() const = 0;
  virtual Backend backend() const = 0;

  /// out = G x.
  /// @throws InvalidArgument "apply_G: x has 3 samples, expected 4" when x.size() != n.
  void apply_G(const Vector& x, Vector& out) const;
  /// out = -M z = -W_u^-1 G^T W_z z, the input of (12).
  /// @throws InvalidArgument when z_hat.size() != n.
  void control(const Vector& z_hat, Vector& out) const;
  /// out = S^-1 v = (I + G W_u^-1 G^T W_z)^-1 v, the solve in (13).
  /// @throws InvalidArgument when v.size() != n.
  void solve_S(const Vector& v, Vector& out) const;
  /// du^T Delta_G^T G^T G Delta_G du = |G Delta_G du|^2.
  /// @throws InvalidArgument when du.size() != n.
  double model_error_energy(const Vector& du) const;

  /// @throws InvalidArgument as the forms above.
  Vector apply_G(const Vector& x) const;
  Vector control(const Vector& z_hat) const;
  Vector solve_S(const Vector& v) const;

 private:
  // The backends: inputs of length n, out distinct from the input (resized by the backend).
  virtual void do_apply_G(const Vector& x, Vector& out) const = 0;
  virtual void do_control(const Vector& z_hat, Vector& out) const = 0;
  virtual void do_solve_S(const Vector& v, Vector& out) const = 0;
  virtual double do_model_error_energy(const Vector& du) const = 0;
};

using LqOperatorPtr = std::shared_ptr<const LqOperator>;

/// Dense reference backend: G, M and an LU factorisation of S formed once (O(n^3)); each
/// product or solve afterwards costs O(n^2).
/// @throws InvalidArgument when G is not square or not finite, when the weights are invalid
///         (LqWeights::validate) or S is not positive definite; n < 2.
LqOperatorPtr make_dense_lq(const Matrix& G, const LqWeights& weights);
/// @throws InvalidArgument as above.
LqOperatorPtr make_dense_lq(const TransferFunction& G, const LqWeights& weights, Eigen::Index n);

/// O(n) backend for filter-based weights (see docs/structured-backend.md).
/// @throws InvalidArgument when the weights are not filter-based or invalid, or n < 2.
LqOperatorPtr make_structured_lq(const TransferFunction& G, const LqWeights& weights,
                                 Eigen::Index n);

/// automatic: structured for filter-based weights, dense otherwise.
/// @throws InvalidArgument as the backend chosen.
LqOperatorPtr make_lq(const TransferFunction& G, const LqWeights& weights, Eigen::Index n,
                      Backend backend = Backend::automatic);

}  // namespace ilc
