#include "ilc/lifted.hpp"

namespace ilc {

Matrix lower_toeplitz(const Vector& first_column) {
  const Eigen::Index n = first_column.size();
  Matrix m = Matrix::Zero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) m.col(j).tail(n - j) = first_column.head(n - j);
  return m;
}

Matrix zero_phase_matrix(const TransferFunction& h, Eigen::Index n) {
  const Matrix H = h.lifted(n);
  return H * H.transpose();
}

Matrix shifted_matrix(double gain, int shift, Eigen::Index n) {
  require_finite(gain, "L gain");
  Matrix L = Matrix::Zero(n, n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const Eigen::Index j = t + shift;
    if (j >= 0 && j < n) L(t, j) = gain;
  }
  return L;
}

}  // namespace ilc
