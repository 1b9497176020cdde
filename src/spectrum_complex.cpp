#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "spectrum.hpp"

namespace ilc::detail {

double spectral_radius(const Eigen::MatrixXcd& A) {
  return Eigen::ComplexEigenSolver<Eigen::MatrixXcd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
}

double largest_singular_value(const Eigen::MatrixXcd& A) {
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(A).singularValues()(0);
}

}  // namespace ilc::detail
