#include "npy.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <string>

#include "errors.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

constexpr std::string_view kMagic = "\x93NUMPY";
constexpr std::size_t kMaxHeaderBytes = std::size_t{1} << 16;
constexpr const char* kExpectedHeader =
    "the dictionary numpy writes: {'descr': ..., 'fortran_order': ..., 'shape': (...)}";

std::string quoted(std::string_view s) {
  constexpr std::size_t max_len = 40;
  std::string out(1, '\'');
  out += escape_for_message(s.substr(0, max_len));
  if (s.size() > max_len) out += "...";
  out += '\'';
  return out;
}

// ---------------------------------------------------------------------------------------------
// The header: a Python literal (dict, tuple, list, str, int, True/False/None), parsed strictly.
// ---------------------------------------------------------------------------------------------

struct Literal {
  enum class Kind { string, integer, boolean, none, tuple, list, dict };
  Kind kind = Kind::none;
  std::string text;            // string
  long long integer = 0;       // integer
  bool boolean = false;        // boolean
  std::vector<Literal> items;  // tuple, list; dict: key, value, key, value, ...
};

class LiteralParser {
 public:
  LiteralParser(std::string_view text, const std::string& source) : s_(text), source_(source) {}

  Literal parse() {
    Literal v = value(0);
    skip();
    if (pos_ != s_.size()) fail("unexpected " + quoted(s_.substr(pos_, 1)));
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source_ + ": header at byte " + std::to_string(pos_) + ": " + what +
                     ", expected " + kExpectedHeader);
  }
  void skip() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }
  bool eat(char c) {
    skip();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool word(std::string_view w) {
    if (s_.substr(pos_, w.size()) != w) return false;
    pos_ += w.size();
    return true;
  }

  Literal value(int depth) {
    if (depth > 8) fail("nested too deeply");
    skip();
    if (pos_ == s_.size()) fail("unexpected end");
    Literal v;
    const char c = s_[pos_];
    if (c == '\'' || c == '"') {
      v.kind = Literal::Kind::string;
      v.text = string_body(c);
    } else if (c >= '0' && c <= '9') {
      v.kind = Literal::Kind::integer;
      v.integer = integer();
    } else if (word("True")) {
      v.kind = Literal::Kind::boolean;
      v.boolean = true;
    } else if (word("False")) {
      v.kind = Literal::Kind::boolean;
    } else if (word("None")) {
      v.kind = Literal::Kind::none;
    } else if (c == '(' || c == '[') {
      v.kind = c == '(' ? Literal::Kind::tuple : Literal::Kind::list;
      ++pos_;
      sequence(c == '(' ? ')' : ']', depth, v.items, false);
    } else if (c == '{') {
      v.kind = Literal::Kind::dict;
      ++pos_;
      sequence('}', depth, v.items, true);
    } else {
      fail("unexpected " + quoted(s_.substr(pos_, 1)));
    }
    return v;
  }

  void sequence(char close, int depth, std::vector<Literal>& items, bool dict) {
    while (true) {
      if (eat(close)) return;
      items.push_back(value(depth + 1));
      if (dict) {
        if (items.back().kind != Literal::Kind::string)
          fail("a dictionary key that is not a string");
        if (!eat(':')) fail("missing ':' after a dictionary key");
        items.push_back(value(depth + 1));
      }
      if (eat(close)) return;
      if (!eat(',')) fail("missing ',' or the closing '" + std::string(1, close) + "'");
    }
  }

  std::string string_body(char quote) {
    const std::size_t start = ++pos_;
    while (pos_ < s_.size() && s_[pos_] != quote) {
      if (s_[pos_] == '\\') fail("an escape sequence in a string (not supported)");
      ++pos_;
    }
    if (pos_ == s_.size()) fail("an unterminated string");
    return std::string(s_.substr(start, pos_++ - start));
  }

  long long integer() {
    long long v = 0;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') {
      const int d = s_[pos_++] - '0';
      if (v > (std::numeric_limits<long long>::max() - d) / 10) fail("an integer out of range");
      v = v * 10 + d;
    }
    if (pos_ < s_.size() && s_[pos_] == 'L') ++pos_;  // Python 2 writes (3L,)
    return v;
  }

  std::string_view s_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

std::string shape_text(const std::vector<long long>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + (shape.size() == 1 ? ",)" : ")");
}

// The float64 type string of a descr: '<f8' is accepted; anything else is named.
void require_float64(const std::string& descr, const std::string& where,
                     const std::string& source) {
  if (descr == "<f8") return;
  if (descr == ">f8")
    throw InputError(source + ": " + where +
                     " is big-endian float64 '>f8', expected little-endian "
                     "float64 '<f8' (numpy: a.astype('<f8'))");
  throw InputError(source + ": " + where + " has dtype " + quoted(descr) +
                   ", expected little-endian float64 '<f8' (numpy: a.astype('<f8'))");
}

double load_le(const char* p) {
  std::uint64_t bits;
  std::memcpy(&bits, p, sizeof bits);
  if constexpr (std::endian::native == std::endian::big) {
    std::uint64_t r = 0;
    for (int i = 0; i < 8; ++i) r = (r << 8) | ((bits >> (8 * i)) & 0xff);
    bits = r;
  }
  return std::bit_cast<double>(bits);
}

void store_le(char* p, double v) {
  std::uint64_t bits = std::bit_cast<std::uint64_t>(v);
  if constexpr (std::endian::native == std::endian::big) {
    std::uint64_t r = 0;
    for (int i = 0; i < 8; ++i) r = (r << 8) | ((bits >> (8 * i)) & 0xff);
    bits = r;
  }
  std::memcpy(p, &bits, sizeof bits);
}

std::uint32_t load_u32(const char* p, int bytes) {
  std::uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

}  // namespace

std::size_t npy_file_bound(const std::vector<std::string>& axes, Eigen::Index n) {
  return 12 + kMaxHeaderBytes + static_cast<std::size_t>(n) * (axes.size() + 1) * 8;
}

namespace {

/// The parsed header of an .npy file: the dictionary's three values and where the data start.
struct NpyHeader {
  Literal descr;
  bool fortran = false;
  std::vector<long long> shape;
  std::size_t data_start = 0;
};

NpyHeader read_header(std::string_view bytes, const std::string& source,
                      const std::string& expected_file) {
  if (bytes.size() < 10 || bytes.substr(0, kMagic.size()) != kMagic)
    throw InputError(source + ": not an .npy file (it does not start with \\x93NUMPY), expected " +
                     expected_file);
  const int major = static_cast<unsigned char>(bytes[6]);
  const int minor = static_cast<unsigned char>(bytes[7]);
  if ((major != 1 && major != 2 && major != 3) || minor != 0)
    throw InputError(source + ": .npy format version " + std::to_string(major) + "." +
                     std::to_string(minor) + ", expected 1.0, 2.0 or 3.0");
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  if (bytes.size() < 8 + length_bytes)
    throw InputError(source + ": truncated in the header, expected " + expected_file);
  const std::size_t header_len = load_u32(bytes.data() + 8, static_cast<int>(length_bytes));
  const std::size_t data_start = 8 + length_bytes + header_len;
  if (header_len > kMaxHeaderBytes)
    throw InputError(source + ": a header of " + std::to_string(header_len) +
                     " bytes, expected at most " + std::to_string(kMaxHeaderBytes));
  if (data_start > bytes.size())
    throw InputError(source + ": truncated in the header (" + std::to_string(bytes.size()) +
                     " bytes, the header ends at byte " + std::to_string(data_start) +
                     "), expected " + expected_file);
  const Literal header = LiteralParser(bytes.substr(8 + length_bytes, header_len), source).parse();

  // The dictionary: exactly descr, fortran_order and shape.
  if (header.kind != Literal::Kind::dict)
    throw InputError(source + ": the header is not a dictionary, expected " + kExpectedHeader);
  const Literal* descr = nullptr;
  const Literal* fortran = nullptr;
  const Literal* shape_value = nullptr;
  for (std::size_t i = 0; i < header.items.size(); i += 2) {
    const std::string& key = header.items[i].text;
    const Literal* value = &header.items[i + 1];
    const Literal** slot = key == "descr"           ? &descr
                           : key == "fortran_order" ? &fortran
                           : key == "shape"         ? &shape_value
                                                    : nullptr;
    if (!slot)
      throw InputError(source + ": unknown header key " + quoted(key) + ", expected " +
                       kExpectedHeader);
    if (*slot)
      throw InputError(source + ": header key " + quoted(key) + " appears twice, expected " +
                       kExpectedHeader);
    *slot = value;
  }
  if (!descr || !fortran || !shape_value)
    throw InputError(source + ": header key '" +
                     std::string(!descr     ? "descr"
                                 : !fortran ? "fortran_order"
                                            : "shape") +
                     "' is missing, expected " + kExpectedHeader);
  if (fortran->kind != Literal::Kind::boolean)
    throw InputError(source + ": 'fortran_order' is not True or False");
  if (shape_value->kind != Literal::Kind::tuple)
    throw InputError(source + ": 'shape' is not a tuple of integers");
  std::vector<long long> shape;
  for (const Literal& d : shape_value->items) {
    if (d.kind != Literal::Kind::integer)
      throw InputError(source + ": 'shape' is not a tuple of integers");
    shape.push_back(d.integer);
  }

  NpyHeader h;
  h.descr = *descr;
  h.fortran = fortran->boolean;
  h.shape = std::move(shape);
  h.data_start = data_start;
  return h;
}

}  // namespace

std::vector<Eigen::VectorXd> parse_npy(std::string_view bytes, const std::string& source_raw,
                                       const std::vector<std::string>& axes, Eigen::Index n,
                                       bool all_required) {
  const std::string source = escape_for_message(source_raw);
  const std::string expected_file = "an .npy file of " + std::to_string(n) +
                                    " float64 samples per axis (" + join_for_message(axes) + ")";
  const NpyHeader h = read_header(bytes, source, expected_file);
  const Literal* descr = &h.descr;
  const std::vector<long long>& shape = h.shape;
  const std::size_t data_start = h.data_start;
  // Where each column of a row goes: the axis index, or -1 (time: read past).
  std::vector<int> field_axis;
  bool fortran_order = false;
  const long long N = n;
  const long long A = static_cast<long long>(axes.size());
  std::vector<bool> seen(axes.size(), false);
  if (descr->kind == Literal::Kind::string) {
    require_float64(descr->text, "the array", source);
    const bool one_axis = A == 1 && shape.size() == 1 && shape[0] == N;
    const bool matrix = shape.size() == 2 && shape[0] == N && shape[1] == A;
    if (!one_axis && !matrix) {
      std::string hint;
      if (shape.size() == 2 && shape[0] == A && shape[1] == N && A != N)
        hint = " (this one is axes x samples: save its transpose, a.T)";
      throw InputError(source + ": a plain array of shape " + shape_text(shape) + ", expected " +
                       shape_text({N, A}) + " (" + std::to_string(N) +
                       " samples in the job x the axes " + join_for_message(axes) +
                       " in the job's order)" + hint);
    }
    fortran_order = h.fortran && matrix;
    for (long long a = 0; a < A; ++a) field_axis.push_back(static_cast<int>(a));
    seen.assign(axes.size(), true);
  } else if (descr->kind == Literal::Kind::list) {
    if (shape.size() != 1 || shape[0] != N)
      throw InputError(source + ": a structured array of shape " + shape_text(shape) +
                       ", expected " + shape_text({N}) + " (" + std::to_string(N) +
                       " samples in the job)");
    for (const Literal& field : descr->items) {
      if (field.kind != Literal::Kind::tuple || field.items.size() < 2 ||
          field.items[0].kind != Literal::Kind::string ||
          field.items[1].kind != Literal::Kind::string)
        throw InputError(source +
                         ": a field of 'descr' that is not ('name', '<f8'), expected "
                         "one float64 field per axis (" +
                         join_for_message(axes) + ")");
      const std::string& name = field.items[0].text;
      if (field.items.size() > 2)
        throw InputError(source + ": field " + quoted(name) +
                         " has a sub-array shape, expected a scalar float64 '<f8'");
      require_float64(field.items[1].text, "field " + quoted(name), source);
      int axis = -2;
      for (std::size_t a = 0; a < axes.size(); ++a)
        if (axes[a] == name) axis = static_cast<int>(a);
      if (axis == -2 && name == "time") axis = -1;
      if (axis == -2)
        throw InputError(source + ": unknown field " + quoted(name) +
                         ", expected one of the job's axes (" + join_for_message(axes) +
                         ") or 'time'");
      if (axis >= 0) {
        if (seen[static_cast<std::size_t>(axis)])
          throw InputError(source + ": field " + quoted(name) + " appears twice");
        seen[static_cast<std::size_t>(axis)] = true;
      }
      field_axis.push_back(axis);
    }
    if (all_required)
      for (std::size_t a = 0; a < axes.size(); ++a)
        if (!seen[a])
          throw InputError(source + ": no field " + quoted(axes[a]) + " for axis " +
                           escape_for_message(axes[a]) + ", expected one float64 field per axis (" +
                           join_for_message(axes) + ")");
  } else {
    throw InputError(source +
                     ": 'descr' is neither a type string nor a list of fields, expected "
                     "'<f8' or [('axis', '<f8'), ...]");
  }

  const std::size_t fields = field_axis.size();
  const std::size_t expected = static_cast<std::size_t>(N) * fields * 8;
  const std::size_t data = bytes.size() - data_start;
  if (data < expected)
    throw InputError(source + ": truncated: " + std::to_string(data) + " bytes of data, expected " +
                     std::to_string(expected) + " (" + std::to_string(N) + " x " +
                     std::to_string(fields) + " float64)");
  if (data > expected)
    throw InputError(source + ": " + std::to_string(data - expected) +
                     " bytes after the data, expected the file to end after " + std::to_string(N) +
                     " x " + std::to_string(fields) + " float64");

  std::vector<Eigen::VectorXd> out(axes.size());
  const char* p = bytes.data() + data_start;
  for (std::size_t f = 0; f < fields; ++f) {
    const int axis = field_axis[f];
    if (axis < 0) continue;
    Eigen::VectorXd& col = out[static_cast<std::size_t>(axis)];
    col.resize(n);
    // Element (t, f) of the row-major (structured or C-order) layout, or of the column-major one.
    const std::size_t stride = fortran_order ? 8 : fields * 8;
    const char* q = p + (fortran_order ? f * static_cast<std::size_t>(N) * 8 : f * 8);
    for (Eigen::Index t = 0; t < n; ++t) {
      const double v = load_le(q + static_cast<std::size_t>(t) * stride);
      if (!std::isfinite(v)) {
        std::string index(1, '[');
        index += std::to_string(t);
        if (descr->kind == Literal::Kind::list) {
          index += "][";
          index += quoted(axes[static_cast<std::size_t>(axis)]);
        } else if (!(A == 1 && shape.size() == 1)) {
          index += ", ";
          index += std::to_string(axis);
        }
        index += ']';
        throw InputError(source + ": a" + index + " = " + format_number(v) +
                         " is not finite, expected finite numbers");
      }
      col[t] = v;
    }
  }
  return out;
}

NamedSignals parse_npy_named(std::string_view bytes, const std::string& source_raw) {
  const std::string source = escape_for_message(source_raw);
  const NpyHeader h = read_header(bytes, source, "an .npy structured array, one field per axis");
  if (h.descr.kind != Literal::Kind::list)
    throw InputError(source +
                     ": a plain array carries no axis names, expected a structured array "
                     "with one named float64 field per axis (numpy: np.rec.fromarrays([...], "
                     "names='a,b'))");
  if (h.shape.size() != 1)
    throw InputError(source + ": a structured array of shape " + shape_text(h.shape) +
                     ", expected one dimension (samples,)");
  NamedSignals out;
  for (const Literal& field : h.descr.items)
    if (field.kind == Literal::Kind::tuple && !field.items.empty() &&
        field.items[0].kind == Literal::Kind::string && field.items[0].text != "time")
      out.axes.push_back(field.items[0].text);
  if (out.axes.empty())
    throw InputError(source +
                     ": a structured array without fields (besides 'time'), expected "
                     "one named float64 field per axis");
  out.columns = parse_npy(bytes, source_raw, out.axes, static_cast<Eigen::Index>(h.shape[0]));
  return out;
}

std::string format_npy(const std::vector<std::string>& axes,
                       const std::vector<Eigen::VectorXd>& columns,
                       std::optional<double> sample_time) {
  return format_npy(axes, column_refs(columns), sample_time);
}

void stream_npy(const std::vector<std::string>& axes, const ColumnRefs& columns,
                std::optional<double> sample_time,
                const std::function<void(std::string_view)>& sink) {
  const Eigen::Index n = columns.empty() ? 0 : columns.front()->size();
  std::string descr = "[";
  const auto add_field = [&](const std::string& name) {
    for (const char c : name)
      if (c == '\'' || c == '\\' || static_cast<unsigned char>(c) < 0x20)
        throw InputError("axis name " + quoted(name) + " cannot be an .npy field name");
    descr += (descr.size() > 1 ? ", ('" : "('") + name + "', '<f8')";
  };
  if (sample_time) add_field("time");
  for (const auto& a : axes) add_field(a);
  descr += "]";
  std::string dict =
      "{'descr': " + descr + ", 'fortran_order': False, 'shape': (" + std::to_string(n) + ",), }";
  // As numpy (>= 1.24) does, room for the length to grow to 21 digits in place; then blanks and a
  // final newline so that the data start at a multiple of 64 bytes.
  dict.append(21 - std::min<std::size_t>(21, std::to_string(n).size()), ' ');
  const bool v1 = dict.size() + 1 + 64 <= 0xffff;  // the padded length fits in 16 bits
  const std::size_t preamble = v1 ? 10 : 12;
  const std::size_t total = (preamble + dict.size() + 1 + 63) / 64 * 64;
  dict.append(total - preamble - dict.size() - 1, ' ');
  dict += '\n';

  std::string header;
  header += kMagic;
  header += static_cast<char>(v1 ? 1 : 2);
  header += '\0';
  const std::size_t len = dict.size();
  for (std::size_t i = 0; i < (v1 ? 2u : 4u); ++i)
    header += static_cast<char>((len >> (8 * i)) & 0xff);
  header += dict;
  sink(header);

  // The rows, interleaved block by block into one reused buffer (1 MiB), not into a copy of
  // the whole file: at n = 1e6 x 3 axes that is 24 MB of fresh memory fewer.
  const std::size_t fields = axes.size() + (sample_time ? 1 : 0);
  if (fields == 0) return;
  const Eigen::Index block = std::max<Eigen::Index>(1, (Eigen::Index{1} << 17) / fields);
  std::string buffer(static_cast<std::size_t>(std::min(n, block)) * fields * 8, '\0');
  for (Eigen::Index from = 0; from < n; from += block) {
    const Eigen::Index to = std::min(n, from + block);
    char* p = buffer.data();
    for (Eigen::Index t = from; t < to; ++t) {
      if (sample_time) {
        store_le(p, static_cast<double>(t) * *sample_time);
        p += 8;
      }
      for (const Eigen::VectorXd* c : columns) {
        store_le(p, (*c)[t]);
        p += 8;
      }
    }
    sink(std::string_view(buffer.data(), static_cast<std::size_t>(p - buffer.data())));
  }
}

std::string format_npy(const std::vector<std::string>& axes, const ColumnRefs& columns,
                       std::optional<double> sample_time) {
  std::string out;
  stream_npy(axes, columns, sample_time, [&](std::string_view part) { out += part; });
  return out;
}

}  // namespace ilc::app
