// Eigenvalues and largest singular values of the dense maps that analysis.cpp,
// mimo_analysis.cpp and families.cpp check. Private to the library.
//
// Eigen's EigenSolver, BDCSVD, ComplexEigenSolver and JacobiSVD are among its costliest templates
// to compile (minutes at -O2 for the four): they are instantiated here, once each, in two
// translation units that compile in parallel (spectrum_real.cpp, spectrum_complex.cpp), instead
// of in every file that needs them.
#pragma once

#include "ilc/types.hpp"

namespace ilc::detail {

/// The eigenvalues of a real square matrix, in EigenSolver's order.
Eigen::VectorXcd eigenvalues(const Matrix& A);
/// max |lambda_i(A)| of a real square matrix.
double spectral_radius(const Matrix& A);
/// sigma_max(A) of a real matrix (BDCSVD, singular values only).
double largest_singular_value(const Matrix& A);

/// max |lambda_i(A)| of a complex square matrix.
double spectral_radius(const Eigen::MatrixXcd& A);
/// sigma_max(A) of a complex matrix (JacobiSVD, singular values only).
double largest_singular_value(const Eigen::MatrixXcd& A);

}  // namespace ilc::detail
