// Loading an MJCF arm for the experiment and finding its three driven axes.
//
// The model convention (models/irb1400.xml documents it): link joints axis1..3, motor rotor
// joints motor1..3, fixed tendons gearbox1..3 with L = motor/N - axis (coefficient 1/N on the
// motor, -1 on the link; stiffness k and damping c give tau = k L + c dL/dt on the link), and a
// site wcp (the wrist centre that follows the path).
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <filesystem>
#include <memory>
#include <string>

namespace ilc::robot {

inline constexpr int kAxes = 3;

/// Where one driven axis lives in the mjModel, and its gearbox.
struct Axis {
  int link_joint = -1;
  int motor_joint = -1;
  int link_qpos = -1;   ///< qpos address of the link joint
  int motor_qpos = -1;
  int link_dof = -1;    ///< dof (qvel) address of the link joint
  int motor_dof = -1;
  int tendon = -1;
  double gear_ratio = 0.0;      ///< N, motor angle / link angle
  double stiffness = 0.0;       ///< k, N m/rad arm side
  double damping = 0.0;         ///< c, N m s/rad arm side
  double rotor_inertia = 0.0;   ///< J_m, kg m^2 (armature of the motor joint)
  double coulomb = 0.0;         ///< N m motor side (frictionloss)
  double viscous = 0.0;         ///< N m s/rad motor side (damping)
};

/// An immutable loaded model; safe to share between threads (each thread makes its own mjData).
class RobotModel {
 public:
  /// The IRB1400-class arm compiled into the binary (models/irb1400.xml).
  static RobotModel load_default();
  /// An MJCF file following the convention above. Throws std::runtime_error with MuJoCo's
  /// message when it does not load, or naming the missing joint / tendon / site.
  static RobotModel load_file(const std::filesystem::path& path);
  /// MJCF text; `name` is how reports refer to it.
  static RobotModel load_xml(const std::string& xml, const std::string& name);

  const mjModel* model() const { return model_.get(); }
  const Axis& axis(int i) const { return axes_.at(static_cast<std::size_t>(i)); }
  int wcp_site() const { return wcp_site_; }
  /// "embedded irb1400.xml" or the file path.
  const std::string& source() const { return source_; }
  /// Physics time step (s).
  double timestep() const { return model_->opt.timestep; }

 private:
  RobotModel(std::shared_ptr<mjModel> model, std::string source);
  std::shared_ptr<mjModel> model_;
  std::array<Axis, kAxes> axes_{};
  int wcp_site_ = -1;
  std::string source_;
};

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// A fresh mjData for the model (one per thread).
DataPtr make_data(const RobotModel& robot);

/// The embedded MJCF text of the default robot.
const std::string& default_model_xml();

}  // namespace ilc::robot
