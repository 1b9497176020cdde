// The standard ILC families besides the paper's (issue 11): norm-optimal, gradient, inverse,
// PD-type, model-free (ilc/families.hpp, ilc/model_free.hpp) and the constrained norm-optimal
// and Kalman-filter ILC (ilc/constrained.hpp). Each steps through LearningAlgorithm.step (bound
// in module.cpp: reused buffers, without the GIL); designs that cost more than O(n) are built
// without the GIL too.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <ilc/constrained.hpp>
#include <ilc/families.hpp>
#include <ilc/model_free.hpp>
#include <string>

#include "convert.hpp"
#include "state.hpp"

namespace ilc::python {

namespace {

std::string repr_number(double v) { return format_value(v); }

std::string repr_optional(const std::optional<double>& v) {
  return v ? repr_number(*v) : std::string("None");
}

StepRule parse_step_rule(const std::string& s) {
  if (s == "fixed") return StepRule::fixed;
  if (s == "steepest") return StepRule::steepest;
  throw InvalidArgument("rule '" + s + "' is not known, expected fixed or steepest");
}

const char* step_rule_name(StepRule r) { return r == StepRule::fixed ? "fixed" : "steepest"; }

const char* phase_name(ModelFreeIlc::Phase p) {
  return p == ModelFreeIlc::Phase::nominal ? "nominal" : "adjoint";
}

/// The library hands out const operators; pybind11 holds them as shared_ptr<T>.
template <class T>
std::shared_ptr<T> unconst(std::shared_ptr<const T> p) {
  return std::const_pointer_cast<T>(std::move(p));
}

/// x checked as an argument of an operator of n samples (the library asserts, Python raises).
Vector operator_input(const DoubleArray& x, Eigen::Index n) {
  Vector v = to_vector(x, "x");
  require_signal(v, n, "x");
  return v;
}

/// A ModelFreeIlc phase step: step_nominal or step_adjoint through step_with.
template <TrialReport (ModelFreeIlc::*Phase)(LearningState&, const Vector&, const Vector*,
                                             StepWorkspace&) const>
TrialReport model_free_step(const ModelFreeIlc& alg, PyState& st, const DoubleArray& z,
                            const std::optional<DoubleArray>& applied) {
  return step_with(st, z, applied,
                   [&alg](LearningState& s, const Vector& zz, const Vector* u, StepWorkspace& ws) {
                     return (alg.*Phase)(s, zz, u, ws);
                   });
}

}  // namespace

void bind_families(py::module_& m) {
  // ---- operators of the model ------------------------------------------------------------------
  py::class_<ModelOperator, std::shared_ptr<ModelOperator>>(m, "ModelOperator", R"doc(
The model G over n samples with its adjoint G^T (gradient ILC). Dense: the lifted matrix, O(n^2) per
product; structured: causal filtering for G and time reversal for G^T = J G J, O(n).)doc")
      .def_property_readonly("samples", &ModelOperator::samples, "n.")
      .def_property_readonly(
          "backend", [](const ModelOperator& o) { return backend_name(o.backend()); },
          "'dense' or 'structured'.")
      .def(
          "apply",
          [](const ModelOperator& o, const DoubleArray& x) {
            Vector v = operator_input(x, o.samples()), out;
            o.apply(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("x"), "G x.")
      .def(
          "apply_adjoint",
          [](const ModelOperator& o, const DoubleArray& x) {
            Vector v = operator_input(x, o.samples()), out;
            o.apply_adjoint(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("x"), "G^T x.");
  m.def(
      "make_model_operator",
      [](const TransferFunction& G, Eigen::Index n, const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return unconst(make_model_operator(G, n, b));
      },
      py::arg("G"), py::arg("n"), py::arg("backend") = "auto",
      "G over n samples as a ModelOperator: 'dense' (the lifted matrix) or 'structured'/'auto' "
      "(filters). Without the GIL. Raises ValueError for n < 2 or an unknown backend.");

  py::class_<InverseOperator, std::shared_ptr<InverseOperator>>(m, "InverseOperator", R"doc(
The stable inverse G^+ of G over the finite trial (inverse ILC, docs/algorithms.md). With
G(q) = q^-d b_d P_mp(q^-1) P_nmp(q^-1) / A(q^-1) (delay d, m zeros outside the unit circle):
  G^+ = [A / (b_d P_mp)](q^-1) * q^(d+m) / R(q),   R(x) = x^m P_nmp(1/x),
a causal stable filter after an anti-causal stable one: the delay is an advance by d, the
non-minimum-phase zeros are inverted non-causally (stable inversion, Devasia, Chen & Paden 1996).
(G G^+ e)(t) = e(t) for t >= d + m. Dense: the lifted product; structured: two recursions, O(n).)doc")
      .def_property_readonly("samples", &InverseOperator::samples, "n.")
      .def_property_readonly(
          "backend", [](const InverseOperator& o) { return backend_name(o.backend()); },
          "'dense' or 'structured'.")
      .def_property_readonly("delay", &InverseOperator::delay, "d, the model's delay.")
      .def_property_readonly("nonminimum_phase_zeros", &InverseOperator::nonminimum_phase_zeros,
                             "m, the number of zeros outside the unit circle.")
      .def(
          "apply",
          [](const InverseOperator& o, const DoubleArray& x) {
            Vector v = operator_input(x, o.samples()), out;
            o.apply(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("x"), "G^+ x.");
  m.def(
      "make_stable_inverse",
      [](const TransferFunction& G, Eigen::Index n, const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return unconst(make_stable_inverse(G, n, b));
      },
      py::arg("G"), py::arg("n"), py::arg("backend") = "auto",
      "The stable inverse of G over n samples (InverseOperator). Without the GIL. Raises "
      "ValueError for n < 2, a zero numerator, a zero on the unit circle or d + m >= n.");

  // ---- norm-optimal ILC ------------------------------------------------------------------------
  py::class_<NormOptimalOptions>(m, "NormOptimalOptions", R"doc(
The weights of norm-optimal ILC (Amann, Owens & Rogers 1996): u_{k+1} minimises
  error_weight |e_{k+1}|^2 + input_weight u^T W_u u + change_weight (u - u_k)^T W_u (u - u_k),
e_{k+1} = e_k - G (u - u_k); W_u = I, or W_u^-1 = H H^T with H = weight_filter (lifted) as in the
LQ design (7). error_weight > 0, input_weight >= 0, change_weight >= 0, their sum > 0.)doc")
      .def(py::init([](double error_weight, double input_weight, double change_weight,
                       std::optional<TransferFunction> weight_filter) {
             NormOptimalOptions o;
             o.error_weight = error_weight;
             o.input_weight = input_weight;
             o.change_weight = change_weight;
             o.weight_filter = std::move(weight_filter);
             return o;
           }),
           py::kw_only(), py::arg("error_weight") = 1.0, py::arg("input_weight") = 0.0,
           py::arg("change_weight") = 1.0, py::arg("weight_filter") = py::none())
      .def_readwrite("error_weight", &NormOptimalOptions::error_weight, "W > 0.")
      .def_readwrite("input_weight", &NormOptimalOptions::input_weight, "rho >= 0.")
      .def_readwrite("change_weight", &NormOptimalOptions::change_weight, "lambda >= 0.")
      .def_readwrite("weight_filter", &NormOptimalOptions::weight_filter,
                     "H with W_u^-1 = H H^T, or None (W_u = I).")
      .def("validate", &NormOptimalOptions::validate, "Raises ValueError naming the bad weight.")
      .def("__repr__", [](const NormOptimalOptions& o) {
        return "NormOptimalOptions(error_weight=" + repr_number(o.error_weight) +
               ", input_weight=" + repr_number(o.input_weight) +
               ", change_weight=" + repr_number(o.change_weight) +
               ", weight_filter=" + (o.weight_filter ? "TransferFunction(...)" : "None") + ")";
      });

  py::class_<NormOptimalIlc, LearningAlgorithm, std::shared_ptr<NormOptimalIlc>>(
      m, "NormOptimalIlc", R"doc(
Norm-optimal ILC: with W = error_weight, rho = input_weight, lambda = change_weight,
  u_{k+1} = (W G^T G + (rho + lambda) W_u)^-1 [(lambda W_u + W G^T G) u_k + W G^T e_k],
u_k the input applied in trial k. Computed as one S solve of the LQ design (12), (13) with
W_z = W / (rho + lambda) I: O(n) per step with the structured backend, O(n^2) dense. backend
'auto', 'dense' or 'structured'; the design is built without the GIL.)doc")
      .def(py::init([](const TransferFunction& G, NormOptimalOptions options, Eigen::Index n,
                       const std::string& backend) {
             const Backend b = parse_backend(backend);
             py::gil_scoped_release release;
             return std::make_shared<NormOptimalIlc>(G, std::move(options), n, b);
           }),
           py::arg("G"), py::arg("options"), py::arg("n"), py::arg("backend") = "auto")
      .def_property_readonly("options", &NormOptimalIlc::options,
                             "The NormOptimalOptions (a copy).")
      .def_property_readonly(
          "backend", [](const NormOptimalIlc& a) { return backend_name(a.lq().backend()); },
          "'dense' or 'structured'.");

  // ---- gradient ILC ----------------------------------------------------------------------------
  py::class_<GradientOptions>(m, "GradientOptions", R"doc(
The step of gradient ILC: rule 'fixed' (beta_k = beta > 0) or 'steepest' (Owens' steepest descent,
beta_k = |G^T e_k|^2 / |G G^T e_k|^2, 0 when G G^T e_k = 0).)doc")
      .def(py::init([](const std::string& rule, double beta) {
             return GradientOptions{parse_step_rule(rule), beta};
           }),
           py::kw_only(), py::arg("rule") = "fixed", py::arg("beta") = 1.0)
      .def_property(
          "rule", [](const GradientOptions& o) { return std::string(step_rule_name(o.rule)); },
          [](GradientOptions& o, const std::string& r) { o.rule = parse_step_rule(r); },
          "'fixed' or 'steepest'.")
      .def_readwrite("beta", &GradientOptions::beta, "beta of the fixed rule.")
      .def("validate", &GradientOptions::validate,
           "Raises ValueError for a fixed beta that is not finite and > 0 (named 'step', the job "
           "key).")
      .def("__repr__", [](const GradientOptions& o) {
        return std::string("GradientOptions(rule='") + step_rule_name(o.rule) +
               "', beta=" + repr_number(o.beta) + ")";
      });

  py::class_<GradientIlc, LearningAlgorithm, std::shared_ptr<GradientIlc>>(m, "GradientIlc", R"doc(
Gradient ILC: u_{k+1} = Q (u_k + beta_k G^T e_k), Q = I when None (a SignalOperator, e.g.
zero_phase_filter(butterworth(2, 0.2), n)). With the true plant and Q = I,
e_{k+1} = (I - beta G G^T) e_k: monotonic in |e|_2 for 0 < beta < 2 / |G|_2^2. G is a
ModelOperator (make_model_operator(G, n, backend)).)doc")
      .def(py::init([](std::shared_ptr<ModelOperator> G, GradientOptions options,
                       std::shared_ptr<SignalOperator> Q) {
             return std::make_shared<GradientIlc>(std::move(G), options, std::move(Q));
           }),
           py::arg("G"), py::arg("options") = GradientOptions{}, py::arg("Q") = py::none())
      .def_property_readonly("options", &GradientIlc::options, "The GradientOptions (a copy).");

  // ---- inverse-model ILC -----------------------------------------------------------------------
  py::class_<InverseIlc, LearningAlgorithm, std::shared_ptr<InverseIlc>>(m, "InverseIlc", R"doc(
Inverse-model ILC: u_{k+1} = Q (u_k + gain G^+ e_k), G^+ the stable inverse (InverseOperator, from
make_stable_inverse: the delay as an advance, non-minimum-phase zeros by non-causal stable
inversion), gain > 0, Q = I when None.)doc")
      .def(py::init([](std::shared_ptr<InverseOperator> G_inv, double gain,
                       std::shared_ptr<SignalOperator> Q) {
             return std::make_shared<InverseIlc>(std::move(G_inv), gain, std::move(Q));
           }),
           py::arg("G_inv"), py::arg("gain") = 0.5, py::arg("Q") = py::none())
      .def_property_readonly("gain", &InverseIlc::gain, "gamma.");

  // ---- PD-type ILC -----------------------------------------------------------------------------
  py::class_<PdOptions>(m, "PdOptions", R"doc(
The gains of PD-type (Arimoto) ILC: kp, kd (finite, not both 0) and the shift s (|s| < n).)doc")
      .def(py::init([](double kp, double kd, int shift) {
             return PdOptions{kp, kd, shift};
           }),
           py::kw_only(), py::arg("kp") = 1.0, py::arg("kd") = 0.0, py::arg("shift") = 1)
      .def_readwrite("kp", &PdOptions::kp, "The proportional gain.")
      .def_readwrite("kd", &PdOptions::kd, "The derivative gain.")
      .def_readwrite("shift", &PdOptions::shift, "s, samples ahead.")
      .def("validate", &PdOptions::validate, py::arg("n"),
           "Raises ValueError for non-finite gains, kp = kd = 0, or |shift| >= n.")
      .def("__repr__", [](const PdOptions& o) {
        return "PdOptions(kp=" + repr_number(o.kp) + ", kd=" + repr_number(o.kd) +
               ", shift=" + std::to_string(o.shift) + ")";
      });

  py::class_<PdIlc, LearningAlgorithm, std::shared_ptr<PdIlc>>(m, "PdIlc", R"doc(
PD-type ILC (Arimoto): u_{k+1}(t) = Q (u_k + L e_k)(t),
  (L e)(t) = kp e(t+s) + kd (e(t+s) - e(t+s-1)),  e = 0 outside 0..n-1.
kd = 0 is the traditional ILC (14) with L = kp q^s. backend 'dense' (L lifted) or 'structured'/'auto'
(sample by sample, O(n)); Q = I when None.)doc")
      .def(py::init([](PdOptions options, Eigen::Index n, const std::string& backend,
                       std::shared_ptr<SignalOperator> Q) {
             const Backend b = parse_backend(backend);
             py::gil_scoped_release release;  // dense: the lifted L, O(n^2)
             return std::make_shared<PdIlc>(options, n, b, std::move(Q));
           }),
           py::arg("options"), py::arg("n"), py::arg("backend") = "auto", py::arg("Q") = py::none())
      .def_property_readonly("options", &PdIlc::options, "The PdOptions (a copy).");

  // ---- model-free gradient ILC -----------------------------------------------------------------
  py::class_<ModelFreeOptions>(m, "ModelFreeOptions", R"doc(
Model-free gradient ILC: alpha > 0 scales the adjoint perturbation (u_adj = u_k + alpha rev(e_k)),
step > 0 is beta (monotone for 0 < beta < 2 / |G|^2, as gradient ILC).)doc")
      .def(py::init([](double alpha, double step) {
             return ModelFreeOptions{alpha, step};
           }),
           py::kw_only(), py::arg("alpha") = 1.0, py::arg("step") = 1.0)
      .def_readwrite("alpha", &ModelFreeOptions::alpha, "alpha, input units per error unit.")
      .def_readwrite("step", &ModelFreeOptions::step, "beta.")
      .def("validate", &ModelFreeOptions::validate, "Raises ValueError naming alpha or step.")
      .def("__repr__", [](const ModelFreeOptions& o) {
        return "ModelFreeOptions(alpha=" + repr_number(o.alpha) + ", step=" + repr_number(o.step) +
               ")";
      });

  py::class_<ModelFreeIlc, LearningAlgorithm, std::shared_ptr<ModelFreeIlc>>(m, "ModelFreeIlc",
                                                                             R"doc(
Gradient ILC u_{k+1} = u_k + beta G^T e_k without a model: for an LTI loop G^T = J G J (J reverses
time), so G^T e_k is measured by an extra (adjoint) trial. Two steps per iteration:
  nominal trial k (phase 'nominal'): step(state, z_k) returns with state.u = u_adj = u_k + alpha
    rev(e_k), the input of the adjoint trial, and state.nominal_u, state.nominal_z = u_k^applied,
    z_k; the phase becomes 'adjoint', state.iteration stays k;
  adjoint trial k (phase 'adjoint'): step(state, z_adj) gives state.u = u_{k+1} = u_k +
    (beta / alpha) rev(z_adj - z_k) (= u_k + beta G^T e_k, the disturbance cancels), empties
    nominal_u/nominal_z and moves to k+1. report.adjoint_trial says which one a step took.
step follows the phase the state records; step_nominal and step_adjoint say which trial was
measured and raise ValueError in the other phase. The adjoint input must be applied unchanged
(`applied` in the adjoint phase is refused). O(n) per phase.)doc")
      .def(py::init([](Eigen::Index n, ModelFreeOptions options) {
             return std::make_shared<ModelFreeIlc>(n, options);
           }),
           py::arg("n"), py::arg("options") = ModelFreeOptions{})
      .def_property_readonly("options", &ModelFreeIlc::options, "The ModelFreeOptions (a copy).")
      .def_static(
          "phase",
          [](const PyState& s) { return std::string(phase_name(ModelFreeIlc::phase(s.get()))); },
          py::arg("state"),
          "'adjoint' when the state waits for the adjoint trial (nominal_z set), else 'nominal'.")
      .def("step_nominal", &model_free_step<&ModelFreeIlc::step_nominal>, py::arg("state"),
           py::arg("z"), py::arg("applied") = py::none(),
           "step() for the measurement of a nominal trial; raises ValueError (the state "
           "unchanged) when the state waits for its adjoint trial. Without the GIL.")
      .def("step_adjoint", &model_free_step<&ModelFreeIlc::step_adjoint>, py::arg("state"),
           py::arg("z"), py::arg("applied") = py::none(),
           "step() for the measurement of the adjoint trial; raises ValueError (the state "
           "unchanged) in the nominal phase and when `applied` is given. Without the GIL.");

  // ---- constrained ILC -------------------------------------------------------------------------
  py::class_<InputConstraints>(m, "InputConstraints", R"doc(
Bounds on u_{k+1} that the constrained algorithms optimise under (not a clamp): for every sample,
u_min <= u[t] <= u_max and |u[t] - applied[t]| <= du_max (against the input applied in trial k).
Together one box lo <= u <= hi; where both cannot hold the magnitude bound wins (as InputLimits).
Each bound is optional (None). Not the same as InputLimits, the tool's last-line safety clamp.)doc")
      .def(py::init([](std::optional<double> u_min, std::optional<double> u_max,
                       std::optional<double> du_max) {
             return InputConstraints{u_min, u_max, du_max};
           }),
           py::kw_only(), py::arg("u_min") = py::none(), py::arg("u_max") = py::none(),
           py::arg("du_max") = py::none())
      .def_readwrite("u_min", &InputConstraints::u_min, "Lower bound on u, or None.")
      .def_readwrite("u_max", &InputConstraints::u_max, "Upper bound on u, or None.")
      .def_readwrite("du_max", &InputConstraints::du_max, "Bound on |u - applied| (> 0), or None.")
      .def_property_readonly("any", &InputConstraints::any, "True when a bound is set.")
      .def("validate", &InputConstraints::validate,
           "Raises ValueError for a non-finite bound, du_max <= 0 or u_min >= u_max.")
      .def(
          "box",
          [](const InputConstraints& c, const DoubleArray& applied) {
            Vector a = to_vector(applied, "applied input"), lo, hi;
            c.box(a, lo, hi);
            return py::make_tuple(to_numpy(std::move(lo)), to_numpy(std::move(hi)));
          },
          py::arg("applied"),
          "(lo, hi), the box for this applied input (-inf / +inf where unbounded).")
      .def("__repr__", [](const InputConstraints& c) {
        return "InputConstraints(u_min=" + repr_optional(c.u_min) +
               ", u_max=" + repr_optional(c.u_max) + ", du_max=" + repr_optional(c.du_max) + ")";
      });

  py::class_<QpOptions>(m, "QpOptions", R"doc(
When the QP solver of the constrained algorithms stops: at the relative KKT residual tolerance
(> 0, 1e-9 by default) or after max_iterations (>= 1) dual iterations.)doc")
      .def(py::init([](double tolerance, long max_iterations) {
             return QpOptions{tolerance, max_iterations};
           }),
           py::kw_only(), py::arg("tolerance") = 1e-9, py::arg("max_iterations") = 50000)
      .def_readwrite("tolerance", &QpOptions::tolerance, "The relative KKT residual to reach.")
      .def_readwrite("max_iterations", &QpOptions::max_iterations, "The most dual iterations.")
      .def("validate", &QpOptions::validate, "Raises ValueError naming the bad option.")
      .def("__repr__", [](const QpOptions& o) {
        return "QpOptions(tolerance=" + repr_number(o.tolerance) +
               ", max_iterations=" + std::to_string(o.max_iterations) + ")";
      });

  py::class_<QpSummary>(m, "QpSummary", "What one QP solve did.")
      .def_readonly("iterations", &QpSummary::iterations,
                    "Dual iterations; 0 when the unconstrained optimum is feasible.")
      .def_readonly("residual", &QpSummary::residual, "The relative KKT residual of the result.")
      .def_readonly("active", &QpSummary::active, "Samples of u at lo or hi.")
      .def_readonly("converged", &QpSummary::converged, "residual <= tolerance.")
      .def("__repr__", [](const QpSummary& s) {
        return "QpSummary(iterations=" + std::to_string(s.iterations) +
               ", residual=" + repr_number(s.residual) + ", active=" + std::to_string(s.active) +
               ", converged=" + (s.converged ? "True" : "False") + ")";
      });

  py::class_<BoxConstrainedLq>(m, "BoxConstrainedLq", R"doc(
The box-constrained LQ problem over one trial:
  minimise (d + G u)^T W_z (d + G u) + u^T W_u u  subject to  lo <= u <= hi,
with the operators of the LQ design (7), (12) (from_weights: make_lq's). Solved by accelerated
proximal gradient on the dual (FISTA with restart), O(n) per iteration with the structured backend,
to the relative KKT residual of the QpOptions.)doc")
      .def_static(
          "from_weights",
          [](const TransferFunction& G, const LqWeights& weights, Eigen::Index n,
             const std::string& backend, QpOptions options) {
            const Backend b = parse_backend(backend);
            py::gil_scoped_release release;
            return BoxConstrainedLq::from_weights(G, weights, n, b, options);
          },
          py::arg("G"), py::arg("weights"), py::arg("n"), py::arg("backend") = "auto",
          py::arg("options") = QpOptions{},
          "The problem of make_lq(G, weights, n, backend) with W_u^-1 from the weights (H H^T, "
          "an explicit matrix, or I). Without the GIL.")
      .def_property_readonly("samples", &BoxConstrainedLq::samples, "n.")
      .def_property_readonly("options", &BoxConstrainedLq::options, "The QpOptions (a copy).")
      .def(
          "solve",
          [](const BoxConstrainedLq& qp, const DoubleArray& d, const DoubleArray& lo,
             const DoubleArray& hi, std::optional<DoubleArray> offset) {
            const Vector dv = to_vector(d, "d"), lv = to_vector(lo, "lo"), hv = to_vector(hi, "hi");
            std::optional<Vector> ov;
            if (offset) ov = to_vector(*offset, "offset");
            Vector u;
            QpSummary s;
            {
              py::gil_scoped_release release;
              s = qp.solve(dv, lv, hv, u, ov ? &*ov : nullptr);
            }
            return py::make_tuple(to_numpy(std::move(u)), s);
          },
          py::arg("d"), py::arg("lo"), py::arg("hi"), py::arg("offset") = py::none(),
          "(u, QpSummary): the constrained optimum (with an offset m the variable is u - m in "
          "the box lo - m .. hi - m; u = m + v is returned). Without the GIL.");

  py::class_<NormOptimalWeights>(m, "NormOptimalWeights", R"doc(
The weights of the norm-optimal criterion for ConstrainedNormOptimalIlc:
  error_weight |e_{k+1}|^2 + input_weight |u_{k+1}|^2 + change_weight |u_{k+1} - u_k|^2.)doc")
      .def(py::init([](double error_weight, double input_weight, double change_weight,
                       std::optional<TransferFunction> weight_filter) {
             NormOptimalWeights w;
             w.error_weight = error_weight;
             w.input_weight = input_weight;
             w.change_weight = change_weight;
             w.weight_filter = std::move(weight_filter);
             return w;
           }),
           py::kw_only(), py::arg("error_weight") = 1.0, py::arg("input_weight") = 0.0,
           py::arg("change_weight") = 1.0, py::arg("weight_filter") = py::none())
      .def_readwrite("error_weight", &NormOptimalWeights::error_weight, "W > 0.")
      .def_readwrite("input_weight", &NormOptimalWeights::input_weight, "rho >= 0.")
      .def_readwrite("change_weight", &NormOptimalWeights::change_weight,
                     "lambda >= 0 (rho + lambda > 0).")
      .def_readwrite("weight_filter", &NormOptimalWeights::weight_filter,
                     "H (a TransferFunction) or None: the weights on u and u - u_k are "
                     "rho W_u and lambda W_u with W_u^-1 = H H^T; W_u = I without it.")
      .def("validate", &NormOptimalWeights::validate, "Raises ValueError naming the bad weight.");

  py::class_<ConstrainedNormOptimalIlc, LearningAlgorithm,
             std::shared_ptr<ConstrainedNormOptimalIlc>>(m, "ConstrainedNormOptimalIlc", R"doc(
Constrained norm-optimal ILC: u_{k+1} is the optimum of the NormOptimalWeights criterion subject to
the InputConstraints (with u_k = u_k^applied in the criterion and the bounds), not the clipped
unconstrained optimum. Without active bounds it is the closed form of NormOptimalIlc. The QP is
solved to the QpOptions' relative KKT residual; the report's solver_iterations, solver_residual
and active_constraints say how. Built without the GIL.)doc")
      .def(
          py::init([](const TransferFunction& G, Eigen::Index n, NormOptimalWeights weights,
                      InputConstraints constraints, const std::string& backend, QpOptions options) {
            const Backend b = parse_backend(backend);
            py::gil_scoped_release release;
            return std::make_shared<ConstrainedNormOptimalIlc>(G, n, weights, constraints, b,
                                                               options);
          }),
          py::arg("G"), py::arg("n"), py::arg("weights") = NormOptimalWeights{},
          py::arg("constraints") = InputConstraints{}, py::arg("backend") = "auto",
          py::arg("options") = QpOptions{})
      .def_property_readonly("weights", &ConstrainedNormOptimalIlc::weights,
                             "The NormOptimalWeights (a copy).")
      .def_property_readonly("constraints", &ConstrainedNormOptimalIlc::constraints,
                             "The InputConstraints (a copy).");

  py::class_<ConstrainedKalmanIlc, LearningAlgorithm, std::shared_ptr<ConstrainedKalmanIlc>>(
      m, "ConstrainedKalmanIlc", R"doc(
The Kalman-filter ILC (Algorithm 1 and its variants, KalmanOptions) with u_{k+1} the constrained
optimum of the LQ criterion (7) behind (12): with d_hat = z_hat_k + kappa_k (z_k - z_hat_k) -
G u_k^applied (the disturbance estimate after (5)),
  u_{k+1}     = argmin_{lo <= u <= hi} (d_hat + G u)^T W_z (d_hat + G u) + u^T W_u u,
  z_hat_{k+1} = d_hat + G u_{k+1}                                            (5)
and kappa_k, p_k, r_Delta,k as KalmanIlc (step 5(c)). Without active bounds it is KalmanIlc's step
((12), (13)). The report carries solver_iterations, solver_residual and active_constraints.
Built without the GIL.)doc")
      .def(py::init([](const TransferFunction& G, const LqWeights& weights, Eigen::Index n,
                       KalmanOptions options, InputConstraints constraints,
                       const std::string& backend, QpOptions qp_options) {
             const Backend b = parse_backend(backend);
             py::gil_scoped_release release;
             return std::make_shared<ConstrainedKalmanIlc>(G, weights, n, options, constraints, b,
                                                           qp_options);
           }),
           py::arg("G"), py::arg("weights"), py::arg("n"), py::arg("options") = KalmanOptions{},
           py::arg("constraints") = InputConstraints{}, py::arg("backend") = "auto",
           py::arg("qp_options") = QpOptions{})
      .def_property_readonly("options", &ConstrainedKalmanIlc::options,
                             "The KalmanOptions (a copy).")
      .def_property_readonly("constraints", &ConstrainedKalmanIlc::constraints,
                             "The InputConstraints (a copy).");
}

}  // namespace ilc::python
