// Forward kinematics against the closed form, and the inverse kinematics round trip.
#include "ilc/robot/kinematics.hpp"
#include "ilc/robot/path.hpp"

#include <gtest/gtest.h>

#include <random>

namespace ilc::robot {
namespace {

TEST(Kinematics, MujocoForwardMatchesClosedForm) {
  const RobotModel robot = RobotModel::load_default();
  DataPtr d = make_data(robot);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Vector3 q(angle(rng), angle(rng), angle(rng));
    const Vector3 p = forward_kinematics(robot, d.get(), q);
    const Vector3 expected = irb1400_forward(q);
    EXPECT_LT((p - expected).norm(), 1e-12) << "q = " << q.transpose() << "\nmujoco "
                                            << p.transpose() << "\nclosed form "
                                            << expected.transpose();
  }
  // Zero pose: lower arm vertical, upper arm horizontal.
  EXPECT_LT((forward_kinematics(robot, d.get(), Vector3::Zero()) - Vector3(0.87, 0.0, 1.195)).norm(),
            1e-12);
}

TEST(Kinematics, InverseRoundTripOverTheWorkspace) {
  const RobotModel robot = RobotModel::load_default();
  DataPtr d = make_data(robot);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> a1(-2.5, 2.5);
  std::uniform_real_distribution<double> a2(-0.8, 1.0);
  std::uniform_real_distribution<double> a3(-0.9, 1.0);
  std::normal_distribution<double> perturb(0.0, 0.05);
  for (int trial = 0; trial < 100; ++trial) {
    const Vector3 q(a1(rng), a2(rng), a3(rng));
    const Vector3 p = forward_kinematics(robot, d.get(), q);
    const Vector3 guess = q + Vector3(perturb(rng), perturb(rng), perturb(rng));
    const Vector3 q_ik = inverse_kinematics(robot, d.get(), p, guess);
    EXPECT_LT((q_ik - q).norm(), 1e-8) << "q = " << q.transpose() << " ik " << q_ik.transpose();
    EXPECT_LT((irb1400_forward(q_ik) - p).norm(), 1e-9);
  }
}

TEST(Kinematics, PaperStartPointsAreReachable) {
  const RobotModel robot = RobotModel::load_default();
  DataPtr d = make_data(robot);
  for (const Vector3& p1 : {Vector3(1.3, 0.1, 0.66), Vector3(0.6, 0.25, 0.8)}) {
    const Vector3 q = inverse_kinematics(robot, d.get(), p1, Vector3(0.0, 0.5, 0.0));
    EXPECT_LT((irb1400_forward(q) - p1).norm(), 1e-9);
  }
}

TEST(Kinematics, UnreachablePointThrows) {
  const RobotModel robot = RobotModel::load_default();
  DataPtr d = make_data(robot);
  EXPECT_THROW(inverse_kinematics(robot, d.get(), Vector3(3.0, 0.0, 0.5), Vector3(0.0, 0.5, 0.0)),
               std::runtime_error);
}

TEST(Path, Fig4PathLengthAndContinuity) {
  const PlanarPath path = PlanarPath::fig4();
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(path.length(), 0.2 + 0.075 * pi / 2 + 0.1 + 0.075 * pi + 0.075, 1e-12);
  for (double s = 0.0; s < path.length(); s += 1e-4) {
    EXPECT_LT((path.at(s + 1e-4) - path.at(s)).norm(), 1e-4 + 1e-12) << "s = " << s;
  }
  EXPECT_LT((path.at(path.length()) - Vector2(0.125, 0.1)).norm(), 1e-12);
}

TEST(Path, SpeedProfileReachesTheProgrammedSpeed) {
  PathMotion motion;
  motion.speed = 0.25;
  const double length = 0.7;
  const double h = 1e-5;
  const double t_mid = motion.rest_before + motion.ramp_time + 0.5;
  EXPECT_NEAR((path_distance(t_mid + h, length, motion) - path_distance(t_mid - h, length, motion)) /
                  (2 * h),
              0.25, 1e-9);
  EXPECT_EQ(path_distance(0.0, length, motion), 0.0);
  EXPECT_NEAR(path_distance(100.0, length, motion), length, 1e-15);
  // Continuous at the end of the ramps.
  const double t_ramp = motion.rest_before + motion.ramp_time;
  EXPECT_NEAR(path_distance(t_ramp - 1e-9, length, motion), path_distance(t_ramp + 1e-9, length, motion),
              1e-9);
}

}  // namespace
}  // namespace ilc::robot
