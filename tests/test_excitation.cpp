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

// ---------------------------------------------------------------------------------------------
// Groups of uncorrelated channels (excitation_group).

/// r_ab(tau) = sum_t a(t) b((t + tau) mod P) / (P peak(a) peak(b)) over the first P samples,
/// by loops.
double circular_correlation(const Vector& a, const Vector& b, Eigen::Index P, Eigen::Index tau) {
  long double acc = 0.0L;
  for (Eigen::Index t = 0; t < P; ++t) acc += a[t] * b[((t + tau) % P + P) % P];
  return static_cast<double>(acc) / (static_cast<double>(P) * a.head(P).cwiseAbs().maxCoeff() *
                                     b.head(P).cwiseAbs().maxCoeff());
}

double max_cross_correlation(const Matrix& u, Eigen::Index P, Eigen::Index max_lag) {
  double worst = 0.0;
  for (Eigen::Index a = 0; a < u.cols(); ++a)
    for (Eigen::Index b = 0; b < u.cols(); ++b)
      if (a != b)
        for (Eigen::Index tau = -max_lag; tau <= max_lag; ++tau)
          worst = std::max(worst, std::abs(circular_correlation(u.col(a), u.col(b), P, tau)));
  return worst;
}

TEST(ExcitationGroup, IndependentChannelsAreCorrelatedTheGroupIsNot) {
  // The measurement behind excitation_group: channels of excitation(options, j) are independent
  // random signals, correlated at the order 1 / sqrt(clocks); a group is not.
  const Eigen::Index n = 1000;
  for (auto kind : {ExcitationKind::prbs, ExcitationKind::steps, ExcitationKind::multisine}) {
    const ExcitationOptions o{n, 1.0, kind, 0.2, 3};
    Matrix independent(n, 3);
    for (int j = 0; j < 3; ++j) independent.col(j) = excitation(o, j);
    const double before = max_cross_correlation(independent, n, 0);
    EXPECT_GT(before, 1e-3) << static_cast<int>(kind);
    const Matrix group = excitation_group(o, 3);
    const Eigen::Index P = excitation_group_period(o, 3);
    EXPECT_LT(max_cross_correlation(group, P, 0),
              kind == ExcitationKind::prbs ? 1.0 / 127 + 1e-12 : 1e-13)
        << static_cast<int>(kind);
  }
}

TEST(ExcitationGroup, MultisineChannelsHaveDisjointBinsAndNoCorrelationAtAnyLag) {
  for (Eigen::Index n : {64, 301}) {
    for (double band : {1.0, 0.4}) {
      const int m = 3;
      const ExcitationOptions o{n, 0.8, ExcitationKind::multisine, band, 5};
      const Matrix u = excitation_group(o, m);
      const auto bins = static_cast<Eigen::Index>(std::floor(band * n / 2.0));
      for (int j = 0; j < m; ++j) {
        EXPECT_NEAR(u.col(j).cwiseAbs().maxCoeff(), 0.8, 1e-15);
        EXPECT_LE(u.col(j).cwiseAbs().maxCoeff(), 0.8);
        // Direct DFT: channel j holds exactly the bins k with (k - 1) mod m = j, k <= bins.
        for (Eigen::Index k = 0; k <= n / 2; ++k) {
          std::complex<double> X = 0.0;
          for (Eigen::Index t = 0; t < n; ++t)
            X += u(t, j) * std::polar(1.0, -2.0 * std::numbers::pi * k * t / n);
          const bool own = k >= 1 && k <= bins && (k - 1) % m == j;
          if (own) {
            EXPECT_GT(std::abs(X), 1e-3) << "n " << n << " channel " << j << " bin " << k;
          } else {
            EXPECT_LT(std::abs(X), 1e-10 * n) << "n " << n << " channel " << j << " bin " << k;
          }
        }
      }
      EXPECT_LT(max_cross_correlation(u, n, n - 1), 1e-13) << "n " << n << " band " << band;
    }
  }
  // One channel is the SISO multisine.
  const ExcitationOptions o{500, 1.0, ExcitationKind::multisine, 0.3, 9};
  EXPECT_TRUE(bitwise_equal(excitation_group(o, 1).col(0), excitation(o, 0)));
}

TEST(ExcitationGroup, PrbsShiftsOneSequenceWithTheStatedBound) {
  // n = 2 * 127 + 30 samples, h = 2: the sequence of degree 7, L = 127, S = 42 for m = 3.
  const ExcitationOptions o{284, 1.5, ExcitationKind::prbs, 0.5, 2};
  const Matrix u = excitation_group(o, 3);
  const Eigen::Index L = 127, h = 2, S = 42, P = L * h;
  EXPECT_EQ(excitation_group_period(o, 3), P);
  EXPECT_TRUE((u.array().abs() == 1.5).all());
  // Held h samples, periodic in P, channel j = channel 0 shifted by j S clocks.
  for (Eigen::Index t = 0; t < u.rows(); ++t) {
    EXPECT_EQ(u(t, 0), u(t - t % h, 0));
    if (t >= P) {
      EXPECT_EQ(u.row(t), u.row(t - P));
    }
    EXPECT_EQ(u(t, 2), u((t + 2 * S * h) % P, 0));
  }
  // |r_ab(tau)| = 1 / L for |tau| <= (S - 1) h; the bound is tight: r_10 = 1 at tau = S h.
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      for (Eigen::Index tau = -(S - 1) * h; tau <= (S - 1) * h; ++tau)
        EXPECT_NEAR(std::abs(circular_correlation(u.col(a), u.col(b), P, tau)), 1.0 / L, 1e-15)
            << a << " " << b << " " << tau;
    }
  EXPECT_NEAR(circular_correlation(u.col(1), u.col(0), P, S * h), 1.0, 1e-15);
  // Too few clocks for the channels.
  EXPECT_EQ(error_message([] {
              excitation_group({10, 1.0, ExcitationKind::prbs, 1.0, 1}, 8);
            }),
            "excitation samples 10 hold a prbs period of 7 clocks of 1 samples, expected at "
            "least 8 clocks for 8 channels");
}

TEST(ExcitationGroup, PrbsIsAMaximumLengthSequenceOfEveryDegree) {
  // With band 1 and n = 2^d - 1 samples the group's channel 0 is one period of the sequence:
  // balanced (2^(d-1) samples at +A) with the two-valued autocorrelation of an m-sequence,
  // r(tau) = -1 / L for tau != 0 (all lags for d <= 11, 24 lags above).
  std::mt19937_64 rng(1);
  for (int d = 2; d <= 20; ++d) {
    const Eigen::Index L = (Eigen::Index{1} << d) - 1;
    const Vector s = excitation_group({L, 1.0, ExcitationKind::prbs, 1.0, 7}, 1).col(0);
    EXPECT_EQ((s.array() > 0.0).count(), L / 2 + 1) << "degree " << d;
    std::vector<Eigen::Index> lags;
    if (d <= 11) {
      for (Eigen::Index tau = 1; tau < L; ++tau) lags.push_back(tau);
    } else {
      std::uniform_int_distribution<Eigen::Index> U(1, L - 1);
      for (int i = 0; i < 24; ++i) lags.push_back(U(rng));
    }
    for (Eigen::Index tau : lags)
      ASSERT_NEAR(circular_correlation(s, s, L, tau), -1.0 / L, 1e-15)
          << "degree " << d << " lag " << tau;
  }
}

TEST(ExcitationGroup, StepsAreZeroMeanAndOrthogonal) {
  for (double band : {0.2, 0.05}) {
    const ExcitationOptions o{2000, 2.0, ExcitationKind::steps, band, 4};
    const int m = 3;
    const Matrix u = excitation_group(o, m);
    const Eigen::Index h = static_cast<Eigen::Index>(std::ceil(1.0 / band - 1e-12));
    for (int j = 0; j < m; ++j) {
      EXPECT_NEAR(u.col(j).cwiseAbs().maxCoeff(), 2.0, 1e-15);
      EXPECT_LE(u.col(j).cwiseAbs().maxCoeff(), 2.0);
      EXPECT_LT(std::abs(u.col(j).sum()) / (2.0 * 2000), 1e-14);
    }
    EXPECT_LT(max_cross_correlation(u, 2000, 0), 1e-14);
    // Shared steps, each held h .. 2h samples (the last one may be cut by the record's end).
    Eigen::Index begin = 0;
    for (Eigen::Index t = 1; t <= 2000; ++t) {
      if (t < 2000 && u.row(t) == u.row(t - 1)) continue;
      if (t < 2000) {
        EXPECT_GE(t - begin, h);
        for (int j = 0; j < m; ++j) EXPECT_NE(u(t, j), u(t - 1, j));
      }
      EXPECT_LE(t - begin, 2 * h);
      begin = t;
    }
  }
  EXPECT_EQ(error_message([] {
              excitation_group({10, 1.0, ExcitationKind::steps, 0.1, 1}, 1);
            }),
            "excitation steps: 10 samples hold 1 steps, expected at least 2 for 1 channels (a "
            "larger band)");
  EXPECT_EQ(
      error_message([] {
        excitation_group({100, 1.0, ExcitationKind::multisine, 0.04, 1}, 3);
      }),
      "excitation band 0.04 holds 2 frequencies of a 100-sample multisine, expected at least 3 "
      "(one per channel)");
  EXPECT_EQ(error_message([] {
              excitation_group({100, 1.0, ExcitationKind::prbs, 1.0, 1}, 0);
            }),
            "excitation channels 0 must be >= 1");
}

}  // namespace
}  // namespace ilc
