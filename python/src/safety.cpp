// The library's front-end pieces (ilc/limits.hpp, ilc/watchdog.hpp, ilc/axis.hpp): input
// limits, the divergence watchdog and one axis as a front end drives it.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <ilc/axis.hpp>
#include <ilc/state_io.hpp>

#include "convert.hpp"
#include "state.hpp"

namespace ilc::python {

namespace {

WatchdogPolicy parse_policy(const std::string& s) {
  if (s == "warn") return WatchdogPolicy::warn;
  if (s == "refuse") return WatchdogPolicy::refuse;
  throw InvalidArgument("watchdog policy '" + s + "' is not known, expected warn or refuse");
}

py::object opt(const std::optional<double>& v) {
  return v ? py::object(py::float_(*v)) : py::object(py::none());
}

}  // namespace

/// Pickle form of the library's flatten(): a list of (name, kind, rows, cols, values).
py::list fields_to_python(const std::vector<NamedField>& fields) {
  py::list out;
  for (const auto& f : fields)
    out.append(py::make_tuple(f.name, static_cast<int>(f.kind), f.rows, f.cols, f.values));
  return out;
}

std::vector<NamedField> fields_from_python(const py::list& list) {
  std::vector<NamedField> fields;
  for (const auto& item : list) {
    const auto t = item.cast<py::tuple>();
    if (t.size() != 5)
      throw py::value_error("state pickle: a field is not (name, kind, rows, cols, values)");
    NamedField f;
    f.name = t[0].cast<std::string>();
    const int kind = t[1].cast<int>();
    if (kind < 0 || kind > 2)
      throw py::value_error("state pickle: field " + f.name + " has an unknown kind");
    f.kind = static_cast<NamedField::Kind>(kind);
    f.rows = t[2].cast<Eigen::Index>();
    f.cols = t[3].cast<Eigen::Index>();
    f.values = t[4].cast<std::vector<double>>();
    fields.push_back(std::move(f));
  }
  return fields;
}

void bind_safety(py::module_& m) {
  // ---- input limits -------------------------------------------------------------------------
  py::class_<ClipReport>(m, "ClipReport", "What InputLimits.apply changed in one input signal.")
      .def_readonly("du_clipped", &ClipReport::du_clipped,
                    "Samples moved to satisfy |u[t] - applied[t]| <= du_max.")
      .def_readonly("u_clipped", &ClipReport::u_clipped,
                    "Samples moved to satisfy |u[t]| <= u_max.")
      .def_readonly("du_violated", &ClipReport::du_violated,
                    "Samples where u_max won and |u[t] - applied[t]| > du_max.")
      .def_readonly("largest_u", &ClipReport::largest_u, "max_t |u[t]| before clipping.")
      .def_readonly("largest_change", &ClipReport::largest_change,
                    "max_t |u[t] - applied[t]| before clipping.")
      .def_readonly("first_clipped", &ClipReport::first_clipped,
                    "The first sample moved by either bound, or None.")
      .def_property_readonly("clipped", &ClipReport::clipped, "True when a sample was moved.");

  py::class_<InputLimits>(m, "InputLimits", R"doc(
Bounds on the input u_{k+1} sent to the machine, given the input applied in trial k:
|u_{k+1}[t] - applied[t]| <= du_max and |u_{k+1}[t]| <= u_max for every t, exactly as a controller
checks them in double. Either bound may be None. The change is limited first, then |u|; when both
cannot hold, u_max wins (counted in ClipReport.du_violated).)doc")
      .def(py::init([](std::optional<double> u_max, std::optional<double> du_max) {
             return InputLimits{u_max, du_max};
           }),
           py::kw_only(), py::arg("u_max") = py::none(), py::arg("du_max") = py::none())
      .def_readwrite("u_max", &InputLimits::u_max, "Bound on |u| (> 0), or None.")
      .def_readwrite("du_max", &InputLimits::du_max, "Bound on |u - applied| (> 0), or None.")
      .def_property_readonly("any", &InputLimits::any, "True when at least one bound is set.")
      .def("validate", &InputLimits::validate, "Raises ValueError for a bound that is not > 0.")
      .def(
          "apply",
          [](const InputLimits& l, const DoubleArray& applied, const DoubleArray& u) {
            Vector a = to_vector(applied, "applied input"), v = to_vector(u, "u");
            ClipReport r = l.apply(a, v);
            return py::make_tuple(to_numpy(std::move(v)), r);
          },
          py::arg("applied"), py::arg("u"),
          "Returns (u bounded, ClipReport); u itself is not changed. Raises ValueError for "
          "invalid limits or signals of other lengths or with non-finite samples.");

  // ---- divergence watchdog ------------------------------------------------------------------
  py::class_<WatchdogOptions>(m, "WatchdogOptions", R"doc(
The divergence watchdog: a trial grows when |z_k|_2 > (1 + tolerance) |z_{k-1}|_2; `after`
consecutive growths are divergence; policy 'warn' (keep learning) or 'refuse' (AxisLearner leaves
the state unchanged).)doc")
      .def(py::init([](int after, double tolerance, const std::string& policy) {
             return WatchdogOptions{after, tolerance, parse_policy(policy)};
           }),
           py::kw_only(), py::arg("after") = 3, py::arg("tolerance") = 0.01,
           py::arg("policy") = "warn")
      .def_readwrite("after", &WatchdogOptions::after, "Consecutive growths that count (>= 1).")
      .def_readwrite("tolerance", &WatchdogOptions::tolerance, "Relative growth tolerance (>= 0).")
      .def_property(
          "policy", [](const WatchdogOptions& o) { return std::string(to_string(o.policy)); },
          [](WatchdogOptions& o, const std::string& p) { o.policy = parse_policy(p); },
          "'warn' or 'refuse'.")
      .def("validate", &WatchdogOptions::validate, "Raises ValueError naming the bad option.");

  py::class_<WatchdogState>(m, "WatchdogState", "The watchdog's memory between trials (a value).")
      .def(py::init([](int growth, std::optional<double> last) {
             return WatchdogState{growth, last};
           }),
           py::kw_only(), py::arg("growth") = 0, py::arg("last_norm_2") = py::none())
      .def_readwrite("growth", &WatchdogState::growth,
                     "Consecutive trials up to the last that grew.")
      .def_property(
          "last_norm_2", [](const WatchdogState& s) { return opt(s.last_norm_2); },
          [](WatchdogState& s, std::optional<double> v) { s.last_norm_2 = v; },
          "|z|_2 of the last trial observed; None before trial 0.")
      .def(
          "__eq__", [](const WatchdogState& a, const WatchdogState& b) { return a == b; },
          py::is_operator())
      .def(py::pickle(
          [](const WatchdogState& s) { return py::make_tuple(s.growth, opt(s.last_norm_2)); },
          [](const py::tuple& t) {
            return WatchdogState{t[0].cast<int>(), t[1].cast<std::optional<double>>()};
          }));

  py::class_<WatchdogVerdict>(m, "WatchdogVerdict", "The watchdog's judgement of one trial.")
      .def_readonly("growth", &WatchdogVerdict::growth,
                    "This trial's |z|_2 grew beyond the tolerance.")
      .def_readonly("growth_count", &WatchdogVerdict::growth_count,
                    "Consecutive growths including this trial.")
      .def_readonly("diverging", &WatchdogVerdict::diverging, "growth_count >= after.")
      .def_readonly("refuse", &WatchdogVerdict::refuse, "Diverging and the policy is refuse.");

  py::class_<DivergenceWatchdog>(m, "DivergenceWatchdog", R"doc(
Counts consecutive trials whose |z|_2 grew by more than the relative tolerance:
growth_k = |z_k|_2 > (1 + tolerance) |z_{k-1}|_2, count_k = count_{k-1} + 1 if growth_k else 0;
diverging when count_k >= after.)doc")
      .def(py::init<WatchdogOptions>(), py::arg("options") = WatchdogOptions{})
      .def_property_readonly("options", &DivergenceWatchdog::options, "The options (a copy).")
      .def("judge", &DivergenceWatchdog::judge, py::arg("state"), py::arg("norm_2"),
           "The verdict for a trial with |z_k|_2 = norm_2; does not change state.")
      .def("observe", &DivergenceWatchdog::observe, py::arg("state"), py::arg("norm_2"),
           "judge(), then moves state past this trial (unchanged on ValueError).");

  // ---- one axis ---------------------------------------------------------------------------
  py::class_<PyAxisState>(m, "AxisState", R"doc(
Everything an axis carries from one trial to the next: the learning state, the input sent in
trial k (output, the default applied input) and the watchdog's memory. Compares with == and
pickles exactly (the library's flatten/restore). Its members read as copies.)doc")
      .def_property_readonly(
          "learning", [](PyAxisState& s) { return PyState(s.get().learning); },
          "The LearningState before trial k (a copy).")
      .def_property_readonly(
          "output", [](PyAxisState& s) { return to_numpy(Vector(s.get().output)); },
          "u_k as sent in trial k, after the limits (a copy).")
      .def_property_readonly(
          "watchdog", [](PyAxisState& s) { return s.get().watchdog; },
          "The watchdog's memory (a copy).")
      .def(
          "__eq__", [](PyAxisState& a, PyAxisState& b) { return a.get() == b.get(); },
          py::is_operator())
      .def(
          "copy",
          [](PyAxisState& s) {
            PyAxisState c;
            c.s = s.get();
            return c;
          },
          "An independent copy.")
      .def(py::pickle([](PyAxisState& s) { return fields_to_python(flatten(s.get())); },
                      [](const py::list& l) {
                        PyAxisState s;
                        s.s = restore_axis_state(fields_from_python(l));
                        return s;
                      }));

  py::class_<AxisUpdate>(m, "AxisUpdate", "What one AxisLearner.update did.")
      .def_readonly("report", &AxisUpdate::report,
                    "The algorithm's TrialReport (norms of z_k = y_k - r).")
      .def_property_readonly(
          "output", [](const AxisUpdate& u) { return to_numpy(Vector(u.output)); },
          "u_{k+1} as sent: the algorithm's u_{k+1} after the limits.")
      .def_readonly("clip", &AxisUpdate::clip, "What the limits changed (ClipReport).")
      .def_readonly("watchdog", &AxisUpdate::watchdog, "The watchdog's verdict on |z_k|_2.")
      .def_readonly("applied_differs", &AxisUpdate::applied_differs,
                    "The applied input differed (bitwise) from u_k computed.")
      .def_readonly("committed", &AxisUpdate::committed,
                    "The state moved to trial k+1 (False only when the watchdog refused).");

  py::class_<AxisLearner, std::shared_ptr<AxisLearner>>(m, "AxisLearner", R"doc(
One SISO axis as a front end drives it: z_k = y_k - r, the applied-input decision, the algorithm's
step, the input limits and the watchdog. update(state, y_measured, applied=None):
  1. z_k = y_measured - r; 2. applied = the given input, else state.output (passed to the
  algorithm only when it differs from u_k computed); 3. the step gives u_{k+1} ((5), (12), (13)
  or (14)); 4. the limits bound u_{k+1} against the applied input; 5. the watchdog judges |z_k|_2.
Refused (policy 'refuse' and diverging): the state stays unchanged. Runs without the GIL.)doc")
      .def(py::init([](std::shared_ptr<LearningAlgorithm> alg, std::optional<DoubleArray> reference,
                       std::optional<InputLimits> limits, std::optional<WatchdogOptions> watchdog) {
             AxisLearner::Options o;
             if (reference) o.reference = to_vector(*reference, "reference");
             if (limits) o.limits = *limits;
             if (watchdog) o.watchdog = *watchdog;
             return std::make_shared<AxisLearner>(std::move(alg), std::move(o));
           }),
           py::arg("algorithm"), py::kw_only(), py::arg("reference") = py::none(),
           py::arg("limits") = py::none(), py::arg("watchdog") = py::none())
      .def_property_readonly("samples", &AxisLearner::samples, "n.")
      .def_property_readonly(
          "reference",
          [](const AxisLearner& l) -> py::object {
            return l.reference() ? py::object(to_numpy(Vector(*l.reference())))
                                 : py::object(py::none());
          },
          "r, or None (z = y).")
      .def_property_readonly("limits", &AxisLearner::limits, "The InputLimits (a copy).")
      .def_property_readonly(
          "watchdog", [](const AxisLearner& l) { return l.watchdog().options(); },
          "The WatchdogOptions (a copy).")
      .def(
          "initial_state",
          [](const AxisLearner& l) {
            PyAxisState s;
            s.s = l.initial_state();
            return s;
          },
          "k = 0: the algorithm's initial state, output = u_0 bounded by u_max, a fresh watchdog.")
      .def(
          "validate", [](const AxisLearner& l, PyAxisState& s) { l.validate(s.get()); },
          py::arg("state"), "Raises ValueError unless the (restored) state fits this axis.")
      .def(
          "update",
          [](const AxisLearner& l, PyAxisState& st, const DoubleArray& y,
             const std::optional<DoubleArray>& applied) {
            require_1d(y, "measured signal");
            if (applied) require_1d(*applied, "applied input");
            AxisState& s = st.get();
            st.busy = true;
            AxisUpdate u;
            try {
              py::gil_scoped_release release;
              copy_into(y, st.measured);
              if (applied) copy_into(*applied, st.applied);
              u = l.update(s, st.measured, applied ? &st.applied : nullptr, st.workspace);
            } catch (...) {
              st.busy = false;
              throw;
            }
            st.busy = false;
            return u;
          },
          py::arg("state"), py::arg("y_measured"), py::arg("applied") = py::none(),
          "Learns from trial k (steps 1-5 above); returns the AxisUpdate. Raises ValueError with "
          "the "
          "library's message and leaves the state unchanged.");
}

}  // namespace ilc::python
