// A group of m coupled axes (issue 15): the transfer matrix and its operators
// (ilc/mimo_system.hpp), the group LQ design (ilc/mimo_lq.hpp), the group Kalman-filter and
// norm-optimal ILC (ilc/mimo_algorithms.hpp), GroupLearner (ilc/group.hpp), MIMO ARX
// (ilc/mimo_identification.hpp), the group excitation (ilc/excitation.hpp) and the group's
// trial-to-trial map (ilc/mimo_analysis.hpp).
//
// Signals are stacked as in the library: one 1-D array of m n samples, channel j at
// [j n, (j+1) n). Where it reads naturally (TransferMatrix.filter, GroupLearner.update,
// identify_mimo_arx) a 2-D (n, m) array (column j: channel j) is taken as well; it is the
// stacked signal's x.reshape(m, n).T, and stacked(a) = a.T.reshape(-1) = a.reshape(-1, order='F').
#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <ilc/excitation.hpp>
#include <ilc/group.hpp>
#include <ilc/mimo_algorithms.hpp>
#include <ilc/mimo_analysis.hpp>
#include <ilc/mimo_identification.hpp>
#include <ilc/mimo_lq.hpp>
#include <ilc/mimo_system.hpp>
#include <ilc/state_io.hpp>
#include <sstream>
#include <string>

#include "convert.hpp"
#include "state.hpp"

namespace ilc::python {

py::list fields_to_python(const std::vector<NamedField>& fields);
std::vector<NamedField> fields_from_python(const py::list& list);

namespace {

std::string repr_number(double v) { return format_value(v); }

GainRule parse_rule(const std::string& s) {
  if (s == "adaptive") return GainRule::adaptive;
  if (s == "fixed" || s == "fixed_gain") return GainRule::fixed;
  if (s == "kalman") return GainRule::kalman;
  throw InvalidArgument("rule '" + s + "' is not known, expected adaptive, fixed or kalman");
}

const char* rule_name(GainRule r) {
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

GainStructure parse_gain(const std::string& s) {
  if (s == "scalar") return GainStructure::scalar;
  if (s == "per_output") return GainStructure::per_output;
  throw InvalidArgument("gain '" + s + "' is not known, expected scalar or per_output");
}

const char* gain_name(GainStructure g) {
  return g == GainStructure::scalar ? "scalar" : "per_output";
}

std::optional<MapMethod> parse_method(const std::optional<std::string>& s) {
  if (!s || *s == "auto") return std::nullopt;
  if (*s == "lifted") return MapMethod::lifted;
  if (*s == "frequency") return MapMethod::frequency;
  throw InvalidArgument("method '" + *s + "' is not known, expected auto, lifted or frequency");
}

template <class T>
std::shared_ptr<T> unconst(std::shared_ptr<const T> p) {
  return std::const_pointer_cast<T>(std::move(p));
}

/// One entry of a transfer matrix given from Python: a TransferFunction or a (num, den) pair.
TransferFunction to_transfer_function(const py::handle& h, const std::string& where) {
  if (py::isinstance<TransferFunction>(h)) return h.cast<TransferFunction>();
  if (py::isinstance<py::sequence>(h) && !py::isinstance<py::str>(h)) {
    const auto seq = h.cast<py::sequence>();
    if (seq.size() == 2) {
      try {
        return TransferFunction(seq[0].cast<std::vector<double>>(),
                                seq[1].cast<std::vector<double>>());
      } catch (const py::cast_error&) {
        // Reported below as not a pair of coefficient lists.
      }
    }
  }
  throw py::type_error(where + " is a " + std::string(py::str(py::type::of(h).attr("__name__"))) +
                       ", expected a TransferFunction or a (num, den) pair of coefficient lists");
}

std::vector<TransferFunction> to_transfer_functions(const py::handle& h, const char* what) {
  if (py::isinstance<py::str>(h) || !py::isinstance<py::sequence>(h))
    throw py::type_error(std::string(what) + " is a " +
                         std::string(py::str(py::type::of(h).attr("__name__"))) +
                         ", expected a list of TransferFunction or (num, den) pairs");
  std::vector<TransferFunction> out;
  const auto seq = h.cast<py::sequence>();
  for (std::size_t i = 0; i < seq.size(); ++i)
    out.push_back(to_transfer_function(seq[i], std::string(what) + "[" + std::to_string(i) + "]"));
  return out;
}

/// A list of filters (W_u^-1 = H_j H_j^T, Q = H_q,j H_q,j^T): None or [] for none, one
/// TransferFunction (or pair) for the same filter on every channel, or a list.
std::vector<TransferFunction> to_filters(const py::object& h, const char* what) {
  if (h.is_none()) return {};
  if (py::isinstance<TransferFunction>(h)) return {h.cast<TransferFunction>()};
  return to_transfer_functions(h, what);
}

TransferMatrix to_transfer_matrix(const py::handle& entries) {
  if (py::isinstance<py::str>(entries) || !py::isinstance<py::sequence>(entries))
    throw py::type_error("transfer is a " +
                         std::string(py::str(py::type::of(entries).attr("__name__"))) +
                         ", expected a list of rows (lists) of entries");
  std::vector<std::vector<TransferFunction>> rows;
  const auto seq = entries.cast<py::sequence>();
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const py::handle row = seq[i];
    if (py::isinstance<py::str>(row) || !py::isinstance<py::sequence>(row))
      throw py::type_error("transfer row " + std::to_string(i) + " is a " +
                           std::string(py::str(py::type::of(row).attr("__name__"))) +
                           ", expected a list of entries");
    std::vector<TransferFunction> r;
    const auto rs = row.cast<py::sequence>();
    for (std::size_t j = 0; j < rs.size(); ++j)
      r.push_back(to_transfer_function(
          rs[j], "transfer entry [" + std::to_string(i) + "][" + std::to_string(j) + "]"));
    rows.push_back(std::move(r));
  }
  return TransferMatrix(std::move(rows));
}

/// A float64 array of any shape (converted by numpy when needed).
using AnyArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A stacked signal from a 1-D array of channels n samples, or a 2-D (n, channels) array.
/// n < 0: unknown (taken from the 2-D shape; a 1-D array then must give it as n).
Vector to_stacked(const AnyArray& a, int channels, Eigen::Index n, const char* what) {
  if (a.ndim() == 1) return to_vector(a, what);
  if (a.ndim() == 2) {
    const auto rows = static_cast<Eigen::Index>(a.shape(0));
    const auto cols = static_cast<Eigen::Index>(a.shape(1));
    if (cols != channels || (n >= 0 && rows != n))
      throw py::value_error(std::string(what) + " has shape (" + std::to_string(rows) + ", " +
                            std::to_string(cols) + "), expected (" +
                            (n >= 0 ? std::to_string(n) : std::string("n")) + ", " +
                            std::to_string(channels) + ") (column j: channel j)");
    Vector v(rows * cols);
    auto r = a.unchecked<2>();
    for (Eigen::Index j = 0; j < cols; ++j)
      for (Eigen::Index t = 0; t < rows; ++t) v(j * rows + t) = r(t, j);
    return v;
  }
  std::string message(what);
  message.append(" has ").append(std::to_string(a.ndim()));
  message.append(" dimensions, expected a 1-D stacked signal or a 2-D (n, channels) array");
  throw py::value_error(message);
}

/// The (n, channels) array of a stacked signal (a copy).
py::array unstacked(const Vector& x, Eigen::Index n) {
  const Eigen::Index channels = x.size() / n;
  py::array_t<double> out({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(channels)});
  auto o = out.mutable_unchecked<2>();
  for (Eigen::Index j = 0; j < channels; ++j)
    for (Eigen::Index t = 0; t < n; ++t) o(t, j) = x(j * n + t);
  return out;
}

/// A record of N samples of several channels: 2-D (N, channels), or 1-D for one channel.
Matrix to_record(const AnyArray& a, const char* what) {
  if (a.ndim() == 1) {
    Matrix m(a.shape(0), 1);
    auto r = a.unchecked<1>();
    for (py::ssize_t t = 0; t < a.shape(0); ++t) m(t, 0) = r(t);
    return m;
  }
  if (a.ndim() == 2) {
    Matrix m(a.shape(0), a.shape(1));
    auto r = a.unchecked<2>();
    for (py::ssize_t t = 0; t < a.shape(0); ++t)
      for (py::ssize_t j = 0; j < a.shape(1); ++j) m(t, j) = r(t, j);
    return m;
  }
  throw py::value_error(std::string(what) + " has " + std::to_string(a.ndim()) +
                        " dimensions, expected a 2-D (N, channels) array (or 1-D for one channel)");
}

/// An index checked in Python (the library asserts): 0 <= i < size.
void require_index(int i, int size, const char* what) {
  if (i < 0 || i >= size)
    throw py::index_error(std::string(what) + " " + std::to_string(i) +
                          " is out of range, expected 0 .. " + std::to_string(size - 1));
}

/// An index into a list of one entry (the same for every index >= 0) or one per index.
void require_index_of(int i, std::size_t entries, const char* what) {
  if (i < 0) throw py::index_error(std::string(what) + " " + std::to_string(i) + " must be >= 0");
  if (entries > 1) require_index(i, static_cast<int>(entries), what);
}

/// (i, j) of a MimoArxOrders table: any i, j >= 0 for one entry, else inside the table.
void require_table_index(const std::vector<std::vector<int>>& t, int i, int j) {
  if (i < 0 || j < 0)
    throw py::index_error("output " + std::to_string(i) + " and input " + std::to_string(j) +
                          " must be >= 0");
  if (t.size() == 1 && t[0].size() == 1) return;
  require_index(i, static_cast<int>(t.size()), "output");
  require_index(j, static_cast<int>(t[static_cast<std::size_t>(i)].size()), "input");
}

std::string transfer_repr(const TransferMatrix& G) {
  std::ostringstream s;
  s << "TransferMatrix(" << G.outputs() << " x " << G.inputs() << ", [";
  for (int i = 0; i < G.outputs(); ++i) {
    s << (i ? ", " : "") << "[";
    for (int j = 0; j < G.inputs(); ++j) {
      const TransferFunction& g = G(i, j);
      s << (j ? ", " : "") << "([";
      for (std::size_t k = 0; k < g.num().size(); ++k)
        s << (k ? ", " : "") << repr_number(g.num()[k]);
      s << "], [";
      for (std::size_t k = 0; k < g.den().size(); ++k)
        s << (k ? ", " : "") << repr_number(g.den()[k]);
      s << "])";
    }
    s << "]";
  }
  s << "])";
  return s.str();
}

py::list entries_as_pairs(const TransferMatrix& G) {
  py::list rows;
  for (int i = 0; i < G.outputs(); ++i) {
    py::list row;
    for (int j = 0; j < G.inputs(); ++j) row.append(py::make_tuple(G(i, j).num(), G(i, j).den()));
    rows.append(row);
  }
  return rows;
}

/// A MIMO map description given from Python as the library's MimoTrialMap.
MimoTrialMap to_mimo_map(const py::handle& h) {
  if (py::isinstance<MimoKalmanMap>(h)) return h.cast<MimoKalmanMap>();
  if (py::isinstance<MimoNormOptimalMap>(h)) return h.cast<MimoNormOptimalMap>();
  if (py::isinstance<MimoGradientMap>(h)) return h.cast<MimoGradientMap>();
  throw py::type_error("map is a " + std::string(py::str(py::type::of(h).attr("__name__"))) +
                       ", expected a MimoKalmanMap, MimoNormOptimalMap or MimoGradientMap");
}

/// kappa of the map functions: a number (one kappa) or a 1-D array (one per output).
Vector to_kappa(const py::object& k) {
  if (py::isinstance<py::float_>(k) || py::isinstance<py::int_>(k))
    return Vector::Constant(1, k.cast<double>());
  return to_vector(k.cast<DoubleArray>(), "kappa");
}

/// GroupState with the workspace of its updates and the one-thread guard.
struct PyGroupState {
  GroupState s;
  GroupWorkspace workspace;
  Vector measured, applied;
  bool busy = false;

  GroupState& get() {
    if (busy)
      throw std::runtime_error(
          "the group state is being updated in another thread; use one state per thread");
    return s;
  }
};

py::list watchdogs_to_python(const std::vector<WatchdogState>& w) {
  py::list out;
  for (const auto& s : w) out.append(s);
  return out;
}

}  // namespace

void bind_mimo(py::module_& m) {
  // ---- the transfer matrix ---------------------------------------------------------------------
  py::class_<TransferMatrix>(m, "TransferMatrix", R"doc(
G(q) = [G_ij(q)], a p x m discrete MIMO system: rows are outputs, columns are inputs,
y_i = sum_j G_ij u_j. Signals are stacked: one 1-D array of m n samples, channel j at
[j n, (j+1) n) (x.reshape(m, n).T is the (n, m) array, column j channel j). The lifted model is the
(p n) x (m n) block matrix whose block (i, j) is the lower-triangular Toeplitz matrix of G_ij; (5),
(12) and (13) hold on it verbatim (docs/mimo.md; the paper gives only the SISO case).

TransferMatrix(entries): entries[i][j] = G_ij, a TransferFunction or a (num, den) pair.
Raises ValueError for no rows, an empty row or rows of different lengths, TypeError for an entry
that is neither.)doc")
      .def(py::init([](const py::object& entries) { return to_transfer_matrix(entries); }),
           py::arg("entries"))
      .def_static(
          "diagonal",
          [](const py::object& d) {
            return TransferMatrix::diagonal(to_transfer_functions(d, "diagonal"));
          },
          py::arg("diagonal"),
          "diag(G_0, ..., G_{m-1}): the decentralised (SISO per axis) system. Raises ValueError "
          "when the list is empty.")
      .def_static("from_state_space", &TransferMatrix::from_state_space, py::arg("A"), py::arg("B"),
                  py::arg("C"), py::arg("D"), R"doc(
The transfer matrix of x(t+1) = A x(t) + B u(t), y(t) = C x(t) + D u(t), x(0) = 0: every entry
over a(q^-1) = det(I - A q^-1), numerators from the Markov parameters g_ij(0) = D_ij,
g_ij(t) = C_i A^(t-1) B_j. Raises ValueError naming the matrix for inconsistent sizes, a
non-square or empty A, or non-finite entries.)doc")
      .def_property_readonly("outputs", &TransferMatrix::outputs, "p, the rows.")
      .def_property_readonly("inputs", &TransferMatrix::inputs, "m, the columns.")
      .def_property_readonly("square", &TransferMatrix::square, "p == m (a group of axes).")
      .def_property_readonly("decoupled", &TransferMatrix::decoupled,
                             "Every off-diagonal entry has an all-zero numerator.")
      .def_property_readonly("entries", &TransferMatrix::entries,
                             "The rows of TransferFunction (a copy).")
      .def(
          "entry",
          [](const TransferMatrix& G, int i, int j) {
            require_index(i, G.outputs(), "output");
            require_index(j, G.inputs(), "input");
            return G(i, j);
          },
          py::arg("i"), py::arg("j"), "G_ij (a copy). Raises IndexError out of range.")
      .def(
          "filter",
          [](const TransferMatrix& G, const AnyArray& u, std::optional<Eigen::Index> n) {
            if (u.ndim() == 2) {
              const Vector x = to_stacked(u, G.inputs(), n ? *n : -1, "u");
              const Eigen::Index rows = static_cast<Eigen::Index>(u.shape(0));
              return unstacked(G.filter(x, rows), rows);
            }
            if (!n)
              throw py::value_error(
                  "n is None, expected the samples of a trial for a 1-D stacked u");
            return py::array(to_numpy(G.filter(to_vector(u, "u"), *n)));
          },
          py::arg("u"), py::arg("n") = py::none(), R"doc(
y = G u over trials of n samples from zero initial state, O(n) per entry. u is stacked (1-D, m n
samples, n given) and y is stacked (p n); or u is (n, m) and y is (n, p). Raises ValueError for a
size that does not fit.)doc")
      .def(
          "filter_adjoint",
          [](const TransferMatrix& G, const AnyArray& u, std::optional<Eigen::Index> n) {
            if (u.ndim() == 2) {
              const Vector x = to_stacked(u, G.outputs(), n ? *n : -1, "u");
              const Eigen::Index rows = static_cast<Eigen::Index>(u.shape(0));
              return unstacked(G.filter_adjoint(x, rows), rows);
            }
            if (!n)
              throw py::value_error(
                  "n is None, expected the samples of a trial for a 1-D stacked u");
            return py::array(to_numpy(G.filter_adjoint(to_vector(u, "u"), *n)));
          },
          py::arg("u"), py::arg("n") = py::none(), R"doc(
y = G^T u (block (j, i) of the adjoint is G_ij^T, time-reversed filtering): u stacked with p
channels (or (n, p)), y with m (or (n, m)).)doc")
      .def("lifted", &TransferMatrix::lifted, py::arg("n"),
           "The (p n) x (m n) lifted block matrix, block (i, j) = G_ij.lifted(n).")
      .def(
          "frequency_response",
          [](const TransferMatrix& G, double omega) { return G.frequency_response(omega); },
          py::arg("omega"), "G(e^{i omega}), p x m complex, omega in rad/sample.")
      .def(
          "frequency_response",
          [](const TransferMatrix& G, const DoubleArray& omega) {
            require_1d(omega, "omega");
            const py::ssize_t p = G.outputs(), q = G.inputs();
            py::array_t<std::complex<double>> out({omega.shape(0), p, q});
            auto o = out.mutable_unchecked<3>();
            auto w = omega.unchecked<1>();
            for (py::ssize_t k = 0; k < omega.shape(0); ++k) {
              const Eigen::MatrixXcd r = G.frequency_response(w(k));
              for (py::ssize_t i = 0; i < p; ++i)
                for (py::ssize_t j = 0; j < q; ++j) o(k, i, j) = r(i, j);
            }
            return out;
          },
          py::arg("omega"), "Over a 1-D array of frequencies: shape (len(omega), p, m).")
      .def("__repr__", &transfer_repr)
      .def(py::pickle([](const TransferMatrix& G) { return entries_as_pairs(G); },
                      [](const py::list& rows) { return to_transfer_matrix(rows); }));

  m.def(
      "make_model_operator",
      [](const TransferMatrix& G, Eigen::Index n, const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return unconst(make_model_operator(G, n, b));
      },
      py::arg("G"), py::arg("n"), py::arg("backend") = "auto",
      "A square group's G over trials of n samples as a ModelOperator on stacked signals "
      "(samples = m n), so that GradientIlc runs on the group: 'dense' (the lifted block "
      "matrix) or 'structured'/'auto' (the entries' filters, O(m^2 n)). Raises ValueError when "
      "G is not square or n < 2.");

  m.def(
      "channelwise",
      [](std::shared_ptr<SignalOperator> op, int channels) {
        return std::const_pointer_cast<SignalOperator>(channelwise(std::move(op), channels));
      },
      py::arg("op"), py::arg("channels"),
      "blockdiag(op, ..., op) on a stacked signal of `channels` channels (a group's Q filter for "
      "GradientIlc). Raises ValueError for channels < 1.");

  // ---- the group LQ design
  // -----------------------------------------------------------------------
  py::class_<MimoLqWeights>(m, "MimoLqWeights", R"doc(
Weights and model-error estimate of a group's LQ design (the criterion (7) on stacked signals):
W_z = zeta I, W_u^-1 = blockdiag(H_0 H_0^T, ..., H_{m-1} H_{m-1}^T) (I without H),
Delta_G = delta_g I. H is None or [] (W_u = I), one filter (the same on every input) or one per
input, each a TransferFunction or a (num, den) pair.)doc")
      .def(py::init([](double zeta, const py::object& H, double delta_g) {
             MimoLqWeights w;
             w.zeta = zeta;
             w.H = to_filters(H, "H");
             w.delta_g = delta_g;
             return w;
           }),
           py::kw_only(), py::arg("zeta") = 1.0, py::arg("H") = py::none(),
           py::arg("delta_g") = 0.0)
      .def_readwrite("zeta", &MimoLqWeights::zeta, "W_z = zeta I on every output.")
      .def_property(
          "H", [](const MimoLqWeights& w) { return w.H; },
          [](MimoLqWeights& w, const py::object& H) { w.H = to_filters(H, "H"); },
          "The filters of W_u^-1 (a list: empty, one for every input, or one per input; a copy).")
      .def_readwrite("delta_g", &MimoLqWeights::delta_g, "Delta_G = delta_g I.")
      .def(
          "filter",
          [](const MimoLqWeights& w, int input) -> std::optional<TransferFunction> {
            require_index_of(input, w.H.size(), "input");
            const TransferFunction* f = w.filter(input);
            return f ? std::optional<TransferFunction>(*f) : std::nullopt;
          },
          py::arg("input"), "H_j of input j, or None when W_u^-1 = I.")
      .def("validate", &MimoLqWeights::validate, py::arg("inputs"),
           "Raises ValueError naming the bad parameter (zeta, delta_g, the number of filters).")
      .def("__repr__", [](const MimoLqWeights& w) {
        return "MimoLqWeights(zeta=" + repr_number(w.zeta) +
               ", len(H)=" + std::to_string(w.H.size()) + ", delta_g=" + repr_number(w.delta_g) +
               ")";
      });

  py::class_<MimoLqOperator, LqOperator, std::shared_ptr<MimoLqOperator>>(m, "MimoLqOperator",
                                                                          R"doc(
The precomputed operators of a group's LQ design, on stacked signals (samples = channels *
trial_samples): M = W_u^-1 G^T W_z, S = I + G M with the lifted block G; control gives
u = -M z_hat of (12), solve_S the solve of (13). Immutable, shareable between threads.)doc")
      .def_property_readonly("channels", &MimoLqOperator::channels, "m, the axes of the group.")
      .def_property_readonly("trial_samples", &MimoLqOperator::trial_samples,
                             "n, the samples of one trial of one axis.")
      .def(
          "model_error_energies",
          [](const MimoLqOperator& l, const DoubleArray& du) {
            Vector v = to_vector(du, "du"), out;
            l.model_error_energies(v, out);
            return to_numpy(std::move(out));
          },
          py::arg("du"),
          "|(G Delta_G du)_i|^2 for each output i (m entries, the data terms of the per-output "
          "r_Delta,k^i of Algorithm 1, step 5(c)); their sum is model_error_energy(du).");

  auto cast_mlq = [](MimoLqOperatorPtr p) { return unconst(std::move(p)); };
  m.def(
      "make_mimo_lq",
      [cast_mlq](const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n,
                 const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return cast_mlq(make_mimo_lq(G, w, n, b));
      },
      py::arg("G"), py::arg("weights"), py::arg("n"), py::arg("backend") = "auto", R"doc(
The group LQ design (12), (13) for a square G over trials of n samples: backend 'auto' or
'structured' (a state-space realisation and the MIMO Kalman innovations factorisation of S, O(n)),
'dense' (the block matrices, O(m^3 n^3) once). Without the GIL. Raises ValueError when G is not
square, the weights are invalid or n < 2.)doc");
  m.def(
      "make_dense_mimo_lq",
      [cast_mlq](const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n) {
        py::gil_scoped_release release;
        return cast_mlq(make_dense_mimo_lq(G, w, n));
      },
      py::arg("G"), py::arg("weights"), py::arg("n"),
      "The dense reference backend of make_mimo_lq (the lifted block G, M and a factorisation of "
      "S).");
  m.def(
      "make_structured_mimo_lq",
      [cast_mlq](const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n) {
        py::gil_scoped_release release;
        return cast_mlq(make_structured_mimo_lq(G, w, n));
      },
      py::arg("G"), py::arg("weights"), py::arg("n"),
      "The O(n) backend of make_mimo_lq (F = G diag(H_j) realised, S = I + zeta F F^T factorised "
      "by the MIMO Kalman innovations form).");

  // ---- the group Kalman-filter ILC
  // ---------------------------------------------------------------
  py::class_<MimoKalmanOptions>(m, "MimoKalmanOptions", R"doc(
The gain rule, gain structure and variances of Algorithm 1 on a group: rule 'adaptive', 'fixed'
or 'kalman' (as KalmanOptions); gain 'per_output' (K_k = diag(kappa_k^i I_n), one recursion p_k^i
per output) or 'scalar' (K_k = kappa_k I, the paper's Algorithm 1 on the stacked signals); p0 (of
every output), r_n (one value, or one per output with the per-output gain), r_delta_d, kappa
(fixed rule). Defaults are the values of Section V-C.)doc")
      .def(py::init([](const std::string& rule, const std::string& gain, double p0,
                       const py::object& r_n, double r_delta_d, double kappa) {
             MimoKalmanOptions o;
             o.rule = parse_rule(rule);
             o.gain = parse_gain(gain);
             o.p0 = p0;
             if (py::isinstance<py::float_>(r_n) || py::isinstance<py::int_>(r_n))
               o.r_n = {r_n.cast<double>()};
             else
               o.r_n = r_n.cast<std::vector<double>>();
             o.r_delta_d = r_delta_d;
             o.kappa = kappa;
             return o;
           }),
           py::kw_only(), py::arg("rule") = "adaptive", py::arg("gain") = "per_output",
           py::arg("p0") = 1e4, py::arg("r_n") = 5e-5, py::arg("r_delta_d") = 1e-6,
           py::arg("kappa") = 0.99)
      .def_property(
          "rule", [](const MimoKalmanOptions& o) { return std::string(rule_name(o.rule)); },
          [](MimoKalmanOptions& o, const std::string& r) { o.rule = parse_rule(r); },
          "'adaptive', 'fixed' or 'kalman'.")
      .def_property(
          "gain", [](const MimoKalmanOptions& o) { return std::string(gain_name(o.gain)); },
          [](MimoKalmanOptions& o, const std::string& g) { o.gain = parse_gain(g); },
          "'per_output' or 'scalar'.")
      .def_readwrite("p0", &MimoKalmanOptions::p0, "p_0 of every output.")
      .def_readwrite("r_n", &MimoKalmanOptions::r_n,
                     "r_n: one value for every output, or one per output (a list).")
      .def_readwrite("r_delta_d", &MimoKalmanOptions::r_delta_d, "r_Delta_d of every output.")
      .def_readwrite("kappa", &MimoKalmanOptions::kappa, "kappa of the fixed rule.")
      .def(
          "r_n_of",
          [](const MimoKalmanOptions& o, int output) {
            require_index_of(output, o.r_n.size(), "output");
            return o.r_n_of(output);
          },
          py::arg("output"), "r_n^i: r_n[0] with one value, r_n[i] otherwise.")
      .def("validate", &MimoKalmanOptions::validate, py::arg("outputs"),
           "Raises ValueError naming the bad parameter (p0, r_n[i], r_delta_d, kappa, the number "
           "of r_n values).")
      .def("__repr__", [](const MimoKalmanOptions& o) {
        std::string rn = "[";
        for (std::size_t i = 0; i < o.r_n.size(); ++i) {  // piece by piece: see repr_vector
          if (i) rn.append(", ");
          rn.append(repr_number(o.r_n[i]));
        }
        return std::string("MimoKalmanOptions(rule='") + rule_name(o.rule) + "', gain='" +
               gain_name(o.gain) + "', p0=" + repr_number(o.p0) + ", r_n=" + rn +
               "], r_delta_d=" + repr_number(o.r_delta_d) + ", kappa=" + repr_number(o.kappa) + ")";
      });

  py::class_<MimoKalmanIlc, LearningAlgorithm, std::shared_ptr<MimoKalmanIlc>>(m, "MimoKalmanIlc",
                                                                               R"doc(
Algorithm 1 on a square group of m axes, on stacked signals (samples = m n), with
K_k = diag(kappa_k^0 I_n, ..., kappa_k^{m-1} I_n) (per_output) or kappa_k I (scalar):
  z_hat_{k+1} = z_hat_k + S^-1 (K_k (y_k - z_hat_k) - G (u_k^applied - u_k))   (5), (13)
  u_{k+1}     = -M z_hat_{k+1}                                                  (12)
  kappa_k^i   = p_k^i / (p_k^i + r_n^i)   (or kappa, fixed rule)
  r_Delta,k^i = |(G Delta_G (u_{k+1} - u_k^applied))_i|^2 / (n-1) + r_Delta_d   (adaptive, step 5(c))
  p_{k+1}^i   = p_k^i r_n^i / (p_k^i + r_n^i) + r_Delta,k^i
With the scalar gain r_Delta,k = |G Delta_G du|^2 / (m (n-1)) + r_Delta_d and state.p holds p_k;
with the per-output gain state.p_outputs holds p_k^i (state.p is 0) and the report's kappa, p and
r_delta are the means over the outputs, kappa_outputs, p_outputs and r_delta_outputs the values
per output. step() has the contract of every LearningAlgorithm (stacked z, applied).)doc")
      .def(py::init([](std::shared_ptr<MimoLqOperator> lq, MimoKalmanOptions o) {
             return std::make_shared<MimoKalmanIlc>(std::move(lq), std::move(o));
           }),
           py::arg("lq"), py::arg("options") = MimoKalmanOptions{})
      .def_property_readonly("channels", &MimoKalmanIlc::channels, "m, the axes of the group.")
      .def_property_readonly("options", &MimoKalmanIlc::options, "The MimoKalmanOptions (a copy).");

  m.def("norm_optimal_weights", &norm_optimal_weights, py::arg("options"),
        "The group LQ weights of a norm-optimal design: zeta = error_weight / (input_weight + "
        "change_weight), H = the weight filter on every input (none: W_u = I), delta_g = 0.");
  m.def(
      "make_norm_optimal",
      [](const TransferMatrix& G, const NormOptimalOptions& options, Eigen::Index n,
         const std::string& backend) {
        const Backend b = parse_backend(backend);
        py::gil_scoped_release release;
        return std::make_shared<NormOptimalIlc>(make_norm_optimal(G, options, n, b));
      },
      py::arg("G"), py::arg("options"), py::arg("n"), py::arg("backend") = "auto", R"doc(
Norm-optimal ILC on a square group, on stacked signals with the lifted block G:
  u_{k+1} = (W G^T G + (rho+lambda) W_u)^-1 [(lambda W_u + W G^T G) u_k + W G^T e_k],
one S solve of the group LQ design (12), (13) per step (make_mimo_lq's backend; 'auto' is the O(n)
structured one). Without the GIL. Raises ValueError for invalid options, a G that is not square or
n < 2.)doc");

  // ---- the group as a front end drives it
  // ---------------------------------------------------------
  py::class_<PyGroupState>(m, "GroupState", R"doc(
Everything a group carries from one trial to the next: the algorithm's (stacked) learning state,
the input sent in trial k (output, stacked, after each axis's limits) and one watchdog memory per
axis. Compares with == (exact) and pickles exactly. Its members read as copies.)doc")
      .def(py::init([](const PyState& learning, const DoubleArray& output,
                       const std::vector<WatchdogState>& watchdog) {
             PyGroupState s;
             s.s.learning = learning.get();
             s.s.output = to_vector(output, "output");
             s.s.watchdog = watchdog;
             return s;
           }),
           py::kw_only(), py::arg("learning"), py::arg("output"), py::arg("watchdog"))
      .def_property_readonly(
          "learning", [](PyGroupState& s) { return PyState(s.get().learning); },
          "The LearningState before trial k, stacked (a copy).")
      .def_property_readonly(
          "output", [](PyGroupState& s) { return to_numpy(Vector(s.get().output)); },
          "u_k as sent in trial k, stacked, after the limits (a copy).")
      .def_property_readonly(
          "watchdog", [](PyGroupState& s) { return watchdogs_to_python(s.get().watchdog); },
          "One WatchdogState per axis (copies).")
      .def(
          "__eq__", [](PyGroupState& a, PyGroupState& b) { return a.get() == b.get(); },
          py::is_operator())
      .def(
          "copy",
          [](PyGroupState& s) {
            PyGroupState c;
            c.s = s.get();
            return c;
          },
          "An independent copy.")
      .def("__copy__",
           [](PyGroupState& s) {
             PyGroupState c;
             c.s = s.get();
             return c;
           })
      .def(
          "__deepcopy__",
          [](PyGroupState& s, py::dict) {
            PyGroupState c;
            c.s = s.get();
            return c;
          },
          py::arg("memo"))
      .def("__repr__",
           [](PyGroupState& st) {
             const GroupState& s = st.get();
             return "GroupState(iteration=" + std::to_string(s.learning.iteration) +
                    ", axes=" + std::to_string(s.watchdog.size()) +
                    ", len(output)=" + std::to_string(s.output.size()) + ")";
           })
      // (1, the learning state's flatten() fields, output, [(growth, last_norm_2)]): exact.
      .def(py::pickle(
          [](PyGroupState& st) {
            const GroupState& s = st.get();
            py::list w;
            for (const auto& x : s.watchdog)
              w.append(py::make_tuple(x.growth, x.last_norm_2
                                                    ? py::object(py::float_(*x.last_norm_2))
                                                    : py::object(py::none())));
            return py::make_tuple(
                1, fields_to_python(flatten(s.learning)),
                std::vector<double>(s.output.data(), s.output.data() + s.output.size()), w);
          },
          [](const py::tuple& t) {
            if (t.size() != 4 || t[0].cast<int>() != 1)
              throw py::value_error(
                  "GroupState pickle: unknown format, expected (1, fields, output, watchdog)");
            PyGroupState s;
            s.s.learning = restore_learning_state(fields_from_python(t[1].cast<py::list>()));
            const auto out = t[2].cast<std::vector<double>>();
            s.s.output =
                Eigen::Map<const Vector>(out.data(), static_cast<Eigen::Index>(out.size()));
            for (const auto& item : t[3].cast<py::list>()) {
              const auto w = item.cast<py::tuple>();
              s.s.watchdog.push_back(
                  WatchdogState{w[0].cast<int>(), w[1].cast<std::optional<double>>()});
            }
            return s;
          }));

  py::class_<GroupUpdate>(m, "GroupUpdate", "What one GroupLearner.update did.")
      .def_readonly("report", &GroupUpdate::report,
                    "The algorithm's TrialReport (norms of the stacked z_k = y_k - r).")
      .def_readonly("axes", &GroupUpdate::axes,
                    "One TrialReport per axis j: kappa, p, r_delta of output j (the group's with "
                    "a scalar gain), the norms of z_k's channel j; its *_outputs are None.")
      .def_property_readonly(
          "output", [](const GroupUpdate& u) { return to_numpy(Vector(u.output)); },
          "u_{k+1} as sent, stacked: the algorithm's u_{k+1} after each axis's limits (a copy).")
      .def_readonly("clip", &GroupUpdate::clip, "What the limits changed, one ClipReport per axis.")
      .def_readonly("watchdog", &GroupUpdate::watchdog,
                    "One WatchdogVerdict per axis, on |z_k|_2 of its channel.")
      .def_readonly("applied_differs", &GroupUpdate::applied_differs,
                    "The applied input differed (bitwise) from u_k computed.")
      .def_readonly("committed", &GroupUpdate::committed,
                    "The state moved to trial k+1 (False only when a watchdog refused).");

  py::class_<GroupLearner, std::shared_ptr<GroupLearner>>(m, "GroupLearner", R"doc(
A square group of m axes as a front end drives it: AxisLearner's steps on the stacked signals
(z_k = y_k - r, the applied input, the algorithm's step (5), (12), (13) or the group's family),
with the input limits of axis j bounding channel j of u_{k+1} and the watchdog of axis j judging
|z_k|_2 of channel j. When any axis's watchdog refuses, the whole group refuses and the state is
left unchanged. The algorithm is any LearningAlgorithm of m n samples on the group's operators
(MimoKalmanIlc, make_norm_optimal, GradientIlc on make_model_operator(TransferMatrix, n)).
limits and watchdog are None (no limits, the default watchdog) or one entry per axis.
Raises ValueError for a reference that is not m n finite samples, or lists of another length.)doc")
      .def(py::init([](std::shared_ptr<LearningAlgorithm> alg, int axes,
                       std::optional<AnyArray> reference,
                       std::optional<std::vector<InputLimits>> limits,
                       std::optional<std::vector<WatchdogOptions>> watchdog) {
             GroupLearner::Options o;
             if (reference) {
               const Eigen::Index n = alg && axes > 0 ? alg->samples() / axes : -1;
               o.reference = to_stacked(*reference, axes, n, "reference");
             }
             if (limits) o.limits = *limits;
             if (watchdog) o.watchdog = *watchdog;
             return std::make_shared<GroupLearner>(std::move(alg), axes, std::move(o));
           }),
           py::arg("algorithm"), py::arg("axes"), py::kw_only(), py::arg("reference") = py::none(),
           py::arg("limits") = py::none(), py::arg("watchdog") = py::none())
      .def_property_readonly("axes", &GroupLearner::axes, "m.")
      .def_property_readonly("trial_samples", &GroupLearner::trial_samples,
                             "n, the samples of one axis's trial.")
      .def_property_readonly("samples", &GroupLearner::samples, "m n.")
      .def_property_readonly(
          "algorithm", [](const GroupLearner& l) { return unconst(l.algorithm_ptr()); },
          "The group's LearningAlgorithm.")
      .def_property_readonly(
          "reference",
          [](const GroupLearner& l) -> py::object {
            return l.options().reference ? py::object(to_numpy(Vector(*l.options().reference)))
                                         : py::object(py::none());
          },
          "r, stacked, or None (z = y).")
      .def_property_readonly(
          "limits", [](const GroupLearner& l) { return l.options().limits; },
          "The InputLimits of each axis (empty: none; copies).")
      .def_property_readonly(
          "watchdog", [](const GroupLearner& l) { return l.options().watchdog; },
          "The WatchdogOptions of each axis (empty: the defaults; copies).")
      .def(
          "initial_state",
          [](const GroupLearner& l) {
            PyGroupState s;
            s.s = l.initial_state();
            return s;
          },
          "k = 0: the algorithm's initial state, output = u_0 with each channel bounded by its "
          "axis's u_max, fresh watchdogs.")
      .def(
          "validate", [](const GroupLearner& l, PyGroupState& s) { l.validate(s.get()); },
          py::arg("state"), "Raises ValueError unless the (restored) state fits this group.")
      .def(
          "update",
          [](const GroupLearner& l, PyGroupState& st, const AnyArray& y,
             const std::optional<AnyArray>& applied) {
            const Vector yv = to_stacked(y, l.axes(), l.trial_samples(), "measured signal");
            std::optional<Vector> av;
            if (applied) av = to_stacked(*applied, l.axes(), l.trial_samples(), "applied input");
            GroupState& s = st.get();
            st.busy = true;
            GroupUpdate u;
            try {
              py::gil_scoped_release release;
              st.measured = yv;
              if (av) st.applied = *av;
              u = l.update(s, st.measured, av ? &st.applied : nullptr, st.workspace);
            } catch (...) {
              st.busy = false;
              throw;
            }
            st.busy = false;
            return u;
          },
          py::arg("state"), py::arg("y_measured"), py::arg("applied") = py::none(), R"doc(
Learns from trial k; y_measured and applied are stacked (m n) or (n, m) arrays; applied None
means state.output. Returns the GroupUpdate. Runs without the GIL. Raises ValueError with the
library's message and leaves the state unchanged.)doc")
      .def(
          "split",
          [](const GroupLearner& l, PyGroupState& s) {
            std::vector<PyAxisState> out;
            for (auto& a : l.split(s.get())) {
              PyAxisState p;
              p.s = std::move(a);
              out.push_back(std::move(p));
            }
            py::list list;
            for (auto& a : out) list.append(py::cast(std::move(a)));
            return list;
          },
          py::arg("state"), R"doc(
The per-axis view, one AxisState per axis: the group's iteration; u, z_hat, nominal_u, nominal_z
and output sliced to channel j; p = p_outputs[j] (per-output gain) or the group's p; watchdog[j].
Raises ValueError for an invalid state or one with a full covariance P.)doc")
      .def(
          "join",
          [](const GroupLearner& l, const py::list& axes) {
            std::vector<AxisState> v;
            for (const auto& a : axes) v.push_back(a.cast<PyAxisState&>().get());
            PyGroupState s;
            s.s = l.join(v);
            return s;
          },
          py::arg("axes"),
          "The inverse of split: join(split(s)) == s. Raises ValueError when there are not m "
          "states, their iterations or sizes differ, or their p differ under one scalar gain.");

  // ---- identification and excitation ------------------------------------------------------------
  py::class_<MimoArxOrders>(m, "MimoArxOrders", R"doc(
The orders of a MIMO ARX model with a diagonal A (System Identification Toolbox's `arx` with
na = diag(na_i)), per output i:
  A_i(q^-1) y_i(t) = sum_j B_ij(q^-1) u_j(t - nk_ij) + e_i(t)
(the paper's (19) per pair is na = nb = nk = 1). na: an int (every output) or one per output;
nb and nk: an int (every pair) or p rows of m entries. nb_ij = 0 leaves input j out of output i.)doc")
      .def(py::init([](const py::object& na, const py::object& nb, const py::object& nk) {
             MimoArxOrders o;
             auto matrix = [](const py::object& x) {
               if (py::isinstance<py::int_>(x))
                 return std::vector<std::vector<int>>{{x.cast<int>()}};
               return x.cast<std::vector<std::vector<int>>>();
             };
             if (py::isinstance<py::int_>(na))
               o.na = {na.cast<int>()};
             else
               o.na = na.cast<std::vector<int>>();
             o.nb = matrix(nb);
             o.nk = matrix(nk);
             return o;
           }),
           py::kw_only(), py::arg("na") = 1, py::arg("nb") = 1, py::arg("nk") = 1)
      .def_static("uniform", &MimoArxOrders::uniform, py::arg("orders"),
                  "The same SISO ArxOrders for every output and every pair.")
      .def_readwrite("na", &MimoArxOrders::na, "One entry, or one per output.")
      .def_readwrite("nb", &MimoArxOrders::nb, "[[nb]] or p rows of m entries.")
      .def_readwrite("nk", &MimoArxOrders::nk, "[[nk]] or p rows of m entries.")
      .def(
          "na_of",
          [](const MimoArxOrders& o, int i) {
            require_index_of(i, o.na.size(), "output");
            return o.na_of(i);
          },
          py::arg("output"), "na_i.")
      .def(
          "nb_of",
          [](const MimoArxOrders& o, int i, int j) {
            require_table_index(o.nb, i, j);
            return o.nb_of(i, j);
          },
          py::arg("output"), py::arg("input"), "nb_ij.")
      .def(
          "nk_of",
          [](const MimoArxOrders& o, int i, int j) {
            require_table_index(o.nk, i, j);
            return o.nk_of(i, j);
          },
          py::arg("output"), py::arg("input"), "nk_ij.")
      .def("validate", &MimoArxOrders::validate, py::arg("outputs"), py::arg("inputs"),
           "Raises ValueError naming the order and its place.");

  py::class_<MimoArxResult>(m, "MimoArxResult",
                            "An identified MIMO ARX model and how well each output fits its data.")
      .def_readonly("model", &MimoArxResult::model,
                    "G_ij = B_ij / A_i: num = [0 (nk_ij times), b_ij], den = [1, a_i] (G_ij = 0 "
                    "for nb_ij = 0).")
      .def_readonly("theta", &MimoArxResult::theta,
                    "Per output i: [a_i1..a_i,na_i, b_i0.., b_i1.., ...], the least-squares "
                    "solution of its regression (copies).")
      .def_readonly("fit_percent", &MimoArxResult::fit_percent,
                    "Per output: the NRMSE fit of the simulated output from rest.")
      .def_readonly("prediction_fit_percent", &MimoArxResult::prediction_fit_percent,
                    "Per output: the same fit of the one-step prediction.")
      .def_readonly("residual_variance", &MimoArxResult::residual_variance,
                    "Per output: |e_i|^2 / (N_eq,i - np_i).")
      .def_readonly("residual_covariance", &MimoArxResult::residual_covariance,
                    "p x p: sum_t e(t) e(t)^T / N_c over the samples every output's regression "
                    "uses.")
      .def_readonly("equations", &MimoArxResult::equations,
                    "Per output: N_eq,i = N - max(na_i, max_j (nk_ij + nb_ij - 1)).");

  m.def(
      "identify_mimo_arx",
      [](const AnyArray& u, const AnyArray& y, const MimoArxOrders& orders) {
        const Matrix um = to_record(u, "input u"), ym = to_record(y, "output y");
        py::gil_scoped_release release;
        return identify_mimo_arx(um, ym, orders);
      },
      py::arg("u"), py::arg("y"), py::arg("orders") = MimoArxOrders{}, R"doc(
MIMO ARX by linear least squares, one regression per output (identify_arx per output, on all
inputs): y_i(t) = phi_i(t)^T theta_i + e_i(t),
  phi_i(t) = [-y_i(t-1)..-y_i(t-na_i), u_0(t-nk_i0)..u_0(t-nk_i0-nb_i0+1), ..., u_{m-1}(..)],
over t = start_i..N-1, by column-pivoting QR. u is (N, m), y is (N, p) (1-D for one channel), from
the same trial (excitation_group gives u). Without the GIL. Raises ValueError for invalid orders,
records of different lengths, non-finite samples, too few equations or an input that does not
excite an output.)doc");

  m.def(
      "excitation_group",
      [](const ExcitationOptions& o, int channels) { return excitation_group(o, channels); },
      py::arg("options"), py::arg("channels"), R"doc(
The excitation of a group of m axes at once, an (n, m) array (column j: input j) whose channels
are uncorrelated by construction: multisine on interleaved DFT bins (r_ab(tau) = 0 at every lag),
prbs as one m-sequence shifted per channel (|r_ab| = 1/L over a period), steps with levels made
orthogonal (r_ab(0) = 0). Raises ValueError for invalid options or too few bins, clocks or
segments for m channels.)doc");
  m.def("excitation_group_period", &excitation_group_period, py::arg("options"),
        py::arg("channels"),
        "P, the samples over which excitation_group's bound holds: L h for prbs, n otherwise.");

  // ---- the group's trial-to-trial map
  // ------------------------------------------------------------
  py::class_<MimoKalmanMap>(m, "MimoKalmanMap", R"doc(
The group Kalman family (MimoKalmanIlc: (12), (13) on the block matrices) on a true plant P:
  z_hat_{k+1} = T(K) z_hat_k + S^-1 K d,  T(K) = I - S^-1 K (I + P M),  M = W_u^-1 G^T W_z,
S = I + G M; K = kappa I (per_output False) or blockdiag(kappa_i I_n) (per_output True), each
kappa in [kappa_min, kappa_max]; with P = G and a scalar kappa, T = (1 - kappa) I. weights gives
zeta and H (delta_g does not enter the map).)doc")
      .def(py::init([](TransferMatrix G, std::optional<MimoLqWeights> weights, double kappa_min,
                       double kappa_max, bool per_output) {
             return MimoKalmanMap{std::move(G), weights ? *weights : MimoLqWeights{}, kappa_min,
                                  kappa_max, per_output};
           }),
           py::arg("G"), py::kw_only(), py::arg("weights") = py::none(), py::arg("kappa_min") = 0.0,
           py::arg("kappa_max") = 1.0, py::arg("per_output") = false)
      .def_readwrite("G", &MimoKalmanMap::G, "The design's model.")
      .def_readwrite("weights", &MimoKalmanMap::weights, "zeta and H of the design.")
      .def_readwrite("kappa_min", &MimoKalmanMap::kappa_min, "The smallest kappa.")
      .def_readwrite("kappa_max", &MimoKalmanMap::kappa_max, "The largest kappa.")
      .def_readwrite("per_output", &MimoKalmanMap::per_output,
                     "One kappa per output (the 2^m corners of the box are analysed).");

  py::class_<MimoNormOptimalMap>(m, "MimoNormOptimalMap", R"doc(
Group norm-optimal ILC on a true plant P (c = rho + lambda, r = rho / c, zeta = W / c, the group
LQ operators of (12), (13)): T = (1 - r) I - M S^-1 (P - r G); the error map (rho = 0):
E = I - P M S^-1. H: the filters of W_u^-1 (None, one, or one per input).)doc")
      .def(py::init([](TransferMatrix G, double error_weight, double input_weight,
                       double change_weight, const py::object& H) {
             return MimoNormOptimalMap{std::move(G), error_weight, input_weight, change_weight,
                                       to_filters(H, "H")};
           }),
           py::arg("G"), py::kw_only(), py::arg("error_weight") = 1.0,
           py::arg("input_weight") = 0.0, py::arg("change_weight") = 1.0, py::arg("H") = py::none())
      .def_readwrite("G", &MimoNormOptimalMap::G, "The design's model.")
      .def_readwrite("error_weight", &MimoNormOptimalMap::error_weight, "W.")
      .def_readwrite("input_weight", &MimoNormOptimalMap::input_weight, "rho.")
      .def_readwrite("change_weight", &MimoNormOptimalMap::change_weight, "lambda.")
      .def_property(
          "H", [](const MimoNormOptimalMap& x) { return x.H; },
          [](MimoNormOptimalMap& x, const py::object& H) { x.H = to_filters(H, "H"); },
          "The weight filters (a list; a copy).");

  py::class_<MimoGradientMap>(m, "MimoGradientMap", R"doc(
Group gradient ILC with a fixed step on a true plant P: T = Q (I - beta G^T P),
Q = blockdiag(H_q,j H_q,j^T); the error map (no Q): E = I - beta P G^T. Hq: None, one filter or
one per axis.)doc")
      .def(py::init([](TransferMatrix G, double beta, const py::object& Hq) {
             return MimoGradientMap{std::move(G), beta, to_filters(Hq, "Hq")};
           }),
           py::arg("G"), py::kw_only(), py::arg("beta") = 1.0, py::arg("Hq") = py::none())
      .def_readwrite("G", &MimoGradientMap::G, "The design's model.")
      .def_readwrite("beta", &MimoGradientMap::beta, "The step.")
      .def_property(
          "Hq", [](const MimoGradientMap& x) { return x.Hq; },
          [](MimoGradientMap& x, const py::object& Hq) { x.Hq = to_filters(Hq, "Hq"); },
          "The Q filters (a list; a copy).");

  py::class_<MimoMapReport, MapReport>(m, "MimoMapReport", R"doc(
A MapReport of a group's map (rho and norm of the block operator: lifted, or sup over w of the
eigenvalues and singular values of T(e^{iw})) with the per-output gains at which they were found
(Kalman family; kappa_rho and kappa_norm hold their largest entry).)doc")
      .def_readonly("kappa_rho_per_output", &MimoMapReport::kappa_rho_per_output,
                    "The K (m entries) of rho (Kalman family; empty otherwise).")
      .def_readonly("kappa_norm_per_output", &MimoMapReport::kappa_norm_per_output,
                    "The K (m entries) of norm (Kalman family; empty otherwise).")
      .def_readonly("omega_rho", &MimoMapReport::omega_rho,
                    "Frequency method: the w (rad/sample) of the supremum of rho.")
      .def("__repr__", [](const MimoMapReport& r) {
        return std::string("MimoMapReport(method='") + to_string(r.method) + "', map='" +
               to_string(r.map) + "', rho=" + repr_number(r.rho) + ", norm=" + repr_number(r.norm) +
               ", converges=" + (r.converges() ? "True" : "False") +
               ", monotonic=" + (r.monotonic() ? "True" : "False") + ")";
      });

  m.def(
      "lifted_mimo_trial_map",
      [](const py::object& map, const TransferMatrix& P, Eigen::Index n, const py::object& kappa) {
        const MimoTrialMap mm = to_mimo_map(map);
        const Vector k = to_kappa(kappa);
        py::gil_scoped_release release;
        return lifted_mimo_trial_map(mm, P, n, k);
      },
      py::arg("map"), py::arg("P"), py::arg("n"), py::arg("kappa") = 1.0, R"doc(
The (m n) x (m n) lifted input map T of the group at the gains kappa (Kalman family: a number for
K = kappa I, or m values for K = blockdiag(kappa_i I); ignored by the other maps), built from the
formulas in dense block matrices. Without the GIL. Raises ValueError when G or P is not square or
they differ in size, n < 2, or a weight or gain is invalid.)doc");
  m.def(
      "mimo_trial_map_response",
      [](const py::object& map, const TransferMatrix& P, double omega, const py::object& kappa) {
        return mimo_trial_map_response(to_mimo_map(map), P, omega, to_kappa(kappa));
      },
      py::arg("map"), py::arg("P"), py::arg("omega"), py::arg("kappa") = 1.0,
      "T(e^{i omega}), m x m complex, at the gains kappa (as lifted_mimo_trial_map).");
  m.def(
      "lifted_mimo_error_map",
      [](const py::object& map, const TransferMatrix& P, Eigen::Index n) {
        const MimoTrialMap mm = to_mimo_map(map);
        py::gil_scoped_release release;
        return lifted_mimo_error_map(mm, P, n);
      },
      py::arg("map"), py::arg("P"), py::arg("n"),
      "The error map E = I + P B of the laws u_{k+1} = u_k + B z_k (norm-optimal without input "
      "weight, gradient without Q), on the samples t >= d_i of each output i (d_i = min_j "
      "delay(P_ij)), stacked by output. Raises ValueError for a law without an error map.");
  m.def(
      "analyse_mimo_lifted",
      [](const py::object& map, const TransferMatrix& P, Eigen::Index n) {
        const MimoTrialMap mm = to_mimo_map(map);
        py::gil_scoped_release release;
        return analyse_mimo_lifted(mm, P, n);
      },
      py::arg("map"), py::arg("P"), py::arg("n"),
      "The lifted analysis of the group: rho and norm of T (and E) over the corners of the "
      "gains, O(corners (m n)^3), without the GIL.");
  m.def(
      "analyse_mimo_frequency",
      [](const py::object& map, const TransferMatrix& P, int points) {
        const MimoTrialMap mm = to_mimo_map(map);
        py::gil_scoped_release release;
        return analyse_mimo_frequency(mm, P, points);
      },
      py::arg("map"), py::arg("P"), py::arg("points") = 4096,
      "The frequency analysis: rho(w) = max|eig T(e^{iw})|, norm(w) = sigma_max on `points` "
      "frequencies in [0, pi], the largest maxima refined; without the GIL. Raises ValueError "
      "for points < 16.");
  m.def(
      "analyse_mimo_trial_map",
      [](const py::object& map, const TransferMatrix& P, Eigen::Index n,
         const std::optional<std::string>& method) {
        const MimoTrialMap mm = to_mimo_map(map);
        const std::optional<MapMethod> mt = parse_method(method);
        py::gil_scoped_release release;
        return analyse_mimo_trial_map(mm, P, n, mt);
      },
      py::arg("map"), py::arg("P"), py::arg("n"), py::arg("method") = py::none(),
      "What `ilc check` runs for a group: method None or 'auto' (lifted when m n <= "
      "kLiftedMaxSamples, frequency otherwise), 'lifted' or 'frequency'. Without the GIL.");
}

}  // namespace ilc::python
