// The learning algorithms: one SISO axis, trial length n.
//
// Conventions (docs/conventions.md): u is added to the reference of the closed loop (Fig. 3);
// the measured signal y_k = z_k + n_k with z = y - r (the measured signal itself when there is
// no reference, Fig. 1); e = r - y = -z; u_0 = 0 and z_hat_0 = 0.
#pragma once

#include "ilc/lq.hpp"
#include "ilc/operators.hpp"

#include <optional>
#include <string_view>

namespace ilc {

/// Memory that one step lends to the next, so that repeated steps on long trials allocate
/// nothing (at n = 10^6, touching fresh memory costs more than the arithmetic). It is not part
/// of the learning state's value: copies start empty, and a saved state need not include it.
struct StepWorkspace {
  StepWorkspace() = default;
  StepWorkspace(const StepWorkspace&) {}
  StepWorkspace& operator=(const StepWorkspace&) { return *this; }
  StepWorkspace(StepWorkspace&&) noexcept = default;
  StepWorkspace& operator=(StepWorkspace&&) noexcept = default;
  ~StepWorkspace() = default;
  Vector a, b, c, d;
};

/// The learning state before trial k: everything a step needs besides the design. It can be
/// saved and restored exactly (all members but the workspace are plain numbers).
struct LearningState {
  long iteration = 0;  ///< k
  Vector u;            ///< u_k, the input for trial k as the algorithm computed it
  Vector z_hat;        ///< z_hat_k (Kalman-filter algorithms; empty otherwise)
  double p = 0.0;      ///< p_k (scalar Kalman recursions)
  Matrix P;            ///< P_k (full-covariance filter only)
  StepWorkspace workspace;  ///< reused memory, not part of the value
};

/// What one between-trial step used and produced.
struct TrialReport {
  long iteration = 0;             ///< k, the trial the measurement came from
  std::optional<double> kappa;    ///< kappa_k used (tr(K_k)/n for the full-covariance filter)
  std::optional<double> p;        ///< p_k used (tr(P_k)/n for the full-covariance filter)
  std::optional<double> r_delta;  ///< r_Delta,k produced
  double norm_inf = 0.0;          ///< |z_k|_inf of the measured signal
  double norm_2 = 0.0;            ///< |z_k|_2 (Euclidean, not scaled by n)
};

/// The between-trial contract every algorithm meets.
class LearningAlgorithm {
 public:
  virtual ~LearningAlgorithm() = default;
  virtual std::string_view name() const = 0;
  virtual Eigen::Index samples() const = 0;
  /// k = 0, u_0 = 0, z_hat_0 = 0, p_0 from the design.
  virtual LearningState initial_state() const = 0;
  /// Checks that a restored state fits this design; throws InvalidArgument otherwise.
  virtual void validate(const LearningState& state) const = 0;
  /// Given y_k measured in trial k, moves `state` to trial k+1 (state.u becomes u_{k+1}).
  /// `applied` is the input actually applied in trial k when it differs from state.u (clipped,
  /// edited by the user); the estimator then uses it in (5). Strong guarantee: on an exception
  /// (wrong length, NaN, ...) the state is unchanged.
  virtual TrialReport step(LearningState& state, const Vector& measured,
                           const Vector* applied = nullptr) const = 0;
};

/// How kappa_k is chosen in the scalar Kalman-filter ILC.
enum class GainRule {
  adaptive,  ///< Algorithm 1: r_Delta,k from the data (step 5(c))
  fixed,     ///< kappa_k = kappa for all k
  kalman,    ///< time-varying Kalman filter with r_Delta,k = r_Delta_d (Sections II-B, II-D)
};

struct KalmanOptions {
  GainRule rule = GainRule::adaptive;
  double p0 = 1e4;
  double r_n = 5e-5;
  double r_delta_d = 1e-6;
  double kappa = 0.99;  ///< fixed rule only
  /// Throws InvalidArgument naming the parameter (p0 <= 0, r_n <= 0, r_delta_d < 0, kappa
  /// outside (0, 1], non-finite).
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
  KalmanIlc(LqOperatorPtr lq, KalmanOptions options);
  std::string_view name() const override;
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  TrialReport step(LearningState& state, const Vector& measured,
                   const Vector* applied = nullptr) const override;
  const KalmanOptions& options() const { return options_; }
  const LqOperator& lq() const { return *lq_; }

 private:
  LqOperatorPtr lq_;
  KalmanOptions options_;
};

/// The full-covariance Kalman filter (6a)-(6c) combined with (12) and (13):
///   K_k = P_k (P_k + R_n)^-1,  P_{k+1} = P_k + R_Delta_d - P_k (P_k + R_n)^-1 P_k.
/// Dense only; O(n^3) per trial.
class FullCovarianceIlc final : public LearningAlgorithm {
 public:
  FullCovarianceIlc(LqOperatorPtr lq, Matrix P0, Matrix R_n, Matrix R_delta_d);
  std::string_view name() const override { return "full_covariance"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  TrialReport step(LearningState& state, const Vector& measured,
                   const Vector* applied = nullptr) const override;

 private:
  LqOperatorPtr lq_;
  Matrix P0_, R_n_, R_delta_d_;
};

/// The traditional ILC (14): u_{k+1} = Q (u_k + L e_k), e_k = -y_k.
class TraditionalIlc final : public LearningAlgorithm {
 public:
  TraditionalIlc(SignalOperatorPtr Q, SignalOperatorPtr L);
  std::string_view name() const override { return "traditional"; }
  Eigen::Index samples() const override;
  LearningState initial_state() const override;
  void validate(const LearningState& state) const override;
  TrialReport step(LearningState& state, const Vector& measured,
                   const Vector* applied = nullptr) const override;

 private:
  SignalOperatorPtr Q_, L_;
};

}  // namespace ilc
