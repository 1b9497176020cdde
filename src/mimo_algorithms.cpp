#include "ilc/mimo_algorithms.hpp"

#include <cassert>
#include <string>

#include "ilc/design.hpp"

namespace ilc {
namespace {

std::string indexed(const char* name, int i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

}  // namespace

double MimoKalmanOptions::r_n_of(int output) const {
  assert(output >= 0);
  if (r_n.size() == 1) return r_n.front();
  assert(static_cast<std::size_t>(output) < r_n.size());
  return r_n[static_cast<std::size_t>(output)];
}

void MimoKalmanOptions::validate(int outputs) const {
  require_positive(p0, "p0");
  const std::size_t count = r_n.size();
  if (gain == GainStructure::scalar && count != 1) {
    throw InvalidArgument("r_n has " + std::to_string(count) +
                          " values, expected 1 for the scalar gain");
  }
  if (count != 1 && count != static_cast<std::size_t>(outputs)) {
    throw InvalidArgument("r_n has " + std::to_string(count) + " values, expected 1 or " +
                          std::to_string(outputs) + " (one per output)");
  }
  if (count == 1) {
    require_positive(r_n.front(), "r_n", "variance");
  } else {
    for (std::size_t i = 0; i < count; ++i)
      require_positive(r_n[i], indexed("r_n", static_cast<int>(i)), "variance");
  }
  require_non_negative(r_delta_d, "r_delta_d", "variance");
  if (rule == GainRule::fixed) require_in(kappa, "kappa", open(0), closed(1));
}

MimoKalmanIlc::MimoKalmanIlc(MimoLqOperatorPtr lq, MimoKalmanOptions options)
    : lq_(std::move(lq)), options_(std::move(options)) {
  if (!lq_) throw InvalidArgument("MimoKalmanIlc needs a group LQ design, got none");
  options_.validate(lq_->channels());
}

LearningState MimoKalmanIlc::initial_state() const {
  LearningState s;
  s.z_hat = Vector::Zero(samples());
  s.u = lq_->control(s.z_hat);  // step 5(a): u_0 = -M z_hat_0 = 0
  if (options_.gain == GainStructure::scalar) {
    s.p = options_.p0;
  } else {
    s.p_outputs = Vector::Constant(channels(), options_.p0);
  }
  return s;
}

void MimoKalmanIlc::validate(const LearningState& s) const {
  require(s.iteration >= 0, "learning state iteration", static_cast<double>(s.iteration), ">= 0");
  require_signal(s.u, samples(), "learning state u");
  require_signal(s.z_hat, samples(), "learning state z_hat");
  if (options_.gain == GainStructure::scalar) {
    require_positive(s.p, "learning state p");
    if (s.p_outputs.size() != 0)
      throw InvalidArgument("learning state p_outputs must be empty for the scalar gain, has " +
                            std::to_string(s.p_outputs.size()) + " entries");
  } else {
    if (s.p_outputs.size() != channels())
      throw InvalidArgument("learning state p_outputs has " + std::to_string(s.p_outputs.size()) +
                            " entries, expected " + std::to_string(channels()) +
                            " (one per output)");
    for (int i = 0; i < channels(); ++i)
      require_positive(s.p_outputs[i], indexed("learning state p_outputs", i));
    require(s.p == 0.0, "learning state p", s.p,
            "0 for the per-output gain (p_outputs holds p_k^i)");
  }
  if (s.P.size() != 0)
    throw InvalidArgument("learning state P must be empty for " + std::string(name()));
  if (s.nominal_u.size() != 0 || s.nominal_z.size() != 0)
    throw InvalidArgument("learning state nominal_u and nominal_z must be empty for " +
                          std::string(name()) + " (they belong to model_free)");
}

TrialReport MimoKalmanIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                   StepWorkspace& ws) const {
  const Eigen::Index n = lq_->trial_samples();
  const int m = channels();
  const MimoKalmanOptions& o = options_;
  const bool per_output = o.gain == GainStructure::per_output;

  TrialReport report;
  report.iteration = state.iteration;
  report.norm_inf = z.lpNorm<Eigen::Infinity>();
  report.norm_2 = z.norm();

  // K_k: one kappa for the group, or kappa_k^i on the rows of output i.
  Vector kappa(per_output ? m : 1);
  for (Eigen::Index i = 0; i < kappa.size(); ++i) {
    kappa[i] = o.rule == GainRule::fixed ? o.kappa
                                         : kappa_of(per_output ? state.p_outputs[i] : state.p,
                                                    o.r_n_of(static_cast<int>(i)));
  }
  // (5) with (12): S (z_hat_{k+1} - z_hat_k) = K_k (y_k - z_hat_k) - G (u_k^a - u_k), which
  // holds for any K_k (docs/mimo.md). The state is touched only at the end.
  Vector& innovation = ws.innovation;
  innovation.resize(samples());
  if (per_output) {
    for (int i = 0; i < m; ++i)
      innovation.segment(i * n, n) =
          kappa[i] * (z.segment(i * n, n) - state.z_hat.segment(i * n, n));
  } else {
    innovation = kappa[0] * (z - state.z_hat);
  }
  if (applied) {
    ws.input_delta = *applied - state.u;
    lq_->apply_G(ws.input_delta, ws.correction);
    innovation -= ws.correction;
  }
  lq_->solve_S(innovation, ws.correction);
  Vector& z_next = ws.z_hat_next;
  Vector& u_next = ws.u_next;
  z_next = state.z_hat + ws.correction;
  lq_->control(z_next, u_next);

  // The recursions of p: one per output, or one for the group.
  Vector p_new = per_output ? state.p_outputs : Vector::Constant(1, state.p);
  if (o.rule != GainRule::fixed) {
    Vector r_delta = Vector::Constant(kappa.size(), o.r_delta_d);
    if (o.rule == GainRule::adaptive) {
      ws.du = u_next - (applied ? *applied : state.u);
      if (per_output) {
        Vector energies;
        lq_->model_error_energies(ws.du, energies);
        r_delta += energies / static_cast<double>(n - 1);
      } else {
        // The pooled variance of the m outputs, sum_i |Delta_i|^2 / sum_i (n - 1).
        r_delta[0] += lq_->model_error_energy(ws.du) / static_cast<double>(m * (n - 1));
      }
    }
    for (Eigen::Index i = 0; i < p_new.size(); ++i)
      p_new[i] = p_next(p_new[i], o.r_n_of(static_cast<int>(i)), r_delta[i]);
    const Vector p_used = per_output ? state.p_outputs : Vector::Constant(1, state.p);
    report.p = p_used.mean();
    report.r_delta = r_delta.mean();
    if (per_output) {
      report.p_outputs = p_used;
      report.r_delta_outputs = r_delta;
    }
  }
  report.kappa = kappa.mean();
  if (per_output) report.kappa_outputs = kappa;

  // Commit: nothing below can throw.
  state.z_hat.swap(z_next);
  state.u.swap(u_next);
  if (per_output) {
    state.p_outputs.swap(p_new);
  } else {
    state.p = p_new[0];
  }
  ++state.iteration;
  return report;
}

MimoLqWeights norm_optimal_weights(const NormOptimalOptions& options) {
  options.validate();
  MimoLqWeights w;
  w.zeta = options.error_weight / (options.input_weight + options.change_weight);
  if (options.weight_filter) w.H.push_back(*options.weight_filter);
  return w;
}

NormOptimalIlc make_norm_optimal(const TransferMatrix& G, const NormOptimalOptions& options,
                                 Eigen::Index n, Backend backend) {
  return NormOptimalIlc(make_mimo_lq(G, norm_optimal_weights(options), n, backend), options);
}

}  // namespace ilc
