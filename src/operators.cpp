#include "ilc/operators.hpp"

#include <cmath>

#include "ilc/lifted.hpp"

namespace ilc {
namespace {

void require_samples(Eigen::Index n) {
  require(n >= 2, "samples n", static_cast<double>(n), "at least 2");
}

class MatrixOperator final : public SignalOperator {
 public:
  explicit MatrixOperator(Matrix m) : m_(std::move(m)) {
    require_samples(m_.rows());
    require_matrix(m_, m_.rows(), m_.rows(), "operator matrix");
  }
  Eigen::Index samples() const override { return m_.rows(); }
  Vector apply(const Vector& x) const override { return m_ * x; }
  Matrix matrix() const override { return m_; }

 private:
  Matrix m_;
};

class CausalFilter final : public SignalOperator {
 public:
  CausalFilter(TransferFunction f, Eigen::Index n) : f_(std::move(f)), n_(n) { require_samples(n); }
  Eigen::Index samples() const override { return n_; }
  Vector apply(const Vector& x) const override { return f_.filter(x); }
  Matrix matrix() const override { return f_.lifted(n_); }

 private:
  TransferFunction f_;
  Eigen::Index n_;
};

class ZeroPhaseFilter final : public SignalOperator {
 public:
  ZeroPhaseFilter(TransferFunction h, Eigen::Index n) : h_(std::move(h)), n_(n) {
    require_samples(n);
  }
  Eigen::Index samples() const override { return n_; }
  // H H^T x: the time-reversed pass first (H^T), then the causal pass (H).
  Vector apply(const Vector& x) const override { return h_.filter(h_.filter_adjoint(x)); }
  Matrix matrix() const override { return zero_phase_matrix(h_, n_); }

 private:
  TransferFunction h_;
  Eigen::Index n_;
};

class ShiftedFilter final : public SignalOperator {
 public:
  ShiftedFilter(double gain, int shift, TransferFunction f, Eigen::Index n)
      : gain_(gain), shift_(shift), f_(std::move(f)), n_(n) {
    require_samples(n);
    require_finite(gain, "L gain");
  }
  Eigen::Index samples() const override { return n_; }
  // (L e)(t) = gain * (f e)(t + shift), zero where t + shift is outside the trial.
  Vector apply(const Vector& x) const override {
    const Vector w = f_.filter(x);
    Vector out = Vector::Zero(n_);
    for (Eigen::Index t = 0; t < n_; ++t) {
      const Eigen::Index j = t + shift_;
      if (j >= 0 && j < n_) out[t] = gain_ * w[j];
    }
    return out;
  }
  Matrix matrix() const override { return shifted_matrix(gain_, shift_, n_) * f_.lifted(n_); }

 private:
  double gain_;
  int shift_;
  TransferFunction f_;
  Eigen::Index n_;
};

}  // namespace

SignalOperatorPtr matrix_operator(Matrix m) {
  return std::make_shared<MatrixOperator>(std::move(m));
}

SignalOperatorPtr causal_filter(TransferFunction f, Eigen::Index n) {
  return std::make_shared<CausalFilter>(std::move(f), n);
}

SignalOperatorPtr zero_phase_filter(TransferFunction h, Eigen::Index n) {
  return std::make_shared<ZeroPhaseFilter>(std::move(h), n);
}

SignalOperatorPtr shifted_filter(double gain, int shift, Eigen::Index n) {
  return shifted_filter(gain, shift, TransferFunction::gain(1.0), n);
}

SignalOperatorPtr shifted_filter(double gain, int shift, TransferFunction f, Eigen::Index n) {
  return std::make_shared<ShiftedFilter>(gain, shift, std::move(f), n);
}

}  // namespace ilc
