#include "ilc/robot/servo.hpp"

#include <ilc/types.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ilc::robot {

double EncoderSpec::resolution() const { return 2.0 * std::numbers::pi / counts_per_rev; }

double EncoderSpec::error_variance() const {
  const double d = resolution();
  return noise_std * noise_std + d * d / 12.0;
}

void EncoderSpec::validate() const {
  require(counts_per_rev >= 1.0 && std::isfinite(counts_per_rev), "encoder counts per rev",
          counts_per_rev, ">= 1");
  require(noise_std >= 0.0 && std::isfinite(noise_std), "encoder noise std", noise_std, ">= 0 rad");
}

void ServoDesign::validate() const {
  require(sample_time > 0.0 && std::isfinite(sample_time), "servo sample time", sample_time, "> 0 s");
  require(velocity_sample_time > 0.0 && velocity_sample_time <= sample_time,
          "velocity-loop sample time", velocity_sample_time, "in (0, Ts]");
  const double ratio = sample_time / velocity_sample_time;
  require(std::abs(ratio - std::round(ratio)) < 1e-9 * ratio, "Ts / Tv", ratio, "an integer");
  require(position_gain > 0.0 && std::isfinite(position_gain), "position gain", position_gain, "> 0 1/s");
  require(velocity_crossover > 0.0 && std::isfinite(velocity_crossover), "velocity crossover",
          velocity_crossover, "> 0 rad/s");
  require(integral_time > 0.0 && std::isfinite(integral_time), "integral time", integral_time, "> 0 s");
  require(torque_limit > 0.0, "torque limit", torque_limit, "> 0 N m");
}

ServoGains design_gains(double rotor_inertia, const ServoDesign& design) {
  design.validate();
  require(rotor_inertia > 0.0, "rotor inertia", rotor_inertia, "> 0 kg m^2");
  ServoGains g;
  g.kp = design.position_gain;
  g.kv = rotor_inertia * design.velocity_crossover;
  g.ti = design.integral_time;
  g.torque_limit = design.torque_limit;
  return g;
}

double position_update(const ServoGains& g, double reference, double correction,
                       double omega_ff, double measurement) {
  return omega_ff + g.kp * (reference + correction - measurement);
}

double velocity_update(const ServoGains& g, double ts, ServoState& s, double omega_ref,
                       double torque_ff, double measurement) {
  const double omega = (measurement - s.last_measurement) / ts;
  s.last_measurement = measurement;
  const double ev = omega_ref - omega;
  const double tau = g.kv * (ev + s.integral / g.ti) + torque_ff;
  const double limited = std::clamp(tau, -g.torque_limit, g.torque_limit);
  if (limited == tau) s.integral += ts * ev;  // anti-windup: hold the integrator in saturation
  return limited;
}

double read_encoder(const EncoderSpec& e, double angle, std::mt19937_64& rng) {
  double noisy = angle;
  if (e.noise_std > 0.0) {
    std::normal_distribution<double> w(0.0, e.noise_std);
    noisy += w(rng);
  }
  const double d = e.resolution();
  return d * std::round(noisy / d);
}

}  // namespace ilc::robot
