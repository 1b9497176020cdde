// Design helpers for the scalar Kalman recursion of Sections II-D and III:
//   kappa_k   = p_k / (p_k + r_n)
//   p_{k+1}   = p_k r_n / (p_k + r_n) + r_Delta
#pragma once

namespace ilc {

/// kappa = p / (p + r_n).
double kappa_of(double p, double r_n);
/// One step of the recursion: p r_n / (p + r_n) + r_delta.
double p_next(double p, double r_n, double r_delta);

/// The fixed point of the recursion with constant r_delta_d > 0:
///   p_inf = r_delta_d / 2 * (1 + sqrt(1 + 4 r_n / r_delta_d)).
/// The paper's (17) prints 2 r_n / r_delta_d under the root, which is not the fixed point;
/// see p_infinity_as_printed and docs/paper-notes.md.
double p_infinity(double r_n, double r_delta_d);
/// (17) exactly as printed in the paper, kept to document the misprint.
double p_infinity_as_printed(double r_n, double r_delta_d);
/// p_inf / (p_inf + r_n).
double kappa_infinity(double r_n, double r_delta_d);
/// The r_delta_d for which kappa_infinity(r_n, r_delta_d) = kappa_inf (0 < kappa_inf < 1):
///   r_delta_d = r_n kappa_inf^2 / (1 - kappa_inf).
double r_delta_d_for_kappa(double r_n, double kappa_inf);

/// p_k after k steps from p0 with constant r_delta_d, in closed form (the recursion is a
/// Moebius map; its k-th power is taken through the eigenvalues of its 2 x 2 matrix).
double p_after(long k, double p0, double r_n, double r_delta_d);

/// The first k with kappa_k < level, for the recursion with constant r_delta_d; -1 when
/// kappa_k stays at or above level for all k (level <= kappa_inf).
long iterations_until_kappa_below(double level, double p0, double r_n, double r_delta_d);

}  // namespace ilc
