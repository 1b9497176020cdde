#include "numbers.hpp"

#include <fmt/format.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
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

/// "00" to "99": two decimal digits at a time.
constexpr char digit_pairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

void put_pair(char* p, std::uint32_t x) { std::memcpy(p, digit_pairs + 2 * x, 2); }

/// The number of decimal digits of 0 < m < 10^17 (from the bit length: 1233 / 4096 ~ log10 2).
int digit_count(std::uint64_t m) {
  static constexpr std::uint64_t pow10[] = {1,
                                            10,
                                            100,
                                            1000,
                                            10000,
                                            100000,
                                            1000000,
                                            10000000,
                                            100000000,
                                            1000000000,
                                            10000000000,
                                            100000000000,
                                            1000000000000,
                                            10000000000000,
                                            100000000000000,
                                            1000000000000000,
                                            10000000000000000,
                                            100000000000000000};
  const int t = (std::bit_width(m) * 1233) >> 12;
  return t + 1 - (m < pow10[t] ? 1 : 0);
}

/// The 8 decimal digits of x < 10^8 as the ASCII bytes of a little-endian word (the first digit
/// in the lowest byte), by lane arithmetic: x = hi 10^4 + lo in two 32-bit lanes, each lane
/// split by 100 into two 16-bit lanes, each of those by 10 into two bytes. (v * 10486) >> 20 is
/// v / 100 for v < 10^4 and (v * 103) >> 10 is v / 10 for v < 100; no lane's product reaches
/// the next lane.
std::uint64_t eight_digits(std::uint32_t x) {
  std::uint64_t v = (x / 10000) | (static_cast<std::uint64_t>(x % 10000) << 32);
  const std::uint64_t hundreds = ((v * 10486) >> 20) & 0x0000007F0000007FULL;
  v = hundreds | ((v - hundreds * 100) << 16);
  const std::uint64_t tens = ((v * 103) >> 10) & 0x000F000F000F000FULL;
  v = tens | ((v - tens * 10) << 8);
  return v + 0x3030303030303030ULL;
}

void put_word(char* p, std::uint64_t w) { std::memcpy(p, &w, 8); }

/// The n decimal digits of 0 < m < 10^n (n <= 17) to p[0, n), written as whole words (may write
/// up to p[16]): the last 8 digits, the 8 before them, and a 17th.
void put_digits(char* p, std::uint64_t m, int n) {
  const std::uint64_t low = eight_digits(static_cast<std::uint32_t>(m % 100000000));
  if (n <= 8) {
    put_word(p, low >> (8 * (8 - n)));  // little-endian: dropping the leading zeros' bytes
    return;
  }
  const auto high = static_cast<std::uint32_t>(m / 100000000);  // < 10^9
  // A 17th digit (16 or 17 digits are a coin toss for real signals: no branch): written at p[0]
  // and overwritten by the next word unless n is 17.
  const int top = n == 17 ? 1 : 0;
  p[0] = static_cast<char>('0' + high / 100000000);
  p += top;
  n -= top;
  put_word(p, eight_digits(high % 100000000) >> (8 * (16 - n)));
  put_word(p + n - 8, low);
}

/// The exact value of a double v >= 1 that is an integer, as decimal digits ending at end;
/// returns the first. (v < 10^22 where it is used, so v / 2^53 < 2^21 and it fits 128 bits.)
char* put_exact_integer(char* end, double v) {
  __extension__ typedef unsigned __int128 uint128;  // GCC and clang; -pedantic knows it so
  uint128 x;
  if (v < 18446744073709551616.0) {  // 2^64
    x = static_cast<std::uint64_t>(v);
  } else {
    int e2 = 0;
    const double m = std::frexp(v, &e2);  // v = m 2^e2, m in [0.5, 1): m 2^53 is the significand
    x = static_cast<uint128>(static_cast<std::uint64_t>(std::ldexp(m, 53))) << (e2 - 53);
  }
  do {
    *--end = static_cast<char>('0' + static_cast<int>(x % 10));
    x /= 10;
  } while (x != 0);
  return end;
}

}  // namespace

char* write_number(char* first, double v) {
  if (!std::isfinite(v) || v == 0.0) return ilc::format_value_to(first, v);  // "0", "-0", "inf"
  // Written in place, left to right; no wide read of a byte just written (that stalls the
  // store forwarding).
  char* p = first;
  *p = '-';  // kept when v < 0 (no branch: the sign of real signals is a coin toss)
  p += std::signbit(v) ? 1 : 0;
  v = std::fabs(v);
  // v = significand 10^exponent with the fewest digits that read back to v.
  const auto dec = fmt::detail::dragonbox::to_decimal(v);
  const std::uint64_t m = dec.significand;
  const int n = digit_count(m);
  const int e = dec.exponent;
  // The lengths of the two forms (without the sign): d.ddde-XX (2 or 3 exponent digits) and
  // ddd000, ddd.ddd or 0.000ddd.
  const int sci_exp = e + n - 1;
  const int abs_exp = sci_exp < 0 ? -sci_exp : sci_exp;
  const int sci_len = n + (n > 1 ? 1 : 0) + 2 + (abs_exp >= 100 ? 3 : 2);
  const int fixed_len = e >= 0 ? n + e : (-e < n ? n + 1 : 2 - e);
  if (fixed_len <= sci_len) {
    if (e > 0) {  // rare: at most 5 zeros would follow the digits (fixed_len <= sci_len)
      char exact[48];
      char* const end = exact + sizeof exact;
      const char* q = put_exact_integer(end, v);
      std::memcpy(p, q, static_cast<std::size_t>(end - q));
      return p + (end - q);
    }
    if (e == 0) {
      put_digits(p, m, n);
      return p + n;
    }
    if (-e < n) {  // ddd.ddd: the digits one place on, then the integer digits moved back
      const int int_digits = n + e;
      put_digits(p + 1, m, n);
      for (int i = 0; i < int_digits; ++i) p[i] = p[i + 1];
      p[int_digits] = '.';
      return p + n + 1;
    }
    // 0.000ddd: at most 4 zeros (fixed_len = 2 - e <= sci_len <= n + 6)
    p[0] = '0';
    p[1] = '.';
    std::memset(p + 2, '0', 8);
    put_digits(p + 2 - e - n, m, n);
    return p + 2 - e;
  }
  put_digits(p + 1, m, n);  // d.ddd: the first digit moved back over the point's place
  p[0] = p[1];
  if (n > 1) {
    p[1] = '.';
    p += n + 1;
  } else {
    p += 1;
  }
  *p++ = 'e';
  *p++ = sci_exp < 0 ? '-' : '+';
  if (abs_exp >= 100) *p++ = static_cast<char>('0' + abs_exp / 100);
  put_pair(p, static_cast<std::uint32_t>(abs_exp % 100));
  return p + 2;
}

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
