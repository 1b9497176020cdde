// The extension module ilc._ilc: the library's classes and functions under their C++ names.
// Docstrings cite the paper's equations (Norrlof 2002) as the headers do.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <ilc/ilc.hpp>
#include <sstream>

#include "convert.hpp"
#include "state.hpp"

namespace py = pybind11;
using namespace ilc;
using ilc::python::backend_name;
using ilc::python::DoubleArray;
using ilc::python::parse_backend;
using ilc::python::PyState;
using ilc::python::to_numpy;
using ilc::python::to_vector;

namespace ilc::python {
void bind_app(py::module_& m);
void bind_safety(py::module_& m);
void bind_workflow(py::module_& m);
void bind_families(py::module_& m);
void bind_mimo(py::module_& m);
py::list fields_to_python(const std::vector<NamedField>& fields);
std::vector<NamedField> fields_from_python(const py::list& list);
}  // namespace ilc::python

namespace {

std::string repr_number(double v) { return format_value(v); }

GainRule parse_rule(const std::string& s) {
  if (s == "adaptive") return GainRule::adaptive;
  if (s == "fixed" || s == "fixed_gain") return GainRule::fixed;
  if (s == "kalman") return GainRule::kalman;
  throw InvalidArgument("rule '" + s + "' is not known, expected adaptive, fixed or kalman");
}

std::string rule_name(GainRule r) {
  switch (r) {
    case GainRule::adaptive:
      return "adaptive";
    case GainRule::fixed:
      return "fixed";
    case GainRule::kalman:
      return "kalman";
  }
  return "adaptive";
}

py::object opt(const std::optional<double>& v) {
  return v ? py::object(py::float_(*v)) : py::object(py::none());
}

py::object opt_long(const std::optional<long>& v) {
  return v ? py::object(py::int_(*v)) : py::object(py::none());
}

/// A per-output vector of the report: None when empty (every algorithm but a group's
/// per-output gain), else a copy.
py::object opt_vector(const Vector& v) {
  return v.size() ? py::object(to_numpy(Vector(v))) : py::object(py::none());
}

Vector vector_or_empty(const std::optional<DoubleArray>& a, const char* what) {
  return a ? to_vector(*a, what) : Vector();
}

/// Exact equality of two vectors of possibly different lengths.
bool same_vector(const Vector& a, const Vector& b) { return a.size() == b.size() && a == b; }

std::string repr_vector(const Vector& v) {
  std::string s = "[";
  // Appended piece by piece: GCC 12's LTO pass warns (-Wstringop-overflow, a false positive)
  // on operator+ with a temporary here (as in convert.hpp).
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i) s.append(", ");
    s.append(format_value(v(i)));
  }
  s.append("]");
  return s;
}

std::string report_repr(const TrialReport& r) {
  auto o = [](const std::optional<double>& v) { return v ? repr_number(*v) : std::string("None"); };
  std::string s = "TrialReport(iteration=" + std::to_string(r.iteration) + ", kappa=" + o(r.kappa) +
                  ", p=" + o(r.p) + ", r_delta=" + o(r.r_delta) +
                  ", norm_inf=" + repr_number(r.norm_inf) + ", norm_2=" + repr_number(r.norm_2);
  // The constrained and model-free fields only where the algorithm sets them.
  if (r.solver_iterations) s += ", solver_iterations=" + std::to_string(*r.solver_iterations);
  if (r.solver_residual) s += ", solver_residual=" + repr_number(*r.solver_residual);
  if (r.active_constraints) s += ", active_constraints=" + std::to_string(*r.active_constraints);
  if (r.adjoint_trial) s += ", adjoint_trial=True";
  // A group's per-output gain only.
  if (r.kappa_outputs.size()) s += ", kappa_outputs=" + repr_vector(r.kappa_outputs);
  if (r.p_outputs.size()) s += ", p_outputs=" + repr_vector(r.p_outputs);
  if (r.r_delta_outputs.size()) s += ", r_delta_outputs=" + repr_vector(r.r_delta_outputs);
  return s + ")";
}

/// Every field of the C++ report.
TrialReport make_report(long iteration, std::optional<double> kappa, std::optional<double> p,
                        std::optional<double> r_delta, double norm_inf, double norm_2,
                        std::optional<long> solver_iterations,
                        std::optional<double> solver_residual,
                        std::optional<long> active_constraints, bool adjoint_trial,
                        Vector kappa_outputs = {}, Vector p_outputs = {},
                        Vector r_delta_outputs = {}) {
  TrialReport r;
  r.iteration = iteration;
  r.kappa = kappa;
  r.p = p;
  r.r_delta = r_delta;
  r.norm_inf = norm_inf;
  r.norm_2 = norm_2;
  r.solver_iterations = solver_iterations;
  r.solver_residual = solver_residual;
  r.active_constraints = active_constraints;
  r.adjoint_trial = adjoint_trial;
  r.kappa_outputs = std::move(kappa_outputs);
  r.p_outputs = std::move(p_outputs);
  r.r_delta_outputs = std::move(r_delta_outputs);
  return r;
}

bool same_report(const TrialReport& a, const TrialReport& b) {
  return a.iteration == b.iteration && a.kappa == b.kappa && a.p == b.p && a.r_delta == b.r_delta &&
         a.norm_inf == b.norm_inf && a.norm_2 == b.norm_2 &&
         a.solver_iterations == b.solver_iterations && a.solver_residual == b.solver_residual &&
         a.active_constraints == b.active_constraints && a.adjoint_trial == b.adjoint_trial &&
         same_vector(a.kappa_outputs, b.kappa_outputs) && same_vector(a.p_outputs, b.p_outputs) &&
         same_vector(a.r_delta_outputs, b.r_delta_outputs);
}

/// Pickles through the library's flatten()/restore_learning_state(), so that a member added to
/// LearningState cannot be dropped here.
py::tuple state_getstate(const LearningState& s) {
  return py::make_tuple(2, ilc::python::fields_to_python(flatten(s)));
}

LearningState state_setstate(const py::tuple& t) {
  if (t.size() != 2 || t[0].cast<int>() != 2)
    throw py::value_error("LearningState pickle: unknown format, expected (2, fields)");
  return restore_learning_state(ilc::python::fields_from_python(t[1].cast<py::list>()));
}

/// step(): the library's step through step_with (reused buffers, without the GIL).
TrialReport step(const LearningAlgorithm& alg, PyState& st, const DoubleArray& measured,
                 const std::optional<DoubleArray>& applied) {
  return ilc::python::step_with(st, measured, applied,
                                [&alg](LearningState& s, const Vector& z, const Vector* u,
                                       StepWorkspace& ws) { return alg.step(s, z, u, ws); });
}

}  // namespace

PYBIND11_MODULE(_ilc, m) {
  m.doc() = "ilc: Iterative Learning Control after Norrlof (2002), the C++ library from Python.";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  // ---- systems ----------------------------------------------------------------------------
  py::class_<TransferFunction>(m, "TransferFunction", R"doc(
G(q) = (b0 + b1 q^-1 + ... + bnb q^-nb) / (a0 + a1 q^-1 + ... + ana q^-na), a discrete SISO system.

Coefficients are in powers of q^-1 and normalised so that a0 = 1. The lifted n x n matrix of G is
lower-triangular Toeplitz with the Markov parameters g(0..n-1) in its first column (Section II-A).

Raises ValueError when num or den is empty, a coefficient is not finite, or a0 = 0.)doc")
      .def(py::init<std::vector<double>, std::vector<double>>(), py::arg("num"), py::arg("den"))
      .def_static("gain", &TransferFunction::gain, py::arg("g"), "G(q) = g, a static gain.")
      .def_property_readonly("num", &TransferFunction::num,
                             "Numerator b0..bnb (powers of q^-1), after a0 = 1.")
      .def_property_readonly("den", &TransferFunction::den,
                             "Denominator a0..ana (powers of q^-1), a0 = 1.")
      .def_property_readonly("order", &TransferFunction::order,
                             "max(nb, na), the order of a realisation.")
      .def("dc_gain", &TransferFunction::dc_gain,
           "G(1), the static gain. Raises ValueError when A(1) = 0.")
      .def(
          "filter",
          [](const TransferFunction& g, const DoubleArray& u) {
            return to_numpy(g.filter(to_vector(u, "u")));
          },
          py::arg("u"),
          "y = G u over the trial from zero initial state (the lifted product), O(n).")
      .def(
          "filter_adjoint",
          [](const TransferFunction& g, const DoubleArray& u) {
            return to_numpy(g.filter_adjoint(to_vector(u, "u")));
          },
          py::arg("u"), "y = G^T u: the time-reversed (anti-causal) filter, O(n).")
      .def(
          "markov", [](const TransferFunction& g, Eigen::Index n) { return to_numpy(g.markov(n)); },
          py::arg("n"), "The Markov parameters g(0), ..., g(n-1).")
      .def("lifted", &TransferFunction::lifted, py::arg("n"),
           "The lifted n x n lower-triangular Toeplitz matrix.")
      .def(
          "state_space",
          [](const TransferFunction& g) {
            StateSpace s = g.state_space();
            return py::make_tuple(s.A, s.B, Eigen::RowVectorXd(s.C), s.D);
          },
          "(A, B, C, D) of the observable canonical realisation x(t+1) = A x + B u, y = C x + D u.")
      .def("series", &TransferFunction::series, py::arg("other"),
           "The series connection self * other.")
      .def("__repr__",
           [](const TransferFunction& g) {
             std::ostringstream s;
             s << "TransferFunction(num=[";
             for (std::size_t i = 0; i < g.num().size(); ++i)
               s << (i ? ", " : "") << repr_number(g.num()[i]);
             s << "], den=[";
             for (std::size_t i = 0; i < g.den().size(); ++i)
               s << (i ? ", " : "") << repr_number(g.den()[i]);
             s << "])";
             return s.str();
           })
      .def(py::pickle([](const TransferFunction& g) { return py::make_tuple(g.num(), g.den()); },
                      [](const py::tuple& t) {
                        return TransferFunction(t[0].cast<std::vector<double>>(),
                                                t[1].cast<std::vector<double>>());
                      }));

  m.def("butterworth", &butterworth, py::arg("order"), py::arg("cutoff"), R"doc(
Butterworth low-pass filter of the given order (1..8), cutoff a fraction of Nyquist in (0, 1).

Bilinear transform of the analogue prototype pre-warped to 2 tan(pi cutoff / 2), unit static gain;
equals scipy.signal.butter(order, cutoff). Section V-C uses order 2, cutoff 0.2 for H and Q.)doc");

  // ---- lifted matrices ---------------------------------------------------------------------
  m.def(
      "lower_toeplitz",
      [](const DoubleArray& c) { return lower_toeplitz(to_vector(c, "first_column")); },
      py::arg("first_column"), "The lower-triangular Toeplitz matrix with this first column.");
  m.def("zero_phase_matrix", &zero_phase_matrix, py::arg("h"), py::arg("n"),
        "The lifted zero-phase filter H H^T over n samples.");
  m.def("shifted_matrix", &shifted_matrix, py::arg("gain"), py::arg("shift"), py::arg("n"),
        "The lifted L = gain q^shift: (L e)(t) = gain e(t + shift), e = 0 outside 0..n-1 (L of "
        "(14)).");

  // ---- signal operators (Q and L of (14)) --------------------------------------------------
  py::class_<SignalOperator, std::shared_ptr<SignalOperator>>(
      m, "SignalOperator", "A linear map R^n -> R^n on trial signals (Q, L of (14)).")
      .def_property_readonly("samples", &SignalOperator::samples, "n.")
      .def(
          "apply",
          [](const SignalOperator& o, const DoubleArray& x) {
            return to_numpy(o.apply(to_vector(x, "x")));
          },
          py::arg("x"), "Op x. Raises ValueError when len(x) != n.")
      .def("matrix", &SignalOperator::matrix, "The lifted n x n matrix of the operator.");
  auto cast_op = [](SignalOperatorPtr p) {
    return std::const_pointer_cast<SignalOperator>(std::move(p));
  };
  m.def(
      "matrix_operator", [cast_op](Matrix x) { return cast_op(matrix_operator(std::move(x))); },
      py::arg("m"), "A given n x n matrix as an operator.");
  m.def(
      "causal_filter",
      [cast_op](TransferFunction f, Eigen::Index n) {
        return cast_op(causal_filter(std::move(f), n));
      },
      py::arg("f"), py::arg("n"),
      "Causal filtering with f over n samples (lower-triangular Toeplitz).");
  m.def(
      "zero_phase_filter",
      [cast_op](TransferFunction h, Eigen::Index n) {
        return cast_op(zero_phase_filter(std::move(h), n));
      },
      py::arg("h"), py::arg("n"),
      "The zero-phase filter H H^T: time-reversed filtering with h, then causal.");
  m.def(
      "shifted_filter",
      [cast_op](double gain, int shift, std::optional<TransferFunction> f, Eigen::Index n) {
        return cast_op(f ? shifted_filter(gain, shift, std::move(*f), n)
                         : shifted_filter(gain, shift, n));
      },
      py::arg("gain"), py::arg("shift"), py::arg("f") = py::none(), py::arg("n"),
      "(L e)(t) = gain (f e)(t + shift), e = 0 outside 0..n-1; f = 1 when None. L(q) = 0.9 q^4 in "
      "Section V-C.");

  // ---- the LQ design (Section II-C) ---------------------------------------------------------
  py::class_<LqWeights>(m, "LqWeights", R"doc(
Weights of the criterion (7) and the model-error estimate of the LQ design (Section II-C):
W_z = zeta I unless W_z is given; W_u^-1 = H H^T (H lifted) unless W_u_inv is given, I when
neither; Delta_G = delta_g I unless Delta_G is given. Explicit matrices force the dense backend.)doc")
      .def(py::init([](double zeta, std::optional<TransferFunction> H, double delta_g,
                       std::optional<Matrix> W_z, std::optional<Matrix> W_u_inv,
                       std::optional<Matrix> Delta_G) {
             LqWeights w;
             w.zeta = zeta;
             w.H = std::move(H);
             w.delta_g = delta_g;
             w.W_z = std::move(W_z);
             w.W_u_inv = std::move(W_u_inv);
             w.Delta_G = std::move(Delta_G);
             return w;
           }),
           py::kw_only(), py::arg("zeta") = 1.0, py::arg("H") = py::none(),
           py::arg("delta_g") = 0.0, py::arg("W_z") = py::none(), py::arg("W_u_inv") = py::none(),
           py::arg("Delta_G") = py::none())
      .def_readwrite("zeta", &LqWeights::zeta, "W_z = zeta I.")
      .def_readwrite("H", &LqWeights::H, "The filter with W_u^-1 = H H^T, or None.")
      .def_readwrite("delta_g", &LqWeights::delta_g, "Delta_G = delta_g I.")
      .def_readwrite("W_z", &LqWeights::W_z, "An explicit n x n W_z, or None (a copy).")
      .def_readwrite("W_u_inv", &LqWeights::W_u_inv, "An explicit n x n W_u^-1, or None (a copy).")
      .def_readwrite("Delta_G", &LqWeights::Delta_G, "An explicit n x n Delta_G, or None (a copy).")
      .def_property_readonly("filter_based", &LqWeights::filter_based,
                             "True when no explicit matrix is given, so the O(n) backend applies.")
      .def("validate", &LqWeights::validate, py::arg("n"),
           "Raises ValueError naming the bad parameter.");

  py::class_<LqOperator, std::shared_ptr<LqOperator>>(m, "LqOperator", R"doc(
The precomputed operators of one LQ design over n samples (immutable, shareable between threads).
With M = W_u^-1 G^T W_z and S = I + G M: control gives u = -M z_hat of (12), solve_S the solve of (13).)doc")
      .def_property_readonly("samples", &LqOperator::samples, "n.")
      .def_property_readonly(
          "backend", [](const LqOperator& l) { return backend_name(l.backend()); },
          "'dense' or 'structured'.")
      .def(
          "apply_G",
          [](const LqOperator& l, const DoubleArray& x) {
            Vector v = to_vector(x, "x"), out;
            require_signal(v, l.samples(), "x");
            l.apply_G(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("x"), "G x.")
      .def(
          "control",
          [](const LqOperator& l, const DoubleArray& x) {
            Vector v = to_vector(x, "z_hat"), out;
            require_signal(v, l.samples(), "z_hat");
            l.control(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("z_hat"), "-M z_hat = -W_u^-1 G^T W_z z_hat, the input of (12).")
      .def(
          "solve_S",
          [](const LqOperator& l, const DoubleArray& x) {
            Vector v = to_vector(x, "v"), out;
            require_signal(v, l.samples(), "v");
            l.solve_S(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("v"), "S^-1 v = (I + G W_u^-1 G^T W_z)^-1 v, the solve in (13).")
      .def(
          "model_error_energy",
          [](const LqOperator& l, const DoubleArray& x) {
            Vector v = to_vector(x, "du");
            require_signal(v, l.samples(), "du");
            return l.model_error_energy(v);
          },
          py::arg("du"), "|G Delta_G du|^2, the data term of r_Delta,k (Algorithm 1, step 5(c)).");

  auto cast_lq = [](LqOperatorPtr p) { return std::const_pointer_cast<LqOperator>(std::move(p)); };
  m.def(
      "make_lq",
      [cast_lq](const TransferFunction& G, const LqWeights& w, Eigen::Index n,
                const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return cast_lq(make_lq(G, w, n, b));
      },
      py::arg("G"), py::arg("weights"), py::arg("n"), py::arg("backend") = "auto", R"doc(
The LQ design of Section II-C for model G over n samples. backend: 'auto' (structured O(n) for
filter-based weights, dense otherwise), 'dense' (O(n^3) once, O(n^2) per product), 'structured'.
Runs without the GIL. Raises ValueError for bad weights or sizes.)doc");
  m.def(
      "make_dense_lq",
      [cast_lq](const Matrix& G, const LqWeights& w) {
        py::gil_scoped_release release;
        return cast_lq(make_dense_lq(G, w));
      },
      py::arg("G"), py::arg("weights"),
      "The dense LQ design for an explicit lifted n x n model matrix G.");

  // ---- learning state and report ------------------------------------------------------------
  py::class_<TrialReport>(m, "TrialReport", R"doc(
What one between-trial step used and produced: iteration k, kappa_k, p_k, r_Delta,k (None for the
traditional ILC (14) and the families, which have none), |z_k|_inf and |z_k|_2 of the measured
signal. The constrained algorithms add the QP solver's solver_iterations, solver_residual and
active_constraints (None otherwise); adjoint_trial is True when a ModelFreeIlc step took the
measurement of an adjoint trial. MimoKalmanIlc with the per-output gain adds kappa_outputs,
p_outputs and r_delta_outputs (one entry per output; kappa, p and r_delta are then their means).)doc")
      .def(py::init([](long iteration, std::optional<double> kappa, std::optional<double> p,
                       std::optional<double> r_delta, double norm_inf, double norm_2,
                       std::optional<long> solver_iterations, std::optional<double> solver_residual,
                       std::optional<long> active_constraints, bool adjoint_trial,
                       std::optional<DoubleArray> kappa_outputs,
                       std::optional<DoubleArray> p_outputs,
                       std::optional<DoubleArray> r_delta_outputs) {
             return make_report(iteration, kappa, p, r_delta, norm_inf, norm_2, solver_iterations,
                                solver_residual, active_constraints, adjoint_trial,
                                vector_or_empty(kappa_outputs, "kappa_outputs"),
                                vector_or_empty(p_outputs, "p_outputs"),
                                vector_or_empty(r_delta_outputs, "r_delta_outputs"));
           }),
           py::kw_only(), py::arg("iteration") = 0, py::arg("kappa") = py::none(),
           py::arg("p") = py::none(), py::arg("r_delta") = py::none(), py::arg("norm_inf") = 0.0,
           py::arg("norm_2") = 0.0, py::arg("solver_iterations") = py::none(),
           py::arg("solver_residual") = py::none(), py::arg("active_constraints") = py::none(),
           py::arg("adjoint_trial") = false, py::arg("kappa_outputs") = py::none(),
           py::arg("p_outputs") = py::none(), py::arg("r_delta_outputs") = py::none())
      .def_readonly("iteration", &TrialReport::iteration, "k, the trial the measurement came from.")
      .def_property_readonly(
          "kappa", [](const TrialReport& r) { return opt(r.kappa); },
          "kappa_k used (tr(K_k)/n for the full-covariance filter (6b)), or None.")
      .def_property_readonly(
          "p", [](const TrialReport& r) { return opt(r.p); },
          "p_k used (tr(P_k)/n for (6c)), or None.")
      .def_property_readonly(
          "r_delta", [](const TrialReport& r) { return opt(r.r_delta); },
          "r_Delta,k produced (Algorithm 1, step 5(c)), or None.")
      .def_readonly("norm_inf", &TrialReport::norm_inf, "|z_k|_inf of the measured signal.")
      .def_readonly("norm_2", &TrialReport::norm_2, "|z_k|_2 (Euclidean, not scaled by n).")
      .def_property_readonly(
          "solver_iterations", [](const TrialReport& r) { return opt_long(r.solver_iterations); },
          "Iterations of the QP solver (constrained algorithms; 0 when the unconstrained optimum "
          "is feasible), or None.")
      .def_property_readonly(
          "solver_residual", [](const TrialReport& r) { return opt(r.solver_residual); },
          "The relative KKT residual the QP solver reached (constrained algorithms), or None.")
      .def_property_readonly(
          "active_constraints", [](const TrialReport& r) { return opt_long(r.active_constraints); },
          "Samples of u_{k+1} at a bound (constrained algorithms), or None.")
      .def_readonly("adjoint_trial", &TrialReport::adjoint_trial,
                    "ModelFreeIlc: the measurement was the adjoint trial of trial k (False: the "
                    "nominal trial, and for every other algorithm).")
      .def_property_readonly(
          "kappa_outputs", [](const TrialReport& r) { return opt_vector(r.kappa_outputs); },
          "kappa_k^i used by each output i (MimoKalmanIlc with the per-output gain; a copy), or "
          "None.")
      .def_property_readonly(
          "p_outputs", [](const TrialReport& r) { return opt_vector(r.p_outputs); },
          "p_k^i used by each output i (per-output gain; a copy), or None.")
      .def_property_readonly(
          "r_delta_outputs", [](const TrialReport& r) { return opt_vector(r.r_delta_outputs); },
          "r_Delta,k^i produced for each output i (per-output gain, Algorithm 1, step 5(c); a "
          "copy), or None.")
      .def("__eq__", &same_report, py::is_operator())
      .def("__repr__", &report_repr)
      .def(py::pickle(
          [](const TrialReport& r) {
            auto list = [](const Vector& v) {
              return std::vector<double>(v.data(), v.data() + v.size());
            };
            return py::make_tuple(r.iteration, opt(r.kappa), opt(r.p), opt(r.r_delta), r.norm_inf,
                                  r.norm_2, opt_long(r.solver_iterations), opt(r.solver_residual),
                                  opt_long(r.active_constraints), r.adjoint_trial,
                                  list(r.kappa_outputs), list(r.p_outputs),
                                  list(r.r_delta_outputs));
          },
          [](const py::tuple& t) {
            // Six fields: a report pickled before the constrained and model-free fields; ten:
            // before the per-output fields of a group.
            if (t.size() != 6 && t.size() != 10 && t.size() != 13)
              throw py::value_error("TrialReport pickle: " + std::to_string(t.size()) +
                                    " fields, expected 6, 10 or 13");
            const bool all = t.size() >= 10;
            auto vec = [&t](std::size_t i) {
              if (t.size() < 13) return Vector();
              const auto v = t[i].cast<std::vector<double>>();
              return Vector(
                  Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size())));
            };
            return make_report(t[0].cast<long>(), t[1].cast<std::optional<double>>(),
                               t[2].cast<std::optional<double>>(),
                               t[3].cast<std::optional<double>>(), t[4].cast<double>(),
                               t[5].cast<double>(),
                               all ? t[6].cast<std::optional<long>>() : std::nullopt,
                               all ? t[7].cast<std::optional<double>>() : std::nullopt,
                               all ? t[8].cast<std::optional<long>>() : std::nullopt,
                               all && t[9].cast<bool>(), vec(10), vec(11), vec(12));
          }));

  py::class_<PyState>(m, "LearningState", R"doc(
The learning state before trial k: iteration k, u_k, z_hat_k (Kalman algorithms), p_k (scalar
recursion), P_k (full covariance), nominal_u, nominal_z (ModelFreeIlc between a nominal trial
and its adjoint trial: u_k^applied and z_k of the nominal trial; empty otherwise), and p_outputs
(p_k^i of each output of a group with MimoKalmanIlc's per-output gain; empty otherwise). Compares with ==
(bitwise on every field) and pickles exactly.

state.u, state.z_hat, state.nominal_u and state.nominal_z are read-only float64 arrays that view the state's memory (no copy). Each
is a snapshot: a later step moves the state on and leaves a view held across it as it was (the
state then continues in a copy). state.P is a copy. Assigning u, z_hat or P copies the values in.
A state must not be stepped or read by two threads at once (RuntimeError).)doc")
      .def(py::init([](long iteration, std::optional<DoubleArray> u,
                       std::optional<DoubleArray> z_hat, double p, std::optional<Matrix> P,
                       std::optional<DoubleArray> nominal_u, std::optional<DoubleArray> nominal_z,
                       std::optional<DoubleArray> p_outputs) {
             LearningState s;
             s.iteration = iteration;
             if (u) s.u = to_vector(*u, "u");
             if (z_hat) s.z_hat = to_vector(*z_hat, "z_hat");
             s.p = p;
             if (P) s.P = std::move(*P);
             if (nominal_u) s.nominal_u = to_vector(*nominal_u, "nominal_u");
             if (nominal_z) s.nominal_z = to_vector(*nominal_z, "nominal_z");
             if (p_outputs) s.p_outputs = to_vector(*p_outputs, "p_outputs");
             return PyState(std::move(s));
           }),
           py::kw_only(), py::arg("iteration") = 0, py::arg("u") = py::none(),
           py::arg("z_hat") = py::none(), py::arg("p") = 0.0, py::arg("P") = py::none(),
           py::arg("nominal_u") = py::none(), py::arg("nominal_z") = py::none(),
           py::arg("p_outputs") = py::none())
      .def_property(
          "iteration", [](const PyState& s) { return s.get().iteration; },
          [](PyState& s, long k) { s.mutate().iteration = k; }, "k, the trial this state is for.")
      .def_property(
          "u", [](py::object self) { return PyState::view(self, 'u'); },
          [](PyState& s, const DoubleArray& a) { s.mutate().u = to_vector(a, "u"); },
          "u_k, the input for trial k as the algorithm computed it (read-only view).")
      .def_property(
          "z_hat", [](py::object self) { return PyState::view(self, 'z'); },
          [](PyState& s, const DoubleArray& a) { s.mutate().z_hat = to_vector(a, "z_hat"); },
          "z_hat_k of (5)/(13) (empty for the traditional ILC; read-only view).")
      .def_property(
          "p", [](const PyState& s) { return s.get().p; },
          [](PyState& s, double p) { s.mutate().p = p; },
          "p_k of the scalar recursion (Section III).")
      .def_property(
          "P", [](const PyState& s) { return s.get().P; },
          [](PyState& s, const Matrix& P) { s.mutate().P = P; },
          "P_k of (6c), full covariance only (a copy).")
      .def_property(
          "nominal_u", [](py::object self) { return PyState::view(self, 'n'); },
          [](PyState& s, const DoubleArray& a) {
            s.mutate().nominal_u = to_vector(a, "nominal_u");
          },
          "ModelFreeIlc waiting for the adjoint trial: u_k^applied of the nominal trial k; empty "
          "otherwise (read-only view).")
      .def_property(
          "nominal_z", [](py::object self) { return PyState::view(self, 'm'); },
          [](PyState& s, const DoubleArray& a) {
            s.mutate().nominal_z = to_vector(a, "nominal_z");
          },
          "ModelFreeIlc waiting for the adjoint trial: z_k of the nominal trial k; empty otherwise "
          "(read-only view).")
      .def_property(
          "p_outputs", [](const PyState& s) { return to_numpy(Vector(s.get().p_outputs)); },
          [](PyState& s, const DoubleArray& a) {
            s.mutate().p_outputs = to_vector(a, "p_outputs");
          },
          "p_k^i of each output (MimoKalmanIlc with the per-output gain, m entries; empty "
          "otherwise; a copy).")
      .def(
          "copy", [](const PyState& s) { return PyState(s.get()); },
          "An independent copy of the state.")
      .def("__copy__", [](const PyState& s) { return PyState(s.get()); })
      .def(
          "__deepcopy__", [](const PyState& s, py::dict) { return PyState(s.get()); },
          py::arg("memo"))
      .def(
          "__eq__", [](const PyState& a, const PyState& b) { return a.get() == b.get(); },
          py::is_operator())
      .def("__repr__",
           [](const PyState& st) {
             const LearningState& s = st.get();
             return "LearningState(iteration=" + std::to_string(s.iteration) +
                    ", len(u)=" + std::to_string(s.u.size()) +
                    ", len(z_hat)=" + std::to_string(s.z_hat.size()) + ", p=" + repr_number(s.p) +
                    ", P=" + std::to_string(s.P.rows()) + "x" + std::to_string(s.P.cols()) +
                    (s.p_outputs.size() ? ", p_outputs=" + repr_vector(s.p_outputs) : "") +
                    (s.nominal_u.size() ? ", waiting for the adjoint trial" : "") + ")";
           })
      .def(py::pickle([](const PyState& s) { return state_getstate(s.get()); },
                      [](const py::tuple& t) { return PyState(state_setstate(t)); }));

  // ---- the algorithms -----------------------------------------------------------------------
  py::class_<LearningAlgorithm, std::shared_ptr<LearningAlgorithm>>(m, "LearningAlgorithm", R"doc(
The between-trial contract of every learning algorithm (one SISO axis, trial length n).
u is added to the reference of the closed loop (Fig. 3); measured is z_k = y_k - r.)doc")
      .def_property_readonly(
          "name", [](const LearningAlgorithm& a) { return std::string(a.name()); },
          "'adaptive', 'fixed_gain', 'kalman', 'full_covariance', 'traditional', 'norm_optimal', "
          "'gradient', 'inverse', 'pd' or 'model_free'.")
      .def_property_readonly("samples", &LearningAlgorithm::samples, "n.")
      .def(
          "initial_state", [](const LearningAlgorithm& a) { return PyState(a.initial_state()); },
          "k = 0, u_0 = 0, z_hat_0 = 0, p_0 from the design (Algorithm 1, step 5(a)).")
      .def(
          "validate", [](const LearningAlgorithm& a, const PyState& s) { a.validate(s.get()); },
          py::arg("state"), "Raises ValueError unless the (restored) state fits this design.")
      .def("step", &step, py::arg("state"), py::arg("z"), py::arg("applied") = py::none(),
           R"doc(
Given the error z_k = y_k - r of trial k, moves state to trial k+1 (state.u becomes u_{k+1}) and returns the
TrialReport. applied is the input actually applied in trial k when it differs from state.u (clipped,
edited); the estimator then uses it in (5). Runs without the GIL. Raises ValueError with the
library's message (wrong length, NaN, a state that does not fit) and leaves the state unchanged.)doc");

  py::class_<KalmanOptions>(m, "KalmanOptions", R"doc(
The gain rule and variances of the scalar Kalman-filter ILC (Algorithm 1, step 2):
rule 'adaptive' (Algorithm 1: r_Delta,k from the data, step 5(c)), 'fixed' (kappa_k = kappa),
'kalman' (r_Delta,k = r_delta_d, Sections II-B, II-D); p0, r_n, r_delta_d, kappa (fixed only).
Defaults are the values of Section V-C.)doc")
      .def(py::init(
               [](const std::string& rule, double p0, double r_n, double r_delta_d, double kappa) {
                 return KalmanOptions{parse_rule(rule), p0, r_n, r_delta_d, kappa};
               }),
           py::kw_only(), py::arg("rule") = "adaptive", py::arg("p0") = 1e4, py::arg("r_n") = 5e-5,
           py::arg("r_delta_d") = 1e-6, py::arg("kappa") = 0.99)
      .def_property(
          "rule", [](const KalmanOptions& o) { return rule_name(o.rule); },
          [](KalmanOptions& o, const std::string& r) { o.rule = parse_rule(r); },
          "'adaptive', 'fixed' or 'kalman'.")
      .def_readwrite("p0", &KalmanOptions::p0, "p_0.")
      .def_readwrite("r_n", &KalmanOptions::r_n, "r_n, the measurement-noise variance.")
      .def_readwrite("r_delta_d", &KalmanOptions::r_delta_d, "r_Delta_d.")
      .def_readwrite("kappa", &KalmanOptions::kappa, "kappa of the fixed rule.")
      .def("validate", &KalmanOptions::validate, "Raises ValueError naming the bad parameter.")
      .def("__repr__", [](const KalmanOptions& o) {
        return "KalmanOptions(rule='" + rule_name(o.rule) + "', p0=" + repr_number(o.p0) +
               ", r_n=" + repr_number(o.r_n) + ", r_delta_d=" + repr_number(o.r_delta_d) +
               ", kappa=" + repr_number(o.kappa) + ")";
      });

  py::class_<KalmanIlc, LearningAlgorithm, std::shared_ptr<KalmanIlc>>(m, "KalmanIlc", R"doc(
Algorithm 1 and its fixed-gain and non-adaptive variants:
  kappa_k     = p_k / (p_k + r_n)                    (or kappa, fixed rule)
  z_hat_{k+1} = z_hat_k + S^-1 (kappa_k (y_k - z_hat_k) - G (u_k^applied - u_k))   (5), (13)
  u_{k+1}     = -M z_hat_{k+1}                       (12)
  r_Delta,k   = |G Delta_G (u_{k+1} - u_k^applied)|^2 / (n-1) + r_Delta_d   (adaptive, step 5(c))
  p_{k+1}     = p_k r_n / (p_k + r_n) + r_Delta,k)doc")
      .def(py::init([](std::shared_ptr<LqOperator> lq, KalmanOptions o) {
             return std::make_shared<KalmanIlc>(std::move(lq), o);
           }),
           py::arg("lq"), py::arg("options") = KalmanOptions{})
      .def_property_readonly("options", &KalmanIlc::options, "The KalmanOptions (a copy).");

  py::class_<FullCovarianceIlc, LearningAlgorithm, std::shared_ptr<FullCovarianceIlc>>(
      m, "FullCovarianceIlc", R"doc(
The full-covariance Kalman filter (6a)-(6c) with (12) and (13):
  K_k = P_k (P_k + R_n)^-1,  P_{k+1} = P_k + R_Delta_d - P_k (P_k + R_n)^-1 P_k.
Dense only, O(n^3) per trial. P0, R_n, R_delta_d are symmetric n x n matrices (R_n positive definite).)doc")
      .def(py::init([](std::shared_ptr<LqOperator> lq, Matrix P0, Matrix R_n, Matrix R_delta_d) {
             return std::make_shared<FullCovarianceIlc>(std::move(lq), std::move(P0),
                                                        std::move(R_n), std::move(R_delta_d));
           }),
           py::arg("lq"), py::arg("P0"), py::arg("R_n"), py::arg("R_delta_d"));

  py::class_<TraditionalIlc, LearningAlgorithm, std::shared_ptr<TraditionalIlc>>(
      m, "TraditionalIlc", R"doc(
The traditional ILC (14): u_{k+1} = Q (u_k + L e_k) with e_k = -y_k (Section V-C: Q = H H^T,
L = 0.9 q^4).)doc")
      .def(py::init([](std::shared_ptr<SignalOperator> Q, std::shared_ptr<SignalOperator> L) {
             return std::make_shared<TraditionalIlc>(std::move(Q), std::move(L));
           }),
           py::arg("Q"), py::arg("L"));

  // ---- design helpers (Sections II-D, III) --------------------------------------------------
  m.def("kappa_of", &kappa_of, py::arg("p"), py::arg("r_n"),
        "kappa = p / (p + r_n) (Section III).");
  m.def("p_next", &p_next, py::arg("p"), py::arg("r_n"), py::arg("r_delta"),
        "One step of the recursion: p r_n / (p + r_n) + r_delta (Section III).");
  m.def("p_infinity", &p_infinity, py::arg("r_n"), py::arg("r_delta_d"), R"doc(
The fixed point of the recursion: p_inf = r_delta_d / 2 (1 + sqrt(1 + 4 r_n / r_delta_d)). The paper's
(17) prints 2 r_n / r_delta_d under the root; see p_infinity_as_printed.)doc");
  m.def("p_infinity_as_printed", &p_infinity_as_printed, py::arg("r_n"), py::arg("r_delta_d"),
        "(17) exactly as printed in the paper, kept to document the misprint.");
  m.def("kappa_infinity", &kappa_infinity, py::arg("r_n"), py::arg("r_delta_d"),
        "kappa_inf = p_inf / (p_inf + r_n).");
  m.def("r_delta_d_for_kappa", &r_delta_d_for_kappa, py::arg("r_n"), py::arg("kappa_inf"),
        "The r_delta_d giving this kappa_inf (Algorithm 1, step 2): r_n kappa_inf^2 / (1 - "
        "kappa_inf).");
  m.def("p_after", &p_after, py::arg("k"), py::arg("p0"), py::arg("r_n"), py::arg("r_delta_d"),
        "p_k after k steps from p0 with constant r_delta_d, in closed form.");
  m.def(
      "iterations_until_kappa_below",
      [](double level, double p0, double r_n, double r_delta_d) -> py::object {
        const long k = iterations_until_kappa_below(level, p0, r_n, r_delta_d);
        return k < 0 ? py::object(py::none()) : py::object(py::int_(k));
      },
      py::arg("level"), py::arg("p0"), py::arg("r_n"), py::arg("r_delta_d"),
      "The first k with kappa_k < level; None when kappa_k never falls below it (level <= "
      "kappa_inf).");

  // ---- noise estimate (Algorithm 1, step 2) -------------------------------------------------
  py::class_<NoiseEstimate>(m, "NoiseEstimate",
                            "r_n estimated from repeated trials (Algorithm 1, step 2).")
      .def_readonly("r_n", &NoiseEstimate::r_n, "The pooled unbiased variance of n_k(t).")
      .def_readonly("degrees", &NoiseEstimate::degrees, "Degrees of freedom, n (m - 1).")
      .def_readonly("relative_std", &NoiseEstimate::relative_std,
                    "sqrt(2 / degrees), for white Gaussian noise.")
      .def("__repr__", [](const NoiseEstimate& e) {
        return "NoiseEstimate(r_n=" + repr_number(e.r_n) +
               ", degrees=" + std::to_string(e.degrees) +
               ", relative_std=" + repr_number(e.relative_std) + ")";
      });
  m.def(
      "estimate_noise_variance",
      [](const std::vector<DoubleArray>& trials) {
        std::vector<Vector> v;
        v.reserve(trials.size());
        for (const auto& t : trials) v.push_back(to_vector(t, "trial"));
        return estimate_noise_variance(v);
      },
      py::arg("trials"), R"doc(
The r_n of Algorithm 1, step 2, from repeated trials: the repeating part (response and
disturbance) cancels, the noise n_k of (1) remains:
r_n = sum_t sum_j (y_j(t) - ybar(t))^2 / (n (m - 1)) from m >= 2 trials run with the same input
(a list of 1-D arrays, or the rows of a 2-D array). Raises ValueError for fewer than two trials,
unequal or zero lengths, non-finite samples.)doc");

  // ---- simulation harness ------------------------------------------------------------------
  py::class_<TrialRecord>(m, "TrialRecord",
                          "One simulated trial: the report and the noise-free norms of z_k.")
      .def_readonly("report", &TrialRecord::report,
                    "What the algorithm reported (norms of the measured y_k).")
      .def_readonly("true_norm_inf", &TrialRecord::true_norm_inf,
                    "|z_k|_inf without measurement noise.")
      .def_readonly("true_norm_2", &TrialRecord::true_norm_2, "|z_k|_2 without measurement noise.");
  m.def(
      "simulate",
      [](const LearningAlgorithm& alg, const TransferFunction& G0, int trials,
         std::optional<DoubleArray> d0, std::optional<DoubleArray> reference, double r_delta_d,
         double r_n, std::uint64_t seed) {
        SimulationOptions o;
        o.trials = trials;
        if (d0) o.disturbance = to_vector(*d0, "disturbance");
        if (reference) o.reference = to_vector(*reference, "reference");
        o.r_delta_d = r_delta_d;
        o.r_n = r_n;
        o.seed = seed;
        py::gil_scoped_release release;
        return simulate(alg, G0, o);
      },
      py::arg("algorithm"), py::arg("G0"), py::kw_only(), py::arg("trials") = 10,
      py::arg("disturbance") = py::none(), py::arg("reference") = py::none(),
      py::arg("r_delta_d") = 0.0, py::arg("r_n") = 0.0, py::arg("seed") = 1,
      R"doc(
Runs `trials` trials from algorithm.initial_state() against the true plant G0 (without the GIL):
  z_k = G0 (u_k + r) - r + d_k,  d_{k+1} = d_k + Delta_d,k,  y_k = z_k + n_k,
Delta_d,k ~ N(0, r_delta_d), n_k ~ N(0, r_n) white, seeded. Returns a list of TrialRecord.)doc");

  // ---- the paper's design (Sections V-A, V-C) -----------------------------------------------
  py::module_ paper =
      m.def_submodule("paper", "The paper's own design (Norrlof 2002, Sections V-A and V-C).");
  paper.attr("p0") = paper::p0;
  paper.attr("zeta") = paper::zeta;
  paper.attr("r_delta_d") = paper::r_delta_d;
  paper.attr("r_n") = paper::r_n;
  paper.attr("delta_g") = paper::delta_g;
  paper.attr("filter_order") = paper::filter_order;
  paper.attr("filter_cutoff") = paper::filter_cutoff;
  paper.attr("fixed_kappa") = paper::fixed_kappa;
  paper.attr("l_gain") = paper::l_gain;
  paper.attr("l_shift") = paper::l_shift;
  paper.attr("kappa_infinity_stated") = paper::kappa_infinity_stated;
  paper.def("motor_model", &paper::motor_model, py::arg("motor"),
            "Model (19) of motor 1, 2 or 3: 0.1 q^-1/(1 - 0.9 q^-1) (1, 2), 0.13 q^-1/(1 - 0.87 "
            "q^-1) (3).");
  paper.def("weight_filter", &paper::weight_filter,
            "H of Section V-C (W_u^-1 = H H^T), also the Q filter of (14).");
  paper.def("lq_weights", &paper::lq_weights,
            "zeta = 1e3, H = weight_filter(), Delta_G = 0.5 I (Section V-C).");
  paper.def(
      "kalman_options",
      [](const std::string& rule) { return paper::kalman_options(parse_rule(rule)); },
      py::arg("rule") = "adaptive",
      "p0, r_n, r_Delta_d of Section V-C for this rule (fixed: kappa = 0.99).");
  paper.def(
      "traditional_ilc",
      [](Eigen::Index n) { return std::make_shared<TraditionalIlc>(paper::traditional_ilc(n)); },
      py::arg("n"),
      "The traditional ILC (14) of Section V-C: Q = H H^T (zero phase), L = 0.9 q^4.");

  ilc::python::bind_families(m);
  ilc::python::bind_safety(m);
  ilc::python::bind_workflow(m);
  // After the families (make_model_operator's overload) and the workflow (MapReport, its base).
  ilc::python::bind_mimo(m);
  ilc::python::bind_app(m);
}
