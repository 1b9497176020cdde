#include "ilc/robot/identification.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

namespace ilc::robot {

TransferFunction FirstOrderModel::transfer_function() const {
  return TransferFunction({0.0, b}, {1.0, -a});
}

FirstOrderModel fit_first_order(const Vector& u, const Vector& y) {
  require(u.size() >= 3, "identification samples", static_cast<double>(u.size()), ">= 3");
  require_signal(y, u.size(), "identification output y");
  require_signal(u, u.size(), "identification input u");
  const Eigen::Index m = u.size() - 1;
  Eigen::MatrixX2d phi(m, 2);
  phi.col(0) = y.head(m);
  phi.col(1) = u.head(m);
  const Vector target = y.tail(m);
  const Eigen::Matrix2d normal = phi.transpose() * phi;
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(normal);
  const double largest = svd.singularValues()(0);
  const double cond = largest > 0.0 ? largest / svd.singularValues()(1) : INFINITY;
  if (!(cond < 1e12)) {
    throw std::runtime_error("identification data do not excite the model (condition number " +
                             format_value(cond) + ")");
  }
  const Eigen::Vector2d theta = phi.colPivHouseholderQr().solve(target);
  FirstOrderModel model;
  model.a = theta(0);
  model.b = theta(1);
  model.residual_rms = std::sqrt((target - phi * theta).squaredNorm() / static_cast<double>(m));
  return model;
}

Vector random_steps(Eigen::Index n, double amplitude, int min_hold, int max_hold, int rest,
                    std::uint64_t seed) {
  require(n >= 1, "excitation samples", static_cast<double>(n), ">= 1");
  require(amplitude > 0.0, "excitation amplitude", amplitude, "> 0");
  require(min_hold >= 1 && max_hold >= min_hold, "excitation hold", min_hold,
          ">= 1 and <= max_hold");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> level(-amplitude, amplitude);
  std::uniform_int_distribution<int> hold(min_hold, max_hold);
  Vector u = Vector::Zero(n);
  Eigen::Index j = rest;
  while (j < n - rest) {
    const double v = level(rng);
    const Eigen::Index end = std::min<Eigen::Index>(n - rest, j + hold(rng));
    u.segment(j, end - j).setConstant(v);
    j = end;
  }
  return u;
}

FirstOrderModel paper_model(int motor) {
  require(motor >= 1 && motor <= 3, "motor", motor, "1, 2 or 3");
  FirstOrderModel m;
  if (motor == 3) {
    m.a = 0.87;
    m.b = 0.13;
  } else {
    m.a = 0.9;
    m.b = 0.1;
  }
  return m;
}

}  // namespace ilc::robot
