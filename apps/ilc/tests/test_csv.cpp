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
