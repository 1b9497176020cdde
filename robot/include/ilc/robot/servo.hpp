// The joint servo of one motor: cascaded P position / PI velocity control on the motor side,
// with velocity and torque feedforward, and the motor encoder it reads.
//
//   theta_m   = Delta round((theta + w) / Delta),  w ~ N(0, sigma^2)          (encoder)
//   omega_ref = omega_ff + K_p (theta_ref + u - theta_m)    every Ts            (P position loop)
//   omega_m   = (theta_m(t) - theta_m(t - Tv)) / Tv         every Tv
//   e_v       = omega_ref - omega_m
//   tau       = K_v (e_v + x_i / T_i) + tau_ff,  x_i += Tv e_v                 (PI velocity loop)
//
// The position loop runs at the ILC sample time Ts with a zero-order hold on omega_ref; the
// velocity loop at Tv (Ts / Tv an integer; Tv = Ts puts the whole servo at the ILC rate).
// All angles are motor-side radians; u is the ILC correction added to the position reference
// (Fig. 3 of the paper).
#pragma once

#include <random>

namespace ilc::robot {

/// Encoder (resolver) of a motor.
struct EncoderSpec {
  double counts_per_rev = 65536;  ///< 16 bit per motor revolution (resolver + converter)
  double noise_std = 5e-5;        ///< rad (motor), white, before quantisation
  double resolution() const;      ///< Delta = 2 pi / counts (rad)
  /// Variance of the measurement error: sigma^2 + Delta^2 / 12 (rad^2, motor side).
  double error_variance() const;
  void validate() const;
};

/// How the servo gains follow from the motor-side inertia of an axis.
struct ServoDesign {
  double sample_time = 0.004;           ///< Ts (s), the ILC sample time and the position loop's
  double velocity_sample_time = 0.0005; ///< Tv (s), the velocity loop's
  double position_gain = 25.0;          ///< K_p (1/s)
  double velocity_crossover = 600.0;    ///< omega_c (rad/s): K_v = J_m omega_c
  double integral_time = 0.05;          ///< T_i (s)
  double torque_limit = 20.0;        ///< |tau| (N m motor side)
  void validate() const;
};

struct ServoGains {
  double kp = 0.0;  ///< 1/s
  double kv = 0.0;  ///< N m s/rad
  double ti = 0.0;  ///< s
  double torque_limit = 0.0;
};

/// K_v = J_m omega_c: the velocity loop is closed at omega_c on the rotor inertia J_m (the
/// part of the inertia the motor sees above the gearbox resonance), so its crossover does not
/// move with the arm's configuration or payload.
ServoGains design_gains(double rotor_inertia, const ServoDesign& design);

/// The state of one axis servo: the integrator and the last encoder reading.
struct ServoState {
  double integral = 0.0;
  double last_measurement = 0.0;
  double omega_ref = 0.0;  ///< held output of the position loop
  double pending_measurement = 0.0;  ///< the reading shared by both loops at a Ts tick
};

/// The position loop (every Ts): omega_ref = omega_ff + K_p (reference + correction - measurement).
double position_update(const ServoGains& gains, double reference, double correction,
                       double omega_ff, double measurement);

/// The velocity loop (every Tv): returns the torque to hold until its next tick and updates
/// `state` (integrator held while the torque is at its limit).
double velocity_update(const ServoGains& gains, double velocity_sample_time, ServoState& state,
                       double omega_ref, double torque_ff, double measurement);

/// Reads the encoder: quantised angle with noise drawn from `rng`.
double read_encoder(const EncoderSpec& encoder, double angle, std::mt19937_64& rng);

}  // namespace ilc::robot
