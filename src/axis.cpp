#include "ilc/axis.hpp"

#include <utility>

#include "learning_commit.hpp"

namespace ilc {

bool operator==(const AxisState& a, const AxisState& b) {
  return a.learning == b.learning && same_values(a.output, b.output) && a.watchdog == b.watchdog;
}

namespace {

const std::shared_ptr<const LearningAlgorithm>& require_algorithm(
    const std::shared_ptr<const LearningAlgorithm>& a) {
  if (!a) throw InvalidArgument("AxisLearner needs a learning algorithm, got none");
  return a;
}

}  // namespace

AxisLearner::AxisLearner(std::shared_ptr<const LearningAlgorithm> algorithm, Options options)
    : algorithm_(require_algorithm(algorithm)),
      options_(std::move(options)),
      watchdog_(options_.watchdog) {
  if (options_.reference) require_signal(*options_.reference, samples(), "reference");
  options_.limits.validate();
}

AxisState AxisLearner::initial_state() const {
  AxisState s;
  s.learning = algorithm_->initial_state();
  s.output = s.learning.u;
  if (options_.limits.u_max) {
    const InputLimits u_only{options_.limits.u_max, std::nullopt};
    u_only.apply(s.output, s.output);
  }
  return s;
}

void AxisLearner::validate(const AxisState& s) const {
  algorithm_->validate(s.learning);
  require_signal(s.output, samples(), "axis state output");
  require_at_least(s.watchdog.growth, "watchdog growth", 0);
  if (s.watchdog.last_norm_2) require_non_negative(*s.watchdog.last_norm_2, "watchdog last |z|_2");
}

AxisUpdate AxisLearner::update(AxisState& state, const Vector& y_measured, const Vector* applied,
                               AxisWorkspace& ws) const {
  validate(state);
  const Eigen::Index n = samples();
  require_signal(y_measured, n, "measured signal");
  if (applied) require_signal(*applied, n, "applied input");

  // 1. z = y - r; without a reference z is y itself, not a copy (8 MB and a pass at n = 1e6).
  if (options_.reference) ws.z = y_measured - *options_.reference;
  const Vector& z = options_.reference ? ws.z : y_measured;
  // 2. The input applied in trial k, passed on only when it is not the one computed.
  const Vector& u_applied = applied ? *applied : state.output;
  AxisUpdate result;
  result.applied_differs = !bitwise_equal(u_applied, state.learning.u);

  // 3. The step, on a copy: a refused trial must leave the state as it was. Assignment reuses
  // the workspace's memory when the sizes match.
  ws.next = state.learning;
  result.report =
      algorithm_->step(ws.next, z, result.applied_differs ? &u_applied : nullptr, ws.step);
  // 4. Limits against the applied input.
  ws.output = ws.next.u;
  result.clip = options_.limits.apply(u_applied, ws.output);
  // 5. Watchdog.
  WatchdogState watch = state.watchdog;
  result.watchdog = watchdog_.observe(watch, result.report.norm_2);
  result.output = ws.output;

  if (result.watchdog.refuse) return result;
  // Commit: swaps and scalar copies, nothing throws.
  detail::commit_learning(state.learning, ws.next);
  state.output.swap(ws.output);
  state.watchdog = watch;
  result.committed = true;
  return result;
}

AxisUpdate AxisLearner::update(AxisState& state, const Vector& y_measured,
                               const Vector* applied) const {
  AxisWorkspace ws;
  return update(state, y_measured, applied, ws);
}

}  // namespace ilc
