#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "spectrum.hpp"

namespace ilc::detail {

Eigen::VectorXcd eigenvalues(const Matrix& A) {
  return Eigen::EigenSolver<Matrix>(A, false).eigenvalues();
}

double spectral_radius(const Matrix& A) { return eigenvalues(A).cwiseAbs().maxCoeff(); }

double largest_singular_value(const Matrix& A) {
  return Eigen::BDCSVD<Matrix>(A).singularValues()(0);
}

}  // namespace ilc::detail
