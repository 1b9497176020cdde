#include "ilc/types.hpp"

#include <charconv>
#include <cmath>

namespace ilc {

std::string format_value(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void require(bool ok, const std::string& what, double value, const std::string& expected) {
  if (!ok) throw InvalidArgument(what + " " + format_value(value) + " must be " + expected);
}

void require_signal(const Vector& v, Eigen::Index n, const std::string& what) {
  if (v.size() != n) {
    throw InvalidArgument(what + " has " + std::to_string(v.size()) + " samples, expected " +
                          std::to_string(n));
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      throw InvalidArgument(what + " sample " + std::to_string(i) + " is " + format_value(v[i]) +
                            ", expected a finite number");
    }
  }
}

void require_matrix(const Matrix& m, Eigen::Index rows, Eigen::Index cols, const std::string& what) {
  if (m.rows() != rows || m.cols() != cols) {
    throw InvalidArgument(what + " is " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                          ", expected " + std::to_string(rows) + "x" + std::to_string(cols));
  }
  for (Eigen::Index j = 0; j < cols; ++j) {
    for (Eigen::Index i = 0; i < rows; ++i) {
      if (!std::isfinite(m(i, j))) {
        throw InvalidArgument(what + " entry (" + std::to_string(i) + ", " + std::to_string(j) +
                              ") is " + format_value(m(i, j)) + ", expected a finite number");
      }
    }
  }
}

}  // namespace ilc
