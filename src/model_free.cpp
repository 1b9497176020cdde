#include "ilc/model_free.hpp"

namespace ilc {

void ModelFreeOptions::validate() const {
  require_positive(alpha, "alpha");
  require_positive(step, "step");
}

ModelFreeIlc::ModelFreeIlc(Eigen::Index n, ModelFreeOptions options) : n_(n), options_(options) {
  require_at_least(n, "samples n", 2);
  options_.validate();
}

LearningState ModelFreeIlc::initial_state() const {
  LearningState s;
  s.u = Vector::Zero(n_);
  return s;
}

void ModelFreeIlc::validate(const LearningState& s) const {
  require(s.iteration >= 0, "learning state iteration", static_cast<double>(s.iteration), ">= 0");
  require_signal(s.u, n_, "learning state u");
  if (s.z_hat.size() != 0 || s.P.size() != 0)
    throw InvalidArgument("learning state of model_free holds no z_hat and no P");
  if (s.p_outputs.size() != 0)
    throw InvalidArgument(
        "learning state p_outputs must be empty for model_free"
        " (it belongs to a group's per-output gain)");
  if ((s.nominal_u.size() == 0) != (s.nominal_z.size() == 0))
    throw InvalidArgument(
        "learning state nominal_u and nominal_z must both be set (waiting for the adjoint "
        "trial) or both be empty");
  if (s.nominal_u.size() != 0) {
    require_signal(s.nominal_u, n_, "learning state nominal_u");
    require_signal(s.nominal_z, n_, "learning state nominal_z");
  }
}

ModelFreeIlc::Phase ModelFreeIlc::phase(const LearningState& state) {
  return state.nominal_z.size() != 0 ? Phase::adjoint : Phase::nominal;
}

TrialReport ModelFreeIlc::step_nominal(LearningState& state, const Vector& z, const Vector* applied,
                                       StepWorkspace& workspace) const {
  validate(state);
  if (phase(state) != Phase::nominal)
    throw InvalidArgument("model_free: trial " + std::to_string(state.iteration) +
                          " waits for its adjoint trial, got the measurement of a nominal trial");
  return step(state, z, applied, workspace);
}

TrialReport ModelFreeIlc::step_adjoint(LearningState& state, const Vector& z, const Vector* applied,
                                       StepWorkspace& workspace) const {
  validate(state);
  if (phase(state) != Phase::adjoint)
    throw InvalidArgument("model_free: trial " + std::to_string(state.iteration) +
                          " is a nominal trial, got the measurement of an adjoint trial");
  return step(state, z, applied, workspace);
}

TrialReport ModelFreeIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                  StepWorkspace& ws) const {
  return phase(state) == Phase::nominal ? nominal(state, z, applied, ws)
                                        : adjoint(state, z, applied, ws);
}

TrialReport ModelFreeIlc::nominal(LearningState& state, const Vector& z, const Vector* applied,
                                  StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  report.norm_inf = z.lpNorm<Eigen::Infinity>();
  report.norm_2 = z.norm();
  const Vector& u = applied ? *applied : state.u;
  // u_adj = u_k + alpha rev(e_k), e_k = -z_k. The workspace vectors carry the three new
  // members, so nothing is allocated once they have n samples.
  ws.u_next = u - options_.alpha * z.reverse();
  ws.input_delta = u;
  ws.innovation = z;
  // Commit: nothing below can throw.
  state.u.swap(ws.u_next);
  state.nominal_u.swap(ws.input_delta);
  state.nominal_z.swap(ws.innovation);
  return report;
}

TrialReport ModelFreeIlc::adjoint(LearningState& state, const Vector& z, const Vector* applied,
                                  StepWorkspace& ws) const {
  if (applied) {
    Eigen::Index t = 0;
    while (t < n_ && (*applied)[t] == state.u[t]) ++t;
    if (t < n_)
      throw InvalidArgument("model_free: the adjoint trial of trial " +
                            std::to_string(state.iteration) + " applied " +
                            format_value((*applied)[t]) + " at sample " + std::to_string(t) +
                            " instead of the adjoint input " + format_value(state.u[t]) +
                            ", expected it unchanged (a clipped adjoint input does not measure "
                            "G^T e; lower alpha)");
  }
  TrialReport report;
  report.iteration = state.iteration;
  report.norm_inf = z.lpNorm<Eigen::Infinity>();
  report.norm_2 = z.norm();
  report.adjoint_trial = true;
  // G^T e_k = rev(z_adj - z_k) / alpha; u_{k+1} = u_k + beta G^T e_k.
  ws.u_next = state.nominal_u + (options_.step / options_.alpha) * (z - state.nominal_z).reverse();
  // Commit: nothing below can throw. The nominal members go back to the workspace.
  state.u.swap(ws.u_next);
  ws.input_delta.swap(state.nominal_u);
  ws.innovation.swap(state.nominal_z);
  state.nominal_u.resize(0);
  state.nominal_z.resize(0);
  ++state.iteration;
  return report;
}

}  // namespace ilc
