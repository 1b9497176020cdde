// The Kalman-filter ILC of Algorithm 1 for a square group of m coupled axes (issue 15), on the
// stacked signals of mimo_system.hpp (m n samples, channel i at [i n, (i+1) n)).
//
// With the group LQ design of mimo_lq.hpp (M = W_u^-1 G^T W_z, S = I + G M) and the gain
// K_k = diag(kappa_k^0 I_n, ..., kappa_k^{m-1} I_n):
//   z_hat_{k+1} = z_hat_k + S^-1 (K_k (y_k - z_hat_k) - G (u_k^applied - u_k))   (5),(13)
//   u_{k+1}     = -M z_hat_{k+1}                                                  (12)
// and one scalar recursion per output i (per_output), or one for the group (scalar):
//   kappa_k^i   = p_k^i / (p_k^i + r_n^i)                 (or kappa, fixed rule)
//   r_Delta,k^i = |(G Delta_G (u_{k+1} - u_k^applied))_i|^2 / (n-1) + r_Delta_d    (adaptive)
//   p_{k+1}^i   = p_k^i r_n^i / (p_k^i + r_n^i) + r_Delta,k^i
// With the scalar gain, r_Delta,k = |G Delta_G du|^2 / (m (n-1)) + r_Delta_d: the pooled
// per-sample variance of the m outputs (the mean of the per-output estimates). docs/mimo.md
// derives both: (13) needs no commuting of K_k with S, so a diagonal K_k changes nothing there.
#pragma once

#include <vector>

#include "ilc/algorithms.hpp"
#include "ilc/mimo_lq.hpp"

namespace ilc {

/// One Kalman recursion for the whole group, or one per output.
enum class GainStructure {
  scalar,      ///< K_k = kappa_k I (the paper's Algorithm 1 on the stacked signals)
  per_output,  ///< K_k = diag(kappa_k^i I_n), one recursion p_k^i per output
};

struct MimoKalmanOptions {
  GainRule rule = GainRule::adaptive;
  GainStructure gain = GainStructure::per_output;
  double p0 = 1e4;                ///< p_0 (of every output)
  std::vector<double> r_n{5e-5};  ///< one value for every output, or one per output
  double r_delta_d = 1e-6;        ///< r_Delta_d (of every output)
  double kappa = 0.99;            ///< fixed rule only (every output)
  /// r_n^i: r_n[0] with one value, r_n[i] otherwise. Asserts 0 <= i < r_n.size() or one value.
  double r_n_of(int output) const;
  /// @throws InvalidArgument naming the parameter: p0 <= 0, an r_n <= 0 ("r_n[1] -1 must be a
  ///         finite variance > 0"), r_delta_d < 0, kappa outside (0, 1] (fixed rule), any
  ///         non-finite value, "r_n has 2 values, expected 1 or 3 (one per output)", or more
  ///         than one r_n with the scalar gain ("r_n has 3 values, expected 1 for the scalar
  ///         gain").
  void validate(int outputs) const;
};

/// Algorithm 1 on a group: LearningState::p holds p_k for the scalar gain (p_outputs empty);
/// LearningState::p_outputs holds p_k^i for the per-output gain (p is then 0). TrialReport's
/// kappa, p and r_delta hold the group's values (scalar) or their means over the outputs
/// (per_output, with the values per output in kappa_outputs, p_outputs, r_delta_outputs).
/// On a group with one axis, both structures equal KalmanIlc.
class MimoKalmanIlc final : public LearningAlgorithm {
 public:
  /// @throws InvalidArgument when lq is null or the options are invalid for its outputs.
  MimoKalmanIlc(MimoLqOperatorPtr lq, MimoKalmanOptions options);
  std::string_view name() const override { return algorithm_name(options_.rule); }
  /// m n.
  Eigen::Index samples() const override { return lq_->samples(); }
  int channels() const { return lq_->channels(); }
  LearningState initial_state() const override;
  /// @throws InvalidArgument naming the member, as LearningAlgorithm::validate, and for
  ///         p_outputs of the wrong length or with an entry <= 0, or a p the structure does not
  ///         use being non-zero.
  void validate(const LearningState& state) const override;
  const MimoKalmanOptions& options() const { return options_; }
  const MimoLqOperator& lq() const { return *lq_; }

 private:
  TrialReport do_step(LearningState& state, const Vector& z, const Vector* applied,
                      StepWorkspace& workspace) const override;
  MimoLqOperatorPtr lq_;
  MimoKalmanOptions options_;
};

/// The group LQ weights of a norm-optimal design (families.hpp): zeta = error_weight /
/// (input_weight + change_weight), H = the weight filter on every input (none: W_u = I),
/// delta_g = 0. @throws InvalidArgument when the options are invalid.
MimoLqWeights norm_optimal_weights(const NormOptimalOptions& options);

/// Norm-optimal ILC on a square group, on stacked signals with the lifted block G:
///   u_{k+1} = (W G^T G + (rho+lambda) W_u)^-1 [(lambda W_u + W G^T G) u_k + W G^T e_k],
/// through the group LQ backend chosen (make_mimo_lq; automatic = structured, O(n)).
/// @throws InvalidArgument when the options are invalid, G is not square or n < 2.
NormOptimalIlc make_norm_optimal(const TransferMatrix& G, const NormOptimalOptions& options,
                                 Eigen::Index n, Backend backend = Backend::automatic);

}  // namespace ilc

namespace ilc {

// ---------------------------------------------------------------------------------------------
// Inverse-model ILC on a square group (docs/mimo.md, "Inverse-model ILC").

/// det G = N(q^-1) / D(q^-1) of a square transfer matrix, by the Leibniz sum over the
/// permutations whose entries are all nonzero (O(m!) terms), on the common denominator
///   D = prod over the distinct denominators a of a^(c_a),
/// c_a the largest number of entries over a that one term of det G or of an (m-1) x (m-1) minor
/// holds (denominators are the same when their coefficients are bit for bit equal: a group
/// from a state space or a MIMO ARX fit shares them). D is then a multiple of every term's
/// denominator, N and every D adj(G)_ij are polynomials. Coefficients of N below 1e-12 times the
/// largest coefficient of its terms at either end are set to 0 (cancellation noise, e.g. a
/// zero det(G(infinity)) from a rank-deficient feedthrough).
/// @throws InvalidArgument when G is not square ("model is 2 x 3, expected a square transfer
///         matrix (one output per input)").
TransferFunction determinant(const TransferMatrix& G);

/// adj(G), (adj G)_ji = (-1)^(i+j) det(G without row i and column j), every entry over the
/// denominator D of determinant(G): G adj(G) = adj(G) G = det(G) I. A 1 x 1 G has adj = [D / D].
/// @throws InvalidArgument when G is not square.
TransferMatrix adjugate(const TransferMatrix& G);

/// The stable inverse of a square group over trials of n samples: an InverseOperator of m n
/// samples (stacked signals), so that InverseIlc(make_stable_inverse(G, n), gamma,
/// channelwise(Q, m)) is u_{k+1} = Q (u_k + gamma G^+ e_k) on the group.
///
/// Coupled G (an off-diagonal entry nonzero): G^+ = P (I_m (x) N^+), where det G = N / D
/// (determinant above), P = D adj(G) is a matrix of causal FIR filters and N^+ the SISO stable
/// inverse of the polynomial N (families.hpp: its delay d as an advance, its m_N zeros outside
/// the unit circle by non-causal stable inversion). Lifted causal filters commute, so
/// G P = N I holds exactly on the lifted trial and, on every channel,
///   (G G^+ e)_i(t) = e_i(t)   for t >= d + m_N
/// (delay() = d and nonminimum_phase_zeros() = m_N of N).
/// Decoupled G: the SISO stable inverse of each G_ii on its channel, exactly the SISO
/// operator; delay() and nonminimum_phase_zeros() of the axis with the largest d_i + m_i, so
/// that on every channel the identity holds for t >= delay() + nonminimum_phase_zeros().
///
/// Dense: the lifted block matrix L(P) blockdiag(N^+) (built in O(m^2 n^2 + m n^3)).
/// Structured (automatic): N^+'s recursions on each channel, then P's FIR filters,
/// O(n (deg N + m deg P)) per channel.
/// @throws InvalidArgument when G is not square, n < 2, det G is identically 0 ("inverse: det G
///         of the 2 x 2 model is identically 0, expected a nonsingular model"), det G (or a
///         decoupled G_ii) has a zero on the unit circle ("inverse: det G zero 1 (|z| 1) is on
///         the unit circle, expected zeros off |z| = 1 (no stable inverse exists)"), or
///         d + m_N >= n ("inverse: det G delay 3 + non-minimum-phase zeros 1 must be less than
///         the samples 4").
InverseOperatorPtr make_stable_inverse(const TransferMatrix& G, Eigen::Index n,
                                       Backend backend = Backend::automatic);

}  // namespace ilc
