// The servo's anti-windup and the encoder's quantisation against their closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ilc/robot/servo.hpp"

namespace ilc::robot {
namespace {

// A PI velocity loop held at a constant velocity error e (motor at rest, so omega = 0 and
// e_v = omega_ref): tau_j = K_v (e + x_j / T_i), x_{j+1} = x_j + Tv e while |tau_j| < limit.
// The torque first reaches the limit at j* = ceil((limit / (K_v e) - 1) T_i / Tv); from there on
// the integrator is held at x* = j* Tv e. Without anti-windup it would grow as j Tv e.
TEST(Servo, AntiWindupHoldsTheIntegratorAtItsValueWhenTheTorqueSaturates) {
  ServoGains g;
  g.kv = 0.3;
  g.ti = 0.05;
  g.torque_limit = 2.0;
  const double tv = 5e-4;
  const double e = 4.0;  // rad/s: K_v e = 1.2 N m, below the limit at first
  const long j_star = static_cast<long>(std::ceil((g.torque_limit / (g.kv * e) - 1.0) * g.ti / tv));
  ASSERT_GT(j_star, 10);
  ServoState s;
  const long steps = 20 * j_star;
  for (long j = 0; j < steps; ++j) {
    const double tau = velocity_update(g, tv, s, e, 0.0, 0.0);
    if (j < j_star) {
      EXPECT_NEAR(tau, g.kv * (e + static_cast<double>(j) * tv * e / g.ti), 1e-12) << "tick " << j;
    } else {
      EXPECT_EQ(tau, g.torque_limit) << "tick " << j;
    }
  }
  const double x_star = static_cast<double>(j_star) * tv * e;
  EXPECT_NEAR(s.integral, x_star, 1e-12);  // bounded; without anti-windup: steps * tv * e
  EXPECT_LT(s.integral, 0.1 * static_cast<double>(steps) * tv * e);

  // The error reverses: the torque leaves the limit at the first tick, at K_v (-e + x* / T_i),
  // and the integrator runs down linearly from x*.
  for (long j = 0; j < 5; ++j) {
    const double x = x_star - static_cast<double>(j) * tv * e;
    const double tau = velocity_update(g, tv, s, -e, 0.0, 0.0);
    EXPECT_NEAR(tau, g.kv * (-e + x / g.ti), 1e-12) << "tick " << j << " after the reversal";
    EXPECT_LT(tau, g.torque_limit);
  }
}

TEST(Servo, VelocityIsTheEncoderDifferenceOverTv) {
  ServoGains g;
  g.kv = 2.0;
  g.ti = 0.1;
  g.torque_limit = 1e9;
  ServoState s;
  s.last_measurement = 1.0;
  const double tv = 1e-3;
  // omega = (1.002 - 1) / 1e-3 = 2 rad/s; e_v = 5 - 2 = 3; tau = 2 (3 + 0 / 0.1) + 0.5.
  EXPECT_NEAR(velocity_update(g, tv, s, 5.0, 0.5, 1.002), 6.5, 1e-9);
  EXPECT_NEAR(s.integral, tv * 3.0, 1e-12);
  EXPECT_EQ(s.last_measurement, 1.002);
}

// Quantisation only: over a ramp that crosses many counts at a step incommensurate with Delta,
// the error read - angle is uniform on [-Delta/2, Delta/2]: mean 0, variance Delta^2 / 12.
TEST(Encoder, QuantisationErrorOverARampHasVarianceDeltaSquaredOverTwelve) {
  EncoderSpec enc;
  enc.noise_std = 0.0;
  const double d = enc.resolution();
  std::mt19937_64 rng(1);
  const long n = 200000;
  const double step = d * (std::sqrt(5.0) - 1.0) / 2.0 * 0.37;  // irrational fraction of a count
  double sum = 0.0, sum2 = 0.0, worst = 0.0;
  for (long j = 0; j < n; ++j) {
    const double angle = 0.3 + static_cast<double>(j) * step;
    const double err = read_encoder(enc, angle, rng) - angle;
    sum += err;
    sum2 += err * err;
    worst = std::max(worst, std::abs(err));
  }
  const double mean = sum / static_cast<double>(n);
  const double var = sum2 / static_cast<double>(n) - mean * mean;
  EXPECT_LE(worst, 0.5 * d * (1.0 + 1e-9));
  EXPECT_NEAR(mean, 0.0, 1e-3 * d);
  EXPECT_NEAR(var / (d * d / 12.0), 1.0, 5e-3);
  EXPECT_NEAR(enc.error_variance(), d * d / 12.0, 1e-30);
}

// Noise before quantisation: the variance of the error is sigma^2 + Delta^2 / 12 (Sheppard's
// correction, exact for sigma >~ Delta); 4e5 samples give a relative standard error of 0.3 %.
TEST(Encoder, NoisyReadingHasVarianceSigmaSquaredPlusDeltaSquaredOverTwelve) {
  EncoderSpec enc;
  const double d = enc.resolution();
  enc.noise_std = 1.5 * d;
  std::mt19937_64 rng(7);
  const long n = 400000;
  double sum = 0.0, sum2 = 0.0;
  for (long j = 0; j < n; ++j) {
    const double angle = 1.0 + 1e-7 * static_cast<double>(j);
    const double err = read_encoder(enc, angle, rng) - angle;
    sum += err;
    sum2 += err * err;
  }
  const double mean = sum / static_cast<double>(n);
  const double var = sum2 / static_cast<double>(n) - mean * mean;
  const double expected = enc.noise_std * enc.noise_std + d * d / 12.0;
  EXPECT_NEAR(var / expected, 1.0, 0.015);
  EXPECT_NEAR(enc.error_variance(), expected, 1e-12 * expected);
}

}  // namespace
}  // namespace ilc::robot
