// Excitation signals: the amplitude bound, the band (a direct DFT for the multisine, the clock
// period for the PRBS), reproducibility and the messages.
#include <cmath>
#include <complex>
#include <numbers>
#include <set>

#include "testing.hpp"

namespace ilc {
namespace {

using testing::error_message;

TEST(Excitation, EveryKindStaysWithinTheAmplitude) {
  for (auto kind : {ExcitationKind::prbs, ExcitationKind::steps, ExcitationKind::multisine}) {
    for (double band : {1.0, 0.3, 0.05}) {
      for (Eigen::Index n : {2, 7, 1000}) {
        if (kind == ExcitationKind::multisine && std::floor(band * n / 2) < 1) continue;
        const Vector u = excitation({n, 0.37, kind, band, 4});
        ASSERT_EQ(u.size(), n);
        EXPECT_LE(u.cwiseAbs().maxCoeff(), 0.37);
        if (kind == ExcitationKind::multisine) {
          EXPECT_NEAR(u.cwiseAbs().maxCoeff(), 0.37, 1e-15);
        }
      }
    }
  }
}

TEST(Excitation, MultisineHasNoEnergyOutsideTheBand) {
  const Eigen::Index n = 512;
  const double band = 0.25;  // bins 1 .. 64
  const Vector u = excitation({n, 1.0, ExcitationKind::multisine, band, 2});
  double inside = 0.0, outside = 0.0;
  for (Eigen::Index k = 0; k <= n / 2; ++k) {
    std::complex<double> X = 0.0;  // the DFT written out, O(n^2)
    for (Eigen::Index t = 0; t < n; ++t)
      X += u[t] * std::polar(1.0, -2.0 * std::numbers::pi * double(k * t) / double(n));
    (k >= 1 && k <= 64 ? inside : outside) += std::norm(X);
    if (k >= 1 && k <= 64) {
      EXPECT_GT(std::abs(X), 1e-3) << "bin " << k;
    }
  }
  EXPECT_LT(outside, 1e-20 * inside);
}

TEST(Excitation, PrbsIsBinaryHeldForTheClockPeriodAndBalanced) {
  const Vector u = excitation({4000, 2.0, ExcitationKind::prbs, 0.25, 1});
  for (Eigen::Index t = 0; t < u.size(); ++t) {
    EXPECT_EQ(std::abs(u[t]), 2.0);
    if (t % 4 != 0) {
      EXPECT_EQ(u[t], u[t - 1]) << t;
    }
  }
  EXPECT_LT(std::abs(u.mean()), 0.1);
}

TEST(Excitation, StepsHoldBetweenOneAndTwoClockPeriods) {
  const Vector u = excitation({5000, 1.0, ExcitationKind::steps, 0.1, 3});
  Eigen::Index run = 1;
  std::set<double> levels;
  for (Eigen::Index t = 1; t < u.size(); ++t) {
    levels.insert(u[t]);
    if (u[t] == u[t - 1]) {
      ++run;
    } else {
      EXPECT_GE(run, 10);
      EXPECT_LE(run, 20);
      run = 1;
    }
  }
  EXPECT_GT(levels.size(), 200u);
}

TEST(Excitation, SeedsAndChannelsGiveReproducibleDifferentSignals) {
  const ExcitationOptions o{300, 1.0, ExcitationKind::prbs, 1.0, 8};
  EXPECT_EQ(excitation(o, 0), excitation(o, 0));
  EXPECT_NE(excitation(o, 0), excitation(o, 1));
  ExcitationOptions other = o;
  other.seed = 9;
  EXPECT_NE(excitation(o, 0), excitation(other, 0));
}

TEST(Excitation, BadOptionsAreNamed) {
  EXPECT_EQ(error_message([] {
              excitation({1, 1.0, ExcitationKind::prbs, 1.0, 1});
            }),
            "excitation samples 1 must be >= 2");
  EXPECT_EQ(error_message([] {
              excitation({10, 0.0, ExcitationKind::prbs, 1.0, 1});
            }),
            "excitation amplitude 0 must be a finite number > 0");
  EXPECT_EQ(error_message([] {
              excitation({10, 1.0, ExcitationKind::prbs, 1.5, 1});
            }),
            "excitation band 1.5 must be a fraction of Nyquist in (0, 1]");
  EXPECT_EQ(error_message([] {
              excitation({100, 1.0, ExcitationKind::multisine, 0.01, 1});
            }),
            "excitation band 0.01 holds no frequency of a 100-sample multisine, expected band >= "
            "0.02");
}

}  // namespace
}  // namespace ilc
