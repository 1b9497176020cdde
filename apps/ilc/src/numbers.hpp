// Number formatting and parsing that round-trips doubles exactly (std::to_chars shortest form,
// std::from_chars; the signal files' writer the same bytes from libfmt's Dragonbox digits).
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
/// The bytes are those of std::to_chars(first, last, v) (ilc::format_value_to), made about twice
/// as fast: the shortest digits come from Dragonbox (libfmt's fmt::detail::dragonbox::to_decimal,
/// which like libstdc++'s Ryu gives the shortest digits nearest to v), laid out as the standard's
/// plain to_chars does: fixed or scientific, whichever is shorter, fixed on a tie; a fixed
/// integer that the shortest digits end in zeros ("1.2e+21" written as 22 digits) is the exact
/// value of v, as libstdc++ prints it. May write anywhere in [first, first + format_value_max).
/// tests/test_csv.cpp compares it with std::to_chars on millions of values.
char* write_number(char* first, double v);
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
