#include "ilc/robot/simulator.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace ilc::robot {

MotorReference motor_reference(const RobotModel& robot, mjData* d, Reference arm) {
  const mjModel* m = robot.model();
  const Eigen::Index n = arm.samples;
  MotorReference r;
  r.theta.resize(3, n);
  r.omega.resize(3, n);
  r.torque.resize(3, n);
  std::vector<mjtNum> result(static_cast<std::size_t>(m->nv));
  std::vector<mjtNum> gravity(static_cast<std::size_t>(m->nv));
  for (Eigen::Index j = 0; j < n; ++j) {
    set_rigid_pose(robot, d, arm.q.col(j));
    for (int i = 0; i < m->nv; ++i) {
      d->qvel[i] = 0.0;
      d->qacc[i] = 0.0;
    }
    mj_comVel(m, d);
    mj_rne(m, d, 0, gravity.data());  // static torques: gravity only
    for (int i = 0; i < kAxes; ++i) {
      const Axis& a = robot.axis(i);
      d->qvel[a.link_dof] = arm.qd(i, j);
      d->qvel[a.motor_dof] = a.gear_ratio * arm.qd(i, j);
      d->qacc[a.link_dof] = arm.qdd(i, j);
      d->qacc[a.motor_dof] = a.gear_ratio * arm.qdd(i, j);
    }
    mj_comVel(m, d);
    mj_rne(m, d, 1, result.data());  // rigid-body M qacc + bias, armature not included
    for (int i = 0; i < kAxes; ++i) {
      const Axis& a = robot.axis(i);
      const double N = a.gear_ratio;
      const double deflection = gravity[static_cast<std::size_t>(a.link_dof)] / a.stiffness;
      r.theta(i, j) = N * (arm.q(i, j) + deflection);
      r.torque(i, j) = result[static_cast<std::size_t>(a.motor_dof)] +
                       m->dof_armature[a.motor_dof] * N * arm.qdd(i, j) +
                       result[static_cast<std::size_t>(a.link_dof)] / N;
    }
  }
  // Velocity feedforward: the derivative of theta_ref (central differences).
  r.omega.setZero();
  const double h = arm.sample_time;
  for (Eigen::Index j = 1; j + 1 < n; ++j) r.omega.col(j) = (r.theta.col(j + 1) - r.theta.col(j - 1)) / (2.0 * h);
  r.arm = std::move(arm);
  return r;
}

ArmSimulator::ArmSimulator(const RobotModel& robot, ServoDesign servo, EncoderSpec encoder)
    : robot_(&robot),
      servo_(servo),
      encoder_(encoder),
      data_(make_data(robot)),
      initial_(make_data(robot)),
      scratch_(make_data(robot)) {
  servo_.validate();
  encoder_.validate();
  auto steps = [&](double period, const char* what) {
    const double ratio = period / robot.timestep();
    const int k = static_cast<int>(std::lround(ratio));
    if (k < 1 || std::abs(ratio - k) > 1e-9 * ratio) {
      std::ostringstream msg;
      msg << what << " " << period << " s must be a multiple of the physics time step "
          << robot.timestep() << " s of " << robot.source();
      throw InvalidArgument(msg.str());
    }
    return k;
  };
  substeps_ = steps(servo_.sample_time, "servo sample time");
  velocity_substeps_ = steps(servo_.velocity_sample_time, "velocity-loop sample time");
  for (int i = 0; i < kAxes; ++i) gains_[static_cast<std::size_t>(i)] =
      design_gains(robot.axis(i).rotor_inertia, servo_);
}

void ArmSimulator::set_initial_pose(const Vector3& q0, double settle_time) {
  const mjModel* m = robot_->model();
  mjData* d = initial_.get();
  const auto ticks = static_cast<Eigen::Index>(std::ceil(settle_time / servo_.sample_time)) + 1;
  const MotorReference hold = motor_reference(
      *robot_, scratch_.get(), hold_reference(*robot_, scratch_.get(), q0, ticks, servo_.sample_time));
  mj_resetData(m, d);
  // Static equilibrium with the motors at theta_ref: k (theta_ref / N - q) = g(q).
  Vector3 q = q0;
  for (int it = 0; it < 20; ++it) {
    for (int i = 0; i < kAxes; ++i) {
      const Axis& a = robot_->axis(i);
      d->qpos[a.link_qpos] = q[i];
      d->qpos[a.motor_qpos] = hold.theta(i, 0);
    }
    for (int i = 0; i < m->nv; ++i) d->qvel[i] = 0.0;
    mj_forward(m, d);
    for (int i = 0; i < kAxes; ++i) {
      const Axis& a = robot_->axis(i);
      q[i] = hold.theta(i, 0) / a.gear_ratio - d->qfrc_bias[a.link_dof] / a.stiffness;
    }
  }
  for (int i = 0; i < kAxes; ++i) d->qpos[robot_->axis(i).link_qpos] = q[i];
  mj_forward(m, d);
  std::array<ServoState, kAxes> servo{};
  for (int i = 0; i < kAxes; ++i) servo[static_cast<std::size_t>(i)].last_measurement = hold.theta(i, 0);
  initial_servo_ = servo;
  ready_ = true;
  // Settle under the servo with the hold reference (noise from a fixed seed); run() starts
  // from initial_, and its end state (physics and servos) becomes the initial state.
  (void)run(hold, {}, 0x5e771eULL);
  mj_copyData(initial_.get(), m, data_.get());
  initial_servo_ = last_servo_;
}

TrialOutput ArmSimulator::run(const MotorReference& ref, const std::array<Vector, kAxes>& u,
                              std::uint64_t seed) {
  if (!ready_) throw std::logic_error("ArmSimulator::run before set_initial_pose");
  const mjModel* m = robot_->model();
  mjData* d = data_.get();
  const Eigen::Index n = ref.samples();
  for (int i = 0; i < kAxes; ++i) {
    const Vector& ui = u[static_cast<std::size_t>(i)];
    if (ui.size() != 0 && ui.size() != n) {
      std::ostringstream msg;
      msg << "correction for motor " << i + 1 << " has " << ui.size() << " samples, expected "
          << n << " (the trial length)";
      throw InvalidArgument(msg.str());
    }
  }
  mj_copyData(d, m, initial_.get());
  std::array<ServoState, kAxes> servo = initial_servo_;
  std::mt19937_64 rng(seed);
  TrialOutput out;
  for (int i = 0; i < kAxes; ++i) {
    out.measured[static_cast<std::size_t>(i)].resize(n);
    out.motor_true[static_cast<std::size_t>(i)].resize(n);
    out.arm[static_cast<std::size_t>(i)].resize(n);
  }
  out.path_error.resize(n);
  const int site = robot_->wcp_site();
  for (Eigen::Index j = 0; j < n; ++j) {
    bool saturated = false;
    for (int s = 0; s < substeps_; ++s) {
      mj_step1(m, d);
      if (s == 0) {
        // Position loops at Ts: the measurement the ILC sees.
        const double* x = d->site_xpos + 3 * site;
        out.path_error[j] = (Vector3(x[0], x[1], x[2]) - ref.arm.position.col(j)).norm();
        for (int i = 0; i < kAxes; ++i) {
          const auto ii = static_cast<std::size_t>(i);
          const Axis& a = robot_->axis(i);
          const double theta = d->qpos[a.motor_qpos];
          const double meas = read_encoder(encoder_, theta, rng);
          out.measured[ii][j] = meas - ref.theta(i, j);
          out.motor_true[ii][j] = theta - ref.theta(i, j);
          out.arm[ii][j] = a.gear_ratio * (d->qpos[a.link_qpos] - ref.arm.q(i, j));
          const double corr = u[ii].size() == 0 ? 0.0 : u[ii][j];
          servo[ii].omega_ref = position_update(gains_[ii], ref.theta(i, j), corr,
                                                ref.omega(i, j), meas);
          // The velocity loop below reads the same sample at s = 0.
          servo[ii].pending_measurement = meas;
        }
      }
      if (s % velocity_substeps_ == 0) {
        for (int i = 0; i < kAxes; ++i) {
          const auto ii = static_cast<std::size_t>(i);
          const Axis& a = robot_->axis(i);
          const double meas = s == 0 ? servo[ii].pending_measurement
                                     : read_encoder(encoder_, d->qpos[a.motor_qpos], rng);
          const double tau = velocity_update(gains_[ii], servo_.velocity_sample_time, servo[ii],
                                             servo[ii].omega_ref, ref.torque(i, j), meas);
          if (std::abs(tau) >= gains_[ii].torque_limit) saturated = true;
          d->qfrc_applied[a.motor_dof] = tau;
        }
      }
      mj_step2(m, d);
    }
    if (saturated) ++out.saturated_ticks;
  }
  last_servo_ = servo;
  for (int i = 0; i < kAxes; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!std::isfinite(out.measured[static_cast<std::size_t>(i)][j])) {
        throw std::runtime_error("the simulation diverged (motor " + std::to_string(i + 1) + ")");
      }
    }
  }
  return out;
}

}  // namespace ilc::robot
