#include "ilc/group.hpp"

#include <string>
#include <utility>

#include "learning_commit.hpp"

namespace ilc {

bool operator==(const GroupState& a, const GroupState& b) {
  return a.learning == b.learning && same_values(a.output, b.output) && a.watchdog == b.watchdog;
}

namespace {

const std::shared_ptr<const LearningAlgorithm>& require_algorithm(
    const std::shared_ptr<const LearningAlgorithm>& a) {
  if (!a) throw InvalidArgument("GroupLearner needs a learning algorithm, got none");
  return a;
}

template <class T>
void require_per_axis(const std::vector<T>& v, int axes, const char* what) {
  if (!v.empty() && static_cast<int>(v.size()) != axes)
    throw InvalidArgument(std::string(what) + " has " + std::to_string(v.size()) +
                          " entries, expected 0 or " + std::to_string(axes) + " (one per axis)");
}

/// Channel j of a stacked signal, or an empty vector when the signal is empty.
Vector channel(const Vector& x, int j, Eigen::Index n) {
  return x.size() ? Vector(x.segment(j * n, n)) : Vector();
}

}  // namespace

GroupLearner::GroupLearner(std::shared_ptr<const LearningAlgorithm> algorithm, int axes,
                           Options options)
    : algorithm_(require_algorithm(algorithm)), axes_(axes), options_(std::move(options)) {
  require_at_least(axes, "axes", 1);
  if (algorithm_->samples() % axes != 0)
    throw InvalidArgument("the algorithm has " + std::to_string(algorithm_->samples()) +
                          " samples, expected a multiple of the " + std::to_string(axes) +
                          " axes (stacked signals)");
  if (options_.reference) require_signal(*options_.reference, samples(), "reference");
  require_per_axis(options_.limits, axes, "limits");
  require_per_axis(options_.watchdog, axes, "watchdog");
  for (const auto& l : options_.limits) l.validate();
  for (int j = 0; j < axes; ++j)
    watchdogs_.emplace_back(options_.watchdog.empty() ? WatchdogOptions{} : options_.watchdog[j]);
}

GroupState GroupLearner::initial_state() const {
  GroupState s;
  s.learning = algorithm_->initial_state();
  s.output = s.learning.u;
  const Eigen::Index n = trial_samples();
  for (int j = 0; j < axes_ && !options_.limits.empty(); ++j)
    if (options_.limits[j].u_max) {
      const InputLimits u_only{options_.limits[j].u_max, std::nullopt};
      Vector c = s.output.segment(j * n, n);
      u_only.apply(c, c);
      s.output.segment(j * n, n) = c;
    }
  s.watchdog.assign(axes_, WatchdogState{});
  return s;
}

void GroupLearner::validate(const GroupState& s) const {
  algorithm_->validate(s.learning);
  require_signal(s.output, samples(), "group state output");
  if (static_cast<int>(s.watchdog.size()) != axes_)
    throw InvalidArgument("group state has " + std::to_string(s.watchdog.size()) +
                          " watchdog states, expected " + std::to_string(axes_) +
                          " (one per axis)");
  for (const auto& w : s.watchdog) {
    require_at_least(w.growth, "watchdog growth", 0);
    if (w.last_norm_2) require_non_negative(*w.last_norm_2, "watchdog last |z|_2");
  }
}

GroupUpdate GroupLearner::update(GroupState& state, const Vector& y_measured, const Vector* applied,
                                 GroupWorkspace& ws) const {
  validate(state);
  const Eigen::Index n = trial_samples();
  require_signal(y_measured, samples(), "measured signal");
  if (applied) require_signal(*applied, samples(), "applied input");

  // 1. z = y - r (y itself without a reference).
  if (options_.reference) ws.z = y_measured - *options_.reference;
  const Vector& z = options_.reference ? ws.z : y_measured;
  // 2. The input applied in trial k, passed on only when it is not the one computed.
  const Vector& u_applied = applied ? *applied : state.output;
  GroupUpdate result;
  result.applied_differs = !bitwise_equal(u_applied, state.learning.u);

  // 3. The step, on a copy: a refused trial leaves the state as it was.
  ws.next = state.learning;
  result.report =
      algorithm_->step(ws.next, z, result.applied_differs ? &u_applied : nullptr, ws.step);
  // 4. Each axis's limits on its channel, against its applied input.
  ws.output = ws.next.u;
  result.clip.resize(axes_);
  if (!options_.limits.empty())
    for (int j = 0; j < axes_; ++j) {
      if (!options_.limits[j].any()) continue;
      const Vector a = u_applied.segment(j * n, n);
      Vector c = ws.output.segment(j * n, n);
      result.clip[j] = options_.limits[j].apply(a, c);
      ws.output.segment(j * n, n) = c;
    }
  // 5. Each axis's watchdog on |z_k|_2 of its channel; the per-axis reports.
  std::vector<WatchdogState> watch = state.watchdog;
  const TrialReport& g = result.report;
  bool refuse = false;
  for (int j = 0; j < axes_; ++j) {
    TrialReport a;
    a.iteration = g.iteration;
    a.kappa = g.kappa_outputs.size() ? std::optional<double>(g.kappa_outputs[j]) : g.kappa;
    a.p = g.p_outputs.size() ? std::optional<double>(g.p_outputs[j]) : g.p;
    a.r_delta = g.r_delta_outputs.size() ? std::optional<double>(g.r_delta_outputs[j]) : g.r_delta;
    const auto zj = z.segment(j * n, n);
    a.norm_inf = zj.cwiseAbs().maxCoeff();
    a.norm_2 = zj.norm();
    a.solver_iterations = g.solver_iterations;
    a.solver_residual = g.solver_residual;
    a.active_constraints = g.active_constraints;
    a.adjoint_trial = g.adjoint_trial;
    result.watchdog.push_back(watchdogs_[j].observe(watch[j], a.norm_2));
    refuse = refuse || result.watchdog.back().refuse;
    result.axes.push_back(std::move(a));
  }
  result.output = ws.output;
  if (refuse) return result;

  // Commit: swaps and scalar copies, nothing throws.
  detail::commit_learning(state.learning, ws.next);
  state.output.swap(ws.output);
  state.watchdog.swap(watch);
  result.committed = true;
  return result;
}

GroupUpdate GroupLearner::update(GroupState& state, const Vector& y_measured,
                                 const Vector* applied) const {
  GroupWorkspace ws;
  return update(state, y_measured, applied, ws);
}

std::vector<AxisState> GroupLearner::split(const GroupState& s) const {
  validate(s);
  if (s.learning.P.size())
    throw InvalidArgument("a group state with a full covariance P has no per-axis view");
  const Eigen::Index n = trial_samples();
  std::vector<AxisState> out(axes_);
  for (int j = 0; j < axes_; ++j) {
    LearningState& l = out[j].learning;
    l.iteration = s.learning.iteration;
    l.u = channel(s.learning.u, j, n);
    l.z_hat = channel(s.learning.z_hat, j, n);
    l.nominal_u = channel(s.learning.nominal_u, j, n);
    l.nominal_z = channel(s.learning.nominal_z, j, n);
    l.p = s.learning.p_outputs.size() ? s.learning.p_outputs[j] : s.learning.p;
    out[j].output = channel(s.output, j, n);
    out[j].watchdog = s.watchdog[j];
  }
  return out;
}

GroupState GroupLearner::join(const std::vector<AxisState>& axes) const {
  if (static_cast<int>(axes.size()) != axes_)
    throw InvalidArgument("join: " + std::to_string(axes.size()) + " axis states, expected " +
                          std::to_string(axes_));
  const Eigen::Index n = trial_samples();
  const bool per_output = algorithm_->initial_state().p_outputs.size() > 0;
  const AxisState& first = axes.front();
  auto stack = [&](auto member, const char* what) {
    const Eigen::Index size = (first.learning.*member).size();
    if (size != 0 && size != n)
      throw InvalidArgument(std::string("join: axis 0 ") + what + " has " + std::to_string(size) +
                            " samples, expected " + std::to_string(n) + " or none");
    Vector out(size ? axes_ * n : 0);
    for (int j = 0; j < axes_; ++j) {
      const Vector& v = axes[j].learning.*member;
      if (v.size() != size)
        throw InvalidArgument("join: axis " + std::to_string(j) + " " + what + " has " +
                              std::to_string(v.size()) + " samples, expected " +
                              std::to_string(size) + " (as axis 0)");
      if (size) out.segment(j * n, n) = v;
    }
    return out;
  };
  GroupState s;
  s.learning.iteration = first.learning.iteration;
  s.learning.u = stack(&LearningState::u, "u");
  s.learning.z_hat = stack(&LearningState::z_hat, "z_hat");
  s.learning.nominal_u = stack(&LearningState::nominal_u, "nominal_u");
  s.learning.nominal_z = stack(&LearningState::nominal_z, "nominal_z");
  if (per_output) s.learning.p_outputs.resize(axes_);
  s.output.resize(axes_ * n);
  for (int j = 0; j < axes_; ++j) {
    const AxisState& a = axes[j];
    if (a.learning.iteration != first.learning.iteration)
      throw InvalidArgument("join: axis " + std::to_string(j) + " is at trial " +
                            std::to_string(a.learning.iteration) + ", expected " +
                            std::to_string(first.learning.iteration) + " (as axis 0)");
    if (a.learning.P.size() || a.learning.p_outputs.size())
      throw InvalidArgument("join: axis " + std::to_string(j) +
                            " holds a covariance P or p_outputs, expected neither");
    if (per_output) {
      s.learning.p_outputs[j] = a.learning.p;
    } else if (a.learning.p != first.learning.p) {
      throw InvalidArgument("axis " + std::to_string(j) + " p " + std::to_string(a.learning.p) +
                            " differs from axis 0 p " + std::to_string(first.learning.p) +
                            "; expected one p for the group's one gain");
    }
    if (a.output.size() != n)
      throw InvalidArgument("join: axis " + std::to_string(j) + " output has " +
                            std::to_string(a.output.size()) + " samples, expected " +
                            std::to_string(n));
    s.output.segment(j * n, n) = a.output;
    s.watchdog.push_back(a.watchdog);
  }
  if (!per_output) s.learning.p = first.learning.p;
  validate(s);
  return s;
}

}  // namespace ilc
