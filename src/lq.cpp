#include "ilc/lq.hpp"

#include <cassert>
#include <cmath>

#include "ilc/lifted.hpp"

namespace ilc {

void LqOperator::apply_G(const Vector& x, Vector& out) const {
  assert(&x != &out);
  require_size(x, samples(), "apply_G: x");
  do_apply_G(x, out);
  assert(out.size() == samples());
}

void LqOperator::control(const Vector& z_hat, Vector& out) const {
  assert(&z_hat != &out);
  require_size(z_hat, samples(), "control: z_hat");
  do_control(z_hat, out);
  assert(out.size() == samples());
}

void LqOperator::solve_S(const Vector& v, Vector& out) const {
  assert(&v != &out);
  require_size(v, samples(), "solve_S: v");
  do_solve_S(v, out);
  assert(out.size() == samples());
}

double LqOperator::model_error_energy(const Vector& du) const {
  require_size(du, samples(), "model_error_energy: du");
  return do_model_error_energy(du);
}

Vector LqOperator::apply_G(const Vector& x) const {
  Vector out;
  apply_G(x, out);
  return out;
}

Vector LqOperator::control(const Vector& z_hat) const {
  Vector out;
  control(z_hat, out);
  return out;
}

Vector LqOperator::solve_S(const Vector& v) const {
  Vector out;
  solve_S(v, out);
  return out;
}

void LqWeights::validate(Eigen::Index n) const {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
  if (W_z) {
    require_matrix(*W_z, n, n, "W_z");
  } else {
    require_positive(zeta, "zeta");
  }
  if (W_u_inv) require_matrix(*W_u_inv, n, n, "W_u^-1");
  if (W_u_inv && H) throw InvalidArgument("W_u^-1 is given both as a matrix and as a filter H");
  if (Delta_G) {
    require_matrix(*Delta_G, n, n, "Delta_G");
  } else {
    require_non_negative(delta_g, "delta_g");
  }
}

namespace {

/// Dense lifted matrices. Two cases:
///  - W_z = zeta I and W_u^-1 = H H^T (or I): S = I + zeta F F^T with F = G H, symmetric
///    positive definite, so one symmetric rank-n update and a Cholesky factorisation; the
///    control -zeta H F^T z is two triangular products and M is never formed.
///  - any explicit W_z or W_u^-1: M = W_u^-1 G^T W_z and an LU factorisation of S = I + G M.
class DenseLq final : public LqOperator {
 public:
  DenseLq(Matrix G, const TransferFunction* g, const LqWeights& w) : G_(std::move(G)) {
    const Eigen::Index n = G_.rows();
    require_matrix(G_, n, n, "G");
    w.validate(n);
    if (!w.W_z && !w.W_u_inv) {
      zeta_ = w.zeta;
      if (w.H) H_ = w.H->lifted(n);
      // F = G H: the lifted series system when G is a filter, a triangular product otherwise.
      if (g && w.H) {
        F_ = g->series(*w.H).lifted(n);
      } else if (w.H) {
        F_ = G_ * H_.triangularView<Eigen::Lower>();
      } else {
        F_ = G_;
      }
      Matrix S = Matrix::Identity(n, n);
      S.selfadjointView<Eigen::Lower>().rankUpdate(F_, zeta_);
      S_llt_.compute(S);
      if (S_llt_.info() != Eigen::Success)
        throw InvalidArgument("I + G W_u^-1 G^T W_z is not positive definite");
    } else {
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
    }
    if (w.Delta_G) GD_ = G_ * *w.Delta_G;
    delta_g_ = w.delta_g;
  }

  Eigen::Index samples() const override { return G_.rows(); }
  Backend backend() const override { return Backend::dense; }
  void do_apply_G(const Vector& x, Vector& out) const override { out.noalias() = G_ * x; }
  void do_control(const Vector& z_hat, Vector& out) const override {
    if (M_.size()) {
      out.noalias() = -(M_ * z_hat);
      return;
    }
    out.noalias() = F_.transpose() * z_hat;
    if (H_.size()) H_.triangularView<Eigen::Lower>().applyThisOnTheLeft(out);
    out *= -zeta_;
  }
  void do_solve_S(const Vector& v, Vector& out) const override {
    if (M_.size()) {
      out = S_lu_.solve(v);
    } else {
      out = v;
      S_llt_.solveInPlace(out);
    }
  }
  double do_model_error_energy(const Vector& du) const override {
    return GD_.size() ? (GD_ * du).squaredNorm() : delta_g_ * delta_g_ * (G_ * du).squaredNorm();
  }

 private:
  Matrix G_;
  // Scaled-identity W_z with W_u^-1 = H H^T:
  double zeta_ = 0.0;
  Matrix H_, F_;
  Eigen::LLT<Matrix> S_llt_;
  // Explicit weight matrices:
  Matrix M_;
  Eigen::PartialPivLU<Matrix> S_lu_;
  Matrix GD_;  // G Delta_G when Delta_G is a matrix
  double delta_g_ = 0.0;
};

}  // namespace

LqOperatorPtr make_dense_lq(const Matrix& G, const LqWeights& weights) {
  return std::make_shared<DenseLq>(G, nullptr, weights);
}

LqOperatorPtr make_dense_lq(const TransferFunction& G, const LqWeights& weights, Eigen::Index n) {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
  return std::make_shared<DenseLq>(G.lifted(n), &G, weights);
}

}  // namespace ilc
