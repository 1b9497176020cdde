// Position kinematics of the wrist centre for the three main axes (wrist axes fixed).
//
// Forward kinematics come from MuJoCo (site wcp) so they hold for any model that follows the
// convention; the inverse is a damped Gauss-Newton iteration on the 3 x 3 site Jacobian.
// irb1400_forward is the closed form for the default arm, an independent check in the tests.
#pragma once

#include "ilc/robot/model.hpp"

#include <Eigen/Dense>

namespace ilc::robot {

using Vector3 = Eigen::Vector3d;

/// Sets the link joints to q (rad), the motors to N q (no gearbox deflection) and every
/// other coordinate to qpos0, then runs the position kinematics on `data`.
void set_rigid_pose(const RobotModel& robot, mjData* data, const Vector3& q);

/// Wrist-centre position (m, world frame) at link angles q (rad).
Vector3 forward_kinematics(const RobotModel& robot, mjData* scratch, const Vector3& q);

struct IkOptions {
  double tolerance = 1e-10;  ///< m, on |p(q) - p|
  int max_iterations = 100;
};

/// Link angles q with forward_kinematics(q) = p, found from q_guess (the nearest branch in
/// practice). Throws std::runtime_error when it does not converge (target out of reach).
Vector3 inverse_kinematics(const RobotModel& robot, mjData* scratch, const Vector3& p,
                           const Vector3& q_guess, const IkOptions& options = {});

/// Closed-form wrist-centre position of the IRB1400 geometry in models/irb1400.xml (m):
///   r = 0.15 + 0.6 sin q2 + 0.72 cos(q2 + q3) + 0.12 sin(q2 + q3)
///   z = 0.475 + 0.6 cos q2 - 0.72 sin(q2 + q3) + 0.12 cos(q2 + q3)
///   p = (r cos q1, r sin q1, z)
Vector3 irb1400_forward(const Vector3& q);

}  // namespace ilc::robot
