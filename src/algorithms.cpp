#include "ilc/algorithms.hpp"

#include <cmath>

#include "ilc/design.hpp"
#include "structured_update.hpp"

namespace ilc {
namespace {

void norms(const Vector& y, TrialReport& r) {
  r.norm_inf = y.lpNorm<Eigen::Infinity>();
  r.norm_2 = y.norm();
}

void require_state_signal(const Vector& v, Eigen::Index n, const std::string& what) {
  require_signal(v, n, "learning state " + what);
}

void require_iteration(long k) {
  require(k >= 0, "learning state iteration", static_cast<double>(k), ">= 0");
}

/// The model-free members and the per-output p of a group must be empty for every other
/// algorithm.
void require_no_adjoint_wait(const LearningState& s, std::string_view name) {
  if (s.nominal_u.size() != 0 || s.nominal_z.size() != 0)
    throw InvalidArgument("learning state nominal_u and nominal_z must be empty for " +
                          std::string(name) + " (they belong to model_free)");
  if (s.p_outputs.size() != 0)
    throw InvalidArgument("learning state p_outputs must be empty for " + std::string(name) +
                          " (it belongs to a group's per-output gain)");
}

}  // namespace

bool operator==(const LearningState& a, const LearningState& b) {
  return a.iteration == b.iteration && a.p == b.p && same_values(a.u, b.u) &&
         same_values(a.z_hat, b.z_hat) && same_values(a.P, b.P) &&
         same_values(a.nominal_u, b.nominal_u) && same_values(a.nominal_z, b.nominal_z) &&
         same_values(a.p_outputs, b.p_outputs);
}

TrialReport LearningAlgorithm::step(LearningState& state, const Vector& z, const Vector* applied,
                                    StepWorkspace& workspace) const {
  validate(state);
  const Eigen::Index n = samples();
  require_signal(z, n, "measured signal");
  if (applied) require_signal(*applied, n, "applied input");
  return do_step(state, z, applied, workspace);
}

TrialReport LearningAlgorithm::step(LearningState& state, const Vector& z,
                                    const Vector* applied) const {
  StepWorkspace workspace;
  return step(state, z, applied, workspace);
}

// ---------------------------------------------------------------------------------------------
void KalmanOptions::validate() const {
  require_positive(p0, "p0");
  require_positive(r_n, "r_n", "variance");
  require_non_negative(r_delta_d, "r_delta_d", "variance");
  if (rule == GainRule::fixed) require_in(kappa, "kappa", open(0), closed(1));
}

KalmanIlc::KalmanIlc(LqOperatorPtr lq, KalmanOptions options)
    : lq_(std::move(lq)), options_(options) {
  if (!lq_) throw InvalidArgument("KalmanIlc needs an LQ design, got none");
  options_.validate();
}

std::string_view algorithm_name(GainRule rule) {
  switch (rule) {
    case GainRule::adaptive:
      return "adaptive";
    case GainRule::fixed:
      return "fixed_gain";
    case GainRule::kalman:
      return "kalman";
  }
  return "kalman";
}

std::string_view KalmanIlc::name() const { return algorithm_name(options_.rule); }

Eigen::Index KalmanIlc::samples() const { return lq_->samples(); }

LearningState KalmanIlc::initial_state() const {
  const Eigen::Index n = samples();
  LearningState s;
  s.z_hat = Vector::Zero(n);
  s.u = lq_->control(s.z_hat);  // step 5(a): u_0 = -M z_hat_0 = 0
  s.p = options_.p0;
  return s;
}

void KalmanIlc::validate(const LearningState& s) const {
  require_iteration(s.iteration);
  require_state_signal(s.u, samples(), "u");
  require_state_signal(s.z_hat, samples(), "z_hat");
  require_positive(s.p, "learning state p");
  if (s.P.size() != 0)
    throw InvalidArgument("learning state P must be empty for " + std::string(name()));
  require_no_adjoint_wait(s, name());
}

TrialReport KalmanIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                               StepWorkspace& ws) const {
  const Eigen::Index n = samples();
  const KalmanOptions& o = options_;

  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);

  const double kappa = o.rule == GainRule::fixed ? o.kappa : kappa_of(state.p, o.r_n);
  // (5) with (12): (I + G M)(z_hat_{k+1} - z_hat_k) = kappa (y_k - z_hat_k) - G (u_k^a - u_k),
  // which is (13) when the applied input is the computed one. All vectors live in the
  // workspace, so a repeated step allocates nothing; the state is touched only at the end.
  // At n = 1e6 a vector pass costs about as much as a filter pass (memory, not arithmetic),
  // and a fresh 8 MB vector as much again in page faults: the correction S^-1 innovation is
  // solved into z_hat_next and z_hat_k added in place, so no pass writes a separate output
  // stream for it and, without an applied input, `correction` is never needed.
  // The structured backend fuses all of it, without an applied input, into three block passes
  // with the same operations sample for sample (src/structured_update.hpp).
  Vector& z_next = ws.z_hat_next;
  Vector& u_next = ws.u_next;
  const bool adaptive = o.rule == GainRule::adaptive;
  double energy = 0.0;  // model_error_energy(u_{k+1} - u_k^a), the adaptive rule's
  if (applied ||
      !detail::structured_kalman_update(*lq_, kappa, z, state.z_hat, adaptive ? &state.u : nullptr,
                                        z_next, u_next, energy)) {
    Vector& innovation = ws.innovation;
    innovation = kappa * (z - state.z_hat);
    if (applied) {
      ws.input_delta = *applied - state.u;
      lq_->apply_G(ws.input_delta, ws.correction);  // G (u_k^a - u_k), correction as scratch
      innovation -= ws.correction;
    }
    lq_->solve_S(innovation, z_next);  // S^-1 innovation = z_hat_{k+1} - z_hat_k
    z_next += state.z_hat;
    lq_->control(z_next, u_next);
    if (adaptive) {
      ws.du = u_next - (applied ? *applied : state.u);
      energy = lq_->model_error_energy(ws.du);
    }
  }

  double p_new = state.p;
  if (o.rule != GainRule::fixed) {
    double r_delta = o.r_delta_d;
    if (adaptive) r_delta += energy / static_cast<double>(n - 1);
    p_new = p_next(state.p, o.r_n, r_delta);
    report.p = state.p;
    report.r_delta = r_delta;
  }
  report.kappa = kappa;

  // Commit: nothing below can throw. The previous z_hat_k and u_k stay in the workspace.
  state.z_hat.swap(z_next);
  state.u.swap(u_next);
  state.p = p_new;
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
FullCovarianceIlc::FullCovarianceIlc(LqOperatorPtr lq, Matrix P0, Matrix R_n, Matrix R_delta_d)
    : lq_(std::move(lq)),
      P0_(std::move(P0)),
      R_n_(std::move(R_n)),
      R_delta_d_(std::move(R_delta_d)) {
  if (!lq_) throw InvalidArgument("FullCovarianceIlc needs an LQ design, got none");
  const Eigen::Index n = lq_->samples();
  require_matrix(P0_, n, n, "P0");
  require_matrix(R_n_, n, n, "R_n");
  require_matrix(R_delta_d_, n, n, "R_delta_d");
  const auto symmetric = [](const Matrix& m) {
    return (m - m.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + m.cwiseAbs().maxCoeff());
  };
  if (!symmetric(P0_)) throw InvalidArgument("P0 must be symmetric");
  if (!symmetric(R_n_)) throw InvalidArgument("R_n must be symmetric");
  if (!symmetric(R_delta_d_)) throw InvalidArgument("R_delta_d must be symmetric");
  if (Eigen::LLT<Matrix>(R_n_).info() != Eigen::Success)
    throw InvalidArgument("R_n must be positive definite");
}

Eigen::Index FullCovarianceIlc::samples() const { return lq_->samples(); }

LearningState FullCovarianceIlc::initial_state() const {
  LearningState s;
  s.z_hat = Vector::Zero(samples());
  s.u = lq_->control(s.z_hat);
  s.P = P0_;
  return s;
}

void FullCovarianceIlc::validate(const LearningState& s) const {
  require_iteration(s.iteration);
  require_state_signal(s.u, samples(), "u");
  require_state_signal(s.z_hat, samples(), "z_hat");
  require_matrix(s.P, samples(), samples(), "learning state P");
  require_no_adjoint_wait(s, name());
}

TrialReport FullCovarianceIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                       StepWorkspace&) const {
  const Eigen::Index n = samples();

  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);

  const Matrix& P = state.P;
  // (6b): K = P (P + R_n)^-1 = ((P + R_n)^-1 P)^T for symmetric P, R_n.
  const Eigen::LDLT<Matrix> PR(P + R_n_);
  const Matrix K = PR.solve(P).transpose();
  // (6c): P_{k+1} = P + R_Delta_d - P (P + R_n)^-1 P. Since P - P (P + R_n)^-1 P =
  // P (P + R_n)^-1 R_n, this is K R_n + R_Delta_d, which avoids the cancellation of (6c) as
  // printed when P >> R_n (p0 = 1e4 against r_n = 5e-5 loses 8 digits there).
  Matrix P_next = K * R_n_ + R_delta_d_;
  P_next = 0.5 * (P_next + P_next.transpose()).eval();

  Vector innovation = K * (z - state.z_hat);
  if (applied) innovation -= lq_->apply_G(*applied - state.u);
  Vector z_next = state.z_hat + lq_->solve_S(innovation);
  Vector u_next = lq_->control(z_next);

  report.kappa = K.trace() / static_cast<double>(n);
  report.p = P.trace() / static_cast<double>(n);
  report.r_delta = R_delta_d_.trace() / static_cast<double>(n);

  state.z_hat.swap(z_next);
  state.u.swap(u_next);
  state.P.swap(P_next);
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
TraditionalIlc::TraditionalIlc(SignalOperatorPtr Q, SignalOperatorPtr L)
    : Q_(std::move(Q)), L_(std::move(L)) {
  if (!Q_ || !L_) throw InvalidArgument("TraditionalIlc needs both Q and L");
  if (Q_->samples() != L_->samples()) {
    throw InvalidArgument("Q has " + std::to_string(Q_->samples()) + " samples but L has " +
                          std::to_string(L_->samples()));
  }
}

Eigen::Index TraditionalIlc::samples() const { return Q_->samples(); }

LearningState TraditionalIlc::initial_state() const {
  LearningState s;
  s.u = Vector::Zero(samples());
  return s;
}

void TraditionalIlc::validate(const LearningState& s) const {
  require_iteration(s.iteration);
  require_state_signal(s.u, samples(), "u");
  if (s.z_hat.size() != 0 || s.P.size() != 0)
    throw InvalidArgument("learning state of the traditional ILC holds only u");
  require_no_adjoint_wait(s, name());
}

TrialReport TraditionalIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                    StepWorkspace&) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  // (14) with e_k = -y_k.
  const Vector& u = applied ? *applied : state.u;
  Vector u_next = Q_->apply(u - L_->apply(z));
  state.u.swap(u_next);
  ++state.iteration;
  return report;
}

}  // namespace ilc
