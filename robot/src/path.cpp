#include "ilc/robot/path.hpp"

#include <ilc/types.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ilc::robot {

PlanarPath::PlanarPath(Vector2 start) : end_(std::move(start)) {}

PlanarPath& PlanarPath::line_to(const Vector2& end) {
  Segment s;
  s.a = end_;
  s.b = end;
  s.length = (end - end_).norm();
  segments_.push_back(s);
  total_ += s.length;
  end_ = end;
  return *this;
}

PlanarPath& PlanarPath::arc(const Vector2& center, double sweep) {
  const Vector2 r = end_ - center;
  const double radius = r.norm();
  require(radius > 0.0, "arc radius", radius, "> 0 (the current end lies on the centre)");
  require(std::isfinite(sweep) && sweep != 0.0, "arc sweep", sweep, "finite and non-zero");
  Segment s;
  s.is_arc = true;
  s.a = center;
  s.b = Vector2(radius, std::atan2(r.y(), r.x()));
  s.sweep = sweep;
  s.length = radius * std::abs(sweep);
  segments_.push_back(s);
  total_ += s.length;
  const double angle = s.b.y() + sweep;
  end_ = center + radius * Vector2(std::cos(angle), std::sin(angle));
  return *this;
}

Vector2 PlanarPath::at(double s) const {
  s = std::clamp(s, 0.0, total_);
  for (const Segment& seg : segments_) {
    if (s <= seg.length || &seg == &segments_.back()) {
      const double f = seg.length > 0.0 ? std::min(s / seg.length, 1.0) : 0.0;
      if (!seg.is_arc) return seg.a + f * (seg.b - seg.a);
      const double angle = seg.b.y() + f * seg.sweep;
      return seg.a + seg.b.x() * Vector2(std::cos(angle), std::sin(angle));
    }
    s -= seg.length;
  }
  return end_;
}

PlanarPath PlanarPath::fig4() {
  const double pi = std::numbers::pi;
  PlanarPath p(Vector2(0.0, 0.0));
  p.line_to(Vector2(0.200, 0.0))
      .arc(Vector2(0.200, 0.075), pi / 2)
      .line_to(Vector2(0.275, 0.175))
      .arc(Vector2(0.200, 0.175), pi)
      .line_to(Vector2(0.125, 0.100));
  return p;
}

void PathMotion::validate(double path_length) const {
  require(speed > 0.0 && std::isfinite(speed), "path speed", speed, "> 0 m/s");
  require(ramp_time > 0.0 && std::isfinite(ramp_time), "ramp time", ramp_time, "> 0 s");
  require(speed * ramp_time < path_length, "speed * ramp time", speed * ramp_time,
          "shorter than the path length " + format_value(path_length) + " m");
  require(rest_before >= 0.0, "rest before", rest_before, ">= 0 s");
  require(rest_after >= 0.0, "rest after", rest_after, ">= 0 s");
  require(sample_time > 0.0, "sample time", sample_time, "> 0 s");
  require(std::abs(axis_a.norm() - 1.0) < 1e-9 && std::abs(axis_b.norm() - 1.0) < 1e-9 &&
              std::abs(axis_a.dot(axis_b)) < 1e-9,
          "plane axes dot product", axis_a.dot(axis_b), "0 with unit axes");
}

double path_distance(double t, double length, const PathMotion& m) {
  const double pi = std::numbers::pi;
  const double V = m.speed;
  const double Ta = m.ramp_time;
  const double ramp_distance = V * Ta / 2.0;
  const double cruise = (length - 2.0 * ramp_distance) / V;
  // Integral of V sin^2(pi tau / (2 Ta)) = V (tau / 2 - Ta / (2 pi) sin(pi tau / Ta)).
  auto ramp = [&](double tau) { return V * (tau / 2.0 - Ta / (2.0 * pi) * std::sin(pi * tau / Ta)); };
  t -= m.rest_before;
  if (t <= 0.0) return 0.0;
  if (t < Ta) return ramp(t);
  if (t < Ta + cruise) return ramp_distance + V * (t - Ta);
  if (t < 2.0 * Ta + cruise) return length - ramp(2.0 * Ta + cruise - t);
  return length;
}

namespace {

void differentiate(Reference& r) {
  const Eigen::Index n = r.samples;
  const double h = r.sample_time;
  r.qd.setZero(3, n);
  r.qdd.setZero(3, n);
  for (Eigen::Index j = 1; j + 1 < n; ++j) {
    r.qd.col(j) = (r.q.col(j + 1) - r.q.col(j - 1)) / (2.0 * h);
    r.qdd.col(j) = (r.q.col(j + 1) - 2.0 * r.q.col(j) + r.q.col(j - 1)) / (h * h);
  }
}

}  // namespace

Reference make_reference(const RobotModel& robot, mjData* scratch, const PlanarPath& path,
                         const PathMotion& motion, const Vector3& q_guess) {
  motion.validate(path.length());
  const double duration = motion.rest_before + 2.0 * motion.ramp_time +
                          (path.length() - motion.speed * motion.ramp_time) / motion.speed +
                          motion.rest_after;
  Reference r;
  r.sample_time = motion.sample_time;
  r.samples = static_cast<Eigen::Index>(std::ceil(duration / motion.sample_time)) + 1;
  r.position.resize(3, r.samples);
  r.q.resize(3, r.samples);
  Vector3 q = q_guess;
  for (Eigen::Index j = 0; j < r.samples; ++j) {
    const double t = static_cast<double>(j) * motion.sample_time;
    const Vector2 s = path.at(path_distance(t, path.length(), motion));
    const Vector3 p = motion.p1 + s.x() * motion.axis_a + s.y() * motion.axis_b;
    q = inverse_kinematics(robot, scratch, p, q);
    r.position.col(j) = p;
    r.q.col(j) = q;
  }
  differentiate(r);
  return r;
}

Reference hold_reference(const RobotModel& robot, mjData* scratch, const Vector3& q,
                         Eigen::Index n, double sample_time) {
  Reference r;
  r.sample_time = sample_time;
  r.samples = n;
  r.q = q.replicate(1, n);
  r.position = forward_kinematics(robot, scratch, q).replicate(1, n);
  differentiate(r);
  return r;
}

}  // namespace ilc::robot
