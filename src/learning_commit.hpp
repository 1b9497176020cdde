// The commit of a learner's update (AxisLearner, GroupLearner): the candidate state the step
// produced is swapped into the state, member by member, so that nothing can throw. One place,
// so that a new LearningState member is committed by both (p_outputs once was not).
#pragma once

#include "ilc/algorithms.hpp"

namespace ilc::detail {

inline void commit_learning(LearningState& state, LearningState& next) noexcept {
  state.u.swap(next.u);
  state.z_hat.swap(next.z_hat);
  state.P.swap(next.P);
  state.nominal_u.swap(next.nominal_u);
  state.nominal_z.swap(next.nominal_z);
  state.p_outputs.swap(next.p_outputs);
  state.p = next.p;
  state.iteration = next.iteration;
}

}  // namespace ilc::detail
