// The standard ILC families besides the paper's: norm-optimal, gradient (fixed step and steepest
// descent), stable-inverse and PD-type ILC (issue 11). Each is a LearningAlgorithm behind the
// same between-trial contract (algorithms.hpp), with a dense and an O(n) structured backend.
//
// Conventions as everywhere: z = y - r, e = -z, u_0 = 0, G lifted lower-triangular Toeplitz of
// the Markov parameters with g(0) on the diagonal. u_k in every update law below is the input
// actually applied in trial k (the `applied` argument of step when given, else state.u): the
// error e_k came from it. The learning state holds only k and u (z_hat, p and P stay empty/0),
// so save/restore goes through state_io's LearningState fields unchanged.
// docs/algorithms.md has the table of update laws, keys and costs.
#pragma once

#include <optional>
#include <string_view>

#include "ilc/algorithms.hpp"
#include "ilc/lq.hpp"
#include "ilc/operators.hpp"

namespace ilc {

// ---------------------------------------------------------------------------------------------
// Operators of the model.

/// The model G over n samples with its adjoint G^T.
///
/// | operation     | in    | out | cost (dense / structured) |
/// |---------------|-------|-----|---------------------------|
/// | apply         | x (n) | n   | O(n^2) / O(n)             |
/// | apply_adjoint | x (n) | n   | O(n^2) / O(n)             |
///
/// Structured: causal filtering for G, time reversal for G^T = J G J. `out` is resized to n and
/// must not be the input (asserted).
class ModelOperator {
 public:
  virtual ~ModelOperator() = default;
  virtual Eigen::Index samples() const = 0;
  virtual Backend backend() const = 0;
  /// out = G x.  @throws InvalidArgument "apply_G: x has 3 samples, expected 4".
  void apply(const Vector& x, Vector& out) const;
  /// out = G^T x.  @throws InvalidArgument "apply_adjoint: x has 3 samples, expected 4".
  void apply_adjoint(const Vector& x, Vector& out) const;

 private:
  virtual void do_apply(const Vector& x, Vector& out) const = 0;
  virtual void do_apply_adjoint(const Vector& x, Vector& out) const = 0;
};
using ModelOperatorPtr = std::shared_ptr<const ModelOperator>;

/// G as a dense lifted matrix (dense) or as filters (structured; automatic = structured).
/// @throws InvalidArgument "samples n 1 must be at least 2" for n < 2.
ModelOperatorPtr make_model_operator(const TransferFunction& G, Eigen::Index n,
                                     Backend backend = Backend::automatic);

/// The stable inverse of G over the finite trial (docs/algorithms.md, "inverse").
///
/// Write G(q) = q^-d b_d P_mp(q^-1) P_nmp(q^-1) / A(q^-1), d the delay (leading zero Markov
/// parameters), P_mp the zeros inside and P_nmp the m zeros outside the unit circle (monic
/// factors 1 - z_i q^-1). Then
///   G^+ = [A / (b_d P_mp)](q^-1)  *  q^(d+m) / R(q),   R(x) = x^m P_nmp(1/x),
/// a causal stable filter times an anti-causal stable filter (R has its roots at the z_i,
/// |z_i| > 1, so 1/R(q) is stable run backwards in time): the delay is handled as an advance by
/// d, the non-minimum-phase zeros by non-causal stable inversion (Devasia, Chen & Paden 1996;
/// the pre-actuation before t = 0 is dropped, e = 0 after the trial). On the finite trial
///   (G G^+ e)(t) = e(t)   for t >= d + m,
/// exactly (the first d outputs cannot be influenced, the next m carry the dropped
/// pre-actuation). Dense: the lifted product C U of the causal (lower) and anti-causal
/// (upper-triangular Toeplitz) parts; structured: forward and backward recursions, O(n).
class InverseOperator {
 public:
  virtual ~InverseOperator() = default;
  virtual Eigen::Index samples() const = 0;
  virtual Backend backend() const = 0;
  /// d, the model's delay.
  virtual int delay() const = 0;
  /// m, the number of zeros outside the unit circle.
  virtual int nonminimum_phase_zeros() const = 0;
  /// out = G^+ x.  @throws InvalidArgument "apply_inverse: x has 3 samples, expected 4".
  void apply(const Vector& x, Vector& out) const;

 private:
  virtual void do_apply(const Vector& x, Vector& out) const = 0;
};
using InverseOperatorPtr = std::shared_ptr<const InverseOperator>;

/// @throws InvalidArgument for n < 2, a zero numerator, a zero within 1e-8 of the unit circle
///         ("inverse: model zero 1 (|z| 1) is on the unit circle, expected zeros off |z| = 1"),
///         or d + m >= n.
InverseOperatorPtr make_stable_inverse(const TransferFunction& G, Eigen::Index n,
                                       Backend backend = Backend::automatic);

// ---------------------------------------------------------------------------------------------
// Norm-optimal ILC (Amann, Owens & Rogers 1996).

struct NormOptimalOptions {
  double error_weight = 1.0;   ///< W
  double input_weight = 0.0;   ///< rho
  double change_weight = 1.0;  ///< lambda
  /// Frequency-shaped input weights as in the LQ design: the weights on u and u - u_k are
  /// rho W_u and lambda W_u with W_u^-1 = H H^T (H lifted); W_u = I without it.
  std::optional<TransferFunction> weight_filter;
  /// @throws InvalidArgument "error_weight 0 must be a finite number > 0", "input_weight -1 must
  ///         be a finite number >= 0", "change_weight 0 must be ... (input_weight + change_weight
  ///         > 0)".
  void validate() const;
};

/// u_{k+1} minimises W |e_{k+1}|^2 + rho u_{k+1}^T W_u u_{k+1} + lambda du^T W_u du,
/// du = u_{k+1} - u_k, e_{k+1} = e_k - G du:
///   u_{k+1} = (W G^T G + (rho+lambda) W_u)^-1 [(lambda W_u + W G^T G) u_k + W G^T e_k].
/// With c = rho + lambda, zeta = W / c, M = zeta W_u^-1 G^T and S = I + G M (the LQ operators of
/// lq.hpp with W_z = zeta I and W_u^-1 = H H^T), the push-through identity
/// (I + M G)^-1 M = M S^-1 gives
///   u_{k+1} = u_k - M S^-1 (z_k - (rho/c) G u_k) - (rho/c) u_k,
/// one S solve per trial: O(n) with the structured LQ backend.
class NormOptimalIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when the options are invalid or the LQ backend refuses (n < 2).
  NormOptimalIlc(const TransferFunction& G, NormOptimalOptions options, Eigen::Index n,
                 Backend backend = Backend::automatic);
  /// On LQ operators built by the caller with W_z = zeta I, zeta = error_weight /
  /// (input_weight + change_weight), and W_u^-1 = H H^T of options.weight_filter (I without
  /// it): a group's (make_norm_optimal in mimo_algorithms.hpp builds them), where the
  /// signals are stacked and G is the lifted block matrix.
  /// @throws InvalidArgument when lq is null or the options are invalid.
  NormOptimalIlc(LqOperatorPtr lq, NormOptimalOptions options);
  std::string_view name() const override { return "norm_optimal"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  const NormOptimalOptions& options() const { return options_; }
  const LqOperator& lq() const { return *lq_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  NormOptimalOptions options_;
  LqOperatorPtr lq_;
};

// ---------------------------------------------------------------------------------------------
// Gradient ILC.

enum class StepRule {
  fixed,     ///< beta_k = beta
  steepest,  ///< beta_k = |G^T e_k|^2 / |G G^T e_k|^2 (0 when G G^T e_k = 0)
};

struct GradientOptions {
  StepRule rule = StepRule::fixed;
  double beta = 1.0;  ///< fixed rule only
  /// @throws InvalidArgument "step -1 must be a finite number > 0" (fixed rule).
  void validate() const;
};

/// u_{k+1} = Q (u_k + beta_k G^T e_k), Q = I when none is given. With the true plant G and
/// Q = I, e_{k+1} = (I - beta G G^T) e_k: monotonic in |e|_2 for 0 < beta < 2 / |G|_2^2.
class GradientIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when G is null, the options are invalid, or Q has another length.
  GradientIlc(ModelOperatorPtr G, GradientOptions options, SignalOperatorPtr Q = nullptr);
  std::string_view name() const override { return "gradient"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  const GradientOptions& options() const { return options_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  ModelOperatorPtr G_;
  GradientOptions options_;
  SignalOperatorPtr Q_;
};

// ---------------------------------------------------------------------------------------------
// Inverse-model ILC.

/// u_{k+1} = Q (u_k + gamma G^+ e_k), G^+ the stable inverse above.
class InverseIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when G_inv is null, gamma is not finite and > 0 ("gain 0 must be a
  ///         finite number > 0"), or Q has another length.
  InverseIlc(InverseOperatorPtr G_inv, double gamma, SignalOperatorPtr Q = nullptr);
  std::string_view name() const override { return "inverse"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  double gain() const { return gamma_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  InverseOperatorPtr G_inv_;
  double gamma_;
  SignalOperatorPtr Q_;
};

// ---------------------------------------------------------------------------------------------
// PD-type ILC (Arimoto).

struct PdOptions {
  double kp = 1.0;
  double kd = 0.0;
  int shift = 1;  ///< s
  /// @throws InvalidArgument for non-finite gains, kp = kd = 0, or |shift| >= n
  ///         ("shift 5 must be in (-5, 5) (|shift| < samples)").
  void validate(Eigen::Index n) const;
};

/// u_{k+1}(t) = Q (u_k + L e_k)(t),  (L e)(t) = kp e(t+s) + kd (e(t+s) - e(t+s-1)),
/// e = 0 outside 0..n-1. kd = 0 is the traditional ILC (14) with L = kp q^s.
class PdIlc final : public LearningAlgorithm {
 public:
  /// Dense: L the lifted matrix; structured (automatic): the two shifted terms sample by
  /// sample.
  /// @throws InvalidArgument when the options are invalid or Q has another length.
  PdIlc(PdOptions options, Eigen::Index n, Backend backend = Backend::automatic,
        SignalOperatorPtr Q = nullptr);
  std::string_view name() const override { return "pd"; }
  Eigen::Index samples() const override { return n_; }
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  const PdOptions& options() const { return options_; }
  /// The lifted L (for analysis and tests).
  const SignalOperator& L() const { return *L_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  PdOptions options_;
  Eigen::Index n_;
  SignalOperatorPtr L_;
  SignalOperatorPtr Q_;
};

}  // namespace ilc
