// Design helpers for the scalar Kalman recursion of Sections II-D and III:
//   kappa_k   = p_k / (p_k + r_n)
//   p_{k+1}   = p_k r_n / (p_k + r_n) + r_Delta
#pragma once

namespace ilc {

/// All functions below that take r_n or r_delta_d throw InvalidArgument when r_n is not a finite
/// variance > 0 or r_delta_d not a finite variance >= 0 (kappa_of and p_next excepted: they are
/// the unchecked arithmetic of one step).

/// kappa = p / (p + r_n). Does not throw.
double kappa_of(double p, double r_n);
/// One step of the recursion: p r_n / (p + r_n) + r_delta. Does not throw.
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
/// @throws InvalidArgument "kappa_inf 1 must be in [0, 1)", or a bad r_n.
double r_delta_d_for_kappa(double r_n, double kappa_inf);

/// p_k after k steps from p0 with constant r_delta_d, in closed form (the recursion is a
/// Moebius map; its k-th power is taken through the eigenvalues of its 2 x 2 matrix).
/// @throws InvalidArgument when p0 is not a finite number > 0, k < 0, or a bad variance.
double p_after(long k, double p0, double r_n, double r_delta_d);

/// The first k with kappa_k < level, for the recursion with constant r_delta_d; -1 when
/// kappa_k stays at or above level for all k (level <= kappa_inf).
/// @throws InvalidArgument "kappa level 1 must be in (0, 1)", or a bad p0 or variance.
long iterations_until_kappa_below(double level, double p0, double r_n, double r_delta_d);

}  // namespace ilc
