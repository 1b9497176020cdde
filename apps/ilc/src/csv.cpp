#include "csv.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <memory>
#include <thread>

#include "errors.hpp"
#include "files.hpp"
#include "matfile.hpp"
#include "npy.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && (is_blank(s.front()) || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (is_blank(s.back()) || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// A value from the file, quoted for a message: at most 40 bytes of it, control bytes escaped.
std::string shown(std::string_view s) {
  constexpr std::size_t max_len = 40;
  std::string out = escape_for_message(s.substr(0, max_len));
  if (s.size() > max_len) out += "...";
  return "'" + out + "'";
}

// Column of position p within the line starting at line_start (1-based).
std::size_t column_of(const char* line_start, const char* p) {
  return static_cast<std::size_t>(p - line_start) + 1;
}

unsigned worker_count(Eigen::Index n) {
  if (n < 50000) return 1;
  return std::clamp(std::thread::hardware_concurrency(), 1u, 8u);
}

// Narrows the field [a, b) to its number: blanks around it and a leading '+' dropped. False
// when a second sign follows the '+' ("+-0.001", "++1"): from_chars would take the '-'.
bool trim_number(const char*& a, const char*& b) {
  while (a < b && is_blank(*a)) ++a;
  while (b > a && is_blank(b[-1])) --b;
  if (a < b && *a == '+') {
    ++a;
    if (a < b && (*a == '-' || *a == '+')) return false;
  }
  return true;
}

// Parses one well-formed line of ncols numbers into dest at row; false on anything unusual.
bool parse_line_fast(const char* f, const char* line_end, std::size_t ncols,
                     const std::vector<double*>& dest, Eigen::Index row) {
  if (line_end > f && line_end[-1] == '\r') --line_end;
  for (std::size_t c = 0; c < ncols; ++c) {
    const char* fe =
        static_cast<const char*>(std::memchr(f, ',', static_cast<std::size_t>(line_end - f)));
    if (!fe) fe = line_end;
    if ((fe == line_end) != (c + 1 == ncols)) return false;
    const char* a = f;
    const char* b = fe;
    if (!trim_number(a, b)) return false;
    double v = 0.0;
    auto res = std::from_chars(a, b, v);
    if (a == b || res.ec != std::errc() || res.ptr != b || !std::isfinite(v)) return false;
    if (dest[c]) dest[c][row] = v;
    f = fe + 1;
  }
  return true;
}

// The data rows of a large file, parsed by several threads. Returns false when the rows are
// not exactly n well-formed lines; the sequential parser then reports the exact error.
bool parse_rows_parallel(const char* p, const char* end, Eigen::Index n, std::size_t ncols,
                         const std::vector<double*>& dest) {
  const unsigned threads = worker_count(n);
  if (threads < 2) return false;
  while (end > p && (end[-1] == '\n' || end[-1] == '\r' || is_blank(end[-1]))) --end;
  if (end == p) return false;
  std::vector<const char*> bounds{p};
  for (unsigned t = 1; t < threads; ++t) {
    const char* guess = std::max(bounds.back(), p + (end - p) * t / threads);
    const char* nl =
        static_cast<const char*>(std::memchr(guess, '\n', static_cast<std::size_t>(end - guess)));
    bounds.push_back(nl ? nl + 1 : end);
  }
  bounds.push_back(end);
  std::vector<Eigen::Index> rows(threads, 0);
  std::vector<char> ok(threads, 1);
  auto run = [&](auto&& body) {
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) pool.emplace_back(body, t);
    for (auto& th : pool) th.join();
  };
  run([&](unsigned t) {
    const char* b = bounds[t];
    const char* e = bounds[t + 1];
    rows[t] = std::count(b, e, '\n') + (t + 1 == threads && e > b ? 1 : 0);
  });
  Eigen::Index total = 0;
  std::vector<Eigen::Index> first(threads);
  for (unsigned t = 0; t < threads; ++t) first[t] = total, total += rows[t];
  if (total != n) return false;
  run([&](unsigned t) {
    const char* q = bounds[t];
    const char* e = bounds[t + 1];
    Eigen::Index row = first[t];
    while (q < e) {
      const char* eol =
          static_cast<const char*>(std::memchr(q, '\n', static_cast<std::size_t>(e - q)));
      if (!eol) eol = e;
      if (!parse_line_fast(q, eol, ncols, dest, row)) {
        ok[t] = 0;
        return;
      }
      ++row;
      q = eol + 1;
    }
  });
  return std::all_of(ok.begin(), ok.end(), [](char c) { return c != 0; });
}

}  // namespace

namespace {

// "<source>:<line>:<column>: " for messages.
struct Where {
  std::string source;
  std::string operator()(std::size_t line, std::size_t col) const {
    return source + ":" + std::to_string(line) + ":" + std::to_string(col) + ": ";
  }
};

// The header line: per CSV column the axis it holds (-1: the time column).
struct Header {
  std::vector<int> column_axis;
  std::vector<bool> seen;  // per axis
};

Header parse_header(std::string_view header, const Where& where,
                    const std::vector<std::string>& axes, bool all_required,
                    const std::string& expected_header) {
  Header h;
  h.seen.assign(axes.size(), false);
  std::size_t pos = 0;
  std::size_t col_index = 0;
  while (true) {
    std::size_t comma = header.find(',', pos);
    std::string_view raw =
        header.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos);
    std::string_view name = trim(raw);
    if (name.size() >= 2 && name.front() == '"' && name.back() == '"')
      name = name.substr(1, name.size() - 2);
    const std::size_t first = raw.find_first_not_of(" \t");
    const std::size_t col = pos + 1 + (first == std::string_view::npos ? 0 : first);
    if (parse_number(name))
      throw InputError(where(1, col) + "missing header: found the number " + shown(name) +
                       ", expected " + expected_header);
    if (name.empty())
      throw InputError(where(1, col) + "empty column name in the header, expected " +
                       expected_header);
    int axis = -2;
    if (name == "time" && col_index == 0) {
      axis = -1;
    } else {
      for (std::size_t a = 0; a < axes.size(); ++a)
        if (axes[a] == name) axis = static_cast<int>(a);
      if (axis == -2) {
        if (name == "time")
          throw InputError(where(1, col) + "column 'time' must be the first column");
        throw InputError(where(1, col) + "unknown column " + shown(name) +
                         ", expected one of the job's axes (" + join_for_message(axes) + ")");
      }
      if (h.seen[static_cast<std::size_t>(axis)])
        throw InputError(where(1, col) + "column " + shown(name) + " appears twice");
      h.seen[static_cast<std::size_t>(axis)] = true;
    }
    h.column_axis.push_back(axis);
    ++col_index;
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  for (std::size_t a = 0; a < axes.size(); ++a)
    if (!h.seen[a] && all_required)
      throw InputError(where(1, 1) + "missing column '" + escape_for_message(axes[a]) +
                       "' for axis " + escape_for_message(axes[a]) + ", expected " +
                       expected_header);
  return h;
}

// The data rows [p, end) (line 2 on): exactly n lines of ncols numbers, blank lines only at the
// end. Fast path first (several threads for large files); on anything unusual the sequential
// parser finds and reports the exact error.
void parse_rows(const char* p, const char* const end, const Where& where, Eigen::Index n,
                std::size_t ncols, const std::vector<double*>& dest) {
  if (parse_rows_parallel(p, end, n, ncols, dest)) return;
  Eigen::Index row = 0;
  std::size_t line = 1;
  while (p < end) {
    ++line;
    const char* eol =
        static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (!eol) eol = end;
    const char* line_start = p;
    const char* line_end = eol;
    if (line_end > line_start && line_end[-1] == '\r') --line_end;
    // Blank lines are allowed only at the end of the file.
    const char* q = line_start;
    while (q < line_end && is_blank(*q)) ++q;
    if (q == line_end) {
      const char* rest = eol;
      while (rest < end && (*rest == '\n' || *rest == '\r' || is_blank(*rest))) ++rest;
      if (rest == end) break;
      throw InputError(where(line, 1) + "blank line, expected " + std::to_string(ncols) +
                       " comma-separated numbers");
    }
    if (row == n)
      throw InputError(where(line, 1) + "more than " + std::to_string(n) +
                       " data rows, expected exactly " + std::to_string(n) +
                       " (samples in the job)");
    std::size_t c = 0;
    const char* f = line_start;
    while (true) {
      const char* fe = f;
      while (fe < line_end && *fe != ',') ++fe;
      if (c >= ncols)
        throw InputError(where(line, column_of(line_start, f)) + "more than " +
                         std::to_string(ncols) + " fields, expected " + std::to_string(ncols) +
                         " as in the header");
      const char* a = f;
      const char* b = fe;
      const bool single_sign = trim_number(a, b);
      const char* field = f;  // the field without its blanks, for messages
      while (field < b && is_blank(*field)) ++field;
      const std::string_view text(field, static_cast<std::size_t>(b - field));
      double v = 0.0;
      auto res = std::from_chars(a, b, v);
      if (a == b && single_sign)
        throw InputError(where(line, column_of(line_start, f)) + "empty field, expected a number");
      if (single_sign && (res.ec == std::errc::result_out_of_range ||
                          (res.ec == std::errc() && res.ptr == b && !std::isfinite(v))))
        throw InputError(where(line, column_of(line_start, field)) + "value " + shown(text) +
                         " is not finite, expected a finite number");
      if (!single_sign || res.ec != std::errc() || res.ptr != b)
        throw InputError(where(line, column_of(line_start, field)) + shown(text) +
                         " is not a number, expected a decimal number");
      if (dest[c]) dest[c][row] = v;
      ++c;
      if (fe == line_end) break;
      f = fe + 1;
    }
    if (c < ncols)
      throw InputError(where(line, column_of(line_start, line_end)) + std::to_string(c) +
                       " fields, expected " + std::to_string(ncols) + " as in the header");
    ++row;
    p = eol < end ? eol + 1 : end;
  }
  if (row < n)
    throw InputError(where(line, 1) + std::to_string(row) + " data rows, expected " +
                     std::to_string(n) + " (samples in the job)");
}

}  // namespace

std::vector<Eigen::VectorXd> parse_signals(std::string_view text, const std::string& source,
                                           const std::vector<std::string>& axes, Eigen::Index n,
                                           bool all_required) {
  const Where where{escape_for_message(source)};
  const std::string expected_header =
      "a header line naming the columns (" + join_for_message(axes) + ")";
  // A UTF-8 byte order mark is tolerated (spreadsheets write one).
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  if (trim(text).empty() || text.find_first_not_of(" \t\r\n") == std::string_view::npos)
    throw InputError(where.source + ":1:1: empty file, expected " + expected_header + " and " +
                     std::to_string(n) + " rows of numbers");

  const char* const begin = text.data();
  const char* const end = begin + text.size();
  const char* eol = static_cast<const char*>(std::memchr(begin, '\n', text.size()));
  if (!eol) eol = end;
  const Header header = parse_header(std::string_view(begin, static_cast<std::size_t>(eol - begin)),
                                     where, axes, all_required, expected_header);

  std::vector<Eigen::VectorXd> out(axes.size());
  for (std::size_t a = 0; a < axes.size(); ++a)
    if (header.seen[a]) out[a].resize(n);
  std::vector<double*> dest(header.column_axis.size(), nullptr);
  for (std::size_t c = 0; c < header.column_axis.size(); ++c)
    if (header.column_axis[c] >= 0)
      dest[c] = out[static_cast<std::size_t>(header.column_axis[c])].data();
  parse_rows(eol < end ? eol + 1 : end, end, where, n, header.column_axis.size(), dest);
  return out;
}

std::optional<SignalFormat> named_signal_format(const std::filesystem::path& path) {
  const std::filesystem::path name = path.has_filename() ? path : path.parent_path();
  std::string ext = name.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".csv") return SignalFormat::csv;
  if (ext == ".npy") return SignalFormat::npy;
  if (ext == ".mat") return SignalFormat::mat;
  return std::nullopt;
}

SignalFormat signal_format(const std::filesystem::path& path) {
  if (!path.has_filename()) return SignalFormat::csv;
  return named_signal_format(path).value_or(SignalFormat::csv);
}

const char* to_string(SignalFormat format) {
  switch (format) {
    case SignalFormat::npy:
      return "npy";
    case SignalFormat::mat:
      return "mat";
    case SignalFormat::csv:
      break;
  }
  return "csv";
}

std::optional<SignalFormat> parse_signal_format(std::string_view name) {
  for (const SignalFormat f : {SignalFormat::csv, SignalFormat::npy, SignalFormat::mat})
    if (name == to_string(f)) return f;
  return std::nullopt;
}

std::size_t signal_file_bound(const std::vector<std::string>& axes, Eigen::Index n) {
  std::size_t names = 0;
  for (const auto& a : axes) names += a.size();
  const std::size_t columns = axes.size() + 1;  // and a time column
  const std::size_t header = 4096 + 8 * (names + 8 + columns);
  return header +
         (static_cast<std::size_t>(std::max<Eigen::Index>(n, 0)) + 1) * columns * max_field_bytes;
}

std::vector<Eigen::VectorXd> read_signals(const std::filesystem::path& path,
                                          const std::vector<std::string>& axes, Eigen::Index n,
                                          bool all_required) {
  switch (signal_format(path)) {
    case SignalFormat::npy: {
      const MappedFile file(path, npy_file_bound(axes, n),
                            "an .npy file of " + std::to_string(n) + " float64 samples per axis");
      return parse_npy(file.text(), path.string(), axes, n, all_required);
    }
    case SignalFormat::mat:
      return read_mat(path, axes, n, all_required);
    case SignalFormat::csv:
      break;
  }
  const std::size_t bound = signal_file_bound(axes, n);
  const MappedFile file(path, bound,
                        "a signal file of a header and " + std::to_string(n) + " rows of at most " +
                            std::to_string(axes.size() + 1) + " numbers (" +
                            std::to_string(max_field_bytes) + " bytes a field)");
  return parse_signals(file.text(), path.string(), axes, n, all_required);
}

namespace {

// Rows [from, to) as CSV lines.
void format_rows(std::string& out, const ColumnRefs& columns, std::optional<double> sample_time,
                 Eigen::Index from, Eigen::Index to) {
  out.reserve(static_cast<std::size_t>(to - from) * (columns.size() + (sample_time ? 1 : 0)) * 24);
  // One row at a time into a buffer, then appended: the shared formatter (numbers.hpp,
  // ilc::format_value_to) without a temporary string per value.
  std::vector<char> row((columns.size() + 1) * (ilc::format_value_max + 1) + 1);
  for (Eigen::Index t = from; t < to; ++t) {
    char* p = row.data();
    bool first = true;
    if (sample_time) {
      p = write_number(p, static_cast<double>(t) * *sample_time);
      first = false;
    }
    for (const auto& col : columns) {
      if (!first) *p++ = ',';
      first = false;
      p = write_number(p, (*col)[t]);
    }
    *p++ = '\n';
    out.append(row.data(), p);
  }
}

std::string header_line(const std::vector<std::string>& axes, std::optional<double> sample_time) {
  std::string header;
  if (sample_time) header += "time";
  for (std::size_t a = 0; a < axes.size(); ++a) {
    if (a > 0 || sample_time) header += ',';
    header += axes[a];
  }
  header += '\n';
  return header;
}

/// Rows per block of the streamed writer: a few MB of text per thread, reused block after
/// block, so that a 10^6-row file never needs its whole text in memory (fresh memory costs
/// page faults on the order of the formatting itself).
constexpr Eigen::Index stream_block_rows = 1 << 15;

// The CSV text in order, handed to sink in pieces: in rounds, `threads` workers format
// consecutive blocks of rows into their own reused buffers, then sink gets the blocks in order.
template <class Sink>
void stream_signals(const std::vector<std::string>& axes, const ColumnRefs& columns,
                    std::optional<double> sample_time, Sink&& sink) {
  const Eigen::Index n = columns.empty() ? 0 : columns.front()->size();
  sink(header_line(axes, sample_time));
  const unsigned threads = worker_count(n);
  std::vector<std::string> buffers(threads);
  for (Eigen::Index round = 0; round < n; round += stream_block_rows * threads) {
    auto block = [&](unsigned t) {
      const Eigen::Index from = std::min(n, round + stream_block_rows * t);
      const Eigen::Index to = std::min(n, from + stream_block_rows);
      buffers[t].clear();
      format_rows(buffers[t], columns, sample_time, from, to);
    };
    if (threads == 1) {
      block(0);
    } else {
      std::vector<std::thread> pool;
      for (unsigned t = 1; t < threads; ++t) pool.emplace_back(block, t);
      block(0);
      for (auto& th : pool) th.join();
    }
    for (const auto& b : buffers) sink(std::string_view(b));
  }
}

}  // namespace

std::string format_signals(const std::vector<std::string>& axes,
                           const std::vector<Eigen::VectorXd>& columns,
                           std::optional<double> sample_time) {
  std::string out;
  stream_signals(axes, column_refs(columns), sample_time,
                 [&](std::string_view part) { out += part; });
  return out;
}

void write_signals(const std::filesystem::path& path, const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns, std::optional<double> sample_time) {
  write_signals(path, signal_format(path), axes, columns, sample_time);
}

void write_signals(const OutputFile& out, const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns, std::optional<double> sample_time) {
  write_signals(out.target, signal_format(out.given), axes, columns, sample_time);
}

void write_signals(const std::filesystem::path& path, SignalFormat format,
                   const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns, std::optional<double> sample_time) {
  prepare_signals(path, format, axes, column_refs(columns), sample_time)->commit();
}

std::unique_ptr<AtomicFileWriter> prepare_signals(const OutputFile& out,
                                                  const std::vector<std::string>& axes,
                                                  const ColumnRefs& columns,
                                                  std::optional<double> sample_time) {
  return prepare_signals(out.target, signal_format(out.given), axes, columns, sample_time);
}

std::unique_ptr<AtomicFileWriter> prepare_signals(const std::filesystem::path& path,
                                                  SignalFormat format,
                                                  const std::vector<std::string>& axes,
                                                  const ColumnRefs& columns,
                                                  std::optional<double> sample_time) {
  auto file = std::make_unique<AtomicFileWriter>(path);
  switch (format) {
    case SignalFormat::npy:
      stream_npy(axes, columns, sample_time, [&](std::string_view part) { file->write(part); });
      break;
    case SignalFormat::mat:
      file->write(format_mat(axes, columns, sample_time));
      break;
    case SignalFormat::csv:
      stream_signals(axes, columns, sample_time, [&](std::string_view part) { file->write(part); });
      break;
  }
  file->sync();
  return file;
}

}  // namespace ilc::app
