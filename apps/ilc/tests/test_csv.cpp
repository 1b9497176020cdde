// Unit tests of the signal files: exact round trips and the time column.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <thread>

#include "csv.hpp"
#include "errors.hpp"
#include "files.hpp"
#include "numbers.hpp"
#include "tool.hpp"

namespace ilc::app {
namespace {

TEST(Csv, RoundTripIsBitExactForRandomDoubles) {
  std::mt19937_64 rng(3);
  std::vector<Eigen::VectorXd> cols(2, Eigen::VectorXd(2000));
  for (auto& c : cols)
    for (Eigen::Index i = 0; i < c.size(); ++i) {
      std::uint64_t bits = rng();
      double v;
      std::memcpy(&v, &bits, 8);
      c[i] = std::isfinite(v) ? v : 0.0;  // every finite bit pattern, subnormals included
    }
  cols[0][0] = -0.0;
  cols[0][1] = 5e-324;
  cols[0][2] = 1.7976931348623157e308;
  const std::string text = format_signals({"a", "b"}, cols);
  const auto back = parse_signals(text, "x.csv", {"b", "a"}, 2000);
  for (Eigen::Index i = 0; i < 2000; ++i) {
    EXPECT_EQ(std::memcmp(&back[1][i], &cols[0][i], 8), 0) << i;
    EXPECT_EQ(std::memcmp(&back[0][i], &cols[1][i], 8), 0) << i;
  }
}

TEST(Csv, WriterFormatsEveryValueAsTheOneFormatterAndShortest) {
  // The writer's text is, row by row, ilc::format_value of each value (the project's one
  // formatter); and each field is no longer than printf's %.17g and reads back to the same bits
  // with strtod (an independent parser).
  std::mt19937_64 rng(11);
  const Eigen::Index n = 3000;
  std::vector<Eigen::VectorXd> cols(3, Eigen::VectorXd(n));
  for (auto& c : cols)
    for (Eigen::Index i = 0; i < n; ++i) {
      std::uint64_t bits = rng();
      double v;
      std::memcpy(&v, &bits, 8);
      c[i] = std::isfinite(v) ? v : std::ldexp(static_cast<double>(bits % 1000), -3);
    }
  cols[1][0] = -2.2250738585072014e-308;  // the longest shortest form, 24 characters
  cols[1][1] = -0.0;
  cols[1][2] = 0.1;
  cols[2][3] = -4.9406564584124654e-324;
  const double dt = 0.001;
  std::string expected = "time,a,b,c\n";
  for (Eigen::Index t = 0; t < n; ++t) {
    expected += ilc::format_value(static_cast<double>(t) * dt);
    for (const auto& c : cols) {
      expected += ',';
      expected += ilc::format_value(c[t]);
    }
    expected += "\n";
  }
  const std::string text = format_signals({"a", "b", "c"}, cols, dt);
  ASSERT_EQ(text.size(), expected.size());
  EXPECT_TRUE(text == expected);
  std::size_t pos = text.find('\n') + 1;
  for (Eigen::Index t = 0; t < n; ++t) {
    const std::size_t eol = text.find('\n', pos);
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    std::size_t start = line.find(',') + 1;  // after the time column
    for (const auto& c : cols) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      const std::string field = line.substr(start, end - start);
      start = end + 1;
      char printf_form[40];
      std::snprintf(printf_form, sizeof printf_form, "%.17g", c[t]);
      EXPECT_LE(field.size(), std::strlen(printf_form)) << field << " vs " << printf_form;
      const double back = std::strtod(field.c_str(), nullptr);
      ASSERT_EQ(std::memcmp(&back, &c[t], 8), 0) << field;
    }
  }
  char buf[ilc::format_value_max];
  EXPECT_EQ(std::string(buf, write_number(buf, -2.2250738585072014e-308)).size(), 24u);
}

TEST(Csv, TimeColumnCrlfBomSpacesAndPlusAreAccepted) {
  const std::string text = "\xEF\xBB\xBFtime, b ,a\r\n0, 1.5 ,+2\r\n0.004,-3e-2,4\r\n\r\n";
  const auto v = parse_signals(text, "x.csv", {"a", "b"}, 2);
  EXPECT_EQ(v[0][0], 2.0);
  EXPECT_EQ(v[0][1], 4.0);
  EXPECT_EQ(v[1][0], 1.5);
  EXPECT_EQ(v[1][1], -0.03);
  const std::string out = format_signals({"a"}, {v[0]}, 0.004);
  EXPECT_EQ(out, "time,a\n0,2\n0.004,4\n");
}

TEST(Csv, TimeMustComeFirst) {
  EXPECT_THROW(parse_signals("a,time\n1,2\n1,2\n", "x.csv", {"a"}, 2), InputError);
}

TEST(Numbers, ParseAndFormat) {
  EXPECT_EQ(parse_number("1e-6"), 1e-6);
  EXPECT_EQ(parse_number("+5"), 5.0);
  EXPECT_FALSE(parse_number("5 "));
  EXPECT_FALSE(parse_number("++5"));
  EXPECT_FALSE(parse_number(""));
  EXPECT_EQ(parse_integer("12"), 12);
  EXPECT_FALSE(parse_integer("1.5"));
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(json_string("a\"b"), "\"a\\\"b\"");
}

}  // namespace
}  // namespace ilc::app

namespace ilc::app {
namespace {

// Large files take the multi-threaded path; it must agree with the sequential one exactly and
// leave error messages to it.
TEST(Csv, LargeFilesRoundTripAndReportErrorsExactly) {
  const Eigen::Index n = 120000;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> d(0.0, 1.0);
  std::vector<Eigen::VectorXd> cols(3, Eigen::VectorXd(n));
  for (auto& c : cols)
    for (Eigen::Index i = 0; i < n; ++i)
      c[i] = d(rng) * std::pow(10.0, static_cast<double>(i % 40) - 20.0);
  const std::vector<std::string> names = {"a", "b", "c"};
  std::string text = format_signals(names, cols, 0.001);
  std::string small =
      format_signals(names, {cols[0].head(10), cols[1].head(10), cols[2].head(10)}, 0.001);
  EXPECT_EQ(text.substr(0, small.size()), small);
  const auto back = parse_signals(text, "big.csv", names, n);
  for (int a = 0; a < 3; ++a)
    for (Eigen::Index i = 0; i < n; ++i)
      ASSERT_EQ(std::memcmp(&back[a][i], &cols[a][i], 8), 0) << a << " " << i;
  // Trailing blank lines are fine; a bad value deep inside is reported with its line.
  EXPECT_NO_THROW(parse_signals(text + "\n\n", "big.csv", names, n));
  std::string bad = text;
  std::size_t pos = 0;
  for (int line = 1; line < 100001; ++line) pos = bad.find('\n', pos) + 1;  // start of line 100001
  bad.insert(bad.find(',', pos) + 1, "x");
  try {
    parse_signals(bad, "big.csv", names, n);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.csv:100001:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_signals(text, "big.csv", names, n - 1), InputError);
  EXPECT_THROW(parse_signals(text, "big.csv", names, n + 1), InputError);
}

}  // namespace
}  // namespace ilc::app

namespace ilc::app {
namespace {

std::string message_of(const std::string& text, const std::vector<std::string>& axes,
                       Eigen::Index n) {
  try {
    parse_signals(text, "x.csv", axes, n);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CsvStrict, APlusFollowedByASignIsNotANumber) {
  EXPECT_EQ(message_of("a,b\n1,+-0.001\n", {"a", "b"}, 1),
            "x.csv:2:3: '+-0.001' is not a number, expected a decimal number");
  EXPECT_EQ(message_of("a\n ++1\n", {"a"}, 1),
            "x.csv:2:2: '++1' is not a number, expected a decimal number");
  EXPECT_EQ(message_of("a\n-+1\n", {"a"}, 1),
            "x.csv:2:1: '-+1' is not a number, expected a decimal number");
  EXPECT_EQ(message_of("a\n+\n", {"a"}, 1), "x.csv:2:1: empty field, expected a number");
  // One '+' is still fine, and the multi-threaded path of a large file refuses '+-' too.
  EXPECT_EQ(parse_signals("a\n+0.5\n", "x.csv", {"a"}, 1)[0][0], 0.5);
  const Eigen::Index n = 60000;
  std::string big = "a\n";
  for (Eigen::Index i = 0; i < n; ++i) big += i == 45678 ? "+-1\n" : "1\n";
  EXPECT_EQ(message_of(big, {"a"}, n),
            "x.csv:45680:1: '+-1' is not a number, expected a decimal number");
}

TEST(CsvStrict, MessagesEscapeControlBytesAndNuls) {
  const std::string header_msg =
      message_of(std::string("a,b\x01\x1b[2J\n1,2\n", 14), {"a", "b"}, 1);
  EXPECT_EQ(header_msg,
            "x.csv:1:3: unknown column 'b\\x01\\x1b[2J', expected one of the job's axes (a, b)");
  const std::string nul_msg = message_of(std::string("a,b\n1,2\0\t\r9\n", 12), {"a", "b"}, 1);
  EXPECT_EQ(nul_msg, "x.csv:2:3: '2\\x00\\x09\\x0d9' is not a number, expected a decimal number");
  for (const auto& m : {header_msg, nul_msg})
    for (char c : m) EXPECT_FALSE(static_cast<unsigned char>(c) < 0x20 || c == 0x7f) << m;
  // Axis names from the job are escaped as well.
  EXPECT_EQ(message_of("a\n1\n", {"a", "b\x07"}, 1),
            "x.csv:1:1: missing column 'b\\x07' for axis b\\x07, expected a header line naming the "
            "columns (a, b\\x07)");
  EXPECT_EQ(escape_for_message(std::string("a\\b\0\x7f\xc3\xa9", 7)), "a\\b\\x00\\x7f\xc3\xa9");
  // Idempotent: main escapes every message again.
  EXPECT_EQ(escape_for_message(escape_for_message(std::string("a\0b", 3))), "a\\x00b");
}

}  // namespace
}  // namespace ilc::app

// Bounded reads: a signal file is read up to signal_file_bound(axes, n) bytes, never more.
namespace ilc::test {
namespace {

using app::InputError;

std::string read_error(const fs::path& path, const std::vector<std::string>& axes, Eigen::Index n) {
  try {
    app::read_signals(path, axes, n);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CsvBounded, TheBoundCoversEveryWellFormedFile) {
  // The longest numbers (24 characters), a time column, CRLF: well inside the bound.
  const std::vector<std::string> axes = {"joint1", "joint2"};
  const Eigen::Index n = 1000;
  std::vector<Eigen::VectorXd> cols(2, Eigen::VectorXd::Constant(n, -2.2250738585072014e-308));
  std::string text = app::format_signals(axes, cols, 1.2345678901234567e-300);
  EXPECT_LT(text.size() * 2, app::signal_file_bound(axes, n));
  EXPECT_EQ(app::signal_file_bound(axes, n),
            4096 + 8 * (12 + 8 + 3) + 1001 * 3 * app::max_field_bytes);
}

TEST(CsvBounded, ALargerRegularFileIsRefusedBeforeReading) {
  ScratchDir dir;
  const fs::path p = dir / "huge.csv";
  write_text(p, "a\n1\n");
  fs::resize_file(p, std::uintmax_t{8} << 30);  // sparse: 8 GiB of zeros, no disk used
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = read_error(p, {"a"}, 5);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(
      msg,
      p.string() + ": larger than " + std::to_string(app::signal_file_bound({"a"}, 5)) +
          " bytes, expected a signal file of a header and 5 rows of at most 2 numbers (128 bytes "
          "a field)");
}

TEST(CsvBounded, DevZeroIsRefusedAtOnce) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = read_error("/dev/zero", {"a"}, 100000);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(msg.rfind("/dev/zero: byte 1 is a NUL, expected a signal file", 0), 0u) << msg;
}

TEST(CsvBounded, AnEndlessFifoStopsAtTheBound) {
  ScratchDir dir;
  const fs::path fifo = dir / "y.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::signal(SIGPIPE, SIG_IGN);
  std::thread writer([&] {
    int fd = ::open(fifo.c_str(), O_WRONLY);
    if (fd < 0) return;
    const std::string header = "a\n", row = "1\n";
    if (::write(fd, header.data(), header.size()) < 0) return;
    std::string chunk;
    for (int i = 0; i < 4096; ++i) chunk += row;
    while (::write(fd, chunk.data(), chunk.size()) > 0) {
    }
    ::close(fd);
  });
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = read_error(fifo, {"a"}, 1000);
  writer.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(msg.rfind(fifo.string() + ": larger than " +
                          std::to_string(app::signal_file_bound({"a"}, 1000)) + " bytes",
                      0),
            0u)
      << msg;
}

TEST(CsvBounded, FifoWithAFileIsReadLikeTheFile) {
  ScratchDir dir;
  const fs::path fifo = dir / "y.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    int fd = ::open(fifo.c_str(), O_WRONLY);
    const std::string text = "a,b\n1,2\n3,4\n";
    if (fd >= 0 && ::write(fd, text.data(), text.size()) > 0) ::close(fd);
  });
  const auto v = app::read_signals(fifo, {"a", "b"}, 2);
  writer.join();
  EXPECT_EQ(v[0][1], 3.0);
  EXPECT_EQ(v[1][1], 4.0);
}

TEST(CsvBounded, ToolRefusesDevZeroAsMeasuredOrReferenceWithinASecond) {
  ScratchDir dir;
  write_text(dir / "job.yaml",
             "samples: 5\naxes:\n  - name: joint1\n    algorithm: traditional\n    l_filter: "
             "{gain: 0.9, shift: 1}\n");
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status,
            0);
  const std::string before = read_text(dir / "s.db");
  auto t0 = std::chrono::steady_clock::now();
  auto r = run_ilc({"update", "--store", "s.db", "--measured", "/dev/zero", "--out", "u1.csv"},
                   dir.path());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(
      r.err,
      "ilc: error: /dev/zero: byte 1 is a NUL, expected a signal file of a header and 5 rows of at "
      "most 2 numbers (128 bytes a field)\n");
  EXPECT_TRUE(read_text(dir / "s.db") == before);
  EXPECT_FALSE(fs::exists(dir / "u1.csv"));

  write_text(
      dir / "job2.yaml",
      "samples: 5\naxes:\n  - name: joint1\n    reference: /dev/zero\n    algorithm: traditional\n"
      "    l_filter: {gain: 0.9, shift: 1}\n");
  t0 = std::chrono::steady_clock::now();
  r = run_ilc({"init", "job2.yaml", "--store", "s2.db", "--out", "u0b.csv"}, dir.path());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("/dev/zero: byte 1 is a NUL"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(reference of axis joint1, job2.yaml:4)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "s2.db"));
}

}  // namespace
}  // namespace ilc::test
