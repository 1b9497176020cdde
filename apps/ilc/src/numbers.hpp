// Number formatting and parsing that round-trips doubles exactly (std::to_chars shortest form,
// std::from_chars).
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace ilc::app {

/// The shortest decimal form that reads back to the same double ("1e-06", "0.1", "-3").
std::string format_number(double v);
/// Appends format_number(v) to out without a temporary string.
void append_number(std::string& out, double v);
/// Parses the whole of text (an optional leading '+' allowed) as a double; nullopt when text
/// is not a number. Non-finite values ("nan", "inf") parse; callers check finiteness.
std::optional<double> parse_number(std::string_view text);
/// Parses the whole of text as a decimal integer.
std::optional<long long> parse_integer(std::string_view text);
/// JSON form of a double: format_number for finite values, null otherwise.
std::string json_number(double v);
/// A JSON string literal.
std::string json_string(std::string_view s);

}  // namespace ilc::app
