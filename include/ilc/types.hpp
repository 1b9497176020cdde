// Common types, argument checks and small shared helpers of the ilc library.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace ilc {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

/// Thrown for bad user input (parameters, sizes, non-finite data). The message names the
/// parameter, the bad value and what was expected. Internal invariants use assert instead.
///
/// When the message starts with the parameter's name (every check below builds it so),
/// parameter() returns that name and with_prefix() lets a front end say where the parameter
/// came from: `e.with_prefix("axes[0].")` turns "r_n -1 must be a finite variance > 0" into
/// "axes[0].r_n -1 must be a finite variance > 0".
class InvalidArgument : public std::invalid_argument {
 public:
  /// A message that names no single parameter (parameter() is empty).
  explicit InvalidArgument(const std::string& message);
  /// The message is `parameter + detail`; detail normally starts with a space.
  InvalidArgument(std::string parameter, std::string detail);

  /// The parameter's name as the message starts with it; empty when none.
  const std::string& parameter() const noexcept { return parameter_; }
  /// The same error with `prefix` put before the parameter's name (before the whole message
  /// when there is no parameter).
  InvalidArgument with_prefix(std::string_view prefix) const;

 private:
  std::string parameter_;
  std::string detail_;
};

/// Formats a double in the shortest form that reads back exactly (std::to_chars): 1e-09 as
/// "1e-09", 0.1 as "0.1", infinities as "inf"/"-inf", NaN as "nan". The one number formatter of
/// the library, the tool and the robot report.
std::string format_value(double v);
/// The longest text format_value gives ("-2.2250738585072014e-308" has 24 characters).
inline constexpr std::size_t format_value_max = 32;
/// format_value(v) written to [first, first + format_value_max) without allocating; returns one
/// past the last character written. For hot paths (the CSV writer's millions of values).
char* format_value_to(char* first, double v);

// ---------------------------------------------------------------------------------------------
// Range checks. Each condition and its message are one call, so that the test and the text
// cannot drift apart (Ceres's OPTION_GT). All throw InvalidArgument whose message is
// "<name> <value> must be <expected>" with the value in shortest round-trip form and
// parameter() == name; NaN fails every check.

/// One end of an interval: open(0) excludes 0, closed(1) includes 1.
struct Bound {
  double value;
  bool inclusive;
};
constexpr Bound open(double v) { return {v, false}; }
constexpr Bound closed(double v) { return {v, true}; }

/// Throws InvalidArgument("<what> <value> must be <expected>") unless ok.
void require(bool ok, const std::string& what, double value, const std::string& expected);

/// x finite. Message "... must be a finite number" (or `expected`).
/// @throws InvalidArgument when x is infinite or NaN.
void require_finite(double x, std::string_view name, std::string_view expected = "a finite number");
/// x finite and > 0. Message "... must be a finite <noun> > 0" (noun: "number", "variance").
/// @throws InvalidArgument otherwise.
void require_positive(double x, std::string_view name, std::string_view noun = "number");
/// x finite and >= 0. Message "... must be a finite <noun> >= 0".
/// @throws InvalidArgument otherwise.
void require_non_negative(double x, std::string_view name, std::string_view noun = "number");
/// x in the interval from lo to hi. Message "... must be in (0, 1]" as the bounds print, with
/// `suffix` appended after a space when given ("in (0, 1) as a fraction of Nyquist").
/// @throws InvalidArgument when x is outside the interval or NaN.
void require_in(double x, std::string_view name, Bound lo, Bound hi, std::string_view suffix = {});
/// Integer x >= min. Message "... must be at least <min>" (or `expected`).
/// @throws InvalidArgument when x < min.
void require_at_least(long long x, std::string_view name, long long min,
                      std::string_view expected = {});

/// Throws unless v has `n` entries, all finite. `what` names the argument.
/// @throws InvalidArgument "<what> has 3 samples, expected 4" or "<what> sample 2 is nan, ...".
void require_signal(const Vector& v, Eigen::Index n, const std::string& what);

/// Throws unless m is rows x cols with all entries finite.
/// @throws InvalidArgument naming the size or the first non-finite entry.
void require_matrix(const Matrix& m, Eigen::Index rows, Eigen::Index cols, const std::string& what);

/// Throws unless v has `n` entries (values unchecked: the O(1) check at operator boundaries).
/// @throws InvalidArgument "<what> has 3 samples, expected 4".
void require_size(const Vector& v, Eigen::Index n, const std::string& what);

/// Exact value equality of two vectors/matrices: same shape and every entry == (so -0 == 0 and
/// NaN != NaN). Unlike Eigen's operator==, different shapes compare unequal instead of asserting.
bool same_values(const Matrix& a, const Matrix& b);
bool same_values(const Vector& a, const Vector& b);
/// Bitwise equality: same size and the same bytes (so -0 != 0, and NaN payloads must match).
bool bitwise_equal(const Vector& a, const Vector& b);

}  // namespace ilc
