#include "ilc/paper.hpp"

#include "ilc/butterworth.hpp"

namespace ilc::paper {

TransferFunction motor_model(int motor) {
  require(motor >= 1 && motor <= 3, "motor", motor, "1, 2 or 3");
  if (motor == 3) return TransferFunction({0.0, 0.13}, {1.0, -0.87});
  return TransferFunction({0.0, 0.1}, {1.0, -0.9});
}

TransferFunction weight_filter() { return butterworth(filter_order, filter_cutoff); }

LqWeights lq_weights() {
  LqWeights w;
  w.zeta = zeta;
  w.H = weight_filter();
  w.delta_g = delta_g;
  return w;
}

KalmanOptions kalman_options(GainRule rule) {
  KalmanOptions o;
  o.rule = rule;
  o.p0 = p0;
  o.r_n = r_n;
  o.r_delta_d = r_delta_d;
  o.kappa = fixed_kappa;
  return o;
}

TraditionalIlc traditional_ilc(Eigen::Index n) {
  return TraditionalIlc(zero_phase_filter(weight_filter(), n), shifted_filter(l_gain, l_shift, n));
}

}  // namespace ilc::paper
