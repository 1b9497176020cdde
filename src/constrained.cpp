#include "ilc/constrained.hpp"

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <limits>

#include "double_double.hpp"
#include "ilc/design.hpp"
#include "ilc/operators.hpp"

namespace ilc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void norms(const Vector& z, TrialReport& r) {
  r.norm_inf = z.lpNorm<Eigen::Infinity>();
  r.norm_2 = z.norm();
}

void put_summary(const QpSummary& s, TrialReport& r) {
  r.solver_iterations = s.iterations;
  r.solver_residual = s.residual;
  r.active_constraints = s.active;
}

/// out = clamp(v, lo, hi) sample by sample.
template <class V>
void clamp_into(const V& v, const Vector& lo, const Vector& hi, Vector& out) {
  out = v.cwiseMax(lo).cwiseMin(hi);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
void InputConstraints::validate() const {
  if (u_min) require_finite(*u_min, "u_min");
  if (u_max) require_finite(*u_max, "u_max");
  if (du_max) require_positive(*du_max, "du_max");
  if (u_min && u_max && !(*u_min < *u_max))
    require(false, "u_min", *u_min, "< u_max " + format_value(*u_max));
}

void InputConstraints::box(const Vector& applied, Vector& lo, Vector& hi) const {
  validate();
  const Eigen::Index n = applied.size();
  const double a_min = u_min.value_or(-kInf), a_max = u_max.value_or(kInf);
  lo.resize(n);
  hi.resize(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    double l = a_min, h = a_max;
    if (du_max) {
      l = std::max(l, applied[t] - *du_max);
      h = std::min(h, applied[t] + *du_max);
    }
    if (l > h) {  // applied[t] too far outside [u_min, u_max]: the magnitude bound wins
      l = h = applied[t] > a_max ? a_max : a_min;
    }
    lo[t] = l;
    hi[t] = h;
  }
}

void QpOptions::validate() const {
  require_positive(tolerance, "tolerance");
  require_at_least(max_iterations, "max_iterations", 1);
}

// ---------------------------------------------------------------------------------------------
BoxConstrainedLq::BoxConstrainedLq(LqOperatorPtr lq, SignalOperatorPtr W_u_inv,
                                   double W_u_inv_bound, QpOptions options)
    : lq_(std::move(lq)),
      W_u_inv_(std::move(W_u_inv)),
      lipschitz_(W_u_inv_bound),
      options_(options) {
  if (!lq_) throw InvalidArgument("BoxConstrainedLq needs an LQ design, got none");
  if (W_u_inv_ && W_u_inv_->samples() != lq_->samples())
    throw InvalidArgument("W_u^-1 has " + std::to_string(W_u_inv_->samples()) +
                          " samples but the LQ design " + std::to_string(lq_->samples()));
  require_positive(lipschitz_, "bound on |W_u^-1|");
  options_.validate();
}

BoxConstrainedLq BoxConstrainedLq::from_weights(const TransferFunction& G, const LqWeights& weights,
                                                Eigen::Index n, Backend backend,
                                                QpOptions options) {
  LqOperatorPtr lq = make_lq(G, weights, n, backend);  // validates the weights and n
  if (weights.W_u_inv) {
    const Matrix& W = *weights.W_u_inv;
    if ((W - W.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + W.cwiseAbs().maxCoeff()))
      throw InvalidArgument("W_u^-1 must be symmetric for the constrained LQ design");
    if (Eigen::LLT<Matrix>(W).info() != Eigen::Success)
      throw InvalidArgument("W_u^-1 must be positive definite for the constrained LQ design");
    // |W|_2 <= |W|_inf for a symmetric W (the largest absolute row sum).
    const double bound = W.cwiseAbs().rowwise().sum().maxCoeff();
    return BoxConstrainedLq(std::move(lq), matrix_operator(W), bound, options);
  }
  BoxConstrainedLq qp = [&] {
    if (weights.H) {
      // |H|_2 <= sum_t |h_t| (Young's inequality for the truncated convolution).
      const double h1 = weights.H->markov(n).lpNorm<1>();
      return BoxConstrainedLq(std::move(lq), zero_phase_filter(*weights.H, n), h1 * h1, options);
    }
    return BoxConstrainedLq(std::move(lq), nullptr, 1.0, options);
  }();
  if (!weights.W_z && !weights.Delta_G) {
    if (!weights.H || weights.H->num().front() != 0.0) {
      qp.pre_G_ = G;
      qp.pre_zeta_ = weights.zeta;
      if (weights.H) {
        qp.pre_H_inv_ = TransferFunction(weights.H->den(), weights.H->num());
        qp.pre_H_ = *weights.H;
      }
    }
  }
  return qp;
}

void BoxConstrainedLq::apply_Q_inv(const Vector& nu, Vector& out, Vector& s1, Vector& s2) const {
  // Q^-1 nu = w - M S^-1 G w = w + control(solve_S(G w)), w = W_u^-1 nu.
  const Vector w = W_u_inv_ ? W_u_inv_->apply(nu) : nu;
  lq_->apply_G(w, s1);
  lq_->solve_S(s1, s2);
  lq_->control(s2, out);
  out += w;
}

namespace {

/// The relative KKT residual of the pair (u(nu), nu): |u - clamp(u + L nu)|_inf / size, and the
/// projection c = clamp(u + L nu) that it compares with. u = clamp(ux) is written too.
double kkt_residual(const Vector& ux, const Vector& nu, double L, const Vector& lo,
                    const Vector& hi, const Vector* offset, double floor, Vector& w, Vector& c,
                    Vector& u) {
  w = ux + L * nu;
  clamp_into(w, lo, hi, c);
  clamp_into(ux, lo, hi, u);
  // Relative to the input u = offset + v, not to the step v.
  const double size =
      offset ? (u + *offset).lpNorm<Eigen::Infinity>() : u.lpNorm<Eigen::Infinity>();
  return (ux - c).lpNorm<Eigen::Infinity>() / std::max(size, floor);
}

/// The active sets of the semismooth Newton step (c = L, as in the residual): the samples where
/// u + L nu leaves [lo, hi], in `set`, with the bound they are held at in `bound`.
void active_set(const Vector& ux, const Vector& nu, double L, const Vector& lo, const Vector& hi,
                std::vector<Eigen::Index>& set, Vector& bound) {
  set.clear();
  for (Eigen::Index t = 0; t < ux.size(); ++t) {
    const double v = ux[t] + L * nu[t];
    if (v > hi[t]) {
      set.push_back(t);
      bound[t] = hi[t];
    } else if (v < lo[t]) {
      set.push_back(t);
      bound[t] = lo[t];
    }
  }
}

}  // namespace

double BoxConstrainedLq::estimate_Q_inv_norm(long& products) const {
  // Power iteration on Q^-1 (symmetric positive definite) from a fixed pseudo-random start
  // (every frequency present); the Rayleigh quotient approaches |Q^-1| from below.
  const Eigen::Index n = samples();
  Vector x(n), y(n), s1, s2;
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  for (Eigen::Index t = 0; t < n; ++t) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    x[t] = static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
  }
  x /= x.norm();
  double estimate = 0.0;
  for (int k = 0; k < 30; ++k) {
    apply_Q_inv(x, y, s1, s2);
    ++products;
    estimate = x.dot(y);
    const double norm = y.norm();
    if (!(norm > 0.0)) break;
    x = y / norm;
  }
  return estimate;
}

void BoxConstrainedLq::precondition(const std::vector<Eigen::Index>& set, const Vector& x,
                                    Vector& out) const {
  out.resize(x.size());
  if (!pre_G_) {
    out = x;
    return;
  }
  const auto m = static_cast<Eigen::Index>(set.size());
  for (Eigen::Index a = 0; a < m;) {
    Eigen::Index b = a + 1;
    // Whole runs: (H_l H_l^T)^-1 is a recursion with the zeros of H as poles (the Butterworth's
    // double zero at -1: growth like l^2), but cutting the runs into chunks leaves the modes
    // across the cuts unpreconditioned, which costs more (docs/algorithms.md).
    while (b < m && set[static_cast<std::size_t>(b)] == set[static_cast<std::size_t>(b - 1)] + 1)
      ++b;
    const Vector chunk = x.segment(a, b - a);
    Vector y = pre_zeta_ * pre_G_->filter_adjoint(pre_G_->filter(chunk));
    if (pre_H_inv_) {
      y += pre_H_inv_->filter_adjoint(pre_H_inv_->filter(chunk));
    } else {
      y += chunk;
    }
    out.segment(a, b - a) = y;
    a = b;
  }
}

void BoxConstrainedLq::apply_Q_inv_on(const std::vector<Eigen::Index>& set, const Vector& x,
                                      Vector& out, Vector& full, Vector& q, Vector& s1,
                                      Vector& s2) const {
  full.setZero();
  for (std::size_t i = 0; i < set.size(); ++i) full[set[i]] = x[static_cast<Eigen::Index>(i)];
  apply_Q_inv(full, q, s1, s2);
  out.resize(static_cast<Eigen::Index>(set.size()));
  for (std::size_t i = 0; i < set.size(); ++i) out[static_cast<Eigen::Index>(i)] = q[set[i]];
}

QpSummary BoxConstrainedLq::solve(const Vector& d, const Vector& lo_u, const Vector& hi_u,
                                  Vector& u, const Vector* offset, Vector* multipliers) const {
  const Eigen::Index n = samples();
  require_signal(d, n, "QP d");
  require_size(lo_u, n, "QP lo");
  require_size(hi_u, n, "QP hi");
  if (offset) require_signal(*offset, n, "QP offset");
  for (Eigen::Index t = 0; t < n; ++t)
    if (!(lo_u[t] <= hi_u[t]))
      throw InvalidArgument("QP box sample " + std::to_string(t) + " has lo " +
                            format_value(lo_u[t]) + " and hi " + format_value(hi_u[t]) +
                            ", expected lo <= hi");
  // The box of the QP's variable v = u - offset.
  Vector lo_v, hi_v;
  if (offset) {
    lo_v = lo_u - *offset;
    hi_v = hi_u - *offset;
  }
  const Vector& lo = offset ? lo_v : lo_u;
  const Vector& hi = offset ? hi_v : hi_u;

  const double L = lipschitz_;  // the bound |W_u^-1| >= |Q^-1|: the residual's scale
  Vector s1, s2, u0, v0;
  lq_->solve_S(d, s1);
  lq_->control(s1, u0);  // the unconstrained optimum
  // With a weight filter, u_0 = H v_0, v_0 = -zeta H^T G^T S^-1 d (control() without its outer
  // H): the exact step 2 evaluates u(nu) from v_0.
  if (pre_H_) v0 = -pre_zeta_ * pre_H_->filter_adjoint(pre_G_->filter_adjoint(s1));
  long it = 0;
  // The dual step 1 / L_est, L_est an estimate of |Q^-1| from below (power iteration), with a
  // margin, and at most the bound L: with W_u^-1 = H H^T the bound can be many times |Q^-1|.
  double step = 1.0 / L;
  if (!((u0.array() >= lo.array()).all() && (u0.array() <= hi.array()).all())) {
    const double estimate = estimate_Q_inv_norm(it);
    step = 1.0 / std::min(L, 1.25 * estimate);
  }
  const double floor = std::max(DBL_EPSILON * (offset ? (u0 + *offset).lpNorm<Eigen::Infinity>()
                                                      : u0.lpNorm<Eigen::Infinity>()),
                                DBL_MIN);
  const double tol = options_.tolerance;

  // Phase 1, FISTA on the dual: nu the iterate, xi the extrapolated point, q_* = Q^-1 of each.
  // It finds the active set; phase 2 (below) solves the equations of that active set.
  Vector nu = Vector::Zero(n), xi = Vector::Zero(n), q_nu = Vector::Zero(n), q_xi = Vector::Zero(n),
         q_new(n), nu_new(n), ux(n), w(n), c(n);
  double theta = 1.0;
  QpSummary summary;
  // Phase 2 starts once the residual is below this (or FISTA stalls), and falls back to FISTA
  // when it fails to reach the tolerance.
  double handover = std::max(tol, 1e-3);
  for (;; ++it) {
    ux = u0 - q_xi;  // u(xi)
    summary.residual = kkt_residual(ux, xi, L, lo, hi, offset, floor, w, c, u);
    if (summary.residual <= tol || it >= options_.max_iterations) {
      nu = xi;
      break;
    }
    if (summary.residual <= handover) {
      // Phase 2, primal-dual active set (Hintermueller, Ito & Kunisch 2002) on the dual: with
      // the active sets A_hi = {u + L nu > hi}, A_lo = {u + L nu < lo} and nu = 0 elsewhere,
      // nu_A solves u(nu)_A = bound_A, i.e. (Q^-1)_AA nu_A = (u0 - bound)_A, by conjugate
      // gradients on the O(n) product with Q^-1.
      Vector p_nu = xi, p_q = q_xi;
      double residual;
      if (pre_H_) {
        Vector p_ux;
        residual = polish_exact(v0, lo, hi, L, offset, floor, p_nu, p_ux, it);
        p_q = u0 - p_ux;
      } else {
        residual = active_set_polish(u0, lo, hi, L, offset, floor, p_nu, p_q, it);
      }
      if (residual <= tol) {
        nu.swap(p_nu);
        ux = u0 - p_q;
        summary.residual = kkt_residual(ux, nu, L, lo, hi, offset, floor, w, c, u);
        break;
      }
      // Not there: continue FISTA with a lower handover, from the polished point (without
      // momentum) when it is the better one.
      handover = std::max(tol, 0.01 * handover);
      if (residual < summary.residual) {
        xi = p_nu;
        nu = p_nu;
        q_xi = p_q;
        q_nu = p_q;
        theta = 1.0;
        ux = u0 - q_xi;
        summary.residual = kkt_residual(ux, xi, L, lo, hi, offset, floor, w, c, u);
      }
      if (it >= options_.max_iterations) {
        nu = xi;
        ux = u0 - q_xi;
        summary.residual = kkt_residual(ux, xi, L, lo, hi, offset, floor, w, c, u);
        break;
      }
    }
    // The prox-gradient step on the dual, xi + step (u - c'), c' = clamp(u + nu / step):
    // exactly 0 where the projection did not move u + xi / step (an inactive sample).
    w = ux + xi / step;
    clamp_into(w, lo, hi, c);
    nu_new = step * (w - c);
    apply_Q_inv(nu_new, q_new, s1, s2);
    // Gradient restart (O'Donoghue & Candes 2015): drop the momentum when it points uphill.
    if ((xi - nu_new).dot(nu_new - nu) > 0.0) theta = 1.0;
    const double theta_next = 0.5 * (1.0 + std::sqrt(1.0 + 4.0 * theta * theta));
    const double beta = (theta - 1.0) / theta_next;
    xi = nu_new + beta * (nu_new - nu);
    q_xi = q_new + beta * (q_new - q_nu);
    nu.swap(nu_new);
    q_nu.swap(q_new);
    theta = theta_next;
  }
  // The residual's w, c, u are those of the returned multiplier nu.
  summary.iterations = it;
  summary.converged = summary.residual <= tol;
  // u = offset + v in the box exactly, and exactly at the bound where the last projection put
  // c on it (u is within the residual of c there): the active set is the multipliers' one.
  if (offset) u += *offset;
  u = u.cwiseMax(lo_u).cwiseMin(hi_u);
  long active = 0;
  for (Eigen::Index t = 0; t < n; ++t) {
    if (w[t] != c[t]) u[t] = c[t] == hi[t] ? hi_u[t] : lo_u[t];
    active += (u[t] == lo_u[t] || u[t] == hi_u[t]) ? 1 : 0;
  }
  summary.active = active;
  if (multipliers) *multipliers = nu;
  return summary;
}

double BoxConstrainedLq::active_set_polish(const Vector& u0, const Vector& lo, const Vector& hi,
                                           double L, const Vector* offset, double floor, Vector& nu,
                                           Vector& q_nu, long& iterations) const {
  const Eigen::Index n = samples();
  const double tol = options_.tolerance;
  Vector ux = u0 - q_nu, w(n), c(n), u(n), full(n), q(n), s1, s2;
  Vector best_nu = nu, best_q = q_nu;
  double best = kkt_residual(ux, nu, L, lo, hi, offset, floor, w, c, u);
  const double size = std::max(
      offset ? (u + *offset).lpNorm<Eigen::Infinity>() : u.lpNorm<Eigen::Infinity>(), floor);
  std::vector<Eigen::Index> set, previous;
  for (int outer = 0; outer < 30 && iterations < options_.max_iterations; ++outer) {
    Vector bound(n);
    active_set(ux, nu, L, lo, hi, set, bound);
    const auto m = static_cast<Eigen::Index>(set.size());
    if (set == previous && outer > 0) {
      // Same active set: CG did not reach the tolerance on it; nothing more to gain here.
      break;
    }
    previous = set;
    // CG on (Q^-1)_AA x = rhs, warm-started from nu_A; its residual is u(nu)_A - bound_A.
    Vector x(m), rhs(m), r(m), p(m), Ap(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      x[i] = nu[set[static_cast<std::size_t>(i)]];
      rhs[i] = u0[set[static_cast<std::size_t>(i)]] - bound[set[static_cast<std::size_t>(i)]];
    }
    if (m > 0) {
      apply_Q_inv_on(set, x, Ap, full, q, s1, s2);
      ++iterations;
      r = rhs - Ap;
      Vector zr;
      precondition(set, r, zr);
      p = zr;
      double rz = r.dot(zr), checkpoint = r.lpNorm<Eigen::Infinity>();
      int stalled = 0;
      Vector best_x = x;
      double best_r = r.lpNorm<Eigen::Infinity>();
      // Stop well inside the tolerance: the residual in u of the result is that of CG on A.
      const double target = 0.1 * tol * size;
      for (int k = 0; k < 4 * static_cast<int>(std::min<Eigen::Index>(m, 5000)) + 50 &&
                      iterations < options_.max_iterations;
           ++k) {
        if (r.lpNorm<Eigen::Infinity>() <= target) break;
        apply_Q_inv_on(set, p, Ap, full, q, s1, s2);
        ++iterations;
        const double pAp = p.dot(Ap);
        if (!(pAp > 0.0)) break;
        const double a = rz / pAp;
        x += a * p;
        r -= a * Ap;
        if (k % 50 == 49) {  // the true residual, against the recursion's drift
          apply_Q_inv_on(set, x, Ap, full, q, s1, s2);
          ++iterations;
          r = rhs - Ap;
          const double now = r.lpNorm<Eigen::Infinity>();
          if (now < best_r) {
            best_r = now;
            best_x = x;
          }
          if (now <= target) break;
          // Stop at the round-off floor: no halving of the true residual in 500 iterations.
          if (now < 0.5 * checkpoint) {
            checkpoint = now;
            stalled = 0;
          } else if (++stalled >= 10) {
            break;
          }
        }
        precondition(set, r, zr);
        const double rz_next = r.dot(zr);
        if (!(rz_next > 0.0)) break;
        p = zr + (rz_next / rz) * p;
        rz = rz_next;
      }
      // The recursion drifts from the true residual: keep the best checked iterate.
      apply_Q_inv_on(set, x, Ap, full, q, s1, s2);
      ++iterations;
      if ((rhs - Ap).lpNorm<Eigen::Infinity>() > best_r) x = best_x;
    }
    nu.setZero();
    for (Eigen::Index i = 0; i < m; ++i) nu[set[static_cast<std::size_t>(i)]] = x[i];
    apply_Q_inv(nu, q_nu, s1, s2);
    ++iterations;
    ux = u0 - q_nu;
    const double residual = kkt_residual(ux, nu, L, lo, hi, offset, floor, w, c, u);
    if (residual < best) {
      best = residual;
      best_nu = nu;
      best_q = q_nu;
    }
    if (residual <= tol) break;
  }
  nu = best_nu;
  q_nu = best_q;
  return best;
}

void BoxConstrainedLq::inner(const Vector& nu, Vector& out) const {
  // K^-1 H^T nu = w - zeta H^T G^T S^-1 G H w, w = H^T nu (Woodbury: K = I + zeta (G H)^T G H,
  // S = I + zeta G H H^T G^T).
  const Vector w = pre_H_->filter_adjoint(nu);
  Vector g, s;
  lq_->apply_G(pre_H_->filter(w), g);
  lq_->solve_S(g, s);
  out = w - pre_zeta_ * pre_H_->filter_adjoint(pre_G_->filter_adjoint(s));
}

void BoxConstrainedLq::apply_H_dd(const Vector& x, Vector& hi, Vector& lo) const {
  // H = b / a: the recursion 1/a in double (stable, and its rounding reaches the modes that b
  // cancels only through b itself), then b summed in double-double.
  const std::vector<double>& a = pre_H_->den();
  const Eigen::Index n = x.size(), na = static_cast<Eigen::Index>(a.size()) - 1;
  Vector s(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    double v = x[t];
    for (Eigen::Index j = 1; j <= na && j <= t; ++j) v -= a[static_cast<std::size_t>(j)] * s[t - j];
    s[t] = v;
  }
  detail::fir_dd(pre_H_->num(), s, hi, lo);
}

void BoxConstrainedLq::apply_Q_inv_exact_on(const std::vector<Eigen::Index>& set, const Vector& x,
                                            Vector& out, Vector& full, Vector& w, Vector& hi,
                                            Vector& lo) const {
  full.setZero();
  for (std::size_t i = 0; i < set.size(); ++i) full[set[i]] = x[static_cast<Eigen::Index>(i)];
  inner(full, w);
  apply_H_dd(w, hi, lo);
  out.resize(static_cast<Eigen::Index>(set.size()));
  for (std::size_t i = 0; i < set.size(); ++i) out[static_cast<Eigen::Index>(i)] = hi[set[i]];
}

void BoxConstrainedLq::precondition_exact(const std::vector<Eigen::Index>& set, const Vector& x,
                                          Vector& out) const {
  using detail::Dd;
  // H = b / a = b_0 B~ A^-1 with B~ the monic numerator: (H_l H_l^T)^-1 = A^T B~^-T B~^-1 A / b_0^2
  // (lower-triangular Toeplitz matrices commute). B~^-1 has the zeros of b as poles: the two
  // recursions run in double-double, so that the modes they amplify by l^4 keep their digits.
  const std::vector<double>& a = pre_H_->den();
  const std::vector<double>& b = pre_H_->num();
  const double b0 = b.front();
  std::vector<double> bt(b.size());
  for (std::size_t j = 0; j < b.size(); ++j) bt[j] = b[j] / b0;
  const auto na = static_cast<Eigen::Index>(a.size()) - 1;
  const auto nb = static_cast<Eigen::Index>(b.size()) - 1;
  out.resize(x.size());
  const auto m = static_cast<Eigen::Index>(set.size());
  std::vector<Dd> w;
  for (Eigen::Index first = 0; first < m;) {
    Eigen::Index last = first + 1;
    while (last < m &&
           set[static_cast<std::size_t>(last)] == set[static_cast<std::size_t>(last - 1)] + 1)
      ++last;
    const Eigen::Index l = last - first;
    const auto r = x.segment(first, l);
    w.assign(static_cast<std::size_t>(l), Dd{});
    // w = B~^-1 A r, forwards.
    for (Eigen::Index t = 0; t < l; ++t) {
      double ar = r[t];
      for (Eigen::Index j = 1; j <= na && j <= t; ++j)
        ar += a[static_cast<std::size_t>(j)] * r[t - j];
      Dd acc{ar, 0.0};
      for (Eigen::Index j = 1; j <= nb && j <= t; ++j)
        acc = add(acc, mul(w[static_cast<std::size_t>(t - j)], -bt[static_cast<std::size_t>(j)]));
      w[static_cast<std::size_t>(t)] = acc;
    }
    // w = B~^-T w, backwards, in place (the later samples are already the new ones).
    for (Eigen::Index t = l - 1; t >= 0; --t) {
      Dd acc = w[static_cast<std::size_t>(t)];
      for (Eigen::Index j = 1; j <= nb && t + j < l; ++j)
        acc = add(acc, mul(w[static_cast<std::size_t>(t + j)], -bt[static_cast<std::size_t>(j)]));
      w[static_cast<std::size_t>(t)] = acc;
    }
    // A^T w / b_0^2 (rounded once), plus zeta G_l^T G_l r.
    const Vector gg = pre_zeta_ * pre_G_->filter_adjoint(pre_G_->filter(Vector(r)));
    for (Eigen::Index t = 0; t < l; ++t) {
      Dd acc = w[static_cast<std::size_t>(t)];
      for (Eigen::Index j = 1; j <= na && t + j < l; ++j)
        acc = add(acc, mul(w[static_cast<std::size_t>(t + j)], a[static_cast<std::size_t>(j)]));
      out[first + t] = (acc.hi + acc.lo) / (b0 * b0) + gg[t];
    }
    first = last;
  }
}

double BoxConstrainedLq::polish_exact(const Vector& v0, const Vector& lo, const Vector& hi,
                                      double L, const Vector* offset, double floor, Vector& nu,
                                      Vector& ux, long& iterations) const {
  const Eigen::Index n = samples();
  const double tol = options_.tolerance;
  Vector w(n), c(n), u(n), full(n), uh(n), ul(n), sl(n), s;
  // u(nu) = H (v0 - K^-1 H^T nu), its high part ux and its low part ul.
  auto evaluate = [&] {
    inner(nu, s);
    apply_H_dd(v0 - s, ux, ul);
    ++iterations;
  };
  evaluate();
  Vector best_nu = nu, best_ux = ux;
  double best = kkt_residual(ux, nu, L, lo, hi, offset, floor, w, c, u);
  const double size = std::max(
      offset ? (u + *offset).lpNorm<Eigen::Infinity>() : u.lpNorm<Eigen::Infinity>(), floor);
  std::vector<Eigen::Index> set, previous;
  for (int outer = 0; outer < 30 && iterations < options_.max_iterations; ++outer) {
    Vector bound(n);
    active_set(ux, nu, L, lo, hi, set, bound);
    if (set == previous && outer > 0) break;
    previous = set;
    const auto m = static_cast<Eigen::Index>(set.size());
    // nu = 0 off the active set.
    {
      Vector kept = Vector::Zero(n);
      for (Eigen::Index t : set) kept[t] = nu[t];
      if (kept != nu) {
        nu.swap(kept);
        evaluate();
      }
    }
    Vector x(m), r(m), dx(m), rr(m), z(m), p(m), Ap(m);
    for (Eigen::Index i = 0; i < m; ++i) x[i] = nu[set[static_cast<std::size_t>(i)]];
    const double target = 0.1 * tol * size;
    // Iterative refinement: the residual u(nu) - bound on A in double-double, rounded once; a
    // correction by preconditioned CG in double to a relative 1e-3.
    for (int refine = 0; refine < 40 && m > 0 && iterations < options_.max_iterations; ++refine) {
      for (Eigen::Index i = 0; i < m; ++i) {
        const Eigen::Index t = set[static_cast<std::size_t>(i)];
        const detail::Dd e = detail::two_sum(ux[t], -bound[t]);
        r[i] = e.hi + (e.lo + ul[t]);
      }
      const double r0 = r.lpNorm<Eigen::Infinity>();
      if (r0 <= target) break;
      dx.setZero();
      rr = r;
      precondition_exact(set, rr, z);
      p = z;
      double rz = rr.dot(z);
      for (int k = 0; k < 200 && iterations < options_.max_iterations; ++k) {
        apply_Q_inv_exact_on(set, p, Ap, full, s, uh, sl);
        ++iterations;
        const double pAp = p.dot(Ap);
        if (!(pAp > 0.0)) break;
        const double alpha = rz / pAp;
        dx += alpha * p;
        rr -= alpha * Ap;
        if (rr.lpNorm<Eigen::Infinity>() <= 1e-3 * r0) break;
        precondition_exact(set, rr, z);
        const double rz_next = rr.dot(z);
        if (!(rz_next > 0.0)) break;
        p = z + (rz_next / rz) * p;
        rz = rz_next;
      }
      x += dx;
      for (Eigen::Index i = 0; i < m; ++i) nu[set[static_cast<std::size_t>(i)]] = x[i];
      evaluate();
    }
    const double residual = kkt_residual(ux, nu, L, lo, hi, offset, floor, w, c, u);
    if (residual < best) {
      best = residual;
      best_nu = nu;
      best_ux = ux;
    }
    if (residual <= tol) break;
  }
  nu = best_nu;
  ux = best_ux;
  return best;
}

// ---------------------------------------------------------------------------------------------
void NormOptimalWeights::validate() const {
  require_positive(error_weight, "error_weight");
  require_non_negative(input_weight, "input_weight");
  require_non_negative(change_weight, "change_weight");
  require(input_weight + change_weight > 0.0, "input_weight + change_weight",
          input_weight + change_weight, "> 0");
}

namespace {

NormOptimalWeights validated(NormOptimalWeights w) {
  w.validate();
  return w;
}

InputConstraints validated(InputConstraints c) {
  c.validate();
  return c;
}

LqWeights norm_optimal_lq_weights(const NormOptimalWeights& w) {
  LqWeights lq;
  lq.zeta = w.error_weight / (w.input_weight + w.change_weight);
  lq.H = w.weight_filter;
  return lq;
}

void require_only_u(const LearningState& s, std::string_view name) {
  require(s.iteration >= 0, "learning state iteration", static_cast<double>(s.iteration), ">= 0");
  if (s.z_hat.size() != 0 || s.P.size() != 0 || s.nominal_u.size() != 0 || s.nominal_z.size() != 0)
    throw InvalidArgument("learning state of " + std::string(name) + " holds only u");
  if (s.p_outputs.size() != 0)
    throw InvalidArgument("learning state p_outputs must be empty for " + std::string(name) +
                          " (it belongs to a group's per-output gain)");
}

}  // namespace

ConstrainedNormOptimalIlc::ConstrainedNormOptimalIlc(const TransferFunction& G, Eigen::Index n,
                                                     NormOptimalWeights weights,
                                                     InputConstraints constraints, Backend backend,
                                                     QpOptions options)
    : weights_(validated(weights)),
      constraints_(validated(constraints)),
      qp_(BoxConstrainedLq::from_weights(G, norm_optimal_lq_weights(weights_), n, backend,
                                         options)) {}

LearningState ConstrainedNormOptimalIlc::initial_state() const {
  LearningState s;
  s.u = Vector::Zero(samples());
  return s;
}

void ConstrainedNormOptimalIlc::validate(const LearningState& s) const {
  require_only_u(s, name());
  require_signal(s.u, samples(), "learning state u");
}

TrialReport ConstrainedNormOptimalIlc::do_step(LearningState& state, const Vector& z,
                                               const Vector* applied, StepWorkspace& ws) const {
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& ua = applied ? *applied : state.u;
  const double s = weights_.input_weight + weights_.change_weight;
  // The criterion in v = u - m, m = (lambda/s) u_k: (W/s)|d + G v|^2 + |v|^2 + const with
  // d = -(e_k + G u_k - G m) = z_k - (rho/s) G u_k.
  Vector& m = ws.input_delta;
  m = (weights_.change_weight / s) * ua;
  Vector& d = ws.innovation;
  qp_.lq().apply_G(ua, ws.correction);
  d = z - (weights_.input_weight / s) * ws.correction;
  Vector lo, hi;
  constraints_.box(ua, lo, hi);
  const QpSummary summary = qp_.solve(d, lo, hi, ws.u_next, &m);
  put_summary(summary, report);
  // Commit: nothing below can throw.
  state.u.swap(ws.u_next);
  ++state.iteration;
  return report;
}

// ---------------------------------------------------------------------------------------------
ConstrainedKalmanIlc::ConstrainedKalmanIlc(const TransferFunction& G, const LqWeights& weights,
                                           Eigen::Index n, KalmanOptions options,
                                           InputConstraints constraints, Backend backend,
                                           QpOptions qp_options)
    : options_(options),
      constraints_(validated(constraints)),
      qp_(BoxConstrainedLq::from_weights(G, weights, n, backend, qp_options)) {
  options_.validate();
}

std::string_view ConstrainedKalmanIlc::name() const { return algorithm_name(options_.rule); }

LearningState ConstrainedKalmanIlc::initial_state() const {
  LearningState s;
  s.z_hat = Vector::Zero(samples());
  s.u = Vector::Zero(samples());
  s.p = options_.p0;
  return s;
}

void ConstrainedKalmanIlc::validate(const LearningState& s) const {
  require(s.iteration >= 0, "learning state iteration", static_cast<double>(s.iteration), ">= 0");
  require_signal(s.u, samples(), "learning state u");
  require_signal(s.z_hat, samples(), "learning state z_hat");
  require_positive(s.p, "learning state p");
  if (s.P.size() != 0 || s.nominal_u.size() != 0 || s.nominal_z.size() != 0)
    throw InvalidArgument("learning state P, nominal_u and nominal_z must be empty for " +
                          std::string(name()));
  if (s.p_outputs.size() != 0)
    throw InvalidArgument("learning state p_outputs must be empty for " + std::string(name()) +
                          " (it belongs to a group's per-output gain)");
}

TrialReport ConstrainedKalmanIlc::do_step(LearningState& state, const Vector& z,
                                          const Vector* applied, StepWorkspace& ws) const {
  const Eigen::Index n = samples();
  const KalmanOptions& o = options_;
  TrialReport report;
  report.iteration = state.iteration;
  norms(z, report);
  const Vector& ua = applied ? *applied : state.u;
  const LqOperator& lq = qp_.lq();

  const double kappa = o.rule == GainRule::fixed ? o.kappa : kappa_of(state.p, o.r_n);
  // (5) without the input: d_hat = z_hat_k + kappa (z_k - z_hat_k) - G u_k^applied, so that
  // z_hat_{k+1} = d_hat + G u_{k+1} for whichever u_{k+1} is chosen.
  Vector& d_hat = ws.innovation;
  lq.apply_G(ua, ws.correction);
  d_hat = state.z_hat + kappa * (z - state.z_hat) - ws.correction;
  Vector lo, hi;
  constraints_.box(ua, lo, hi);
  const QpSummary summary = qp_.solve(d_hat, lo, hi, ws.u_next);
  lq.apply_G(ws.u_next, ws.correction);
  ws.z_hat_next = d_hat + ws.correction;

  double p_new = state.p;
  if (o.rule != GainRule::fixed) {
    double r_delta = o.r_delta_d;
    if (o.rule == GainRule::adaptive) {
      ws.du = ws.u_next - ua;
      r_delta += lq.model_error_energy(ws.du) / static_cast<double>(n - 1);
    }
    p_new = p_next(state.p, o.r_n, r_delta);
    report.p = state.p;
    report.r_delta = r_delta;
  }
  report.kappa = kappa;
  put_summary(summary, report);

  // Commit: nothing below can throw.
  state.z_hat.swap(ws.z_hat_next);
  state.u.swap(ws.u_next);
  state.p = p_new;
  ++state.iteration;
  return report;
}

}  // namespace ilc
