// Number formatting and parsing that round-trips doubles exactly (std::to_chars shortest form,
// std::from_chars).
#pragma once

#include <ilc/types.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ilc::app {

/// The shortest decimal form that reads back to the same double ("1e-06", "0.1", "-3"): the
/// library's ilc::format_value, the one formatter of the project.
std::string format_number(double v);
/// Appends format_number(v) to out without a temporary string (ilc::format_value_to).
void append_number(std::string& out, double v);
/// format_number(v) written to [first, first + ilc::format_value_max); returns one past the end.
inline char* write_number(char* first, double v) { return ilc::format_value_to(first, v); }
/// Parses the whole of text (one optional sign: "+1", "-1"; never "+-1") as a decimal double;
/// nullopt when text is not a number. Non-finite values ("nan", "inf") parse; callers check
/// finiteness.
std::optional<double> parse_number(std::string_view text);
/// Parses the whole of text as a decimal integer (no "0x1", no "1e3"); nullopt when it is not
/// one or is out of the range of long long.
std::optional<long long> parse_integer(std::string_view text);
/// JSON form of a double: format_number for finite values, null otherwise.
std::string json_number(double v);
/// A JSON string literal.
std::string json_string(std::string_view s);
/// Text from a file or the user made safe for a one-line message: control bytes (NUL, tab,
/// newline, escape, DEL, ...) become \xNN; everything else, UTF-8 included, is kept. Escaping
/// twice gives the same text as once, so a reader's message may be escaped again by main.
std::string escape_for_message(std::string_view s);
/// Names (axes, columns, fields) for a message: each escaped, separated by ", ".
std::string join_for_message(const std::vector<std::string>& names);

}  // namespace ilc::app
