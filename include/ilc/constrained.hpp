// Constrained optimal ILC: u_{k+1} is the optimum of the design's criterion subject to bounds on
// the input, not the clipped unconstrained optimum. For norm-optimal ILC and for the paper's LQ
// design (12) behind the Kalman-filter ILC.
#pragma once

#include <optional>
#include <vector>

#include "ilc/algorithms.hpp"

namespace ilc {

/// Bounds on u_{k+1}, for every sample t:
///   u_min <= u[t] <= u_max   and   |u[t] - applied[t]| <= du_max,
/// with applied = u_k^applied, the input applied in trial k. du_max bounds the change against
/// the applied input, as InputLimits (the tool's safety clamp) does; it is not a bound on
/// u[t] - u[t-1] within the trial. Together they are one box lo[t] <= u[t] <= hi[t]. Where
/// both cannot hold (applied[t] more than du_max outside [u_min, u_max]) the magnitude bound
/// wins, as in InputLimits: the box is the end of [u_min, u_max] nearest to applied[t]. Every
/// bound is optional.
struct InputConstraints {
  std::optional<double> u_min = std::nullopt;
  std::optional<double> u_max = std::nullopt;
  std::optional<double> du_max = std::nullopt;

  bool any() const { return u_min || u_max || du_max; }
  /// @throws InvalidArgument "u_min inf must be a finite number", "du_max 0 must be a finite
  ///         number > 0", "u_min 2 must be < u_max 1".
  void validate() const;
  /// The box for the given applied input (lo = -inf, hi = +inf where unbounded).
  /// @throws InvalidArgument when the constraints are invalid.
  void box(const Vector& applied, Vector& lo, Vector& hi) const;
};

/// When the QP solver stops.
struct QpOptions {
  double tolerance = 1e-9;      ///< relative KKT residual (QpSummary::residual) to reach
  long max_iterations = 50000;  ///< products with Q^-1; stop there even short of the tolerance
  /// @throws InvalidArgument "tolerance 0 must be a finite number > 0", "max_iterations 0 must
  ///         be at least 1".
  void validate() const;
};

/// What one QP solve did.
struct QpSummary {
  long iterations = 0;     ///< products with Q^-1; 0 when the unconstrained optimum is feasible
  double residual = 0.0;   ///< relative KKT residual of the returned u (see BoxConstrainedLq)
  long active = 0;         ///< samples of the returned u at lo or hi
  bool converged = false;  ///< residual <= tolerance
};

/// The box-constrained LQ problem over one trial of n samples:
///
///   minimise  (d + G u)^T W_z (d + G u) + u^T W_u u   subject to  lo <= u <= hi   (QP)
///
/// with the operators of an LQ design (lq.hpp: M = W_u^-1 G^T W_z, S = I + G M) and W_u^-1.
/// With Q = G^T W_z G + W_u, its optimum without bounds is u_0 = -M S^-1 d = control(solve_S(d)).
///
/// Method, on the dual (docs/algorithms.md, "Constrained"). For a multiplier nu (n),
/// u(nu) = u_0 - Q^-1 nu is the stationary point of the Lagrangian, with
///   Q^-1 nu = W_u^-1 nu - M S^-1 G W_u^-1 nu     (Woodbury)
/// so one product with Q^-1 is one with W_u^-1, G, S^-1 and M: O(n) with the structured
/// backend and filter-based weights. The KKT residual of a pair (u(nu), nu) is
///   r = |u - clamp(u + L nu, lo, hi)|_inf / max(|clamp(u)|_inf, eps |u_0|_inf),
/// L >= |Q^-1| the bound |W_u^-1| given (1 for W_u = I); u, u_0 with the offset added when one
/// is given (relative to the input, not to v). r = 0 exactly when u is feasible, nu > 0 only
/// where u = hi and nu < 0 only where u = lo (stationarity Q u - b + nu = 0 holds by
/// construction).
///  1. FISTA with gradient restart (O'Donoghue & Candes 2015), step 1 / (1.25 L_est), L_est
///     the power-iteration estimate of |Q^-1| (30 products; at most L), until r <= 1e-3;
///  2. primal-dual active set steps (semismooth Newton, Hintermueller, Ito & Kunisch 2002):
///     nu = 0 off the active set A = {u + L nu outside [lo, hi]} and (Q^-1)_AA nu_A =
///     (u_0 - bound)_A by preconditioned conjugate gradients, the preconditioner on each run of
///     active samples the run's own Q ((H H^T)^-1 + zeta G^T G as filters, on whole runs;
///     none for explicit matrices); repeated until r <= tolerance, back to 1
///     with a lower hand-over when a step does not reach it.
/// Every iteration of either is one product with Q^-1 (QpSummary::iterations counts them). It
/// returns u = clamp(u(nu), lo, hi), which satisfies the bounds exactly in double, with u[t] set
/// to the bound where nu[t] != 0 (it is within the residual of it).
///
/// | argument | size | meaning                                      |
/// |----------|------|----------------------------------------------|
/// | d        | n    | the part of the predicted error that u does not change |
/// | lo, hi   | n    | the box, lo <= hi (entries may be -inf / +inf) |
/// | u        | n    | out: the constrained optimum                 |
///
/// The paper's weights (zeta = 1e3, H the Butterworth) make (Q^-1)_AA very badly conditioned;
/// without step 2 and its preconditioner FISTA alone stalls near 1e-8 (docs/algorithms.md).
class BoxConstrainedLq {
 public:
  /// W_u_inv null means W_u = I. W_u_inv_bound >= |W_u^-1|_2 (the largest eigenvalue).
  /// @throws InvalidArgument when lq is null, the sizes differ, the bound is not finite > 0 or
  ///         the options are invalid.
  BoxConstrainedLq(LqOperatorPtr lq, SignalOperatorPtr W_u_inv, double W_u_inv_bound,
                   QpOptions options);
  /// The operators of make_lq(G, weights, n, backend) with W_u^-1 from the weights: H H^T as
  /// an O(n) filter (bound (sum_t |h_t|)^2), an explicit symmetric positive definite matrix
  /// (bound its largest absolute row sum), or I.
  /// @throws InvalidArgument as make_lq, when W_u^-1 is not symmetric positive definite, or the
  ///         options are invalid.
  static BoxConstrainedLq from_weights(const TransferFunction& G, const LqWeights& weights,
                                       Eigen::Index n, Backend backend, QpOptions options);

  Eigen::Index samples() const { return lq_->samples(); }
  const LqOperator& lq() const { return *lq_; }
  const LqOperatorPtr& lq_ptr() const { return lq_; }
  const QpOptions& options() const { return options_; }

  /// Solves (QP). With an offset m, the QP's variable is v = u - m (the box lo - m <= v <=
  /// hi - m) and u = m + v is returned. u is within [lo, hi] exactly in double, and exactly at
  /// lo[t] or hi[t] where the final multiplier is non-zero. Does not throw after its checks.
  /// @throws InvalidArgument when d, lo, hi or *offset does not have n samples, d or *offset is
  ///         not finite, or lo[t] > hi[t] or NaN.
  /// With `multipliers`, the final multiplier nu is written there (n samples): u(nu) = u_0 -
  /// Q^-1 nu is the u returned, to the residual; nu > 0 at hi, < 0 at lo, 0 on free samples.
  QpSummary solve(const Vector& d, const Vector& lo, const Vector& hi, Vector& u,
                  const Vector* offset = nullptr, Vector* multipliers = nullptr) const;

 private:
  void apply_Q_inv(const Vector& nu, Vector& out, Vector& s1, Vector& s2) const;
  /// out = (Q^-1)_AA x for the samples A of `set`; full, q, s1, s2 are scratch (full of n).
  void apply_Q_inv_on(const std::vector<Eigen::Index>& set, const Vector& x, Vector& out,
                      Vector& full, Vector& q, Vector& s1, Vector& s2) const;
  double estimate_Q_inv_norm(long& products) const;
  double active_set_polish(const Vector& u0, const Vector& lo, const Vector& hi, double L,
                           const Vector* offset, double floor, Vector& nu, Vector& q_nu,
                           long& iterations) const;
  /// out = P x on the samples of `set`, P the preconditioner of the active-set equations: on
  /// each run of consecutive samples of length l, (H_l H_l^T)^-1 + zeta G_l^T G_l (the chunk's
  /// own Q; H = I without a weight filter). Identity when none is set.
  void precondition(const std::vector<Eigen::Index>& set, const Vector& x, Vector& out) const;
  // Step 2 for a weight filter H (W_u^-1 = H H^T, H = b/a with b_0 != 0), with the passes
  // that the zeros of b on the unit circle make ill-conditioned in double-double: Q^-1 =
  // H K^-1 H^T with K^-1 = I - zeta H^T G^T S^-1 G H, u(nu) = H (v_0 - K^-1 H^T nu) with u_0 =
  // H v_0, the outer H's numerator and the preconditioner's (H_l H_l^T)^-1 in double-double
  // (src/double_double.hpp), the active-set equations solved by iterative refinement with
  // their residual in double-double (docs/algorithms.md).
  /// out = K^-1 H^T nu (double).
  void inner(const Vector& nu, Vector& out) const;
  /// hi + lo = H x, the numerator summed in double-double.
  void apply_H_dd(const Vector& x, Vector& hi, Vector& lo) const;
  /// out = (Q^-1)_AA x = (H K^-1 H^T)_AA x, rounded once.
  void apply_Q_inv_exact_on(const std::vector<Eigen::Index>& set, const Vector& x, Vector& out,
                            Vector& full, Vector& w, Vector& hi, Vector& lo) const;
  /// precondition() with (H_l H_l^T)^-1 = A_l^T B_l^-T B_l^-1 A_l, the B_l recursions in
  /// double-double.
  void precondition_exact(const std::vector<Eigen::Index>& set, const Vector& x, Vector& out) const;
  double polish_exact(const Vector& v0, const Vector& lo, const Vector& hi, double L,
                      const Vector* offset, double floor, Vector& nu, Vector& ux,
                      long& iterations) const;
  LqOperatorPtr lq_;
  SignalOperatorPtr W_u_inv_;
  double lipschitz_;
  QpOptions options_;
  // The preconditioner's filters (from_weights with filter-based weights only).
  std::optional<TransferFunction> pre_G_, pre_H_inv_, pre_H_;
  double pre_zeta_ = 0.0;
};

/// The weights of the norm-optimal criterion (Amann, Owens & Rogers):
///   error_weight |e_{k+1}|^2 + input_weight |u_{k+1}|^2 + change_weight |u_{k+1} - u_k|^2,
///   e_{k+1} = e_k - G (u_{k+1} - u_k).
struct NormOptimalWeights {
  double error_weight = 1.0;   ///< W > 0
  double input_weight = 0.0;   ///< rho >= 0
  double change_weight = 1.0;  ///< lambda >= 0, rho + lambda > 0
  /// Frequency-shaped input weights, as NormOptimalOptions::weight_filter: the weights on u and
  /// u - u_k are rho W_u and lambda W_u with W_u^-1 = H H^T; W_u = I without it.
  std::optional<TransferFunction> weight_filter = std::nullopt;
  /// @throws InvalidArgument "error_weight 0 must be a finite number > 0", "input_weight -1
  ///         must be a finite number >= 0", "input_weight + change_weight 0 must be > 0".
  void validate() const;
};

/// Constrained norm-optimal ILC: u_{k+1} minimises the criterion of NormOptimalWeights subject
/// to InputConstraints, with u_k = u_k^applied (the input that produced e_k = -z_k) in the
/// criterion and in the bounds. With s = rho + lambda, v = u - (lambda/s) u_k^applied it is
/// (QP) with W_z = (W/s) I, W_u (I, or (H H^T)^-1 with the weight filter) and d = z_k - (rho/s)
/// G u_k^applied; without active bounds it is the closed form
///   u_{k+1} = (W G^T G + (rho + lambda) W_u)^-1 [(lambda W_u + W G^T G) u_k + W G^T e_k].
/// The report carries solver_iterations, solver_residual and active_constraints.
class ConstrainedNormOptimalIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when the weights, constraints or options are invalid, or as
  ///         make_lq (n < 2, structured backend for a model it cannot take).
  ConstrainedNormOptimalIlc(const TransferFunction& G, Eigen::Index n, NormOptimalWeights weights,
                            InputConstraints constraints, Backend backend = Backend::automatic,
                            QpOptions options = {});
  std::string_view name() const override { return "norm_optimal"; }
  Eigen::Index samples() const override { return qp_.samples(); }
  /// k = 0, u_0 = 0 (bounded by the constraints only from trial 1 on: u_0 is not optimised).
  LearningState initial_state() const override;
  /// @throws InvalidArgument as LearningAlgorithm::validate; z_hat, P, nominal_* must be empty.
  void validate(const LearningState& state) const override;
  const NormOptimalWeights& weights() const { return weights_; }
  const InputConstraints& constraints() const { return constraints_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  NormOptimalWeights weights_;
  InputConstraints constraints_;
  BoxConstrainedLq qp_;
};

/// The Kalman-filter ILC (KalmanIlc) with u_{k+1} the constrained optimum of the LQ criterion
/// behind (12). With d_hat = z_hat_k + kappa_k (z_k - z_hat_k) - G u_k^applied (the estimate
/// (11) of the disturbance after the update (5)),
///   u_{k+1}     = argmin_{lo <= u <= hi} (d_hat + G u)^T W_z (d_hat + G u) + u^T W_u u,
///   z_hat_{k+1} = d_hat + G u_{k+1}                                              (5)
/// and kappa_k, p_k, r_Delta,k as in KalmanIlc. Without active bounds this is KalmanIlc's
/// step ((12), (13)). The report carries solver_iterations, solver_residual, active_constraints.
class ConstrainedKalmanIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument as BoxConstrainedLq::from_weights, KalmanOptions::validate and
  ///         InputConstraints::validate.
  ConstrainedKalmanIlc(const TransferFunction& G, const LqWeights& weights, Eigen::Index n,
                       KalmanOptions options, InputConstraints constraints,
                       Backend backend = Backend::automatic, QpOptions qp_options = {});
  std::string_view name() const override;
  Eigen::Index samples() const override { return qp_.samples(); }
  LearningState initial_state() const override;
  /// @throws InvalidArgument as KalmanIlc::validate.
  void validate(const LearningState& state) const override;
  const KalmanOptions& options() const { return options_; }
  const InputConstraints& constraints() const { return constraints_; }
  const LqOperator& lq() const { return qp_.lq(); }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  KalmanOptions options_;
  InputConstraints constraints_;
  BoxConstrainedLq qp_;
};

}  // namespace ilc
