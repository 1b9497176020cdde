// The learning algorithms: one SISO axis, trial length n.
//
// Conventions (docs/conventions.md): u is added to the reference of the closed loop (Fig. 3);
// the measured signal y_k = z_k + n_k with z = y - r (the measured signal itself when there is
// no reference, Fig. 1); e = r - y = -z; u_0 = 0 and z_hat_0 = 0.
#pragma once

#include <optional>
#include <string_view>

#include "ilc/lq.hpp"
#include "ilc/operators.hpp"

namespace ilc {

/// The learning state before trial k: everything a step needs besides the design. A value:
/// copies are independent, `==` compares every member exactly, and state_io.hpp flattens it to
/// named fields and back bit for bit.
struct LearningState {
  long iteration = 0;  ///< k
  Vector u;            ///< u_k, the input for trial k as the algorithm computed it
  Vector z_hat;        ///< z_hat_k (Kalman-filter algorithms; empty otherwise)
  double p = 0.0;      ///< p_k (scalar Kalman recursions)
  Matrix P;            ///< P_k (full-covariance filter only; empty otherwise)
  /// ModelFreeIlc between the nominal trial k and its adjoint trial: u_k^applied and z_k of the
  /// nominal trial. Both empty in every other case; both non-empty (n samples) exactly while a
  /// model-free algorithm waits for the adjoint trial (model_free.hpp).
  Vector nominal_u;
  Vector nominal_z;
  /// p_k^i of each output i: MimoKalmanIlc with a per-output gain (mimo_algorithms.hpp), m
  /// entries. Empty for every other algorithm.
  Vector p_outputs;

  /// Exact: same k, same p (==) and every vector/matrix of the same shape with equal entries.
  friend bool operator==(const LearningState& a, const LearningState& b);
  friend bool operator!=(const LearningState& a, const LearningState& b) { return !(a == b); }
};

/// Memory that a step lends to the next, so that repeated steps on long trials allocate
/// nothing (at n = 10^6, touching fresh memory costs more than the arithmetic). Kept apart from
/// the state, as pinocchio keeps Data apart from Model: the state is a value, the workspace only
/// scratch. Its contents on entry do not matter; one workspace serves any algorithm and any n,
/// but not two steps running at the same time.
struct StepWorkspace {
  Vector innovation;   ///< kappa_k (y_k - z_hat_k) - G (u_k^applied - u_k), right side of (13)
  Vector input_delta;  ///< u_k^applied - u_k
  Vector correction;   ///< S^-1 innovation = z_hat_{k+1} - z_hat_k
  Vector z_hat_next;   ///< z_hat_{k+1}; holds z_hat_k after the step (swapped in)
  Vector u_next;       ///< u_{k+1}; holds u_k after the step (swapped in)
  Vector du;           ///< u_{k+1} - u_k^applied, for r_Delta,k
};

/// What one between-trial step used and produced.
struct TrialReport {
  long iteration = 0;             ///< k, the trial the measurement came from
  std::optional<double> kappa;    ///< kappa_k used (tr(K_k)/n for the full-covariance filter)
  std::optional<double> p;        ///< p_k used (tr(P_k)/n for the full-covariance filter)
  std::optional<double> r_delta;  ///< r_Delta,k produced
  double norm_inf = 0.0;          ///< |z_k|_inf of the error signal
  double norm_2 = 0.0;            ///< |z_k|_2 (Euclidean, not scaled by n)
  // Constrained algorithms (constrained.hpp) only; empty otherwise.
  std::optional<long> solver_iterations;   ///< iterations of the QP solver
  std::optional<double> solver_residual;   ///< relative KKT residual it reached
  std::optional<long> active_constraints;  ///< samples of u_{k+1} at a bound
  /// ModelFreeIlc only: the measurement was the adjoint trial of trial k (false: nominal).
  bool adjoint_trial = false;
  // MimoKalmanIlc with a per-output gain (mimo_algorithms.hpp) only, one entry per output;
  // empty otherwise (kappa, p and r_delta above then hold their means over the outputs).
  Vector kappa_outputs;    ///< kappa_k^i used
  Vector p_outputs;        ///< p_k^i used
  Vector r_delta_outputs;  ///< r_Delta,k^i produced
};

/// The between-trial contract every algorithm meets.
///
/// | symbol      | size | meaning                                                     |
/// |-------------|------|-------------------------------------------------------------|
/// | z           | n    | the error of trial k, z_k = y_k - r (y_k itself without r)  |
/// | applied     | n    | u_k^applied, the input actually applied in trial k           |
/// | state.u     | n    | u_k before, u_{k+1} after the step                           |
///
/// The measured output y and the reference r never reach an algorithm: AxisLearner
/// (ilc/axis.hpp) forms z = y - r and decides what was applied.
class LearningAlgorithm {
 public:
  virtual ~LearningAlgorithm() = default;
  virtual std::string_view name() const = 0;
  /// n, the trial length.
  virtual Eigen::Index samples() const = 0;
  /// k = 0, u_0 = 0, z_hat_0 = 0, p_0 from the design.
  virtual LearningState initial_state() const = 0;
  /// Checks that a restored state fits this design.
  /// @throws InvalidArgument naming the member (wrong length, non-finite entry, k < 0,
  ///         p <= 0, a member this algorithm does not use being non-empty).
  virtual void validate(const LearningState& state) const = 0;

  /// Given the error z_k = y_k - r of trial k, moves `state` to trial k+1 (state.u becomes
  /// u_{k+1}). `applied` is the input actually applied in trial k when it differs from state.u
  /// (clipped, edited by the user); the estimator then uses it in (5); nullptr means state.u.
  /// `workspace` is scratch memory reused across steps. Strong guarantee: on an exception the
  /// state is unchanged.
  /// @throws InvalidArgument when validate(state) fails, when z or *applied does not have n
  ///         samples or holds a non-finite sample.
  TrialReport step(LearningState& state, const Vector& z, const Vector* applied,
                   StepWorkspace& workspace) const;
  /// The same with a workspace of its own (allocates on every call).
  /// @throws InvalidArgument as above.
  TrialReport step(LearningState& state, const Vector& z, const Vector* applied = nullptr) const;

 private:
  /// The step proper: state validated, z and *applied of length n and finite.
  virtual TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                              StepWorkspace& workspace) const = 0;
};

/// How kappa_k is chosen in the scalar Kalman-filter ILC.
enum class GainRule {
  adaptive,  ///< Algorithm 1: r_Delta,k from the data (step 5(c))
  fixed,     ///< kappa_k = kappa for all k
  kalman,    ///< time-varying Kalman filter with r_Delta,k = r_Delta_d (Sections II-B, II-D)
};

/// The algorithm's name for the rule, as the job file spells it: "adaptive", "fixed_gain",
/// "kalman" (LearningAlgorithm::name of the Kalman family, constrained or not).
std::string_view algorithm_name(GainRule rule);

struct KalmanOptions {
  GainRule rule = GainRule::adaptive;
  double p0 = 1e4;
  double r_n = 5e-5;
  double r_delta_d = 1e-6;
  double kappa = 0.99;  ///< fixed rule only
  /// @throws InvalidArgument naming the parameter (p0 <= 0, r_n <= 0, r_delta_d < 0, kappa
  ///         outside (0, 1], non-finite): "r_n -1 must be a finite variance > 0".
  void validate() const;
};

/// Algorithm 1 of the paper and its fixed-gain and non-adaptive variants:
///   kappa_k     = p_k / (p_k + r_n)                          (or kappa, fixed rule)
///   z_hat_{k+1} = z_hat_k + S^-1 (kappa_k (y_k - z_hat_k) - G (u_k^applied - u_k))   (5),(13)
///   u_{k+1}     = -M z_hat_{k+1}                             (12)
///   r_Delta,k   = |G Delta_G (u_{k+1} - u_k^applied)|^2 / (n-1) + r_Delta_d   (adaptive)
///   p_{k+1}     = p_k r_n / (p_k + r_n) + r_Delta,k
class KalmanIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when lq is null or the options are invalid.
  KalmanIlc(LqOperatorPtr lq, KalmanOptions options);
  std::string_view name() const override;
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  const KalmanOptions& options() const { return options_; }
  const LqOperator& lq() const { return *lq_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  LqOperatorPtr lq_;
  KalmanOptions options_;
};

/// The full-covariance Kalman filter (6a)-(6c) combined with (12) and (13):
///   K_k = P_k (P_k + R_n)^-1,  P_{k+1} = P_k + R_Delta_d - P_k (P_k + R_n)^-1 P_k.
/// Dense only; O(n^3) per trial.
class FullCovarianceIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when lq is null, a matrix is not n x n and finite, not symmetric,
  ///         or R_n is not positive definite.
  FullCovarianceIlc(LqOperatorPtr lq, Matrix P0, Matrix R_n, Matrix R_delta_d);
  std::string_view name() const override { return "full_covariance"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  LqOperatorPtr lq_;
  Matrix P0_, R_n_, R_delta_d_;
};

/// The traditional ILC (14): u_{k+1} = Q (u_k + L e_k), e_k = -y_k.
class TraditionalIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when Q or L is null or their lengths differ.
  TraditionalIlc(SignalOperatorPtr Q, SignalOperatorPtr L);
  std::string_view name() const override { return "traditional"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  SignalOperatorPtr Q_, L_;
};

}  // namespace ilc
