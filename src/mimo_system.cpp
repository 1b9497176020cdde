#include "ilc/mimo_system.hpp"

#include <cassert>
#include <cmath>
#include <string>
#include <utility>

#include "dense_model.hpp"
#include "filter_kernels.hpp"
#include "ilc/analysis.hpp"

namespace ilc {
namespace {

bool all_zero(const std::vector<double>& c) {
  for (double v : c)
    if (v != 0.0) return false;
  return true;
}

void require_stacked(const Vector& x, Eigen::Index channels, Eigen::Index n,
                     const std::string& what) {
  if (n < 1) throw InvalidArgument("samples n " + std::to_string(n) + " must be at least 1");
  if (x.size() != channels * n) {
    std::string message = what;
    message += " has ";
    message += std::to_string(x.size());
    message += " samples, expected ";
    message += std::to_string(channels * n);
    message += " (";
    message += std::to_string(channels);
    message += " channels of ";
    message += std::to_string(n);
    message += ")";
    throw InvalidArgument(message);
  }
}

void require_finite(const Matrix& X, const char* name) {
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (!std::isfinite(X(i, j))) {
        std::string message = "state space: ";
        message += name;
        message += "(";
        message += std::to_string(i);
        message += ", ";
        message += std::to_string(j);
        message += ") is ";
        message += format_value(X(i, j));
        message += ", expected a finite number";
        throw InvalidArgument(message);
      }
}

void require_rows(const Matrix& X, const char* name, Eigen::Index rows, const char* of) {
  if (X.rows() != rows) {
    std::string message = "state space: ";
    message += name;
    message += " has ";
    message += std::to_string(X.rows());
    message += " rows, expected ";
    message += std::to_string(rows);
    message += " (";
    message += of;
    message += ")";
    throw InvalidArgument(message);
  }
}

void require_cols(const Matrix& X, const char* name, Eigen::Index cols, const char* of) {
  if (X.cols() != cols) {
    std::string message = "state space: ";
    message += name;
    message += " has ";
    message += std::to_string(X.cols());
    message += " columns, expected ";
    message += std::to_string(cols);
    message += " (";
    message += of;
    message += ")";
    throw InvalidArgument(message);
  }
}

/// Coefficients 1, a_1, ..., a_r of det(I - A q^-1) = q^-r det(qI - A), by the Faddeev-LeVerrier
/// recursion: M_0 = 0, a_0 = 1; M_k = A M_{k-1} + a_{k-1} I, a_k = -tr(A M_k) / k.
std::vector<double> characteristic_polynomial(const Matrix& A) {
  const Eigen::Index r = A.rows();
  std::vector<double> a(static_cast<std::size_t>(r) + 1, 0.0);
  a[0] = 1.0;
  Matrix M = Matrix::Zero(r, r);
  for (Eigen::Index k = 1; k <= r; ++k) {
    M = A * M;
    M.diagonal().array() += a[static_cast<std::size_t>(k - 1)];
    a[static_cast<std::size_t>(k)] = -(A * M).trace() / static_cast<double>(k);
  }
  return a;
}

// G as its entries' filters: one causal (adjoint: anti-causal) pass per nonzero entry.
class StructuredMimoModel final : public ModelOperator {
 public:
  StructuredMimoModel(const TransferMatrix& G, Eigen::Index n) : m_(G.outputs()), n_(n) {
    for (int i = 0; i < m_; ++i)
      for (int j = 0; j < m_; ++j)
        if (!all_zero(G(i, j).num()))
          entries_.push_back({i, j, detail::padded(G(i, j).num(), G(i, j).den())});
  }
  Eigen::Index samples() const override { return m_ * n_; }
  Backend backend() const override { return Backend::structured; }

 private:
  struct Entry {
    int row, col;
    detail::Polynomials p;
  };
  void run(const Vector& x, Vector& out, bool adjoint) const {
    out.setZero(m_ * n_);
    Vector y(n_);
    for (const Entry& e : entries_) {
      const int from = adjoint ? e.row : e.col;
      const int to = adjoint ? e.col : e.row;
      detail::filter(e.p, x.data() + from * n_, y.data(), n_, adjoint);
      out.segment(to * n_, n_) += y;
    }
  }
  void do_apply(const Vector& x, Vector& out) const override { run(x, out, false); }
  void do_apply_adjoint(const Vector& x, Vector& out) const override { run(x, out, true); }

  int m_;
  Eigen::Index n_;
  std::vector<Entry> entries_;
};

}  // namespace

Eigen::Map<const Matrix> stacked(const Vector& x, Eigen::Index n) {
  assert(n > 0 && x.size() % n == 0);
  return {x.data(), n, x.size() / n};
}

Eigen::Map<Matrix> stacked(Vector& x, Eigen::Index n) {
  assert(n > 0 && x.size() % n == 0);
  return {x.data(), n, x.size() / n};
}

TransferMatrix::TransferMatrix(std::vector<std::vector<TransferFunction>> entries)
    : entries_(std::move(entries)) {
  if (entries_.empty()) throw InvalidArgument("transfer has no rows, expected at least one");
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].empty()) {
      throw InvalidArgument("transfer row " + std::to_string(i) +
                            " is empty, expected at least one entry");
    }
    if (entries_[i].size() != entries_[0].size()) {
      std::string message = "transfer row ";
      message += std::to_string(i);
      message += " has ";
      message += std::to_string(entries_[i].size());
      message += " entries, expected ";
      message += std::to_string(entries_[0].size());
      message += " (as row 0)";
      throw InvalidArgument(message);
    }
  }
}

TransferMatrix TransferMatrix::diagonal(const std::vector<TransferFunction>& diagonal) {
  if (diagonal.empty()) throw InvalidArgument("diagonal is empty, expected at least one entry");
  const std::size_t m = diagonal.size();
  std::vector<std::vector<TransferFunction>> rows(
      m, std::vector<TransferFunction>(m, TransferFunction::gain(0.0)));
  for (std::size_t i = 0; i < m; ++i) rows[i][i] = diagonal[i];
  return TransferMatrix(std::move(rows));
}

TransferMatrix TransferMatrix::from_state_space(const Matrix& A, const Matrix& B, const Matrix& C,
                                                const Matrix& D) {
  if (A.rows() == 0) throw InvalidArgument("state space: A is empty, expected a square matrix");
  require_cols(A, "A", A.rows(), "A must be square");
  require_rows(B, "B", A.rows(), "the rows of A");
  require_cols(C, "C", A.rows(), "the rows of A");
  if (B.cols() == 0) throw InvalidArgument("state space: B has no columns, expected an input");
  if (C.rows() == 0) throw InvalidArgument("state space: C has no rows, expected an output");
  require_rows(D, "D", C.rows(), "the rows of C");
  require_cols(D, "D", B.cols(), "the columns of B");
  require_finite(A, "A");
  require_finite(B, "B");
  require_finite(C, "C");
  require_finite(D, "D");

  const Eigen::Index r = A.rows();
  const std::vector<double> a = characteristic_polynomial(A);
  // Markov parameters g(0) = D, g(t) = C A^(t-1) B for t = 1 .. r, as p x m matrices.
  std::vector<Matrix> g;
  g.reserve(static_cast<std::size_t>(r) + 1);
  g.push_back(D);
  Matrix AtB = B;
  for (Eigen::Index t = 1; t <= r; ++t) {
    g.push_back(C * AtB);
    AtB = A * AtB;
  }
  std::vector<std::vector<TransferFunction>> rows;
  for (Eigen::Index i = 0; i < C.rows(); ++i) {
    std::vector<TransferFunction> row;
    for (Eigen::Index j = 0; j < B.cols(); ++j) {
      std::vector<double> b(static_cast<std::size_t>(r) + 1, 0.0);
      for (Eigen::Index k = 0; k <= r; ++k)
        for (Eigen::Index l = 0; l <= k; ++l)
          b[static_cast<std::size_t>(k)] +=
              a[static_cast<std::size_t>(l)] * g[static_cast<std::size_t>(k - l)](i, j);
      row.emplace_back(std::move(b), a);
    }
    rows.push_back(std::move(row));
  }
  return TransferMatrix(std::move(rows));
}

const TransferFunction& TransferMatrix::operator()(int i, int j) const {
  assert(i >= 0 && i < outputs() && j >= 0 && j < inputs());
  return entries_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
}

bool TransferMatrix::decoupled() const {
  for (int i = 0; i < outputs(); ++i)
    for (int j = 0; j < inputs(); ++j)
      if (i != j && !all_zero((*this)(i, j).num())) return false;
  return true;
}

Vector TransferMatrix::filter(const Vector& u, Eigen::Index n) const {
  require_stacked(u, inputs(), n, "filter: u");
  Vector y = Vector::Zero(outputs() * n);
  for (int i = 0; i < outputs(); ++i)
    for (int j = 0; j < inputs(); ++j)
      if (!all_zero((*this)(i, j).num()))
        y.segment(i * n, n) += (*this)(i, j).filter(u.segment(j * n, n));
  return y;
}

Vector TransferMatrix::filter_adjoint(const Vector& u, Eigen::Index n) const {
  require_stacked(u, outputs(), n, "filter_adjoint: u");
  Vector y = Vector::Zero(inputs() * n);
  for (int i = 0; i < outputs(); ++i)
    for (int j = 0; j < inputs(); ++j)
      if (!all_zero((*this)(i, j).num()))
        y.segment(j * n, n) += (*this)(i, j).filter_adjoint(u.segment(i * n, n));
  return y;
}

Matrix TransferMatrix::lifted(Eigen::Index n) const {
  Matrix G = Matrix::Zero(outputs() * n, inputs() * n);
  for (int i = 0; i < outputs(); ++i)
    for (int j = 0; j < inputs(); ++j) G.block(i * n, j * n, n, n) = (*this)(i, j).lifted(n);
  return G;
}

Eigen::MatrixXcd TransferMatrix::frequency_response(double omega) const {
  Eigen::MatrixXcd R(outputs(), inputs());
  for (int i = 0; i < outputs(); ++i)
    for (int j = 0; j < inputs(); ++j) R(i, j) = ilc::frequency_response((*this)(i, j), omega);
  return R;
}

ModelOperatorPtr make_model_operator(const TransferMatrix& G, Eigen::Index n, Backend backend) {
  if (!G.square()) {
    throw InvalidArgument("model is " + std::to_string(G.outputs()) + " x " +
                          std::to_string(G.inputs()) +
                          ", expected a square transfer matrix (one output per input)");
  }
  if (n < 2) throw InvalidArgument("samples n " + std::to_string(n) + " must be at least 2");
  if (backend == Backend::dense) return detail::dense_model_operator(G.lifted(n));
  return std::make_shared<StructuredMimoModel>(G, n);
}

namespace {

class Channelwise final : public SignalOperator {
 public:
  Channelwise(SignalOperatorPtr op, int channels) : op_(std::move(op)), channels_(channels) {}
  Eigen::Index samples() const override { return channels_ * op_->samples(); }
  Vector apply(const Vector& x) const override {
    const Eigen::Index n = op_->samples();
    Vector out(samples());
    for (int j = 0; j < channels_; ++j) out.segment(j * n, n) = op_->apply(x.segment(j * n, n));
    return out;
  }
  Matrix matrix() const override {
    const Eigen::Index n = op_->samples();
    const Matrix block = op_->matrix();
    Matrix out = Matrix::Zero(samples(), samples());
    for (int j = 0; j < channels_; ++j) out.block(j * n, j * n, n, n) = block;
    return out;
  }

 private:
  SignalOperatorPtr op_;
  int channels_;
};

}  // namespace

SignalOperatorPtr channelwise(SignalOperatorPtr op, int channels) {
  if (!op) throw InvalidArgument("channelwise needs an operator, got none");
  require_at_least(channels, "channels", 1);
  if (channels == 1) return op;
  return std::make_shared<Channelwise>(std::move(op), channels);
}

}  // namespace ilc
