#include "ilc/mimo_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "frequency_search.hpp"
#include "spectrum.hpp"

namespace ilc {
namespace {

using detail::largest_singular_value;
using detail::spectral_radius;

using Complex = std::complex<double>;
using ComplexMatrix = Eigen::MatrixXcd;

const TransferMatrix& model_of(const MimoTrialMap& map) {
  return std::visit([](const auto& m) -> const TransferMatrix& { return m.G; }, map);
}

int channels_of(const MimoTrialMap& map) { return model_of(map).inputs(); }

void require_filters(const std::vector<TransferFunction>& H, int m, const char* name) {
  if (H.size() > 1 && H.size() != static_cast<std::size_t>(m)) {
    throw InvalidArgument(std::string(name) + " has " + std::to_string(H.size()) +
                          " filters, expected 0, 1 or " + std::to_string(m) + " (one per input)");
  }
}

const TransferFunction* filter_of(const std::vector<TransferFunction>& H, int j) {
  if (H.empty()) return nullptr;
  return H.size() == 1 ? &H.front() : &H[static_cast<std::size_t>(j)];
}

void require_kappa(double kappa, const std::string& what) {
  require(std::isfinite(kappa) && kappa >= 0.0 && kappa <= 1.0, what, kappa, "in [0, 1]");
}

/// Checks the map and the plant; returns m.
int validate(const MimoTrialMap& map, const TransferMatrix& P) {
  const TransferMatrix& G = model_of(map);
  if (!G.square()) {
    throw InvalidArgument("model is " + std::to_string(G.outputs()) + " x " +
                          std::to_string(G.inputs()) +
                          ", expected a square transfer matrix (one output per input)");
  }
  if (P.outputs() != G.outputs() || P.inputs() != G.inputs()) {
    throw InvalidArgument("plant P is " + std::to_string(P.outputs()) + " x " +
                          std::to_string(P.inputs()) + ", expected " + std::to_string(G.outputs()) +
                          " x " + std::to_string(G.inputs()) + " (as the model)");
  }
  const int m = G.inputs();
  if (const auto* k = std::get_if<MimoKalmanMap>(&map)) {
    k->weights.validate(m);
    require_kappa(k->kappa_min, "kappa_min");
    require_kappa(k->kappa_max, "kappa_max");
    require(k->kappa_min <= k->kappa_max, "kappa_min", k->kappa_min,
            "at most kappa_max " + format_value(k->kappa_max));
  } else if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) {
    NormOptimalOptions{o->error_weight, o->input_weight, o->change_weight, std::nullopt}.validate();
    require_filters(o->H, m, "H");
  } else {
    const auto& g = std::get<MimoGradientMap>(map);
    require_positive(g.beta, "step");
    require_filters(g.Hq, m, "q_filter");
  }
  return m;
}

/// K's diagonal per output (m entries) from 1 or m gains.
Vector gains(const Vector& kappa, int m) {
  if (kappa.size() != 1 && kappa.size() != m) {
    throw InvalidArgument("kappa has " + std::to_string(kappa.size()) + " entries, expected 1 or " +
                          std::to_string(m) + " (one per output)");
  }
  for (Eigen::Index i = 0; i < kappa.size(); ++i) require_kappa(kappa[i], "kappa");
  return kappa.size() == 1 ? Vector::Constant(m, kappa[0]) : kappa;
}

void require_samples(Eigen::Index n) {
  if (n < 2) throw InvalidArgument("trial map: samples " + std::to_string(n) + " must be >= 2");
}

/// blockdiag(H_j H_j^T), the lifted zero-phase weights (identity blocks without a filter).
Matrix zero_phase_blocks(const std::vector<TransferFunction>& H, int m, Eigen::Index n) {
  Matrix W = Matrix::Identity(m * n, m * n);
  for (int j = 0; j < m; ++j)
    if (const TransferFunction* h = filter_of(H, j)) {
      const Matrix L = h->lifted(n);
      W.block(j * n, j * n, n, n) = L * L.transpose();
    }
  return W;
}

/// diag(|H_j(e^{iw})|^2).
Vector zero_phase_gains(const std::vector<TransferFunction>& H, int m, double omega) {
  Vector d = Vector::Ones(m);
  for (int j = 0; j < m; ++j)
    if (const TransferFunction* h = filter_of(H, j))
      d[j] = std::norm(frequency_response(*h, omega));
  return d;
}

const std::vector<TransferFunction>& lq_filters(const MimoKalmanMap& k) { return k.weights.H; }

/// The parts of the Kalman family's map that do not depend on K: S and A = I + P M, so that
/// T(K) = I - S^-1 K A. (Lifted.)
struct KalmanParts {
  Eigen::PartialPivLU<Matrix> S;
  Matrix A;
};

KalmanParts kalman_parts(const MimoKalmanMap& k, const TransferMatrix& P, Eigen::Index n) {
  const int m = k.G.inputs();
  const Matrix G = k.G.lifted(n);
  const Matrix M = k.weights.zeta * zero_phase_blocks(lq_filters(k), m, n) * G.transpose();
  Matrix S = G * M;
  S.diagonal().array() += 1.0;
  Matrix A = P.lifted(n) * M;
  A.diagonal().array() += 1.0;
  return {Eigen::PartialPivLU<Matrix>(S), std::move(A)};
}

Matrix kalman_map(const KalmanParts& parts, const Vector& K, Eigen::Index n) {
  Matrix KA = parts.A;
  for (Eigen::Index i = 0; i < K.size(); ++i) KA.middleRows(i * n, n) *= K[i];
  Matrix T = -parts.S.solve(KA);
  T.diagonal().array() += 1.0;
  return T;
}

/// B of u_{k+1} = u_k + B z_k (norm-optimal without input weight, gradient without Q).
bool has_error_map(const MimoTrialMap& map) {
  if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) return o->input_weight == 0.0;
  if (const auto* g = std::get_if<MimoGradientMap>(&map)) return g->Hq.empty();
  return false;
}

/// M and S of the norm-optimal map (lifted): M = zeta W_u^-1 G^T, S = I + G M.
struct NormOptimalParts {
  double r = 0.0;
  Matrix G, M;
  Eigen::PartialPivLU<Matrix> S;
};

NormOptimalParts norm_optimal_parts(const MimoNormOptimalMap& o, Eigen::Index n) {
  const int m = o.G.inputs();
  const double c = o.input_weight + o.change_weight;
  NormOptimalParts parts;
  parts.r = o.input_weight / c;
  parts.G = o.G.lifted(n);
  parts.M = (o.error_weight / c) * zero_phase_blocks(o.H, m, n) * parts.G.transpose();
  Matrix S = parts.G * parts.M;
  S.diagonal().array() += 1.0;
  parts.S.compute(S);
  return parts;
}

/// The lifted input map of a family (not Kalman).
Matrix family_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n) {
  const Matrix Pl = P.lifted(n);
  if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) {
    const NormOptimalParts parts = norm_optimal_parts(*o, n);
    Matrix T = -parts.M * parts.S.solve(Pl - parts.r * parts.G);
    T.diagonal().array() += 1.0 - parts.r;
    return T;
  }
  const auto& g = std::get<MimoGradientMap>(map);
  const int m = g.G.inputs();
  Matrix I_bGP = -g.beta * g.G.lifted(n).transpose() * Pl;
  I_bGP.diagonal().array() += 1.0;
  if (g.Hq.empty()) return I_bGP;
  return zero_phase_blocks(g.Hq, m, n) * I_bGP;
}

/// d_i = min_j delay(P_ij), -1 when output i is reached by no input.
std::vector<int> reach(const TransferMatrix& P) {
  std::vector<int> d(static_cast<std::size_t>(P.outputs()), -1);
  for (int i = 0; i < P.outputs(); ++i)
    for (int j = 0; j < P.inputs(); ++j) {
      const int dij = summarize_model(P(i, j)).delay;
      if (dij >= 0 && (d[i] < 0 || dij < d[i])) d[i] = dij;
    }
  return d;
}

/// The indices t >= d_i of each output i (stacked) that the input reaches within n samples.
std::vector<Eigen::Index> reached_samples(const TransferMatrix& P, Eigen::Index n) {
  std::vector<Eigen::Index> idx;
  const std::vector<int> d = reach(P);
  for (int i = 0; i < P.outputs(); ++i)
    if (d[i] >= 0)
      for (Eigen::Index t = d[i]; t < n; ++t) idx.push_back(i * n + t);
  return idx;
}

Matrix full_error_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n) {
  const Matrix Pl = P.lifted(n);
  Matrix E;
  if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) {
    const NormOptimalParts parts = norm_optimal_parts(*o, n);
    // E = I - P M S^-1 = I - ((S^-T) (P M)^T)^T.
    const Matrix PM = Pl * parts.M;
    const Matrix S = parts.S.reconstructedMatrix();
    E = -Eigen::PartialPivLU<Matrix>(S.transpose()).solve(PM.transpose()).transpose();
  } else {
    const auto& g = std::get<MimoGradientMap>(map);
    E = -g.beta * Pl * g.G.lifted(n).transpose();
  }
  E.diagonal().array() += 1.0;
  return E;
}

/// The gains at which the Kalman family is analysed: the ends (scalar) or the 2^m corners.
std::vector<Vector> kalman_corners(const MimoKalmanMap& k, int m) {
  if (!k.per_output) {
    std::vector<Vector> c{Vector::Constant(m, k.kappa_min)};
    if (k.kappa_max != k.kappa_min) c.push_back(Vector::Constant(m, k.kappa_max));
    return c;
  }
  if (m > 12) {
    throw InvalidArgument("per-output kappa: " + std::to_string(m) +
                          " outputs give too many corners, expected at most 12 outputs");
  }
  std::vector<Vector> c;
  for (unsigned mask = 0; mask < (1u << m); ++mask) {
    Vector K(m);
    for (int i = 0; i < m; ++i) K[i] = (mask >> i) & 1u ? k.kappa_max : k.kappa_min;
    c.push_back(K);
  }
  return c;
}

ComplexMatrix identity(int m) { return ComplexMatrix::Identity(m, m); }

/// The frequency response of the error map E(e^{iw}) = I + P(w) B(w).
ComplexMatrix error_map_response(const MimoTrialMap& map, const TransferMatrix& P, double w) {
  const int m = channels_of(map);
  const ComplexMatrix Pw = P.frequency_response(w);
  if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) {
    const ComplexMatrix Gw = o->G.frequency_response(w);
    const double zeta = o->error_weight / (o->input_weight + o->change_weight);
    const ComplexMatrix Mw =
        zeta * zero_phase_gains(o->H, m, w).cast<Complex>().asDiagonal() * Gw.adjoint();
    const ComplexMatrix Sw = identity(m) + Gw * Mw;
    // P M S^-1 = (S^-H (P M)^H)^H.
    return identity(m) - Sw.adjoint().partialPivLu().solve((Pw * Mw).adjoint()).adjoint();
  }
  const auto& g = std::get<MimoGradientMap>(map);
  return identity(m) - g.beta * Pw * g.G.frequency_response(w).adjoint();
}

void set_gains(MimoMapReport& r, const Vector& rho_at, const Vector& norm_at) {
  r.kappa_rho_per_output = rho_at;
  r.kappa_norm_per_output = norm_at;
  r.kappa_rho = rho_at.maxCoeff();
  r.kappa_norm = norm_at.maxCoeff();
}

}  // namespace

Matrix lifted_mimo_trial_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n,
                             const Vector& kappa) {
  const int m = validate(map, P);
  require_samples(n);
  const Vector K = gains(kappa, m);
  if (const auto* k = std::get_if<MimoKalmanMap>(&map))
    return kalman_map(kalman_parts(*k, P, n), K, n);
  return family_map(map, P, n);
}

Eigen::MatrixXcd mimo_trial_map_response(const MimoTrialMap& map, const TransferMatrix& P,
                                         double omega, const Vector& kappa) {
  const int m = validate(map, P);
  const Vector K = gains(kappa, m);
  const ComplexMatrix Pw = P.frequency_response(omega);
  const ComplexMatrix I = identity(m);
  if (const auto* k = std::get_if<MimoKalmanMap>(&map)) {
    const ComplexMatrix Gw = k->G.frequency_response(omega);
    const ComplexMatrix Mw =
        k->weights.zeta * zero_phase_gains(lq_filters(*k), m, omega).cast<Complex>().asDiagonal() *
        Gw.adjoint();
    const ComplexMatrix Sw = I + Gw * Mw;
    const ComplexMatrix KA = K.cast<Complex>().asDiagonal() * (I + Pw * Mw);
    return I - Sw.partialPivLu().solve(KA);
  }
  if (const auto* o = std::get_if<MimoNormOptimalMap>(&map)) {
    const ComplexMatrix Gw = o->G.frequency_response(omega);
    const double c = o->input_weight + o->change_weight, r = o->input_weight / c;
    const ComplexMatrix Mw = (o->error_weight / c) *
                             zero_phase_gains(o->H, m, omega).cast<Complex>().asDiagonal() *
                             Gw.adjoint();
    const ComplexMatrix Sw = I + Gw * Mw;
    return (1.0 - r) * I - Mw * Sw.partialPivLu().solve(Pw - r * Gw);
  }
  const auto& g = std::get<MimoGradientMap>(map);
  const ComplexMatrix Gw = g.G.frequency_response(omega);
  return zero_phase_gains(g.Hq, m, omega).cast<Complex>().asDiagonal() *
         (I - g.beta * Gw.adjoint() * Pw);
}

Matrix lifted_mimo_error_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n) {
  validate(map, P);
  require_samples(n);
  if (!has_error_map(map)) {
    throw InvalidArgument(
        "error map: the law has a Q filter, an input weight or is of the Kalman family; its "
        "error has no map of its own");
  }
  const std::vector<Eigen::Index> idx = reached_samples(P, n);
  if (idx.empty()) {
    throw InvalidArgument("error map: the plant reaches no output sample of " + std::to_string(n));
  }
  return full_error_map(map, P, n)(idx, idx);
}

MimoMapReport analyse_mimo_lifted(const MimoTrialMap& map, const TransferMatrix& P,
                                  Eigen::Index n) {
  const int m = validate(map, P);
  require_samples(n);
  MimoMapReport r;
  r.method = MapMethod::lifted;
  if (const auto* k = std::get_if<MimoKalmanMap>(&map)) {
    const KalmanParts parts = kalman_parts(*k, P, n);
    r.rho = r.norm = -1.0;
    Vector rho_at, norm_at;
    if (!k->per_output) {
      // T(kappa) = I - kappa B, B = S^-1 (I + P M): eigenvalues 1 - kappa lambda(B), one
      // decomposition for both ends.
      const Eigen::VectorXcd lambda = detail::eigenvalues(parts.S.solve(parts.A));
      for (const Vector& K : kalman_corners(*k, m)) {
        const double rho = (1.0 - K[0] * lambda.array()).abs().maxCoeff();
        if (rho > r.rho) {
          r.rho = rho;
          rho_at = K;
        }
        const double norm = largest_singular_value(kalman_map(parts, K, n));
        if (norm > r.norm) {
          r.norm = norm;
          norm_at = K;
        }
      }
    } else {
      for (const Vector& K : kalman_corners(*k, m)) {
        const Matrix T = kalman_map(parts, K, n);
        const double rho = spectral_radius(T), norm = largest_singular_value(T);
        if (rho > r.rho) {
          r.rho = rho;
          rho_at = K;
        }
        if (norm > r.norm) {
          r.norm = norm;
          norm_at = K;
        }
      }
    }
    set_gains(r, rho_at, norm_at);
    r.input_rho = r.rho;
    r.input_norm = r.norm;
    return r;
  }
  const Matrix T = family_map(map, P, n);
  r.rho = r.input_rho = spectral_radius(T);
  r.norm = r.input_norm = largest_singular_value(T);
  if (has_error_map(map) && !reached_samples(P, n).empty()) {
    const Matrix E = lifted_mimo_error_map(map, P, n);
    r.map = MapKind::error;
    const std::vector<int> d = reach(P);
    r.error_from = std::max(0, *std::max_element(d.begin(), d.end()));
    r.rho = spectral_radius(E);
    r.norm = largest_singular_value(E);
  }
  return r;
}

MimoMapReport analyse_mimo_frequency(const MimoTrialMap& map, const TransferMatrix& P, int points) {
  const int m = validate(map, P);
  if (points < 16) {
    throw InvalidArgument("frequency analysis: points " + std::to_string(points) +
                          " must be at least 16");
  }
  MimoMapReport r;
  r.method = MapMethod::frequency;
  r.rho = r.norm = r.input_norm = -1.0;
  std::vector<Vector> corners{Vector::Ones(m)};
  if (const auto* k = std::get_if<MimoKalmanMap>(&map)) corners = kalman_corners(*k, m);
  const bool error = has_error_map(map);
  Vector rho_at = corners.front(), norm_at = corners.front();
  for (const Vector& K : corners) {
    const detail::Supremum rho = detail::frequency_supremum(
        [&](double w) { return spectral_radius(mimo_trial_map_response(map, P, w, K)); }, points);
    const detail::Supremum input_norm = detail::frequency_supremum(
        [&](double w) { return largest_singular_value(mimo_trial_map_response(map, P, w, K)); },
        points);
    const detail::Supremum norm =
        error ? detail::frequency_supremum(
                    [&](double w) { return largest_singular_value(error_map_response(map, P, w)); },
                    points)
              : input_norm;
    if (rho.value > r.rho) {
      r.rho = rho.value;
      r.omega_rho = rho.omega;
      rho_at = K;
    }
    if (norm.value > r.norm) {
      r.norm = norm.value;
      r.omega_norm = norm.omega;
      norm_at = K;
    }
    r.input_norm = std::max(r.input_norm, input_norm.value);
  }
  if (std::holds_alternative<MimoKalmanMap>(map)) {
    set_gains(r, rho_at, norm_at);
  } else {
    r.kappa_rho = r.kappa_norm = 1.0;
  }
  // E(e^{iw}) = I + P B and T(e^{iw}) = I + B P have the same eigenvalues.
  r.input_rho = r.rho;
  if (error) r.map = MapKind::error;
  return r;
}

MimoMapReport analyse_mimo_trial_map(const MimoTrialMap& map, const TransferMatrix& P,
                                     Eigen::Index n, std::optional<MapMethod> method) {
  const MapMethod how = method.value_or(
      channels_of(map) * n <= kLiftedMaxSamples ? MapMethod::lifted : MapMethod::frequency);
  return how == MapMethod::lifted ? analyse_mimo_lifted(map, P, n) : analyse_mimo_frequency(map, P);
}

}  // namespace ilc
