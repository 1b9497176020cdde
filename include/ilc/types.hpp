// Common types and argument checks of the ilc library.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <stdexcept>
#include <string>

namespace ilc {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

/// Thrown for bad user input (parameters, sizes, non-finite data). The message names the
/// parameter, the bad value and what was expected. Internal invariants use assert instead.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Formats a double with enough digits to be read back exactly.
std::string format_value(double v);

/// Throws InvalidArgument("<what> <value> must be <expected>") unless ok.
void require(bool ok, const std::string& what, double value, const std::string& expected);

/// Throws unless v has `n` entries, all finite. `what` names the argument.
void require_signal(const Vector& v, Eigen::Index n, const std::string& what);

/// Throws unless m is rows x cols with all entries finite.
void require_matrix(const Matrix& m, Eigen::Index rows, Eigen::Index cols, const std::string& what);

}  // namespace ilc
