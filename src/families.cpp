#include "ilc/families.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <string>

#include "dense_model.hpp"
#include "filter_kernels.hpp"
#include "ilc/lifted.hpp"
#include "spectrum.hpp"

namespace ilc {
namespace {

void require_samples(Eigen::Index n) {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
}

void norms(const Vector& z, TrialReport& r) {
  r.norm_inf = z.lpNorm<Eigen::Infinity>();
  r.norm_2 = z.norm();
}

/// The state of an algorithm that keeps only k and u.
void validate_u_only(const LearningState& s, Eigen::Index n, std::string_view name) {
  require(s.iteration >= 0, "learning state iteration", static_cast<double>(s.iteration), ">= 0");
  require_signal(s.u, n, "learning state u");
  if (s.z_hat.size() != 0 || s.P.size() != 0 || s.p != 0.0)
    throw InvalidArgument("learning state of the " + std::string(name) +
                          " ILC holds only k and u (z_hat, P empty and p 0)");
  if (s.nominal_u.size() != 0 || s.nominal_z.size() != 0)
    throw InvalidArgument("learning state nominal_u and nominal_z must be empty for " +
                          std::string(name) + " (they belong to model_free)");
  if (s.p_outputs.size() != 0)
    throw InvalidArgument("learning state p_outputs must be empty for " + std::string(name) +
                          " (it belongs to a group's per-output gain)");
}

LearningState zero_state(Eigen::Index n) {
  LearningState s;
  s.u = Vector::Zero(n);
  return s;
}

void require_q(const SignalOperatorPtr& Q, Eigen::Index n) {
  if (Q && Q->samples() != n)
    throw InvalidArgument("q_filter has " + std::to_string(Q->samples()) + " samples, expected " +
                          std::to_string(n));
}

/// out = Q x (out = x without Q).
void apply_q(const SignalOperatorPtr& Q, Vector& x) {
  if (Q) x = Q->apply(x);
}

// ---------------------------------------------------------------------------------------------
// G as a given lifted matrix (SISO or a group's block matrix; dense_model.hpp).
class DenseModel final : public ModelOperator {
 public:
  explicit DenseModel(Matrix G) : G_(std::move(G)) { assert(G_.rows() == G_.cols()); }
  Eigen::Index samples() const override { return G_.rows(); }
  Backend backend() const override { return Backend::dense; }

 private:
  void do_apply(const Vector& x, Vector& out) const override { out.noalias() = G_ * x; }
  void do_apply_adjoint(const Vector& x, Vector& out) const override {
    out.noalias() = G_.transpose() * x;
  }
  Matrix G_;
};

class StructuredModel final : public ModelOperator {
 public:
  StructuredModel(const TransferFunction& G, Eigen::Index n)
      : p_(detail::padded(G.num(), G.den())), n_(n) {}
  Eigen::Index samples() const override { return n_; }
  Backend backend() const override { return Backend::structured; }

 private:
  void do_apply(const Vector& x, Vector& out) const override {
    out.resize(n_);
    detail::filter(p_, x.data(), out.data(), n_, false);
  }
  void do_apply_adjoint(const Vector& x, Vector& out) const override {
    out.resize(n_);
    detail::filter(p_, x.data(), out.data(), n_, true);
  }
  detail::Polynomials p_;
  Eigen::Index n_;
};

// ---------------------------------------------------------------------------------------------
// The factors of the stable inverse (families.hpp):
//   G^+ = C(q^-1) q^s / R(q),  C = A / (b_d P_mp),  s = d + m.
struct InverseFactors {
  int delay = 0;
  int nmp = 0;
  TransferFunction causal = TransferFunction::gain(1.0);   ///< C = A / (b_d P_mp)
  TransferFunction reverse = TransferFunction::gain(1.0);  ///< 1 / R(q^-1), run backwards
};

/// Real coefficients of prod_i (1 - z_i x) in powers of x (conjugate pairs give real ones).
std::vector<double> monic_product(const std::vector<std::complex<double>>& zeros) {
  std::vector<std::complex<double>> c{1.0};
  for (const auto& z : zeros) {
    std::vector<std::complex<double>> next(c.size() + 1, 0.0);
    for (std::size_t i = 0; i < c.size(); ++i) {
      next[i] += c[i];
      next[i + 1] -= z * c[i];
    }
    c = std::move(next);
  }
  std::vector<double> out(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) out[i] = c[i].real();
  return out;
}

InverseFactors factor_inverse(const TransferFunction& G, Eigen::Index n) {
  const std::vector<double>& num = G.num();
  std::size_t d = 0;
  while (d < num.size() && num[d] == 0.0) ++d;
  if (d == num.size())
    throw InvalidArgument(
        "inverse: the model's numerator is 0, expected a model with a nonzero numerator");
  std::size_t last = num.size() - 1;
  while (num[last] == 0.0) --last;
  // B~(x) = b_d + b_{d+1} x + ... ; its zeros in q are the roots of b_d q^mb + ... + b_last.
  const auto mb = static_cast<Eigen::Index>(last - d);
  const double b0 = num[d];
  std::vector<std::complex<double>> inside, outside;
  if (mb > 0) {
    Matrix C = Matrix::Zero(mb, mb);
    for (Eigen::Index j = 0; j < mb; ++j) C(0, j) = -num[d + 1 + static_cast<std::size_t>(j)] / b0;
    for (Eigen::Index i = 1; i < mb; ++i) C(i, i - 1) = 1.0;
    const Eigen::VectorXcd zeros = detail::eigenvalues(C);
    for (Eigen::Index i = 0; i < mb; ++i) {
      const std::complex<double> z = zeros[i];
      if (std::abs(std::abs(z) - 1.0) <= 1e-8) {
        const std::string text = z.imag() == 0.0
                                     ? format_value(z.real())
                                     : format_value(z.real()) + (z.imag() < 0 ? "-" : "+") +
                                           format_value(std::abs(z.imag())) + "i";
        throw InvalidArgument("inverse: model zero " + text + " (|z| " + format_value(std::abs(z)) +
                              ") is on the unit circle, expected zeros off |z| = 1 (no stable "
                              "inverse exists)");
      }
      (std::abs(z) < 1.0 ? inside : outside).push_back(z);
    }
  }
  InverseFactors f;
  f.delay = static_cast<int>(d);
  f.nmp = static_cast<int>(outside.size());
  if (static_cast<Eigen::Index>(f.delay + f.nmp) >= n)
    throw InvalidArgument("inverse: delay " + std::to_string(f.delay) +
                          " + non-minimum-phase zeros " + std::to_string(f.nmp) +
                          " must be less than the samples " + std::to_string(n));
  std::vector<double> mp = monic_product(inside);
  for (double& c : mp) c *= b0;
  f.causal = TransferFunction(G.den(), mp);
  // R(x) = x^m P_nmp(1/x): the coefficients of P_nmp reversed; 1/R(q) runs backwards as the
  // causal 1/R(q^-1) on the time-reversed signal (its poles are the z_i, |z_i| > 1, so the
  // roots of R(q^-1) in q are 1/z_i: stable).
  std::vector<double> R = monic_product(outside);
  std::reverse(R.begin(), R.end());
  f.reverse = TransferFunction({1.0}, R);
  return f;
}

class DenseInverse final : public InverseOperator {
 public:
  DenseInverse(const InverseFactors& f, Eigen::Index n) : delay_(f.delay), nmp_(f.nmp) {
    // C (lower) times the anti-causal part U = F^T q^s (upper-triangular Toeplitz; upper
    // triangular Toeplitz matrices commute, so the advance may stand on either side).
    const Matrix U = f.reverse.lifted(n).transpose() * shifted_matrix(1.0, f.delay + f.nmp, n);
    M_ = f.causal.lifted(n) * U;
  }
  Eigen::Index samples() const override { return M_.rows(); }
  Backend backend() const override { return Backend::dense; }
  int delay() const override { return delay_; }
  int nonminimum_phase_zeros() const override { return nmp_; }

 private:
  void do_apply(const Vector& x, Vector& out) const override { out.noalias() = M_ * x; }
  int delay_, nmp_;
  Matrix M_;
};

class StructuredInverse final : public InverseOperator {
 public:
  StructuredInverse(const InverseFactors& f, Eigen::Index n)
      : delay_(f.delay),
        nmp_(f.nmp),
        causal_(detail::padded(f.causal.num(), f.causal.den())),
        reverse_(detail::padded(f.reverse.num(), f.reverse.den())),
        n_(n) {}
  Eigen::Index samples() const override { return n_; }
  Backend backend() const override { return Backend::structured; }
  int delay() const override { return delay_; }
  int nonminimum_phase_zeros() const override { return nmp_; }

 private:
  void do_apply(const Vector& x, Vector& out) const override {
    const Eigen::Index s = delay_ + nmp_;
    out.resize(n_);
    // Advance by s (zeros after the trial), backward pass 1/R(q), forward pass C: in place.
    out.head(n_ - s) = x.tail(n_ - s);
    out.tail(s).setZero();
    detail::filter(reverse_, out.data(), out.data(), n_, true);
    detail::filter(causal_, out.data(), out.data(), n_, false);
  }
  int delay_, nmp_;
  detail::Polynomials causal_, reverse_;
  Eigen::Index n_;
};

// (L e)(t) = (kp + kd) e(t + s) - kd e(t + s - 1), each e = 0 outside 0..n-1: O(n).
class PdFilter final : public SignalOperator {
 public:
  PdFilter(double kp, double kd, int shift, Eigen::Index n)
      : kp_(kp), kd_(kd), shift_(shift), n_(n) {}
  Eigen::Index samples() const override { return n_; }
  Vector apply(const Vector& x) const override {
    Vector out(n_);
    auto at = [&](Eigen::Index j) { return j >= 0 && j < n_ ? x[j] : 0.0; };
    for (Eigen::Index t = 0; t < n_; ++t)
      out[t] = (kp_ + kd_) * at(t + shift_) - kd_ * at(t + shift_ - 1);
    return out;
  }
  Matrix matrix() const override {
    return shifted_matrix(kp_ + kd_, shift_, n_) + shifted_matrix(-kd_, shift_ - 1, n_);
  }

 private:
  double kp_, kd_;
  int shift_;
  Eigen::Index n_;
};

}  // namespace

ModelOperatorPtr detail::dense_model_operator(Matrix G) {
  return std::make_shared<DenseModel>(std::move(G));
}

// ---------------------------------------------------------------------------------------------
void ModelOperator::apply(const Vector& x, Vector& out) const {
  assert(&x != &out);
  require_size(x, samples(), "apply_G: x");
  do_apply(x, out);
}

void ModelOperator::apply_adjoint(const Vector& x, Vector& out) const {
  assert(&x != &out);
  require_size(x, samples(), "apply_adjoint: x");
  do_apply_adjoint(x, out);
}

ModelOperatorPtr make_model_operator(const TransferFunction& G, Eigen::Index n, Backend backend) {
  require_samples(n);
  if (backend == Backend::dense) return detail::dense_model_operator(G.lifted(n));
  return std::make_shared<StructuredModel>(G, n);
}

void InverseOperator::apply(const Vector& x, Vector& out) const {
  assert(&x != &out);
  require_size(x, samples(), "apply_inverse: x");
  do_apply(x, out);
}

InverseOperatorPtr make_stable_inverse(const TransferFunction& G, Eigen::Index n, Backend backend) {
  require_samples(n);
  const InverseFactors f = factor_inverse(G, n);
  if (backend == Backend::dense) return std::make_shared<DenseInverse>(f, n);
  return std::make_shared<StructuredInverse>(f, n);
}

// ---------------------------------------------------------------------------------------------
void NormOptimalOptions::validate() const {
  require_positive(error_weight, "error_weight");
  require_non_negative(input_weight, "input_weight");
  require_non_negative(change_weight, "change_weight");
  require(input_weight + change_weight > 0.0, "change_weight", change_weight,
          "> 0 when input_weight is 0 (input_weight + change_weight > 0)");
}

NormOptimalIlc::NormOptimalIlc(const TransferFunction& G, NormOptimalOptions options,
                               Eigen::Index n, Backend backend)
    : options_(std::move(options)) {
  options_.validate();
  LqWeights w;
  w.zeta = options_.error_weight / (options_.input_weight + options_.change_weight);
  w.H = options_.weight_filter;
  lq_ = make_lq(G, w, n, backend);
}

NormOptimalIlc::NormOptimalIlc(LqOperatorPtr lq, NormOptimalOptions options)
    : options_(std::move(options)), lq_(std::move(lq)) {
  if (!lq_) throw InvalidArgument("NormOptimalIlc needs an LQ design, got none");
  options_.validate();
}

Eigen::Index NormOptimalIlc::samples() const { return lq_->samples(); }

LearningState NormOptimalIlc::initial_state() const { return zero_state(samples()); }

void NormOptimalIlc::validate(const LearningState& s) const {
  validate_u_only(s, samples(), name());
}

TrialReport NormOptimalIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                    StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& u = applied ? *applied : state.u;
  const double r = options_.input_weight / (options_.input_weight + options_.change_weight);
  // u_{k+1} = u_k - M S^-1 (z_k - r G u_k) - r u_k, r = rho / (rho + lambda).
  Vector& v = ws.innovation;
  v = z;
  if (r != 0.0) {
    lq_->apply_G(u, ws.correction);
    v -= r * ws.correction;
  }
  lq_->solve_S(v, ws.correction);
  lq_->control(ws.correction, ws.du);  // -M S^-1 v
  Vector& u_next = ws.u_next;
  u_next = (1.0 - r) * u + ws.du;
  // Commit: nothing below throws.
  state.u.swap(u_next);
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
void GradientOptions::validate() const {
  if (rule == StepRule::fixed) require_positive(beta, "step");
}

GradientIlc::GradientIlc(ModelOperatorPtr G, GradientOptions options, SignalOperatorPtr Q)
    : G_(std::move(G)), options_(options), Q_(std::move(Q)) {
  if (!G_) throw InvalidArgument("GradientIlc needs a model operator, got none");
  options_.validate();
  require_q(Q_, G_->samples());
}

Eigen::Index GradientIlc::samples() const { return G_->samples(); }

LearningState GradientIlc::initial_state() const { return zero_state(samples()); }

void GradientIlc::validate(const LearningState& s) const { validate_u_only(s, samples(), name()); }

TrialReport GradientIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                 StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& u = applied ? *applied : state.u;
  Vector& g = ws.correction;
  G_->apply_adjoint(z, g);  // G^T z = -G^T e
  double beta = options_.beta;
  if (options_.rule == StepRule::steepest) {
    G_->apply(g, ws.innovation);
    const double num = g.squaredNorm(), den = ws.innovation.squaredNorm();
    beta = den > 0.0 ? num / den : 0.0;
  }
  Vector& u_next = ws.u_next;
  u_next = u - beta * g;
  apply_q(Q_, u_next);
  state.u.swap(u_next);
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
InverseIlc::InverseIlc(InverseOperatorPtr G_inv, double gamma, SignalOperatorPtr Q)
    : G_inv_(std::move(G_inv)), gamma_(gamma), Q_(std::move(Q)) {
  if (!G_inv_) throw InvalidArgument("InverseIlc needs an inverse operator, got none");
  require_positive(gamma_, "gain");
  require_q(Q_, G_inv_->samples());
}

Eigen::Index InverseIlc::samples() const { return G_inv_->samples(); }

LearningState InverseIlc::initial_state() const { return zero_state(samples()); }

void InverseIlc::validate(const LearningState& s) const { validate_u_only(s, samples(), name()); }

TrialReport InverseIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                                StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& u = applied ? *applied : state.u;
  G_inv_->apply(z, ws.correction);  // G^+ z = -G^+ e
  Vector& u_next = ws.u_next;
  u_next = u - gamma_ * ws.correction;
  apply_q(Q_, u_next);
  state.u.swap(u_next);
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
void PdOptions::validate(Eigen::Index n) const {
  require_finite(kp, "kp");
  require_finite(kd, "kd");
  if (kp == 0.0 && kd == 0.0)
    throw InvalidArgument("kp", " 0 and kd 0: expected at least one nonzero gain");
  const double bound = static_cast<double>(n);
  require_in(shift, "shift", open(-bound), open(bound), "(|shift| < samples)");
}

PdIlc::PdIlc(PdOptions options, Eigen::Index n, Backend backend, SignalOperatorPtr Q)
    : options_(options), n_(n), Q_(std::move(Q)) {
  require_samples(n);
  options_.validate(n);
  require_q(Q_, n);
  const double kp = options_.kp, kd = options_.kd;
  const int s = options_.shift;
  if (backend == Backend::dense) {
    Matrix L = shifted_matrix(kp + kd, s, n);
    if (kd != 0.0) L += shifted_matrix(-kd, s - 1, n);
    L_ = matrix_operator(std::move(L));
  } else {
    L_ = std::make_shared<PdFilter>(kp, kd, s, n);
  }
}

LearningState PdIlc::initial_state() const { return zero_state(n_); }

void PdIlc::validate(const LearningState& s) const { validate_u_only(s, n_, name()); }

TrialReport PdIlc::do_step(LearningState& state, const Vector& z, const Vector* applied,
                           StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& u = applied ? *applied : state.u;
  Vector& u_next = ws.u_next;
  u_next = u - L_->apply(z);  // L e = -L z
  apply_q(Q_, u_next);
  state.u.swap(u_next);
  ++state.iteration;
  return report;
}

}  // namespace ilc
