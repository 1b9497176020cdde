#include "ilc/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "frequency_search.hpp"
#include "ilc/families.hpp"
#include "ilc/lifted.hpp"
#include "ilc/operators.hpp"
#include "spectrum.hpp"

namespace ilc {
namespace {

std::complex<double> polynomial_at(const std::vector<double>& c, std::complex<double> q_inv) {
  // c_0 + c_1 q^-1 + ... by Horner's rule in q^-1.
  std::complex<double> acc = 0.0;
  for (auto it = c.rbegin(); it != c.rend(); ++it) acc = acc * q_inv + *it;
  return acc;
}

void require_kappa(double kappa, const std::string& what) {
  require(std::isfinite(kappa) && kappa >= 0.0 && kappa <= 1.0, what, kappa, "in [0, 1]");
}

bool is_family(const TrialMap& map) {
  return !std::holds_alternative<KalmanMap>(map) && !std::holds_alternative<TraditionalMap>(map);
}
void validate_family_map(const TrialMap& map);
bool has_error_map(const TrialMap& map);
Matrix full_error_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n);
Matrix lifted_family_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n);
std::complex<double> family_map_response(const TrialMap& map, const TransferFunction& P,
                                         double omega);

void validate_map(const TrialMap& map) {
  if (is_family(map)) return validate_family_map(map);
  if (const auto* k = std::get_if<KalmanMap>(&map)) {
    require(std::isfinite(k->zeta) && k->zeta > 0.0, "zeta", k->zeta, "a finite number > 0");
    require_kappa(k->kappa_min, "kappa_min");
    require_kappa(k->kappa_max, "kappa_max");
    require(k->kappa_min <= k->kappa_max, "kappa_min", k->kappa_min,
            "at most kappa_max " + format_value(k->kappa_max));
  } else {
    const auto& t = std::get<TraditionalMap>(map);
    require(std::isfinite(t.l_gain), "l_filter gain", t.l_gain, "a finite number");
  }
}

/// A = S^-1 (I + P M) (Kalman family, T = I - kappa A) or T = Q (I - L P) (traditional).
Matrix lifted_core(const TrialMap& map, const TransferFunction& P, Eigen::Index n) {
  if (n < 2) throw InvalidArgument("trial map: samples " + std::to_string(n) + " must be >= 2");
  validate_map(map);
  if (is_family(map)) return lifted_family_map(map, P, n);
  Matrix out(n, n);
  Vector e = Vector::Zero(n), a, b, c;
  if (const auto* k = std::get_if<KalmanMap>(&map)) {
    LqWeights w;
    w.zeta = k->zeta;
    w.H = k->H;
    const LqOperatorPtr lq = make_lq(k->G, w, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      e[j] = 1.0;
      lq->control(e, a);    // a = -M e_j
      b = e - P.filter(a);  // (I + P M) e_j
      lq->solve_S(b, c);
      out.col(j) = c;
      e[j] = 0.0;
    }
  } else {
    const auto& t = std::get<TraditionalMap>(map);
    const SignalOperatorPtr L = shifted_filter(t.l_gain, t.l_shift, n);
    const SignalOperatorPtr Q = t.Hq ? zero_phase_filter(*t.Hq, n) : nullptr;
    for (Eigen::Index j = 0; j < n; ++j) {
      e[j] = 1.0;
      b = e - L->apply(P.filter(e));
      out.col(j) = Q ? Q->apply(b) : b;
      e[j] = 0.0;
    }
  }
  return out;
}

}  // namespace

std::complex<double> frequency_response(const TransferFunction& G, double omega) {
  const std::complex<double> q_inv = std::polar(1.0, -omega);
  return polynomial_at(G.num(), q_inv) / polynomial_at(G.den(), q_inv);
}

ModelSummary summarize_model(const TransferFunction& G) {
  ModelSummary s;
  const std::vector<double>& a = G.den();
  const Eigen::Index na = static_cast<Eigen::Index>(a.size()) - 1;
  if (na > 0) {
    // Companion matrix of z^na + a_1 z^(na-1) + ... + a_na.
    Matrix C = Matrix::Zero(na, na);
    for (Eigen::Index i = 0; i < na; ++i) C(0, i) = -a[i + 1];
    for (Eigen::Index i = 1; i < na; ++i) C(i, i - 1) = 1.0;
    const Eigen::VectorXcd poles = detail::eigenvalues(C);
    for (Eigen::Index i = 0; i < na; ++i) s.poles.push_back(poles[i]);
    std::sort(s.poles.begin(), s.poles.end(), [](auto x, auto y) {
      if (std::abs(x) != std::abs(y)) return std::abs(x) > std::abs(y);
      return x.imag() > y.imag();
    });
  }
  s.stable = std::all_of(s.poles.begin(), s.poles.end(), [](auto p) { return std::abs(p) < 1.0; });
  s.delay = -1;
  for (std::size_t i = 0; i < G.num().size(); ++i) {
    if (G.num()[i] != 0.0) {
      s.delay = static_cast<int>(i);
      break;
    }
  }
  double bsum = 0.0, asum = 0.0;
  for (double c : G.num()) bsum += c;
  for (double c : a) asum += c;
  s.static_gain = bsum / asum;  // +-inf or NaN for a pole at 1, by IEEE division
  return s;
}

Matrix lifted_trial_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n,
                        double kappa) {
  require_kappa(kappa, "kappa");
  Matrix core = lifted_core(map, P, n);
  if (std::holds_alternative<KalmanMap>(map)) {
    core *= -kappa;
    core.diagonal().array() += 1.0;
  }
  return core;
}

std::complex<double> trial_map_response(const TrialMap& map, const TransferFunction& P,
                                        double omega, double kappa) {
  if (is_family(map)) return family_map_response(map, P, omega);
  const std::complex<double> p = frequency_response(P, omega);
  if (const auto* k = std::get_if<KalmanMap>(&map)) {
    const std::complex<double> g = frequency_response(k->G, omega);
    const double h2 = k->H ? std::norm(frequency_response(*k->H, omega)) : 1.0;
    const std::complex<double> m = k->zeta * h2 * std::conj(g);
    const double s = 1.0 + k->zeta * h2 * std::norm(g);
    return 1.0 - kappa * (1.0 + p * m) / s;
  }
  const auto& t = std::get<TraditionalMap>(map);
  const double q = t.Hq ? std::norm(frequency_response(*t.Hq, omega)) : 1.0;
  const std::complex<double> l = t.l_gain * std::polar(1.0, omega * t.l_shift);
  return q * (1.0 - l * p);
}

const char* to_string(MapMethod method) {
  return method == MapMethod::lifted ? "lifted" : "frequency";
}

const char* to_string(MapKind kind) { return kind == MapKind::input ? "input" : "error"; }

namespace {
int error_map_start(const TransferFunction& P) { return std::max(summarize_model(P).delay, 0); }
}  // namespace

Matrix lifted_error_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n) {
  if (n < 2) throw InvalidArgument("error map: samples " + std::to_string(n) + " must be >= 2");
  validate_map(map);
  if (!has_error_map(map))
    throw InvalidArgument(
        "error map: the law has a Q filter or an input weight; its error has no map of its own");
  const Eigen::Index d = error_map_start(P);
  if (d >= n)
    throw InvalidArgument("error map: the plant's delay " + std::to_string(d) +
                          " leaves no sample of " + std::to_string(n) + " that the input reaches");
  return full_error_map(map, P, n).bottomRightCorner(n - d, n - d);
}

MapReport analyse_lifted(const TrialMap& map, const TransferFunction& P, Eigen::Index n) {
  MapReport r;
  r.method = MapMethod::lifted;
  const Matrix core = lifted_core(map, P, n);
  if (const auto* k = std::get_if<KalmanMap>(&map)) {
    // T(kappa) = I - kappa A: the eigenvalues of T are 1 - kappa lambda(A), one decomposition
    // serves every kappa.
    const Eigen::VectorXcd lambda = detail::eigenvalues(core);
    r.rho = -1.0;
    r.norm = -1.0;
    for (double kappa : {k->kappa_min, k->kappa_max}) {
      const double rho = (1.0 - kappa * lambda.array()).abs().maxCoeff();
      if (rho > r.rho) {
        r.rho = rho;
        r.kappa_rho = kappa;
      }
      Matrix T = -kappa * core;
      T.diagonal().array() += 1.0;
      const double norm = detail::largest_singular_value(T);
      if (norm > r.norm) {
        r.norm = norm;
        r.kappa_norm = kappa;
      }
      if (k->kappa_min == k->kappa_max) break;
    }
    r.input_rho = r.rho;
    r.input_norm = r.norm;
    return r;
  }
  r.rho = r.input_rho = detail::spectral_radius(core);
  r.norm = r.input_norm = detail::largest_singular_value(core);
  if (has_error_map(map) && error_map_start(P) < n) {
    const Matrix E = lifted_error_map(map, P, n);
    r.map = MapKind::error;
    r.error_from = error_map_start(P);
    r.rho = detail::spectral_radius(E);
    r.norm = detail::largest_singular_value(E);
  }
  return r;
}

MapReport analyse_frequency(const TrialMap& map, const TransferFunction& P, int points) {
  validate_map(map);
  if (points < 16) {
    throw InvalidArgument("frequency analysis: points " + std::to_string(points) +
                          " must be at least 16");
  }
  MapReport r;
  r.method = MapMethod::frequency;
  r.norm = -1.0;
  std::vector<double> kappas{1.0};
  if (const auto* k = std::get_if<KalmanMap>(&map)) kappas = {k->kappa_min, k->kappa_max};
  for (double kappa : kappas) {
    auto f = [&](double w) { return std::abs(trial_map_response(map, P, w, kappa)); };
    const detail::Supremum best = detail::frequency_supremum(f, points);
    if (best.value > r.norm) {
      r.norm = best.value;
      r.kappa_norm = kappa;
      r.omega_norm = best.omega;
    }
  }
  r.rho = r.norm;
  r.kappa_rho = r.kappa_norm;
  r.input_rho = r.input_norm = r.norm;
  if (has_error_map(map)) r.map = MapKind::error;  // E(e^{iw}) = T(e^{iw}) on infinite trials
  return r;
}

MapReport analyse_trial_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n,
                            std::optional<MapMethod> method) {
  const MapMethod m =
      method.value_or(n <= kLiftedMaxSamples ? MapMethod::lifted : MapMethod::frequency);
  return m == MapMethod::lifted ? analyse_lifted(map, P, n) : analyse_frequency(map, P);
}

// ---------------------------------------------------------------------------------------------
// The families of ilc/families.hpp (issue 11).
namespace {

void validate_family_map(const TrialMap& map) {
  if (const auto* m = std::get_if<NormOptimalMap>(&map)) {
    NormOptimalOptions{m->error_weight, m->input_weight, m->change_weight, m->H}.validate();
  } else if (const auto* g = std::get_if<GradientMap>(&map)) {
    require_positive(g->beta, "step");
  } else if (const auto* i = std::get_if<InverseMap>(&map)) {
    require_positive(i->gamma, "gain");
  } else {
    const auto& p = std::get<PdMap>(map);
    require_finite(p.kp, "kp");
    require_finite(p.kd, "kd");
  }
}

/// The algorithm of a family's map, structured backend.
std::unique_ptr<LearningAlgorithm> family_algorithm(const TrialMap& map, Eigen::Index n) {
  std::unique_ptr<LearningAlgorithm> alg;
  auto q_of = [n](const std::optional<TransferFunction>& Hq) {
    return Hq ? zero_phase_filter(*Hq, n) : SignalOperatorPtr();
  };
  if (const auto* m = std::get_if<NormOptimalMap>(&map)) {
    alg = std::make_unique<NormOptimalIlc>(
        m->G, NormOptimalOptions{m->error_weight, m->input_weight, m->change_weight, m->H}, n,
        Backend::structured);
  } else if (const auto* g = std::get_if<GradientMap>(&map)) {
    alg = std::make_unique<GradientIlc>(make_model_operator(g->G, n),
                                        GradientOptions{StepRule::fixed, g->beta}, q_of(g->Hq));
  } else if (const auto* i = std::get_if<InverseMap>(&map)) {
    alg = std::make_unique<InverseIlc>(make_stable_inverse(i->G, n), i->gamma, q_of(i->Hq));
  } else {
    const auto& p = std::get<PdMap>(map);
    alg =
        std::make_unique<PdIlc>(PdOptions{p.kp, p.kd, p.shift}, n, Backend::structured, q_of(p.Hq));
  }
  return alg;
}

/// Columns T e_j by the algorithms' own step with u_k = e_j and z_k = P e_j (no disturbance):
/// O(n) per column with the structured backends, O(n^2) in all.
Matrix lifted_family_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n) {
  std::unique_ptr<LearningAlgorithm> alg = family_algorithm(map, n);
  Matrix out(n, n);
  StepWorkspace ws;
  LearningState s = alg->initial_state();
  Vector e = Vector::Zero(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    e[j] = 1.0;
    s.u = e;
    s.iteration = 0;
    alg->step(s, P.filter(e), nullptr, ws);
    out.col(j) = s.u;
    e[j] = 0.0;
  }
  return out;
}

bool has_error_map(const TrialMap& map) {
  if (const auto* t = std::get_if<TraditionalMap>(&map)) return !t->Hq;
  if (const auto* m = std::get_if<NormOptimalMap>(&map)) return m->input_weight == 0.0;
  if (const auto* g = std::get_if<GradientMap>(&map)) return !g->Hq;
  if (const auto* i = std::get_if<InverseMap>(&map)) return !i->Hq;
  if (const auto* p = std::get_if<PdMap>(&map)) return !p->Hq;
  return false;  // Kalman: the estimate's map
}

/// E = I + P B, B z = u_{k+1} for u_k = 0 and the error z_k = z (the law u_{k+1} = u_k + B z_k),
/// column by column through the algorithms' own step (traditional: B = -L).
Matrix full_error_map(const TrialMap& map, const TransferFunction& P, Eigen::Index n) {
  Matrix out(n, n);
  Vector e = Vector::Zero(n);
  if (const auto* t = std::get_if<TraditionalMap>(&map)) {
    const SignalOperatorPtr L = shifted_filter(t->l_gain, t->l_shift, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      e[j] = 1.0;
      out.col(j) = e - P.filter(L->apply(e));
      e[j] = 0.0;
    }
    return out;
  }
  std::unique_ptr<LearningAlgorithm> alg = family_algorithm(map, n);
  StepWorkspace ws;
  LearningState s = alg->initial_state();
  for (Eigen::Index j = 0; j < n; ++j) {
    e[j] = 1.0;
    s.u.setZero();
    s.iteration = 0;
    alg->step(s, e, nullptr, ws);
    out.col(j) = e + P.filter(s.u);
    e[j] = 0.0;
  }
  return out;
}

double q_response(const std::optional<TransferFunction>& Hq, double omega) {
  return Hq ? std::norm(frequency_response(*Hq, omega)) : 1.0;
}

std::complex<double> family_map_response(const TrialMap& map, const TransferFunction& P,
                                         double omega) {
  const std::complex<double> p = frequency_response(P, omega);
  if (const auto* m = std::get_if<NormOptimalMap>(&map)) {
    const std::complex<double> g = frequency_response(m->G, omega);
    const double c = m->input_weight + m->change_weight, r = m->input_weight / c;
    const double zeta = m->error_weight / c, h2 = q_response(m->H, omega);
    const std::complex<double> mm = zeta * h2 * std::conj(g);
    const double s = 1.0 + zeta * h2 * std::norm(g);
    return 1.0 - (r + mm * p) / s;  // (1 - r) + r m g / s - m p / s with m g = s - 1
  }
  if (const auto* g = std::get_if<GradientMap>(&map)) {
    const std::complex<double> gw = frequency_response(g->G, omega);
    return q_response(g->Hq, omega) * (1.0 - g->beta * std::conj(gw) * p);
  }
  if (const auto* i = std::get_if<InverseMap>(&map)) {
    const std::complex<double> gw = frequency_response(i->G, omega);
    return q_response(i->Hq, omega) * (1.0 - i->gamma * p / gw);
  }
  const auto& d = std::get<PdMap>(map);
  const std::complex<double> l =
      std::polar(1.0, omega * d.shift) * (d.kp + d.kd - d.kd * std::polar(1.0, -omega));
  return q_response(d.Hq, omega) * (1.0 - l * p);
}

}  // namespace
}  // namespace ilc
