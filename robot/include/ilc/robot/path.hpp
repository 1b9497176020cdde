// The Cartesian path of the experiment and its joint and motor references.
//
// A planar path of straight segments and circular arcs (the character of the paper's Fig. 4),
// traversed with a smooth speed profile: the speed rises as V sin^2(pi t / (2 T_a)) over the
// ramp time T_a, stays at the programmed speed V and falls symmetrically, so the path
// acceleration is continuous along the path (it jumps only in direction at line/arc joints).
#pragma once

#include "ilc/robot/kinematics.hpp"

#include <Eigen/Dense>

#include <array>
#include <vector>

namespace ilc::robot {

using Vector2 = Eigen::Vector2d;

/// A path in a plane: lines and arcs joined end to start (positions in m, plane coordinates).
class PlanarPath {
 public:
  explicit PlanarPath(Vector2 start);
  /// A straight line from the current end to `end`.
  PlanarPath& line_to(const Vector2& end);
  /// An arc about `center` through `sweep` radians (positive counter-clockwise) from the
  /// current end. Throws InvalidArgument when the end lies on the centre.
  PlanarPath& arc(const Vector2& center, double sweep);

  double length() const { return total_; }
  /// The point at arc length s (clamped to [0, length]).
  Vector2 at(double s) const;

  /// The path used in both experiments: 200 mm straight, a 90 degree arc of radius 75 mm,
  /// 100 mm straight, a half circle of radius 75 mm and 75 mm straight (728 mm in all).
  static PlanarPath fig4();

 private:
  struct Segment {
    bool is_arc = false;
    Vector2 a;  ///< line start, or arc centre
    Vector2 b;  ///< line end, or (radius, start angle)
    double sweep = 0.0;
    double length = 0.0;
  };
  Vector2 end_;
  std::vector<Segment> segments_;
  double total_ = 0.0;
};

/// How the path is placed and traversed.
struct PathMotion {
  Vector3 p1 = Vector3::Zero();            ///< start point, world frame (m)
  Vector3 axis_a = Vector3(0.0, 1.0, 0.0);  ///< world direction of the plane's first coordinate
  Vector3 axis_b = Vector3(0.0, 0.0, 1.0);  ///< world direction of the second coordinate
  double speed = 0.1;                      ///< programmed speed V (m/s)
  double ramp_time = 0.3;                  ///< T_a (s)
  double rest_before = 0.1;                ///< standstill before the motion (s)
  double rest_after = 0.6;                 ///< standstill after it (s), lets the servo settle
  double sample_time = 0.004;              ///< Ts (s)
  /// Throws InvalidArgument naming the bad field.
  void validate(double path_length) const;
};

/// The references of one trial, n samples at t = j Ts, j = 0..n-1.
struct Reference {
  double sample_time = 0.0;
  Eigen::Index samples = 0;
  Eigen::Matrix3Xd position;  ///< wrist centre (m), 3 x n
  Eigen::Matrix3Xd q;         ///< link angles (rad), 3 x n
  Eigen::Matrix3Xd qd;        ///< rad/s
  Eigen::Matrix3Xd qdd;       ///< rad/s^2
};

/// Path parameter s(t) of the smooth speed profile (m) for a path of length `length`.
double path_distance(double t, double length, const PathMotion& motion);

/// Samples the path, solves the inverse kinematics sample by sample (each from the previous
/// solution, the first from `q_guess`) and differentiates the link angles by central
/// differences.
Reference make_reference(const RobotModel& robot, mjData* scratch, const PlanarPath& path,
                         const PathMotion& motion, const Vector3& q_guess);

/// A standstill reference at the link angles q for n samples.
Reference hold_reference(const RobotModel& robot, mjData* scratch, const Vector3& q,
                         Eigen::Index n, double sample_time);

}  // namespace ilc::robot
