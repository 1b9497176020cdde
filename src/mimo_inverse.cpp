// det G, adj G and the stable inverse of a square group (mimo_algorithms.hpp, issue 15).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "filter_kernels.hpp"
#include "ilc/mimo_algorithms.hpp"

namespace ilc {
namespace {

using Poly = std::vector<double>;  // coefficients in powers of q^-1

bool all_zero(const Poly& c) {
  return std::all_of(c.begin(), c.end(), [](double v) { return v == 0.0; });
}

void require_square(const TransferMatrix& G) {
  if (!G.square()) {
    throw InvalidArgument("model is " + std::to_string(G.outputs()) + " x " +
                          std::to_string(G.inputs()) +
                          ", expected a square transfer matrix (one output per input)");
  }
}

/// The sign of a permutation given as the images of 0 .. size-1 (by counting inversions).
int sign(const std::vector<int>& perm) {
  int inversions = 0;
  for (std::size_t a = 0; a < perm.size(); ++a)
    for (std::size_t b = a + 1; b < perm.size(); ++b)
      if (perm[a] > perm[b]) ++inversions;
  return inversions % 2 == 0 ? 1 : -1;
}

/// One nonzero product of entries, G_{r_0 c_0} ... G_{r_l c_l}, with its sign.
struct Term {
  int sign = 1;
  std::vector<std::pair<int, int>> entries;
};

/// The nonzero terms of the Leibniz sum of det(G restricted to rows x cols).
std::vector<Term> leibniz_terms(const TransferMatrix& G, const std::vector<int>& rows,
                                std::vector<int> cols) {
  std::vector<Term> terms;
  std::sort(cols.begin(), cols.end());
  do {
    Term t;
    t.sign = sign(cols);
    bool zero = false;
    for (std::size_t k = 0; k < rows.size() && !zero; ++k) {
      zero = all_zero(G(rows[k], cols[k]).num());
      t.entries.emplace_back(rows[k], cols[k]);
    }
    if (!zero) terms.push_back(std::move(t));
  } while (std::next_permutation(cols.begin(), cols.end()));
  return terms;
}

std::vector<int> all_but(int m, int skip) {
  std::vector<int> v;
  for (int k = 0; k < m; ++k)
    if (k != skip) v.push_back(k);
  return v;
}

/// The algebra of det and adj over one common denominator D (mimo_algorithms.hpp).
class CommonDenominator {
 public:
  explicit CommonDenominator(const TransferMatrix& G) : G_(G), m_(G.outputs()) {
    index_.assign(static_cast<std::size_t>(m_ * m_), -1);
    for (int i = 0; i < m_; ++i)
      for (int j = 0; j < m_; ++j) {
        const Poly& a = G(i, j).den();
        if (a.size() == 1) continue;  // a = 1 (TransferFunction normalises a_0 = 1)
        const auto at = std::find(distinct_.begin(), distinct_.end(), a);
        index_[slot(i, j)] = static_cast<int>(at - distinct_.begin());
        if (at == distinct_.end()) distinct_.push_back(a);
      }
    power_.assign(distinct_.size(), 0);
    const std::vector<int> every = all_but(m_, -1);
    full_ = leibniz_terms(G, every, every);
    for (const Term& t : full_) cover(t);
    minors_.resize(static_cast<std::size_t>(m_ * m_));
    for (int i = 0; i < m_; ++i)
      for (int j = 0; j < m_; ++j) {
        minors_[slot(i, j)] = leibniz_terms(G, all_but(m_, i), all_but(m_, j));
        for (const Term& t : minors_[slot(i, j)]) cover(t);
      }
    D_ = {1.0};
    for (std::size_t a = 0; a < distinct_.size(); ++a)
      for (int p = 0; p < power_[a]; ++p) D_ = detail::convolve(D_, distinct_[a]);
  }

  const Poly& D() const { return D_; }

  /// N = D det G, and the largest coefficient of its terms (the scale of its cancellation).
  Poly numerator(double& scale) const { return sum(full_, scale); }
  /// D (adj G)_ji = (-1)^(i+j) D det(G without row i and column j).
  Poly adjugate(int j, int i) const {
    double scale = 0.0;
    Poly p = sum(minors_[slot(i, j)], scale);
    if ((i + j) % 2 != 0)
      for (double& c : p) c = -c;
    return p;
  }

 private:
  std::size_t slot(int i, int j) const { return static_cast<std::size_t>(i * m_ + j); }

  std::vector<int> counts(const Term& t) const {
    std::vector<int> c(distinct_.size(), 0);
    for (const auto& [i, j] : t.entries)
      if (index_[slot(i, j)] >= 0) ++c[static_cast<std::size_t>(index_[slot(i, j)])];
    return c;
  }

  void cover(const Term& t) {
    const std::vector<int> c = counts(t);
    for (std::size_t a = 0; a < c.size(); ++a) power_[a] = std::max(power_[a], c[a]);
  }

  /// sum over the terms of sign * prod B * D / prod A (a polynomial: D covers every term).
  Poly sum(const std::vector<Term>& terms, double& scale) const {
    Poly total{0.0};
    scale = 0.0;
    for (const Term& t : terms) {
      Poly p{static_cast<double>(t.sign)};
      for (const auto& [i, j] : t.entries) p = detail::convolve(p, G_(i, j).num());
      const std::vector<int> c = counts(t);
      for (std::size_t a = 0; a < c.size(); ++a)
        for (int k = c[a]; k < power_[a]; ++k) p = detail::convolve(p, distinct_[a]);
      for (double v : p) scale = std::max(scale, std::abs(v));
      if (p.size() > total.size()) total.resize(p.size(), 0.0);
      for (std::size_t k = 0; k < p.size(); ++k) total[k] += p[k];
    }
    return total;
  }

  const TransferMatrix& G_;
  int m_;
  std::vector<Poly> distinct_;  // the distinct denominators other than 1
  std::vector<int> index_;      // entry (i, j) -> its denominator in distinct_, -1 for 1
  std::vector<int> power_;      // c_a
  std::vector<Term> full_;
  std::vector<std::vector<Term>> minors_;
  Poly D_;
};

/// Cancellation noise at either end of N set to 0 (mimo_algorithms.hpp, determinant).
constexpr double kCancellation = 1e-12;

void clean_ends(Poly& N, double scale) {
  const double tol = kCancellation * scale;
  for (double& c : N) {
    if (std::abs(c) > tol) break;
    c = 0.0;
  }
  for (auto c = N.rbegin(); c != N.rend(); ++c) {
    if (std::abs(*c) > tol) break;
    *c = 0.0;
  }
}

/// make_stable_inverse's message with `who` ("det G", "G_11") for the model.
InverseOperatorPtr siso_inverse(const TransferFunction& g, Eigen::Index n, Backend backend,
                                const std::string& who) {
  try {
    return make_stable_inverse(g, n, backend);
  } catch (const InvalidArgument& e) {
    std::string message = e.what();
    const std::string head = "inverse: ", model = "inverse: model ";
    if (message.rfind(model, 0) == 0)
      message = head + who + " " + message.substr(model.size());
    else if (message.rfind(head, 0) == 0)
      message = head + who + " " + message.substr(head.size());
    throw InvalidArgument(message);
  }
}

// ---------------------------------------------------------------------------------------------
// Decoupled: G_ii^+ on channel i, the SISO operators themselves.
class DecoupledInverse final : public InverseOperator {
 public:
  DecoupledInverse(std::vector<InverseOperatorPtr> axes, Backend backend)
      : axes_(std::move(axes)), backend_(backend) {
    for (const auto& a : axes_)
      if (a->delay() + a->nonminimum_phase_zeros() > delay_ + nmp_) {
        delay_ = a->delay();
        nmp_ = a->nonminimum_phase_zeros();
      }
  }
  Eigen::Index samples() const override {
    return static_cast<Eigen::Index>(axes_.size()) * axes_.front()->samples();
  }
  Backend backend() const override { return backend_; }
  int delay() const override { return delay_; }
  int nonminimum_phase_zeros() const override { return nmp_; }

 private:
  void do_apply(const Vector& x, Vector& out) const override {
    const Eigen::Index n = axes_.front()->samples();
    out.resize(samples());
    Vector in(n), y(n);
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      const auto at = static_cast<Eigen::Index>(i) * n;
      in = x.segment(at, n);
      axes_[i]->apply(in, y);
      out.segment(at, n) = y;
    }
  }
  std::vector<InverseOperatorPtr> axes_;
  Backend backend_;
  int delay_ = 0, nmp_ = 0;
};

// Coupled: G^+ = P (I (x) N^+), P = D adj(G) causal FIR.
class CoupledInverse final : public InverseOperator {
 public:
  CoupledInverse(InverseOperatorPtr N_inv, std::vector<Poly> P, int m, Backend backend)
      : N_inv_(std::move(N_inv)),
        P_(std::move(P)),
        m_(m),
        n_(N_inv_->samples()),
        backend_(backend) {
    if (backend == Backend::dense) {
      // blockdiag(N^+) by its columns, then block (i, j) = L(P_ij) N^+.
      Matrix N_inv_matrix(n_, n_);
      Vector e = Vector::Zero(n_), column;
      for (Eigen::Index c = 0; c < n_; ++c) {
        e[c] = 1.0;
        N_inv_->apply(e, column);
        N_inv_matrix.col(c) = column;
        e[c] = 0.0;
      }
      M_ = Matrix::Zero(m_ * n_, m_ * n_);
      for (int i = 0; i < m_; ++i)
        for (int j = 0; j < m_; ++j)
          if (!all_zero(P_[slot(i, j)]))
            M_.block(i * n_, j * n_, n_, n_).noalias() =
                TransferFunction(P_[slot(i, j)], {1.0}).lifted(n_) * N_inv_matrix;
    }
  }
  Eigen::Index samples() const override { return m_ * n_; }
  Backend backend() const override { return backend_; }
  int delay() const override { return N_inv_->delay(); }
  int nonminimum_phase_zeros() const override { return N_inv_->nonminimum_phase_zeros(); }

 private:
  std::size_t slot(int i, int j) const { return static_cast<std::size_t>(i * m_ + j); }

  void do_apply(const Vector& x, Vector& out) const override {
    if (backend_ == Backend::dense) {
      out.noalias() = M_ * x;
      return;
    }
    // w_j = N^+ x_j, then out_i(t) = sum_j sum_k P_ij[k] w_j(t - k).
    Vector in(n_), w(m_ * n_), y(n_);
    for (int j = 0; j < m_; ++j) {
      in = x.segment(j * n_, n_);
      N_inv_->apply(in, y);
      w.segment(j * n_, n_) = y;
    }
    out.setZero(m_ * n_);
    for (int i = 0; i < m_; ++i)
      for (int j = 0; j < m_; ++j) {
        const Poly& p = P_[slot(i, j)];
        const double* wj = w.data() + j * n_;
        double* oi = out.data() + i * n_;
        for (std::size_t k = 0; k < p.size(); ++k) {
          if (p[k] == 0.0) continue;
          const auto lag = static_cast<Eigen::Index>(k);
          for (Eigen::Index t = lag; t < n_; ++t) oi[t] += p[k] * wj[t - lag];
        }
      }
  }

  InverseOperatorPtr N_inv_;
  std::vector<Poly> P_;  // P_ij at i m + j
  int m_;
  Eigen::Index n_;
  Backend backend_;
  Matrix M_;  // dense only
};

}  // namespace

TransferFunction determinant(const TransferMatrix& G) {
  require_square(G);
  const CommonDenominator cd(G);
  double scale = 0.0;
  Poly N = cd.numerator(scale);
  clean_ends(N, scale);
  return TransferFunction(std::move(N), cd.D());
}

TransferMatrix adjugate(const TransferMatrix& G) {
  require_square(G);
  const int m = G.outputs();
  const CommonDenominator cd(G);
  std::vector<std::vector<TransferFunction>> rows(static_cast<std::size_t>(m));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i)
      rows[static_cast<std::size_t>(j)].emplace_back(cd.adjugate(j, i), cd.D());
  return TransferMatrix(std::move(rows));
}

InverseOperatorPtr make_stable_inverse(const TransferMatrix& G, Eigen::Index n, Backend backend) {
  require_square(G);
  if (n < 2) throw InvalidArgument("samples n " + std::to_string(n) + " must be at least 2");
  const int m = G.outputs();
  const std::string singular = "inverse: det G of the " + std::to_string(m) + " x " +
                               std::to_string(m) +
                               " model is identically 0, expected a nonsingular model";
  if (G.decoupled()) {
    std::vector<InverseOperatorPtr> axes;
    for (int i = 0; i < m; ++i) {
      if (all_zero(G(i, i).num())) throw InvalidArgument(singular);
      const std::string who = "G_" + std::to_string(i) + std::to_string(i);
      axes.push_back(siso_inverse(G(i, i), n, backend, who));
    }
    if (m == 1) return axes.front();
    return std::make_shared<DecoupledInverse>(std::move(axes), backend);
  }
  const CommonDenominator cd(G);
  double scale = 0.0;
  Poly N = cd.numerator(scale);
  clean_ends(N, scale);
  if (all_zero(N)) throw InvalidArgument(singular);
  InverseOperatorPtr N_inv =
      siso_inverse(TransferFunction(std::move(N), {1.0}), n,
                   backend == Backend::dense ? Backend::dense : Backend::structured, "det G");
  std::vector<Poly> P(static_cast<std::size_t>(m * m));
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) P[static_cast<std::size_t>(i * m + j)] = cd.adjugate(i, j);
  return std::make_shared<CoupledInverse>(
      std::move(N_inv), std::move(P), m,
      backend == Backend::dense ? Backend::dense : Backend::structured);
}

}  // namespace ilc
