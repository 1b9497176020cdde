// DivergenceWatchdog on hand-built norm sequences.
#include <cmath>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;

/// Feeds the norms and returns "g" (growth), "D" (diverging), "R" (refuse) or "." per trial.
std::string run(const DivergenceWatchdog& w, std::initializer_list<double> norms) {
  WatchdogState s;
  std::string out;
  for (double x : norms) {
    const WatchdogVerdict v = w.observe(s, x);
    EXPECT_EQ(s.growth, v.growth_count);
    EXPECT_EQ(*s.last_norm_2, x);
    out += v.refuse ? 'R' : v.diverging ? 'D' : v.growth ? 'g' : '.';
  }
  return out;
}

TEST(Watchdog, FirstTrialNeverGrows) {
  const DivergenceWatchdog w(WatchdogOptions{1, 0.0, WatchdogPolicy::warn});
  EXPECT_EQ(run(w, {5.0}), ".");
}

TEST(Watchdog, ThreeConsecutiveGrowthsAreDivergence) {
  const DivergenceWatchdog w;  // after 3, tolerance 1 %
  EXPECT_EQ(run(w, {1.0, 2.0, 4.0, 8.0, 16.0}), ".ggDD");
  EXPECT_EQ(run(w, {1.0, 2.0, 4.0, 3.0, 6.0, 12.0, 24.0}), ".gg.ggD");
}

TEST(Watchdog, PlateauWithinToleranceIsNotDivergence) {
  const DivergenceWatchdog w;
  // +0.5 % per trial, then +2.5 %.
  EXPECT_EQ(run(w, {1.0, 1.005, 1.005 * 1.005, 1.005 * 1.005 * 1.005, 1.04}), "....g");
  // +1 % per trial for 50 trials (exactly the tolerance) is a plateau, not divergence.
  WatchdogState plateau;
  double x = 1.0;
  for (int k = 0; k < 50; ++k, x *= 1.0 + 0.01) EXPECT_FALSE(w.observe(plateau, x).growth) << k;
  // Exactly (1 + tol) times the last norm is not growth; one ulp above is.
  WatchdogState st;
  w.observe(st, 2.0);
  EXPECT_FALSE(w.judge(st, 1.01 * 2.0).growth);
  EXPECT_TRUE(w.judge(st, std::nextafter(1.01 * 2.0, 3.0)).growth);
}

TEST(Watchdog, ZeroToleranceCountsEveryIncrease) {
  const DivergenceWatchdog w(WatchdogOptions{2, 0.0, WatchdogPolicy::warn});
  EXPECT_EQ(run(w, {1.0, 1.0, std::nextafter(1.0, 2.0), 1.5, 1.4}), "..gD.");
}

TEST(Watchdog, RefusePolicyRefusesOnlyWhenDiverging) {
  const DivergenceWatchdog w(WatchdogOptions{2, 0.01, WatchdogPolicy::refuse});
  EXPECT_EQ(run(w, {0.0, 1.0, 2.0, 1.0}), ".gR.");
  EXPECT_EQ(to_string(WatchdogPolicy::refuse), "refuse");
  EXPECT_EQ(to_string(WatchdogPolicy::warn), "warn");
}

TEST(Watchdog, JudgeLeavesTheStateAlone) {
  const DivergenceWatchdog w;
  WatchdogState s{2, 1.0};
  const WatchdogState before = s;
  const WatchdogVerdict v = w.judge(s, 2.0);
  EXPECT_TRUE(v.diverging);
  EXPECT_EQ(v.growth_count, 3);
  EXPECT_EQ(s, before);
}

TEST(Watchdog, BadOptionsAndNorms) {
  EXPECT_EQ(error_message([] {
              DivergenceWatchdog(WatchdogOptions{0, 0.01, WatchdogPolicy::warn});
            }),
            "watchdog after 0 must be at least 1");
  EXPECT_EQ(error_message([] {
              DivergenceWatchdog(WatchdogOptions{3, -0.5, WatchdogPolicy::warn});
            }),
            "watchdog tolerance -0.5 must be a finite number >= 0");
  const DivergenceWatchdog w;
  WatchdogState s;
  EXPECT_EQ(error_message([&] { w.observe(s, NAN); }),
            "error norm |z|_2 nan must be a finite number >= 0");
  EXPECT_EQ(s, WatchdogState{});
}

}  // namespace
}  // namespace ilc
