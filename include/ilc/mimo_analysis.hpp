// The trial-to-trial analysis of a group's learning (issue 15): the library part of `ilc check`
// for a group of m coupled axes, with the design model G and a true plant P, both m x m
// transfer matrices, on stacked signals of m n samples (mimo_system.hpp).
//
// Each map is built from the formulas in dense block matrices (lifted: (m n) x (m n), blocks
// n x n; frequency: m x m complex at each w), independently of the group's LQ backends.
// With the lifted G, P, W_u^-1 = blockdiag(H_j H_j^T) (I without H) and W_z = zeta I:
//
//   Kalman family (mimo_lq.hpp's (12), (13)), z_k = P u_k + d, u_k = -M z_hat_k:
//     d_hat_{k+1} = d_hat_k + K (y_k - z_hat_k),  S z_hat_{k+1} = d_hat_{k+1}  (z_hat = G u +
//     d_hat) z_hat_{k+1} = T(K) z_hat_k + S^-1 K d, T(K) = I - S^-1 K (I + P M),   M = zeta W_u^-1
//     G^T,  S = I + G M, K = kappa I (scalar) or blockdiag(kappa_i I_n) (per output: K acts on the
//     outputs, before S^-1). With P = G: T = I - S^-1 K S, which is (1 - kappa) I for a scalar
//     kappa. T(e^{iw}) = I - S(w)^-1 K (I + P(w) M(w)),  M(w) = zeta D_H(w) G(w)^H, D_H =
//     diag(|H_j(e^{iw})|^2), S(w) = I + G(w) M(w).
//   Norm-optimal (families.hpp, c = rho + lambda, r = rho / c, zeta = W / c):
//     T = (1 - r) I - M S^-1 (P - r G);  the error map (rho = 0): E = I - P M S^-1.
//   Gradient with a fixed step, Q = blockdiag(H_q,j H_q,j^T):
//     T = Q (I - beta G^T P);  the error map (no Q): E = I - beta P G^T;
//     T(e^{iw}) = D_Q (I - beta G(w)^H P(w)),  E(e^{iw}) = I - beta P(w) G(w)^H.
//
// rho and norm: the lifted method takes dense eigenvalues and the largest singular value of the
// (m n) x (m n) matrix (O((m n)^3)); the frequency method the spectrum of the block Laurent
// operator, the union over w of the eigenvalues of T(e^{iw}), so rho = sup_w max|eig T(e^{iw})|,
// and norm = sup_w sigma_max(T(e^{iw})) (for m = 1 both are sup_w |T(e^{iw})|, analysis.hpp).
#pragma once

#include <optional>
#include <variant>
#include <vector>

#include "ilc/analysis.hpp"
#include "ilc/mimo_lq.hpp"
#include "ilc/mimo_system.hpp"

namespace ilc {

/// The group Kalman family: kappa in [kappa_min, kappa_max], either one kappa for the group or
/// (per_output) one per output, each anywhere in the range. T(K) is affine in K, so its largest
/// singular value is convex in K and its maximum over the range is at a corner: the ends for a
/// scalar kappa, the 2^m corners of the box for per-output gains. The spectral radius for a
/// scalar kappa is max |1 - kappa lambda(S^-1 (I + P M))|, convex too; for per-output gains the
/// analysis reports the largest over the corners, which need not bound the inside of the box.
struct MimoKalmanMap {
  TransferMatrix G;
  MimoLqWeights weights;  ///< zeta and H (delta_g does not enter the map)
  double kappa_min = 0.0;
  double kappa_max = 1.0;
  bool per_output = false;
};

/// Group norm-optimal ILC (NormOptimalMap for a group): H holds 0, 1 or m filters of W_u^-1.
struct MimoNormOptimalMap {
  TransferMatrix G;
  double error_weight = 1.0;
  double input_weight = 0.0;
  double change_weight = 1.0;
  std::vector<TransferFunction> H;
};

/// Group gradient ILC with a fixed step (GradientMap for a group): Hq holds 0, 1 or m filters.
struct MimoGradientMap {
  TransferMatrix G;
  double beta = 1.0;
  std::vector<TransferFunction> Hq;
};

using MimoTrialMap = std::variant<MimoKalmanMap, MimoNormOptimalMap, MimoGradientMap>;

/// A MapReport (printed as for one axis) with the gains of the Kalman family per output.
struct MimoMapReport : MapReport {
  /// The K (m entries) at which rho and norm were found (Kalman family; the scalar kappa_rho and
  /// kappa_norm of MapReport hold their largest entry).
  Vector kappa_rho_per_output;
  Vector kappa_norm_per_output;
  double omega_rho = 0.0;  ///< frequency method: the w of the supremum of rho
};

/// The (m n) x (m n) lifted input map T of the group at the gains kappa (Kalman family: 1 entry
/// for K = kappa I, or m for K = blockdiag(kappa_i I); ignored by the other maps).
/// @throws InvalidArgument when G or P is not square, they differ in size ("plant P is 3 x 3,
///         expected 2 x 2 (as the model)"), n < 2, a weight or gain is invalid, or kappa has
///         another size or an entry outside [0, 1].
Matrix lifted_mimo_trial_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n,
                             const Vector& kappa = Vector::Ones(1));

/// T(e^{iw}), m x m, at the gains kappa (as lifted_mimo_trial_map). @throws as it.
Eigen::MatrixXcd mimo_trial_map_response(const MimoTrialMap& map, const TransferMatrix& P,
                                         double omega, const Vector& kappa = Vector::Ones(1));

/// The error map of the laws u_{k+1} = u_k + B z_k (norm-optimal without input weight, gradient
/// without Q): E = I + P B restricted to the samples t >= d_i of each output i,
/// d_i = min_j delay(P_ij) (the first sample any input reaches); the other samples of the error
/// do not change (E is the identity on them). Stacked by output: sum_i (n - d_i) rows.
/// @throws InvalidArgument as lifted_mimo_trial_map, for a law without an error map of its own
///         or when no sample is reached.
Matrix lifted_mimo_error_map(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n);

/// The lifted analysis: as analyse_lifted (analysis.hpp), map `error` for the laws with an error
/// map (error_from = the largest d_i), rho and norm of T (and E) over the corners of the gains.
/// Costs O(corners (m n)^3).
MimoMapReport analyse_mimo_lifted(const MimoTrialMap& map, const TransferMatrix& P, Eigen::Index n);

/// The frequency analysis: rho(w) = max|eig T(e^{iw})| and norm(w) = sigma_max (of E(e^{iw})
/// for the laws with an error map; input_norm of T(e^{iw})) on `points` frequencies in [0, pi],
/// each of the 8 largest local maxima refined by golden-section search between its neighbours.
/// @throws InvalidArgument as lifted_mimo_trial_map, or points < 16.
MimoMapReport analyse_mimo_frequency(const MimoTrialMap& map, const TransferMatrix& P,
                                     int points = 4096);

/// Lifted when m n <= kLiftedMaxSamples, frequency otherwise (or as method says).
MimoMapReport analyse_mimo_trial_map(const MimoTrialMap& map, const TransferMatrix& P,
                                     Eigen::Index n,
                                     std::optional<MapMethod> method = std::nullopt);

}  // namespace ilc
