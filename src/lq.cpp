#include "ilc/lq.hpp"

#include "ilc/lifted.hpp"

#include <cmath>

namespace ilc {

void LqWeights::validate(Eigen::Index n) const {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
  if (W_z) {
    require_matrix(*W_z, n, n, "W_z");
  } else {
    require(std::isfinite(zeta) && zeta > 0.0, "zeta", zeta, "a finite number > 0");
  }
  if (W_u_inv) require_matrix(*W_u_inv, n, n, "W_u^-1");
  if (W_u_inv && H) throw InvalidArgument("W_u^-1 is given both as a matrix and as a filter H");
  if (Delta_G) {
    require_matrix(*Delta_G, n, n, "Delta_G");
  } else {
    require(std::isfinite(delta_g) && delta_g >= 0.0, "delta_g", delta_g, "a finite number >= 0");
  }
}

namespace {

/// Dense lifted matrices: G, M = W_u^-1 G^T W_z, the LU factors of S = I + G M, G Delta_G.
class DenseLq final : public LqOperator {
 public:
  DenseLq(Matrix G, const LqWeights& w) : G_(std::move(G)) {
    const Eigen::Index n = G_.rows();
    require_matrix(G_, n, n, "G");
    w.validate(n);
    Matrix GtWz = w.W_z ? Matrix(G_.transpose() * *w.W_z) : Matrix(w.zeta * G_.transpose());
    if (w.W_u_inv) {
      M_ = *w.W_u_inv * GtWz;
    } else if (w.H) {
      const Matrix H = w.H->lifted(n);
      M_ = H * (H.transpose() * GtWz);
    } else {
      M_ = std::move(GtWz);
    }
    S_lu_.compute(Matrix::Identity(n, n) + G_ * M_);
    GD_ = w.Delta_G ? Matrix(G_ * *w.Delta_G) : Matrix(w.delta_g * G_);
  }

  Eigen::Index samples() const override { return G_.rows(); }
  Backend backend() const override { return Backend::dense; }
  Vector apply_G(const Vector& x) const override { return G_ * x; }
  Vector control(const Vector& z_hat) const override { return -(M_ * z_hat); }
  Vector solve_S(const Vector& v) const override { return S_lu_.solve(v); }
  double model_error_energy(const Vector& du) const override { return (GD_ * du).squaredNorm(); }

 private:
  Matrix G_;
  Matrix M_;
  Eigen::PartialPivLU<Matrix> S_lu_;
  Matrix GD_;
};

}  // namespace

LqOperatorPtr make_dense_lq(const Matrix& G, const LqWeights& weights) {
  return std::make_shared<DenseLq>(G, weights);
}

LqOperatorPtr make_dense_lq(const TransferFunction& G, const LqWeights& weights, Eigen::Index n) {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
  return std::make_shared<DenseLq>(G.lifted(n), weights);
}

}  // namespace ilc
