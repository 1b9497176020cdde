#include "ilc/robot/kinematics.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace ilc::robot {

void set_rigid_pose(const RobotModel& robot, mjData* data, const Vector3& q) {
  const mjModel* m = robot.model();
  for (int i = 0; i < m->nq; ++i) data->qpos[i] = m->qpos0[i];
  for (int i = 0; i < kAxes; ++i) {
    const Axis& a = robot.axis(i);
    data->qpos[a.link_qpos] = q[i];
    data->qpos[a.motor_qpos] = a.gear_ratio * q[i];
  }
  mj_kinematics(m, data);
  mj_comPos(m, data);
}

Vector3 forward_kinematics(const RobotModel& robot, mjData* scratch, const Vector3& q) {
  set_rigid_pose(robot, scratch, q);
  const double* x = scratch->site_xpos + 3 * robot.wcp_site();
  return {x[0], x[1], x[2]};
}

Vector3 inverse_kinematics(const RobotModel& robot, mjData* scratch, const Vector3& p,
                           const Vector3& q_guess, const IkOptions& options) {
  const mjModel* m = robot.model();
  std::vector<mjtNum> jacp(static_cast<std::size_t>(3 * m->nv));
  Vector3 q = q_guess;
  double err_norm = 0.0;
  for (int it = 0; it < options.max_iterations; ++it) {
    const Vector3 x = forward_kinematics(robot, scratch, q);
    const Vector3 err = p - x;
    err_norm = err.norm();
    if (err_norm < options.tolerance) return q;
    mj_jacSite(m, scratch, jacp.data(), nullptr, robot.wcp_site());
    Eigen::Matrix3d J;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < kAxes; ++c) {
        J(r, c) = jacp[static_cast<std::size_t>(r * m->nv + robot.axis(c).link_dof)];
      }
    }
    // Damped least squares: robust near the stretched-arm singularity.
    const double lambda = 1e-8;
    Vector3 dq = (J.transpose() * J + lambda * Eigen::Matrix3d::Identity())
                     .ldlt()
                     .solve(J.transpose() * err);
    const double step = dq.norm();
    if (step > 0.2) dq *= 0.2 / step;  // keep to the branch of the guess
    q += dq;
  }
  std::ostringstream msg;
  msg << "inverse kinematics did not converge for the wrist-centre position (" << p.x() << ", "
      << p.y() << ", " << p.z() << ") m of " << robot.source() << ": residual " << err_norm
      << " m after " << options.max_iterations << " iterations (out of reach?)";
  throw std::runtime_error(msg.str());
}

Vector3 irb1400_forward(const Vector3& q) {
  const double s2 = std::sin(q[1]);
  const double c2 = std::cos(q[1]);
  const double s23 = std::sin(q[1] + q[2]);
  const double c23 = std::cos(q[1] + q[2]);
  const double r = 0.15 + 0.6 * s2 + 0.72 * c23 + 0.12 * s23;
  const double z = 0.475 + 0.6 * c2 - 0.72 * s23 + 0.12 * c23;
  return {r * std::cos(q[0]), r * std::sin(q[0]), z};
}

}  // namespace ilc::robot
