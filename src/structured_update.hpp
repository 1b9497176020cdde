// Internal: the structured backend's fused step of Algorithm 1 (KalmanIlc::do_step). Not
// installed; implemented in structured_lq.cpp.
#pragma once

#include "ilc/lq.hpp"

namespace ilc::detail {

/// Without an applied input, (13) and the energy of the adaptive rule,
///   z_next = z_hat + S^-1 (kappa (z - z_hat)),   u_next = control(z_next),
///   energy = model_error_energy(u_next - *u_base)            (0 when u_base is null),
/// with the operations of solve_S, control and model_error_energy sample for sample, as three
/// block passes: the innovations pass with kappa (z - z_hat) formed on the fly (writes the scaled
/// innovations into z_next); the adjoint pass of the solve, + z_hat, G^T and H^T as one
/// anti-causal recursion (writes z_next and H^T G^T z_next into u_next); H, - u_base and the
/// energy of G du as one causal recursion (writes u_next). Each n-vector is read and written
/// once; six filter passes and four vector passes become three. Below one chunk of the block
/// passes (block_filter.hpp) every sample is computed serially and the result is bit for bit
/// that of the operations one by one; above, they differ by rounding only (the start states of
/// the sub-blocks of a fused pass are combined once for the cascade).
/// Returns false, and touches nothing, when lq is not the structured backend or its orders are
/// outside those of the fused passes (G and H each of order 1 .. kMaxFusedOrder); the caller
/// then composes the operations. z_next and u_next are resized to n and must not be z, z_hat or
/// *u_base.
bool structured_kalman_update(const LqOperator& lq, double kappa, const Vector& z,
                              const Vector& z_hat, const Vector* u_base, Vector& z_next,
                              Vector& u_next, double& energy);

/// Largest order of G and of H for which structured_kalman_update fuses the passes.
constexpr int kMaxFusedOrder = 4;

}  // namespace ilc::detail
