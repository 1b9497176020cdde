// The Python side of ilc::LearningState: the state itself, the buffers that a step reads its
// measured and applied signals into, and the leases that let numpy arrays view u_k and z_hat_k
// without a copy.
//
// A view of state.u points at the state's own buffer. A step swaps or frees that buffer, so a
// view must not outlive it: before anything changes a buffer that a live view points at (a
// step, an assignment, a restore), the buffer moves into the lease that the views share, and
// the state continues with a copy. Views therefore never dangle and never change under the
// reader (each is a snapshot of u_k); the copy is made only when a view is alive across a step,
// which the C++ code, having no views, never needs.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <ilc/algorithms.hpp>
#include <ilc/axis.hpp>
#include <memory>
#include <optional>
#include <stdexcept>

#include "convert.hpp"

namespace ilc::python {

namespace py = pybind11;

/// The memory of one buffer handed out to numpy views: empty while the state still owns it.
struct Lease {
  Vector detached;
};

class PyState {
 public:
  PyState() = default;
  explicit PyState(LearningState s) : s_(std::move(s)) {}
  PyState(const PyState& o) : s_(o.s_) {}
  PyState& operator=(const PyState&) = delete;

  /// The state for reading; throws while a step on it runs in another thread.
  const LearningState& get() const;
  /// The state for changing: detaches every buffer that a live view points at first.
  LearningState& mutate();

  /// A read-only numpy view of u (which = 'u'), z_hat ('z'), nominal_u ('n') or nominal_z
  /// ('m'); `self` is kept alive by it.
  static py::array view(py::object self, char which);

  /// Reused memory for the signals of a step and the step's scratch (no allocation per step at
  /// fixed n). After a step the workspace holds u_k and z_hat_k (swapped out of the state).
  Vector measured, applied;
  StepWorkspace workspace;
  /// Set while a step on this state runs without the GIL.
  bool busy = false;

 private:
  void detach(Vector& v, std::shared_ptr<Lease>& lease);
  LearningState s_;
  std::shared_ptr<Lease> lease_u_, lease_z_, lease_nu_, lease_nz_;
};

/// AxisState with the workspace of its updates and the one-thread guard (safety.cpp binds it;
/// GroupLearner.split in mimo.cpp makes them).
struct PyAxisState {
  AxisState s;
  AxisWorkspace workspace;
  Vector measured, applied;
  bool busy = false;

  AxisState& get() {
    if (busy)
      throw std::runtime_error(
          "the axis state is being updated in another thread; use one state per thread");
    return s;
  }
};

/// One between-trial step from Python: the signals are copied into the state's reused buffers
/// and `run(state, measured, applied_or_null, workspace)` (a library step) runs without the GIL.
/// The state is marked busy meanwhile, so that another thread cannot read or step it.
template <class Run>
TrialReport step_with(PyState& st, const DoubleArray& measured,
                      const std::optional<DoubleArray>& applied, Run&& run) {
  require_1d(measured, "measured signal");
  if (applied) require_1d(*applied, "applied input");
  LearningState& s = st.mutate();
  st.busy = true;
  TrialReport r;
  try {
    py::gil_scoped_release release;
    copy_into(measured, st.measured);
    if (applied) copy_into(*applied, st.applied);
    r = run(s, st.measured, applied ? &st.applied : nullptr, st.workspace);
  } catch (...) {
    st.busy = false;
    throw;
  }
  st.busy = false;
  return r;
}

}  // namespace ilc::python
