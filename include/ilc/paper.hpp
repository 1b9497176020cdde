// The paper's own design (Norrlof 2002, Sections V-A and V-C), in one place: the identified
// motor models (19), the LQ weights, the Kalman-filter variances and the traditional ILC (14)
// used for comparison. Examples, tests, benchmarks and the robot experiment take them from here.
#pragma once

#include "ilc/algorithms.hpp"
#include "ilc/lq.hpp"
#include "ilc/operators.hpp"
#include "ilc/system.hpp"

namespace ilc::paper {

inline constexpr double p0 = 1e4;             ///< p_0
inline constexpr double zeta = 1e3;           ///< W_z = zeta I
inline constexpr double r_delta_d = 1e-6;     ///< r_Delta_d
inline constexpr double r_n = 5e-5;           ///< r_n
inline constexpr double delta_g = 0.5;        ///< Delta_G = 0.5 I
inline constexpr int filter_order = 2;        ///< H: Butterworth of order 2 ...
inline constexpr double filter_cutoff = 0.2;  ///< ... at 0.2 of the Nyquist frequency
inline constexpr double fixed_kappa = 0.99;   ///< the fixed-gain comparison (Section V-D)
inline constexpr double l_gain = 0.9;         ///< L(q) = 0.9 q^4 in (14)
inline constexpr int l_shift = 4;
inline constexpr double kappa_infinity_stated = 0.10;  ///< kappa_inf as Section V-C states it

/// Model (19) of motor `motor` (1, 2 or 3): 0.1 q^-1 / (1 - 0.9 q^-1) for motors 1 and 2,
/// 0.13 q^-1 / (1 - 0.87 q^-1) for motor 3.
/// @throws InvalidArgument "motor 4 must be 1, 2 or 3".
TransferFunction motor_model(int motor);

/// The Butterworth filter H of Section V-C (W_u^-1 = H H^T), also the Q filter of (14).
TransferFunction weight_filter();

/// zeta = 1e3, H = weight_filter(), Delta_G = 0.5 I.
LqWeights lq_weights();

/// Algorithm 1 with p0, r_n, r_Delta_d of Section V-C, for the given gain rule (the fixed rule
/// uses kappa = 0.99).
KalmanOptions kalman_options(GainRule rule = GainRule::adaptive);

/// The traditional ILC (14) of Section V-C over n samples: Q = H H^T (zero phase), L = 0.9 q^4.
TraditionalIlc traditional_ilc(Eigen::Index n);

}  // namespace ilc::paper
