// One trial of the arm under its servos: the plant G^0 of the paper (from the ILC correction u
// added to each motor's position reference to the measured motor angle) as a MuJoCo simulation.
//
// Every Ts the position loops read the encoders (the ILC measurement) and set the velocity
// references; every Tv the velocity loops read the encoders again and set the motor torques,
// held for Tv / dt physics steps (zero-order hold). Gravity acts on the links; the gearboxes are the
// model's tendons; friction is on the motors.
#pragma once

#include "ilc/robot/path.hpp"
#include "ilc/robot/servo.hpp"

#include <ilc/types.hpp>

#include <array>
#include <cstdint>

namespace ilc::robot {

/// Motor-side references and feedforward of one trial (3 x n each).
struct MotorReference {
  Reference arm;             ///< the arm-side reference it came from
  Eigen::Matrix3Xd theta;    ///< theta_ref = N (q_ref + g(q_ref) / k) (rad, motor): the link
                             ///< reference plus the static gearbox deflection under gravity
  Eigen::Matrix3Xd omega;    ///< velocity feedforward d theta_ref / dt (rad/s, motor)
  Eigen::Matrix3Xd torque;   ///< torque feedforward (N m, motor): the rigid-body inverse
                             ///< dynamics, J_m N qdd + tau_link / N; no friction, no elasticity
  Eigen::Index samples() const { return arm.samples; }
};

/// Feedforward for a reference (uses `scratch` for the inverse dynamics).
MotorReference motor_reference(const RobotModel& robot, mjData* scratch, Reference arm);

/// What one trial measured, n samples each.
struct TrialOutput {
  std::array<Vector, kAxes> measured;    ///< y = encoder - theta_ref (rad, motor side)
  std::array<Vector, kAxes> motor_true;  ///< theta_m - theta_ref, no encoder error
  std::array<Vector, kAxes> arm;         ///< N (q - q_ref): arm-side error in motor radians
  Vector path_error;                     ///< |p_wcp - p_ref| (m)
  long saturated_ticks = 0;              ///< ticks with a motor torque at its limit
};

/// The servoed arm with a fixed initial state. Not thread-safe: one per thread.
class ArmSimulator {
 public:
  ArmSimulator(const RobotModel& robot, ServoDesign servo, EncoderSpec encoder);

  /// The initial state of every following trial: the static equilibrium with the motors at
  /// their reference for q0 (which includes the gravity deflection of the gearboxes), then
  /// `settle_time` s of holding under the servo (noise from a fixed seed), recorded exactly.
  void set_initial_pose(const Vector3& q0, double settle_time = 1.0);

  /// Runs one trial from the initial state with the corrections u (one per motor, n samples;
  /// empty means zero). `seed` drives the encoder noise.
  TrialOutput run(const MotorReference& ref, const std::array<Vector, kAxes>& u,
                  std::uint64_t seed);

  const std::array<ServoGains, kAxes>& gains() const { return gains_; }
  const ServoDesign& servo() const { return servo_; }
  const EncoderSpec& encoder() const { return encoder_; }
  int substeps() const { return substeps_; }

 private:
  const RobotModel* robot_;
  ServoDesign servo_;
  EncoderSpec encoder_;
  std::array<ServoGains, kAxes> gains_{};
  int substeps_ = 0;           ///< physics steps per Ts
  int velocity_substeps_ = 0;  ///< physics steps per Tv
  DataPtr data_;
  DataPtr initial_;
  DataPtr scratch_;
  std::array<ServoState, kAxes> initial_servo_{};
  std::array<ServoState, kAxes> last_servo_{};
  bool ready_ = false;
};

}  // namespace ilc::robot
