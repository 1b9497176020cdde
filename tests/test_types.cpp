// The validation helpers, the key-path prefix, format_value and parallel_for.
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;

TEST(Validate, MessagesKeepTheirForm) {
  EXPECT_EQ(error_message([] { require_positive(-1.0, "p0"); }),
            "p0 -1 must be a finite number > 0");
  EXPECT_EQ(error_message([] { require_positive(INFINITY, "r_n", "variance"); }),
            "r_n inf must be a finite variance > 0");
  EXPECT_EQ(error_message([] { require_non_negative(-1e-9, "r_delta_d", "variance"); }),
            "r_delta_d -1e-09 must be a finite variance >= 0");
  EXPECT_EQ(error_message([] { require_in(1.5, "kappa", open(0), closed(1)); }),
            "kappa 1.5 must be in (0, 1]");
  EXPECT_EQ(error_message([] { require_in(0.0, "kappa", open(0), closed(1)); }),
            "kappa 0 must be in (0, 1]");
  EXPECT_EQ(error_message(
                [] { require_in(1.0, "cutoff", open(0), open(1), "as a fraction of Nyquist"); }),
            "cutoff 1 must be in (0, 1) as a fraction of Nyquist");
  EXPECT_EQ(error_message([] { require_in(NAN, "level", closed(0), closed(1)); }),
            "level nan must be in [0, 1]");
  EXPECT_EQ(error_message([] { require_finite(-INFINITY, "L gain"); }),
            "L gain -inf must be a finite number");
  EXPECT_EQ(error_message([] { require_at_least(1, "samples n", 2); }),
            "samples n 1 must be at least 2");
  EXPECT_EQ(error_message([] { require_at_least(0, "trials", 1, "a count >= 1"); }),
            "trials 0 must be a count >= 1");
}

TEST(Validate, BoundsAreInclusiveOnlyWhenClosed) {
  EXPECT_NO_THROW(require_in(0.0, "x", closed(0), open(1)));
  EXPECT_THROW(require_in(1.0, "x", closed(0), open(1)), InvalidArgument);
  EXPECT_NO_THROW(require_in(1.0, "x", open(0), closed(1)));
  EXPECT_NO_THROW(require_in(std::nextafter(0.0, 1.0), "x", open(0), closed(1)));
  EXPECT_NO_THROW(require_positive(4.9e-324, "x"));
  EXPECT_NO_THROW(require_non_negative(0.0, "x"));
  EXPECT_NO_THROW(require_non_negative(-0.0, "x"));
}

TEST(Validate, FrontEndsPrefixTheKeyPath) {
  try {
    KalmanOptions o;
    o.r_n = -1.0;
    o.validate();
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.parameter(), "r_n");
    const InvalidArgument p = e.with_prefix("axes[0].");
    EXPECT_EQ(std::string(p.what()), "axes[0].r_n -1 must be a finite variance > 0");
    EXPECT_EQ(p.parameter(), "axes[0].r_n");
    EXPECT_EQ(std::string(p.with_prefix("job.").what()),
              "job.axes[0].r_n -1 must be a finite variance > 0");
  }
  const InvalidArgument plain("P0 must be symmetric");
  EXPECT_EQ(plain.parameter(), "");
  EXPECT_EQ(std::string(plain.with_prefix("axes[1]: ").what()), "axes[1]: P0 must be symmetric");
  // Size messages carry the parameter too.
  try {
    require_signal(Vector::Zero(2), 3, "reference");
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.parameter(), "reference");
    EXPECT_EQ(std::string(e.with_prefix("axes[2].").what()),
              "axes[2].reference has 2 samples, expected 3");
  }
}

TEST(FormatValue, ShortestRoundTrip) {
  EXPECT_EQ(format_value(0.1), "0.1");
  EXPECT_EQ(format_value(1e-9), "1e-09");
  EXPECT_EQ(format_value(-0.0), "-0");
  EXPECT_EQ(format_value(INFINITY), "inf");
  EXPECT_EQ(format_value(NAN), "nan");
  std::mt19937_64 rng(1);
  for (int i = 0; i < 1000; ++i) {
    double v;
    const std::uint64_t bits = rng();
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) continue;
    const std::string text = format_value(v);
    double back = 0.0;
    std::from_chars(text.data(), text.data() + text.size(), back);
    EXPECT_EQ(back, v) << text;
  }
}

TEST(Equality, ShapesAndValues) {
  EXPECT_TRUE(same_values(Matrix(0, 0), Matrix(0, 0)));
  EXPECT_FALSE(same_values(Matrix(0, 0), Matrix(0, 3)));
  EXPECT_FALSE(same_values(Matrix(Matrix::Zero(2, 3)), Matrix(Matrix::Zero(3, 2))));
  EXPECT_TRUE(same_values(Vector(Vector::Constant(2, -0.0)), Vector(Vector::Zero(2))));
  EXPECT_FALSE(bitwise_equal(Vector::Constant(2, -0.0), Vector::Zero(2)));
  EXPECT_FALSE(same_values(Vector(Vector::Constant(1, NAN)), Vector(Vector::Constant(1, NAN))));
  LearningState a, b;
  EXPECT_EQ(a, b);
  b.P = Matrix::Zero(1, 1);
  EXPECT_NE(a, b);
  b = a;
  b.iteration = 1;
  EXPECT_NE(a, b);
}

TEST(ParallelFor, RunsEveryIndexOnce) {
  for (unsigned threads : {0u, 1u, 2u, 7u}) {
    std::vector<std::atomic<int>> hits(50);
    parallel_for(
        hits.size(), [&](std::size_t i) { ++hits[i]; }, threads);
    for (const auto& h : hits) EXPECT_EQ(h.load(), 1);
  }
  parallel_for(0, [](std::size_t) { FAIL(); });
}

TEST(ParallelFor, RethrowsTheSmallestFailingIndex) {
  for (unsigned threads : {1u, 4u}) {
    std::atomic<int> ran{0};
    try {
      parallel_for(
          20,
          [&](std::size_t i) {
            ++ran;
            if (i == 13 || i == 5 || i == 17)
              throw std::runtime_error("index " + std::to_string(i));
          },
          threads);
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "index 5");
    }
    EXPECT_EQ(ran.load(), 20);  // every index ran
  }
}

}  // namespace
}  // namespace ilc
