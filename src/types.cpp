#include "ilc/types.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

namespace ilc {

InvalidArgument::InvalidArgument(const std::string& message)
    : std::invalid_argument(message), detail_(message) {}

InvalidArgument::InvalidArgument(std::string parameter, std::string detail)
    : std::invalid_argument(parameter + detail),
      parameter_(std::move(parameter)),
      detail_(std::move(detail)) {}

InvalidArgument InvalidArgument::with_prefix(std::string_view prefix) const {
  if (parameter_.empty()) return InvalidArgument(std::string(prefix) + detail_);
  return InvalidArgument(std::string(prefix) + parameter_, detail_);
}

char* format_value_to(char* first, double v) {
  return std::to_chars(first, first + format_value_max, v).ptr;
}

std::string format_value(double v) {
  char buf[format_value_max];
  return std::string(buf, format_value_to(buf, v));
}

namespace {

[[noreturn]] void fail(std::string_view name, double value, std::string expected) {
  throw InvalidArgument(std::string(name), " " + format_value(value) + " must be " + expected);
}

std::string bound_text(double v) { return format_value(v); }

}  // namespace

void require(bool ok, const std::string& what, double value, const std::string& expected) {
  if (!ok) fail(what, value, expected);
}

void require_finite(double x, std::string_view name, std::string_view expected) {
  if (!std::isfinite(x)) fail(name, x, std::string(expected));
}

void require_positive(double x, std::string_view name, std::string_view noun) {
  if (!(std::isfinite(x) && x > 0.0)) fail(name, x, "a finite " + std::string(noun) + " > 0");
}

void require_non_negative(double x, std::string_view name, std::string_view noun) {
  if (!(std::isfinite(x) && x >= 0.0)) fail(name, x, "a finite " + std::string(noun) + " >= 0");
}

void require_in(double x, std::string_view name, Bound lo, Bound hi, std::string_view suffix) {
  const bool above = lo.inclusive ? x >= lo.value : x > lo.value;
  const bool below = hi.inclusive ? x <= hi.value : x < hi.value;
  if (above && below) return;  // NaN fails both
  std::string expected = "in ";
  expected += lo.inclusive ? '[' : '(';
  expected += bound_text(lo.value);
  expected += ", ";
  expected += bound_text(hi.value);
  expected += hi.inclusive ? ']' : ')';
  if (!suffix.empty()) {
    expected += ' ';
    expected += suffix;
  }
  fail(name, x, expected);
}

void require_at_least(long long x, std::string_view name, long long min,
                      std::string_view expected) {
  if (x >= min) return;
  throw InvalidArgument(std::string(name), " " + std::to_string(x) + " must be " +
                                               (expected.empty() ? "at least " + std::to_string(min)
                                                                 : std::string(expected)));
}

void require_size(const Vector& v, Eigen::Index n, const std::string& what) {
  if (v.size() != n) {
    throw InvalidArgument(
        what, " has " + std::to_string(v.size()) + " samples, expected " + std::to_string(n));
  }
}

void require_signal(const Vector& v, Eigen::Index n, const std::string& what) {
  require_size(v, n, what);
  // One vectorised pass without an early exit decides (0 x is 0 for every finite x, NaN for an
  // infinity or a NaN, and a NaN survives the sum); only a signal that fails is scanned again
  // for its first bad sample. At n = 1e6 this halves the cost of the checks of every step.
  if (!std::isnan((v.array() * 0.0).sum())) return;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      throw InvalidArgument(what, " sample " + std::to_string(i) + " is " + format_value(v[i]) +
                                      ", expected a finite number");
    }
  }
}

void require_matrix(const Matrix& m, Eigen::Index rows, Eigen::Index cols,
                    const std::string& what) {
  if (m.rows() != rows || m.cols() != cols) {
    throw InvalidArgument(what, " is " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                                    ", expected " + std::to_string(rows) + "x" +
                                    std::to_string(cols));
  }
  for (Eigen::Index j = 0; j < cols; ++j) {
    for (Eigen::Index i = 0; i < rows; ++i) {
      if (!std::isfinite(m(i, j))) {
        throw InvalidArgument(what, " entry (" + std::to_string(i) + ", " + std::to_string(j) +
                                        ") is " + format_value(m(i, j)) +
                                        ", expected a finite number");
      }
    }
  }
}

bool same_values(const Matrix& a, const Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

bool same_values(const Vector& a, const Vector& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

bool bitwise_equal(const Vector& a, const Vector& b) {
  return a.size() == b.size() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(),
                                       static_cast<std::size_t>(a.size()) * sizeof(double)) == 0);
}

}  // namespace ilc
