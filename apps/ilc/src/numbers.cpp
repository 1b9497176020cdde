#include "numbers.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ilc/types.hpp>
#include <system_error>

namespace ilc::app {
namespace {

/// Removes one optional leading '+'. Returns false when what follows cannot start a number by
/// itself: empty, a second sign ("+-1", "++1") or a space.
bool strip_plus(std::string_view& text) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && text.front() == '-') return false;
  }
  return !text.empty() && text.front() != '+' && text.front() != ' ';
}

}  // namespace

void append_number(std::string& out, double v) {
  char buf[ilc::format_value_max];
  out.append(buf, ilc::format_value_to(buf, v));
}

std::string format_number(double v) { return ilc::format_value(v); }

std::optional<double> parse_number(std::string_view text) {
  if (!strip_plus(text)) return std::nullopt;
  double v = 0.0;
  auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  // Out-of-range values (1e999) come back as result_out_of_range: not a usable number.
  if (res.ec != std::errc() || res.ptr != text.data() + text.size()) return std::nullopt;
  return v;
}

std::optional<long long> parse_integer(std::string_view text) {
  if (!strip_plus(text)) return std::nullopt;
  long long v = 0;
  // Decimal only (base 10: "0x1" stops at 'x'); out of range is result_out_of_range.
  auto res = std::from_chars(text.data(), text.data() + text.size(), v, 10);
  if (res.ec != std::errc() || res.ptr != text.data() + text.size()) return std::nullopt;
  return v;
}

std::string json_number(double v) { return std::isfinite(v) ? format_number(v) : "null"; }

std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

std::string escape_for_message(std::string_view s) {
  static const char hex[] = "0123456789abcdef";
  std::string out;
  out.reserve(s.size());
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += ch;
    }
  }
  return out;
}

std::string join_for_message(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += ", ";
    out += escape_for_message(n);
  }
  return out;
}

}  // namespace ilc::app
