// InputLimits: hand-made cases, the exact double check a controller makes, adversarial values.
#include <cfloat>
#include <cmath>
#include <limits>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;

/// The checks a controller makes, literally.
::testing::AssertionResult holds(const InputLimits& l, const Vector& applied, const Vector& u) {
  for (Eigen::Index t = 0; t < u.size(); ++t) {
    if (l.du_max && !(std::abs(u[t] - applied[t]) <= *l.du_max))
      return ::testing::AssertionFailure()
             << "du_max broken at " << t << ": u " << format_value(u[t]) << " applied "
             << format_value(applied[t]);
    if (l.u_max && !(std::abs(u[t]) <= *l.u_max))
      return ::testing::AssertionFailure()
             << "u_max broken at " << t << ": u " << format_value(u[t]);
  }
  return ::testing::AssertionSuccess();
}

Vector vec(std::initializer_list<double> v) {
  Vector out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) out[i++] = x;
  return out;
}

TEST(InputLimits, HandMadeCase) {
  const InputLimits l{2.0, 0.5};
  const Vector applied = vec({0.0, 1.0, 1.9, -1.0, 0.0});
  Vector u = vec({0.2, 2.0, 2.3, -3.0, 0.0});
  const ClipReport r = l.apply(applied, u);
  // t=0 inside; t=1 change 1 -> 1.5; t=2 change 0.4 ok but |2.3| > 2 -> 2; t=3 change 2 ->
  // -1.5; t=4 untouched.
  EXPECT_TRUE(same_values(u, vec({0.2, 1.5, 2.0, -1.5, 0.0})));
  EXPECT_EQ(r.du_clipped, 2);
  EXPECT_EQ(r.u_clipped, 1);
  EXPECT_EQ(r.du_violated, 0);
  EXPECT_EQ(r.largest_u, 3.0);
  EXPECT_EQ(r.largest_change, 2.0);
  ASSERT_TRUE(r.first_clipped);
  EXPECT_EQ(*r.first_clipped, 1);
  EXPECT_TRUE(r.clipped());
}

TEST(InputLimits, NothingToClip) {
  const InputLimits none;
  EXPECT_FALSE(none.any());
  Vector u = vec({1e300, -5.0});
  const ClipReport r = none.apply(vec({0.0, 0.0}), u);
  EXPECT_FALSE(r.clipped());
  EXPECT_FALSE(r.first_clipped);
  EXPECT_EQ(r.largest_u, 1e300);
  EXPECT_TRUE(same_values(u, vec({1e300, -5.0})));
}

TEST(InputLimits, DuMaxHoldsWhereAppliedPlusDuRoundsUp) {
  // 0.1 + 0.2 = 0.30000000000000004 and 0.30000000000000004 - 0.1 > 0.2 in double: clamp to
  // applied + du overshoots by one ulp, as the tool did.
  const double applied = 0.1, du = 0.2;
  ASSERT_GT(std::abs((applied + du) - applied), du);
  const InputLimits l{std::nullopt, du};
  Vector u = vec({1.0});
  const Vector a = vec({applied});
  const ClipReport r = l.apply(a, u);
  EXPECT_EQ(r.du_clipped, 1);
  EXPECT_TRUE(holds(l, a, u));
  // The largest value that holds: one ulp further away breaks the check.
  EXPECT_FALSE(std::abs(std::nextafter(u[0], 2.0) - applied) <= du);
  EXPECT_LT(u[0], applied + du);
}

TEST(InputLimits, HugeMagnitudesAndSubnormals) {
  const double big = 1.5e308, sub = 4.9e-324;
  struct Case {
    double applied, u, u_max, du_max;
  };
  const Case cases[] = {
      {big, -big, DBL_MAX, 1e308},  // u - applied overflows to -inf
      {big, big, DBL_MAX, 1e308},
      {1e308, DBL_MAX, DBL_MAX, 1e308},  // applied + du overflows to inf
      {-1e308, -DBL_MAX, DBL_MAX, 1e308},
      {0.0, 1.0, 1.0, sub},  // the smallest subnormal step
      {sub, -sub, 1.0, sub},
      {3 * sub, 1.0, 2 * sub, sub},
      {1.0, 1.0 + 1e-16, 1.0, DBL_MIN},
  };
  for (const Case& c : cases) {
    const InputLimits l{c.u_max, c.du_max};
    Vector u = vec({c.u}), a = vec({c.applied});
    const ClipReport r = l.apply(a, u);
    EXPECT_TRUE(std::isfinite(u[0]));
    EXPECT_EQ(r.du_violated, 0);  // every case is feasible: |applied| <= u_max + du_max
    EXPECT_TRUE(holds(l, a, u)) << c.applied << " " << c.u;
  }
}

TEST(InputLimits, RandomSweepHoldsExactly) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> U(-1.0, 1.0), E(-300.0, 300.0);
  Eigen::Index clipped = 0;
  for (int rep = 0; rep < 2000; ++rep) {
    const double scale = std::pow(10.0, E(rng) / (rep % 3 == 0 ? 1.0 : 100.0));
    const double du = std::abs(U(rng)) * scale + DBL_MIN;
    const double umax = 3.0 * du * (0.5 + std::abs(U(rng)));
    const InputLimits l{rep % 5 == 0 ? std::nullopt : std::optional<double>(umax), du};
    const Eigen::Index n = 16;
    Vector a(n), u(n);
    for (Eigen::Index t = 0; t < n; ++t) {
      a[t] = U(rng) * umax;  // feasible: |a| <= u_max
      u[t] = a[t] + 4.0 * du * U(rng);
    }
    // Adversarial: make a + du round up where possible.
    a[0] = std::min(0.1 * scale, 0.7 * umax);
    u[0] = a[0] + 10.0 * du;
    const Vector before = u;
    const ClipReport r = l.apply(a, u);
    EXPECT_EQ(r.du_violated, 0);
    ASSERT_TRUE(holds(l, a, u)) << "rep " << rep;
    clipped += r.du_clipped + r.u_clipped;
    // Samples that were within the bounds are untouched.
    for (Eigen::Index t = 0; t < n; ++t) {
      const bool inside =
          std::abs(before[t] - a[t]) <= du && (!l.u_max || std::abs(before[t]) <= umax);
      if (inside) {
        EXPECT_EQ(u[t], before[t]);
      }
      // A clipped sample moves toward the applied input, and stays within one ulp-step of the
      // real bound a +- du (the rounding of a + du is at most half an ulp of it).
      if (!inside && !(l.u_max && std::abs(u[t]) == umax)) {
        const double exact_gap = std::abs(std::abs(u[t] - a[t]) - du);
        EXPECT_LE(exact_gap, 2.0 * std::abs(std::nextafter(std::abs(a[t]) + du, INFINITY) -
                                            (std::abs(a[t]) + du)));
      }
    }
  }
  EXPECT_GT(clipped, 5000);  // the sweep exercised the clipping
}

TEST(InputLimits, UMaxWinsWhenBothCannotHold) {
  const InputLimits l{1.0, 0.5};
  Vector u = vec({3.0, -0.2});
  const Vector a = vec({2.0, -2.0});  // |applied| > u_max + du_max at t=0 and t=1
  const ClipReport r = l.apply(a, u);
  EXPECT_EQ(u[0], 1.0);
  EXPECT_EQ(u[1], -1.0);
  EXPECT_EQ(r.du_violated, 2);
  // Both samples: the change is limited first (to 2.5 and -1.5), then |u| (to 1 and -1).
  EXPECT_EQ(r.du_clipped, 2);
  EXPECT_EQ(r.u_clipped, 2);
}

TEST(InputLimits, MessagesNameTheParameter) {
  Vector u = Vector::Zero(3);
  EXPECT_EQ(error_message([&] {
              InputLimits{-1.0, std::nullopt}.validate();
            }),
            "u_max -1 must be a finite number > 0");
  EXPECT_EQ(error_message([&] {
              InputLimits{std::nullopt, 0.0}.apply(Vector::Zero(3), u);
            }),
            "du_max 0 must be a finite number > 0");
  EXPECT_EQ(error_message([&] {
              InputLimits{1.0, 1.0}.apply(Vector::Zero(2), u);
            }),
            "applied input has 2 samples, expected 3");
}

}  // namespace
}  // namespace ilc
