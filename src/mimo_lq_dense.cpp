// The dense reference backend of the group LQ design (mimo_lq.hpp): the lifted block matrices,
// formed once. With W_z = zeta I and W_u^-1 = blockdiag(H_j H_j^T),
//   M = W_u^-1 G^T W_z = zeta blockdiag(H_j) F^T,   F = G blockdiag(H_j) (block (i, j) = G_ij H_j),
//   S = I + G M = I + zeta F F^T,
// symmetric positive definite, so S is factorised by Cholesky as src/lq.cpp's DenseLq does for
// one axis, and M is never formed. A decoupled group gives, block by block, the SISO matrices.
#include <string>
#include <vector>

#include "ilc/mimo_lq.hpp"

namespace ilc {
namespace {

class DenseMimoLq final : public MimoLqOperator {
 public:
  DenseMimoLq(const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n) : n_(n) {
    if (!G.square()) {
      throw InvalidArgument("model is " + std::to_string(G.outputs()) + " x " +
                            std::to_string(G.inputs()) +
                            ", expected a square transfer matrix (one output per input)");
    }
    if (n < 2) throw InvalidArgument("samples n " + std::to_string(n) + " must be at least 2");
    w.validate(G.inputs());
    m_ = G.inputs();
    zeta_ = w.zeta;
    delta_g_ = w.delta_g;
    const Eigen::Index N = static_cast<Eigen::Index>(m_) * n;
    G_ = G.lifted(n);
    // F = G blockdiag(H_j): each block the lifted series system G_ij H_j, as DenseLq forms
    // F = G H for one axis, so that a decoupled group reproduces it entry for entry.
    F_.resize(N, N);
    H_.resize(static_cast<std::size_t>(m_));
    for (int j = 0; j < m_; ++j) {
      const TransferFunction* h = w.filter(j);
      if (h) H_[static_cast<std::size_t>(j)] = h->lifted(n);
      for (int i = 0; i < m_; ++i) {
        F_.block(i * n, j * n, n, n) = h ? G(i, j).series(*h).lifted(n) : G(i, j).lifted(n);
      }
    }
    Matrix S = Matrix::Identity(N, N);
    S.selfadjointView<Eigen::Lower>().rankUpdate(F_, zeta_);
    S_llt_.compute(S);
    if (S_llt_.info() != Eigen::Success)
      throw InvalidArgument("I + G W_u^-1 G^T W_z is not positive definite");
  }

  int channels() const override { return m_; }
  Eigen::Index trial_samples() const override { return n_; }
  Backend backend() const override { return Backend::dense; }

  void do_apply_G(const Vector& x, Vector& out) const override { out.noalias() = G_ * x; }

  void do_control(const Vector& z_hat, Vector& out) const override {
    out.noalias() = F_.transpose() * z_hat;
    for (int j = 0; j < m_; ++j) {
      const Matrix& H = H_[static_cast<std::size_t>(j)];
      if (H.size() == 0) continue;
      auto block = out.segment(j * n_, n_);
      H.triangularView<Eigen::Lower>().applyThisOnTheLeft(block);
    }
    out *= -zeta_;
  }

  void do_solve_S(const Vector& v, Vector& out) const override {
    out = v;
    S_llt_.solveInPlace(out);
  }

  double do_model_error_energy(const Vector& du) const override {
    return delta_g_ * delta_g_ * (G_ * du).squaredNorm();
  }

  void do_model_error_energies(const Vector& du, Vector& out) const override {
    const Vector Gdu = G_ * du;
    out.resize(m_);
    for (int i = 0; i < m_; ++i)
      out[i] = delta_g_ * delta_g_ * Gdu.segment(i * n_, n_).squaredNorm();
  }

 private:
  Eigen::Index n_;
  int m_ = 0;
  double zeta_ = 0.0;
  double delta_g_ = 0.0;
  Matrix G_, F_;
  std::vector<Matrix> H_;  // lifted H_j, empty where W_u^-1 has an identity block
  Eigen::LLT<Matrix> S_llt_;
};

}  // namespace

MimoLqOperatorPtr make_dense_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                                     Eigen::Index n) {
  return std::make_shared<DenseMimoLq>(G, weights, n);
}

}  // namespace ilc
