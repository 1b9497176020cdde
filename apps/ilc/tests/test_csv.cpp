// Unit tests of the signal files: exact round trips and the time column.
#include <gtest/gtest.h>

#include "csv.hpp"
#include "errors.hpp"
#include "numbers.hpp"

#include <cstring>
#include <random>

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
    for (Eigen::Index i = 0; i < n; ++i) c[i] = d(rng) * std::pow(10.0, static_cast<double>(i % 40) - 20.0);
  const std::vector<std::string> names = {"a", "b", "c"};
  std::string text = format_signals(names, cols, 0.001);
  std::string small = format_signals(names, {cols[0].head(10), cols[1].head(10), cols[2].head(10)}, 0.001);
  EXPECT_EQ(text.substr(0, small.size()), small);
  const auto back = parse_signals(text, "big.csv", names, n);
  for (int a = 0; a < 3; ++a)
    for (Eigen::Index i = 0; i < n; ++i) ASSERT_EQ(std::memcmp(&back[a][i], &cols[a][i], 8), 0) << a << " " << i;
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
