// The O(n) structured backend of a group's LQ design (docs/mimo-structured.md).
//
// With W_z = zeta I, W_u^-1 = blockdiag(H_j H_j^T), Delta_G = delta_g I and the series system
// F = G blockdiag(H_j) (entry F_ij = G_ij H_j, lifted exactly as the product of the lifted
// blocks), the operators of mimo_lq.hpp are
//   apply_G(x)               = G x                         the entries' causal filters
//   control(z)               = -zeta blockdiag(H_j H_j^T) G^T z   anti-causal G_ij, H_j, causal H_j
//   model_error_energies(du) = delta_g^2 |(G du)_i|^2       per output
//   solve_S(v)               = (I + zeta F F^T)^-1 v       MIMO Kalman factorisation
//
// The solve: S is the covariance of v = F w + e, w ~ white(0, zeta I_m), e ~ white(0, I_m). F is
// realised per output row i in the observable canonical form over the row's common denominator
// d_i (the product of the distinct denominator factors of the row's entries, each to the highest
// multiplicity an entry needs; see Realisation), so that
//   x(t+1) = A x(t) + B w(t),  v(t) = C x(t) + D w(t) + e(t),  x(0) = 0,
// A = blockdiag(companion(d_i)), C picks the first state of each row block. The one-step Kalman
// predictor with correlated noise (cross covariance zeta B D^T), started from P_0 = 0, gives
//   Sigma_t = C P_t C^T + zeta D D^T + I                         (m x m)
//   K_t     = (A P_t C^T + zeta B D^T) Sigma_t^-1                (nx x m)
//   P_{t+1} = Abar_t P_t Abar_t^T + zeta (B - K_t D)(B - K_t D)^T + K_t K_t^T,  Abar_t = A - K_t C
// and the innovations eps = L^-1 v with S = L blockdiag(Sigma_t) L^T (time-major order), so
//   forward  (eps = L^-1 v):  eps_t = v_t - C xh_t,  s_t = Sigma_t^-1 eps_t,
//                             xh_{t+1} = A xh_t + K_t eps_t,  xh_0 = 0
//   backward (y = L^-T s):    y_t = s_t + K_t^T lam_t,  lam_{t-1} = A^T lam_t - C^T y_t,
//                             lam_{n-1} = 0.
// The Riccati recursion runs once, in the constructor, in quadruple precision, and its gains are
// stored until they are stationary (the test of structured_lq.cpp: once per block of 64 steps,
// the largest relative change per step <= 1e-20), then one constant set.
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <string>
#include <vector>

#include "block_filter.hpp"
#include "filter_kernels.hpp"
#include "ilc/mimo_lq.hpp"

namespace ilc {
namespace {

using detail::block_filter;
using detail::block_filter_energy;
using detail::BlockPower;
using detail::convolve;
using detail::padded;
using detail::Polynomials;

/// As in structured_lq.cpp: quadruple precision where the compiler has it, else long double.
#if defined(__SIZEOF_FLOAT128__) && !defined(ILC_NO_FLOAT128)
__extension__ typedef __float128 RiccatiReal;
#else
typedef long double RiccatiReal;
#endif

constexpr int kBlock = 64;
constexpr double kStationaryTolerance = 1e-20;

std::size_t sz(Eigen::Index i) { return static_cast<std::size_t>(i); }

bool all_zero(const std::vector<double>& c) {
  for (double v : c)
    if (v != 0.0) return false;
  return true;
}

/// c with trailing zeros removed (at least one coefficient kept).
std::vector<double> trimmed(std::vector<double> c) {
  while (c.size() > 1 && c.back() == 0.0) c.pop_back();
  return c;
}

/// Index of the last nonzero coefficient (0 for the zero polynomial).
int degree(const std::vector<double>& c) {
  for (std::size_t i = c.size(); i-- > 0;)
    if (c[i] != 0.0) return static_cast<int>(i);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The realisation of F = G blockdiag(H_j), row by row.
// ---------------------------------------------------------------------------------------------

/// Row i of F in the observable canonical form over its common denominator
///   d_i(q^-1) = 1 + a_1 q^-1 + ... + a_r q^-r   (r = order; a padded with zeros to r),
/// F_ij = c_ij(q^-1) / d_i(q^-1), c_ij = c_ij,0 + ... + c_ij,r q^-r:
///   x_k(t+1) = x_{k+1}(t) - a_k x_1(t) + sum_j (c_ij,k - a_k c_ij,0) w_j(t)   (x_{r+1} = 0)
///   v_i(t)   = x_1(t) + sum_j c_ij,0 w_j(t) + e_i(t).
struct RowRealisation {
  int order = 0;
  std::vector<double> a;               ///< a_1 .. a_r
  std::vector<std::vector<double>> c;  ///< c[j] = c_ij,0 .. c_ij,r
};

/// The common denominator of row i: every entry's denominator is the product of two factors,
/// that of G_ij and that of H_j (normalised to a_0 = 1, trailing zeros -- poles at 0 -- dropped,
/// the delay being carried by the numerator instead). Factors are compared for exact equality;
/// d_i is the product of the distinct factors, each to the highest multiplicity one entry needs,
/// and the numerator of entry j is num(G_ij) num(H_j) times the factors d_i has beyond the
/// entry's own. For a row sharing one denominator A_i (a MIMO ARX model) and one H for all
/// inputs, d_i = A_i den(H) and the order is that of the SISO series G_ii H: minimal when F_ij
/// are coprime. Distinct factors with common roots make the realisation non-minimal (still
/// exact: the extra modes are those of the factors, stable when G and H are).
RowRealisation realise_row(const TransferMatrix& G, int i, const std::vector<Polynomials>& h) {
  const int m = G.inputs();
  std::vector<std::vector<double>> factors;  // distinct, normalised, trimmed
  std::vector<std::vector<int>> counts(sz(m));
  std::vector<std::vector<double>> nums(sz(m));
  const auto factor_index = [&](const std::vector<double>& f) {
    for (std::size_t k = 0; k < factors.size(); ++k)
      if (factors[k] == f) return static_cast<int>(k);
    factors.push_back(f);
    return static_cast<int>(factors.size()) - 1;
  };
  for (int j = 0; j < m; ++j) {
    const TransferFunction& g = G(i, j);
    if (all_zero(g.num())) continue;
    const Polynomials gp = padded(g.num(), g.den());
    const Polynomials& hp = h[sz(j)];
    nums[sz(j)] = convolve(gp.b, hp.b);
    for (const std::vector<double>* den : {&gp.a, &hp.a}) {
      const std::vector<double> f = trimmed(*den);
      if (f.size() == 1) continue;  // den = 1
      const int k = factor_index(f);
      counts[sz(j)].resize(factors.size(), 0);
      ++counts[sz(j)][sz(k)];
    }
  }
  std::vector<int> multiplicity(factors.size(), 0);
  for (int j = 0; j < m; ++j) {
    counts[sz(j)].resize(factors.size(), 0);
    for (std::size_t k = 0; k < factors.size(); ++k)
      multiplicity[k] = std::max(multiplicity[k], counts[sz(j)][k]);
  }
  std::vector<double> d{1.0};
  for (std::size_t k = 0; k < factors.size(); ++k)
    for (int r = 0; r < multiplicity[k]; ++r) d = convolve(d, factors[k]);

  RowRealisation row;
  row.order = degree(d);
  row.c.assign(sz(m), {});
  for (int j = 0; j < m; ++j) {
    if (nums[sz(j)].empty()) continue;
    std::vector<double> c = nums[sz(j)];
    for (std::size_t k = 0; k < factors.size(); ++k)
      for (int r = counts[sz(j)][k]; r < multiplicity[k]; ++r) c = convolve(c, factors[k]);
    row.order = std::max(row.order, degree(c));
    row.c[sz(j)] = std::move(c);
  }
  row.a.assign(sz(row.order), 0.0);
  for (int k = 1; k <= row.order && k < static_cast<int>(d.size()); ++k)
    row.a[sz(k - 1)] = d[sz(k)];
  for (std::vector<double>& c : row.c) c.resize(sz(row.order) + 1, 0.0);
  return row;
}

/// The state space (A, B, C, D) of F: nx states, m inputs and outputs; A block-companion (kept
/// as its coefficients), C picks the first state of each row block with states.
struct Realisation {
  int m = 0;
  int nx = 0;
  std::vector<int> offset;  ///< first state of row i's block
  std::vector<int> order;   ///< r_i (0: output i has no state)
  std::vector<double> a;    ///< a of the state's row: A(k, head(k)) = -a[k]
  std::vector<int> row_of;  ///< the output whose block holds state k
  std::vector<double> B;    ///< nx x m, row-major
  std::vector<double> D;    ///< m x m, row-major
  bool has_state(int i) const { return order[sz(i)] > 0; }
};

Realisation realise(const TransferMatrix& G, const std::vector<Polynomials>& h) {
  Realisation r;
  r.m = G.outputs();
  const int m = r.m;
  std::vector<RowRealisation> rows;
  for (int i = 0; i < m; ++i) {
    rows.push_back(realise_row(G, i, h));
    r.offset.push_back(r.nx);
    r.order.push_back(rows.back().order);
    r.nx += rows.back().order;
  }
  r.a.assign(sz(r.nx), 0.0);
  r.row_of.assign(sz(r.nx), 0);
  r.B.assign(sz(r.nx) * sz(m), 0.0);
  r.D.assign(sz(m) * sz(m), 0.0);
  for (int i = 0; i < m; ++i) {
    const RowRealisation& row = rows[sz(i)];
    for (int k = 0; k < row.order; ++k) {
      const int s = r.offset[sz(i)] + k;
      r.a[sz(s)] = row.a[sz(k)];
      r.row_of[sz(s)] = i;
    }
    for (int j = 0; j < m; ++j) {
      const std::vector<double>& c = row.c[sz(j)];
      if (c.empty()) continue;
      r.D[sz(i) * sz(m) + sz(j)] = c[0];
      for (int k = 0; k < row.order; ++k)
        r.B[sz(r.offset[sz(i)] + k) * sz(m) + sz(j)] = c[sz(k) + 1] - row.a[sz(k)] * c[0];
    }
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// The Riccati recursion (quadruple precision) and the stored gains.
// ---------------------------------------------------------------------------------------------

/// Gains: K_t (nx x m, row-major) and Sigma_t^-1 (m x m) for t < stored(), then constant.
struct Gains {
  int nx = 0, m = 0;
  std::vector<double> K, Sinv;          ///< stored() blocks each
  std::vector<double> K_inf, Sinv_inf;  ///< t >= stored()
  Eigen::Index stored() const {
    return m == 0 ? 0 : static_cast<Eigen::Index>(Sinv.size() / (sz(m) * sz(m)));
  }
};

template <class Real>
Real abs_value(Real x) {
  return x < 0 ? -x : x;
}

/// One step of the recursion of the header comment, exploiting the structure: A X costs O(nx)
/// per column (companion blocks), C X picks m rows, so a step costs O(nx^2 m).
template <class Real>
class MimoRiccati {
 public:
  MimoRiccati(const Realisation& r, double zeta)
      : r_(r),
        nx_(sz(r.nx)),
        m_(sz(r.m)),
        zeta_(zeta),
        P_(nx_ * nx_, 0),
        X_(nx_ * nx_),
        Y_(nx_ * nx_),
        N_(nx_ * m_),
        K_(nx_ * m_),
        R_(nx_ * m_),
        Sigma_(m_ * m_),
        Sinv_(m_ * m_),
        L_(m_ * m_),
        B_(r.B.begin(), r.B.end()),
        D_(r.D.begin(), r.D.end()),
        a_(r.a.begin(), r.a.end()) {}

  void step() {
    const std::size_t nx = nx_, m = m_;
    // Sigma = C P C^T + zeta D D^T + I.
    for (std::size_t i = 0; i < m; ++i)
      for (std::size_t l = 0; l < m; ++l) {
        Real s = i == l ? 1 : 0;
        if (r_.has_state(int(i)) && r_.has_state(int(l))) s += P_[head(i) * nx + head(l)];
        Real dd = 0;
        for (std::size_t j = 0; j < m; ++j) dd += D_[i * m + j] * D_[l * m + j];
        Sigma_[i * m + l] = s + zeta_ * dd;
      }
    invert_sigma();
    // N = A P C^T + zeta B D^T (P C^T: the head columns of P).
    for (std::size_t k = 0; k < nx; ++k)
      for (std::size_t l = 0; l < m; ++l) {
        Real s = 0;
        if (r_.has_state(int(l))) s = apply_A_entry(P_, k, head(l), nx);
        Real bd = 0;
        for (std::size_t j = 0; j < m; ++j) bd += B_[k * m + j] * D_[l * m + j];
        N_[k * m + l] = s + zeta_ * bd;
      }
    // K = N Sigma^-1, R = B - K D.
    for (std::size_t k = 0; k < nx; ++k)
      for (std::size_t l = 0; l < m; ++l) {
        Real s = 0;
        for (std::size_t q = 0; q < m; ++q) s += N_[k * m + q] * Sinv_[q * m + l];
        K_[k * m + l] = s;
      }
    for (std::size_t k = 0; k < nx; ++k)
      for (std::size_t j = 0; j < m; ++j) {
        Real s = B_[k * m + j];
        for (std::size_t l = 0; l < m; ++l) s -= K_[k * m + l] * D_[l * m + j];
        R_[k * m + j] = s;
      }
    // X = Abar P, Y = Abar X^T (= Abar P Abar^T, P symmetric).
    abar_times(P_, X_, false);
    abar_times(X_, Y_, true);
    norm_p_ = 0;
    norm_dp_ = 0;
    for (std::size_t k = 0; k < nx; ++k)
      for (std::size_t c = 0; c <= k; ++c) {
        Real v = (Y_[k * nx + c] + Y_[c * nx + k]) / 2;
        for (std::size_t j = 0; j < m; ++j)
          v += zeta_ * R_[k * m + j] * R_[c * m + j] + K_[k * m + j] * K_[c * m + j];
        const Real w = k == c ? 1 : 2;
        const Real dv = v - P_[k * nx + c];
        norm_dp_ += w * dv * dv;
        norm_p_ += w * v * v;
        P_[k * nx + c] = v;
        P_[c * nx + k] = v;
      }
  }

  const std::vector<Real>& K() const { return K_; }
  const std::vector<Real>& Sigma() const { return Sigma_; }
  const std::vector<Real>& Sinv() const { return Sinv_; }
  Real norm_p() const { return norm_p_; }
  Real norm_dp() const { return norm_dp_; }
  bool sigma_positive() const { return sigma_positive_; }

 private:
  std::size_t head(std::size_t i) const { return sz(r_.offset[i]); }

  /// (A X)(k, c) for X nx x nx row-major: X(k+1, c) (same block) - a_k X(head(k), c).
  Real apply_A_entry(const std::vector<Real>& X, std::size_t k, std::size_t c,
                     std::size_t nx) const {
    const std::size_t i = sz(r_.row_of[k]);
    const std::size_t last = head(i) + sz(r_.order[i]) - 1;
    Real s = k < last ? X[(k + 1) * nx + c] : Real(0);
    return s - a_[k] * X[head(i) * nx + c];
  }

  /// out = Abar X (transposed: Abar X^T), Abar = A - K C.
  void abar_times(const std::vector<Real>& X_in, std::vector<Real>& out, bool transposed) {
    const std::size_t nx = nx_, m = m_;
    const auto x = [&](std::size_t r, std::size_t c) {
      return transposed ? X_in[c * nx + r] : X_in[r * nx + c];
    };
    for (std::size_t k = 0; k < nx; ++k) {
      const std::size_t i = sz(r_.row_of[k]);
      const std::size_t h = head(i);
      const std::size_t last = h + sz(r_.order[i]) - 1;
      for (std::size_t c = 0; c < nx; ++c) {
        Real s = (k < last ? x(k + 1, c) : Real(0)) - a_[k] * x(h, c);
        for (std::size_t l = 0; l < m; ++l)
          if (r_.has_state(int(l))) s -= K_[k * m + l] * x(head(l), c);
        out[k * nx + c] = s;
      }
    }
  }

  /// Sinv = Sigma^-1 by a Cholesky factorisation (Sigma >= I, symmetric positive definite).
  void invert_sigma() {
    const std::size_t m = m_;
    sigma_positive_ = true;
    for (std::size_t j = 0; j < m; ++j) {
      for (std::size_t i = j; i < m; ++i) {
        Real s = (Sigma_[i * m + j] + Sigma_[j * m + i]) / 2;
        for (std::size_t k = 0; k < j; ++k) s -= L_[i * m + k] * L_[j * m + k];
        if (i == j) {
          if (!(s > 0)) {
            sigma_positive_ = false;
            s = 1;
          }
          L_[j * m + j] = sqrt_real(s);
        } else {
          L_[i * m + j] = s / L_[j * m + j];
        }
      }
    }
    // Sinv column by column: L L^T x = e_c.
    for (std::size_t c = 0; c < m; ++c) {
      std::vector<Real>& y = tmp_;
      y.assign(m, 0);
      for (std::size_t i = 0; i < m; ++i) {
        Real s = i == c ? 1 : 0;
        for (std::size_t k = 0; k < i; ++k) s -= L_[i * m + k] * y[k];
        y[i] = s / L_[i * m + i];
      }
      for (std::size_t i = m; i-- > 0;) {
        Real s = y[i];
        for (std::size_t k = i + 1; k < m; ++k) s -= L_[k * m + i] * y[k];
        y[i] = s / L_[i * m + i];
      }
      for (std::size_t i = 0; i < m; ++i) Sinv_[i * m + c] = y[i];
    }
    for (std::size_t i = 0; i < m; ++i)  // exactly symmetric
      for (std::size_t c = 0; c < i; ++c) {
        const Real v = (Sinv_[i * m + c] + Sinv_[c * m + i]) / 2;
        Sinv_[i * m + c] = v;
        Sinv_[c * m + i] = v;
      }
  }

  /// Newton's square root in Real, from the double estimate (two steps: quadruple precision).
  static Real sqrt_real(Real s) {
    Real x = std::sqrt(static_cast<double>(s));
    for (int it = 0; it < 3; ++it) x = (x + s / x) / 2;
    return x;
  }

  const Realisation& r_;
  std::size_t nx_, m_;
  Real zeta_;
  std::vector<Real> P_, X_, Y_, N_, K_, R_, Sigma_, Sinv_, L_, tmp_;
  std::vector<Real> B_, D_, a_;
  Real norm_p_ = 0, norm_dp_ = 0;
  bool sigma_positive_ = true;
};

/// Once per block of kBlock steps: the largest squared relative change per step of (P, K, Sigma)
/// in the block against kStationaryTolerance^2 (as structured_lq.cpp's monitor).
template <class Real>
class Monitor {
 public:
  bool observe(Eigen::Index t, const MimoRiccati<Real>& r) {
    const Real dk = relative_change(r.K(), K_prev_);
    const Real ds = relative_change(r.Sigma(), S_prev_);
    const Real dp = r.norm_p() > 0 ? r.norm_dp() / r.norm_p() : Real(0);
    if (t > 0) block_change_ = std::max({block_change_, dk, ds, dp});
    K_prev_ = r.K();
    S_prev_ = r.Sigma();
    if ((t + 1) % kBlock != 0) return false;
    if (block_change_ <= Real(kStationaryTolerance) * Real(kStationaryTolerance)) return true;
    block_change_ = 0;
    return false;
  }

 private:
  /// (max |x - prev| / max |x|)^2.
  static Real relative_change(const std::vector<Real>& x, const std::vector<Real>& prev) {
    if (prev.size() != x.size()) return 0;
    Real nx = 0, nd = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      nx = std::max(nx, abs_value(x[i]));
      nd = std::max(nd, abs_value(x[i] - prev[i]));
    }
    return nx > 0 ? (nd / nx) * (nd / nx) : Real(0);
  }
  std::vector<Real> K_prev_, S_prev_;
  Real block_change_ = 0;
};

Gains factorise(const Realisation& r, double zeta, Eigen::Index n) {
  using Real = RiccatiReal;
  Gains g;
  g.nx = r.nx;
  g.m = r.m;
  MimoRiccati<Real> riccati(r, zeta);
  Monitor<Real> monitor;
  const auto append = [](std::vector<double>& to, const std::vector<Real>& x) {
    for (const Real& v : x) to.push_back(static_cast<double>(v));
  };
  for (Eigen::Index t = 0; t < n; ++t) {
    riccati.step();
    if (!riccati.sigma_positive() || !std::isfinite(static_cast<double>(riccati.norm_p()))) {
      throw InvalidArgument(
          "model G: the Riccati recursion of the structured MIMO backend overflowed at sample " +
          std::to_string(t) + "; expected a stable G (or at least F = G H detectable)");
    }
    append(g.K, riccati.K());
    append(g.Sinv, riccati.Sinv());
    if (r.nx == 0 || monitor.observe(t, riccati)) break;
  }
  const std::size_t kb = sz(r.nx) * sz(r.m), sb = sz(r.m) * sz(r.m);
  g.K_inf.assign(g.K.end() - static_cast<std::ptrdiff_t>(kb), g.K.end());
  g.Sinv_inf.assign(g.Sinv.end() - static_cast<std::ptrdiff_t>(sb), g.Sinv.end());
  g.K.shrink_to_fit();
  g.Sinv.shrink_to_fit();
  return g;
}

// ---------------------------------------------------------------------------------------------
// The solve: forward innovations pass and backward adjoint pass, O(nx m) per sample.
// ---------------------------------------------------------------------------------------------

/// The passes with the number of channels fixed at compile time (M = 0: run time).
template <int M>
struct SolvePasses {
  static void run(const Realisation& r, const Gains& g, const double* v, double* y,
                  Eigen::Index n) {
    const int m = M > 0 ? M : r.m;
    const int nx = r.nx;
    std::vector<double> state(sz(nx) + 1, 0.0);  // state[nx] = 0: the state after a block's last
    double* x = state.data();
    std::vector<int> next(sz(nx)), head(sz(nx));
    for (int k = 0; k < nx; ++k) {
      const int i = r.row_of[sz(k)];
      const int last = r.offset[sz(i)] + r.order[sz(i)] - 1;
      next[sz(k)] = k < last ? k + 1 : nx;
      head[sz(k)] = i;
    }
    std::vector<int> head_state(sz(m));  // the state C picks for output i, or nx (none: 0)
    for (int i = 0; i < m; ++i) head_state[sz(i)] = r.has_state(i) ? r.offset[sz(i)] : nx;
    const double* a = r.a.data();
    const Eigen::Index T = std::min(g.stored(), n);
    const std::size_t kb = sz(nx) * sz(m), sb = sz(m) * sz(m);
    constexpr int W = M > 0 ? M : 16;
    std::array<double, W> eps_fixed{}, x0_fixed{}, y_fixed{};
    std::vector<double> eps_dyn, x0_dyn, y_dyn;
    double* eps = eps_fixed.data();
    double* x0 = x0_fixed.data();
    double* yt = y_fixed.data();
    if (M == 0 || m > W) {
      eps_dyn.assign(sz(m), 0.0);
      x0_dyn.assign(sz(m), 0.0);
      y_dyn.assign(sz(m), 0.0);
      eps = eps_dyn.data();
      x0 = x0_dyn.data();
      yt = y_dyn.data();
    }

    // Forward: eps_t = v_t - C xh, s_t = Sinv eps_t, xh <- A xh + K eps_t.
    for (Eigen::Index t = 0; t < n; ++t) {
      const double* K = t < T ? &g.K[sz(t) * kb] : g.K_inf.data();
      const double* Sinv = t < T ? &g.Sinv[sz(t) * sb] : g.Sinv_inf.data();
      for (int i = 0; i < m; ++i) {
        x0[i] = x[head_state[sz(i)]];
        eps[i] = v[sz(i) * sz(n) + sz(t)] - x0[i];
      }
      for (int i = 0; i < m; ++i) {
        double s = 0.0;
        for (int l = 0; l < m; ++l) s += Sinv[i * m + l] * eps[l];
        y[sz(i) * sz(n) + sz(t)] = s;
      }
      for (int k = 0; k < nx; ++k) {
        double s = x[next[sz(k)]] - a[k] * x0[head[sz(k)]];
        const double* Kk = K + sz(k) * sz(m);
        for (int l = 0; l < m; ++l) s += Kk[l] * eps[l];
        x[k] = s;
      }
    }

    // Backward: y_t = s_t + K^T lam, lam <- A^T lam - C^T y_t, lam_{n-1} = 0. In the companion
    // blocks (A^T lam)_head = -sum_k a_k lam_k, (A^T lam)_k = lam_{k-1} otherwise.
    double* lam = x;
    std::fill(state.begin(), state.end(), 0.0);
    for (Eigen::Index t = n - 1; t >= 0; --t) {
      const double* K = t < T ? &g.K[sz(t) * kb] : g.K_inf.data();
      for (int i = 0; i < m; ++i) yt[i] = y[sz(i) * sz(n) + sz(t)];
      for (int i = 0; i < m; ++i) x0[i] = 0.0;  // -sum_k a_k lam_k per block
      for (int k = 0; k < nx; ++k) {
        const double* Kk = K + sz(k) * sz(m);
        const double lk = lam[k];
        for (int l = 0; l < m; ++l) yt[l] += Kk[l] * lk;
        x0[head[sz(k)]] -= a[k] * lk;
      }
      for (int k = nx - 1; k >= 0; --k) {
        const int i = head[sz(k)];
        lam[k] = k == head_state[sz(i)] ? x0[i] - yt[i] : lam[k - 1];
      }
      for (int i = 0; i < m; ++i) y[sz(i) * sz(n) + sz(t)] = yt[i];
    }
  }
};

/// The same passes, operation for operation, when every row has the same order R (a MIMO ARX
/// model with one H): the state is an M x R array, so the loops unroll and nothing is indexed
/// indirectly.
template <int M, int R>
struct UniformPasses {
  static void run(const Realisation& r, const Gains& g, const double* v, double* y,
                  Eigen::Index n) {
    constexpr std::size_t kb = std::size_t{M} * R * M, sb = std::size_t{M} * M;
    double a[M * R];
    for (int k = 0; k < M * R; ++k) a[k] = r.a[sz(k)];
    const Eigen::Index T = std::min(g.stored(), n);
    double x[M][R + 1] = {};  // x[i][R] = 0
    const auto forward = [&](Eigen::Index t, const double* K, const double* Sinv) {
      double x0[M], eps[M];
      for (int i = 0; i < M; ++i) {
        x0[i] = x[i][0];
        eps[i] = v[sz(i) * sz(n) + sz(t)] - x0[i];
      }
      for (int i = 0; i < M; ++i) {
        double s = 0.0;
        for (int l = 0; l < M; ++l) s += Sinv[i * M + l] * eps[l];
        y[sz(i) * sz(n) + sz(t)] = s;
      }
      for (int i = 0; i < M; ++i)
        for (int k = 0; k < R; ++k) {
          double s = x[i][k + 1] - a[i * R + k] * x0[i];
          const double* Kk = K + (i * R + k) * M;
          for (int l = 0; l < M; ++l) s += Kk[l] * eps[l];
          x[i][k] = s;
        }
    };
    for (Eigen::Index t = 0; t < T; ++t) forward(t, &g.K[sz(t) * kb], &g.Sinv[sz(t) * sb]);
    {
      double K[kb], Sinv[sb];
      std::copy(g.K_inf.begin(), g.K_inf.end(), K);
      std::copy(g.Sinv_inf.begin(), g.Sinv_inf.end(), Sinv);
      for (Eigen::Index t = T; t < n; ++t) forward(t, K, Sinv);
    }

    double lam[M][R] = {};
    const auto backward = [&](Eigen::Index t, const double* K) {
      double yt[M], acc[M];
      for (int i = 0; i < M; ++i) {
        yt[i] = y[sz(i) * sz(n) + sz(t)];
        acc[i] = 0.0;
      }
      for (int i = 0; i < M; ++i)
        for (int k = 0; k < R; ++k) {
          const double* Kk = K + (i * R + k) * M;
          const double lk = lam[i][k];
          for (int l = 0; l < M; ++l) yt[l] += Kk[l] * lk;
          acc[i] -= a[i * R + k] * lk;
        }
      for (int i = 0; i < M; ++i) {
        for (int k = R - 1; k > 0; --k) lam[i][k] = lam[i][k - 1];
        lam[i][0] = acc[i] - yt[i];
        y[sz(i) * sz(n) + sz(t)] = yt[i];
      }
    };
    {
      double K[kb];
      std::copy(g.K_inf.begin(), g.K_inf.end(), K);
      for (Eigen::Index t = n - 1; t >= T; --t) backward(t, K);
    }
    for (Eigen::Index t = T - 1; t >= 0; --t) backward(t, &g.K[sz(t) * kb]);
  }
};

/// UniformPasses for M = 2, 3 and R = 1 .. 8 when the rows' orders agree, else SolvePasses.
template <int M, int R = 1>
void uniform_or_general(const Realisation& r, const Gains& g, const double* v, double* y,
                        Eigen::Index n) {
  if constexpr (R > 8) {
    SolvePasses<M>::run(r, g, v, y, n);
  } else {
    if (r.nx == M * R &&
        std::all_of(r.order.begin(), r.order.end(), [](int o) { return o == R; })) {
      UniformPasses<M, R>::run(r, g, v, y, n);
    } else {
      uniform_or_general<M, R + 1>(r, g, v, y, n);
    }
  }
}

// ---------------------------------------------------------------------------------------------

/// Scratch n-vectors of the calling thread: the operator stays immutable and shareable between
/// threads, and a repeated call allocates nothing.
double* scratch(std::size_t which, Eigen::Index n) {
  thread_local std::array<std::vector<double>, 2> buffers;
  std::vector<double>& b = buffers[which];
  if (b.size() < sz(n)) b.resize(sz(n));
  return b.data();
}

class StructuredMimoLq final : public MimoLqOperator {
 public:
  StructuredMimoLq(const TransferMatrix& G, const MimoLqWeights& w, Eigen::Index n)
      : m_(G.inputs()), n_(n), zeta_(w.zeta), delta_g_(w.delta_g) {
    for (int j = 0; j < m_; ++j) {
      const TransferFunction* H = w.filter(j);
      h_.push_back(H ? padded(H->num(), H->den()) : padded({1.0}, {1.0}));
      has_h_.push_back(H != nullptr);
      h_power_.push_back(detail::df2t_block_power(h_.back()));
    }
    for (int i = 0; i < m_; ++i)
      for (int j = 0; j < m_; ++j)
        if (!all_zero(G(i, j).num())) {
          Entry e{i, j, padded(G(i, j).num(), G(i, j).den()), {}};
          e.power = detail::df2t_block_power(e.p);
          entries_.push_back(std::move(e));
        }
    realisation_ = realise(G, h_);
    gains_ = factorise(realisation_, zeta_, n_);
  }

  int channels() const override { return m_; }
  Eigen::Index trial_samples() const override { return n_; }
  Backend backend() const override { return Backend::structured; }

  /// The order of the realisation of F and the samples of stored gains (for tests and docs).
  int states() const { return realisation_.nx; }
  Eigen::Index stored_gains() const { return gains_.stored(); }

 private:
  struct Entry {
    int row, col;
    Polynomials p;
    BlockPower power;
  };

  /// out = G x (adjoint: G^T x), the entries' filters summed into each output channel.
  void filter(const double* x, double* out, bool adjoint) const {
    const Eigen::Index n = n_;
    std::vector<bool> written(sz(m_), false);
    double* tmp = scratch(0, n);
    for (const Entry& e : entries_) {
      const int from = adjoint ? e.row : e.col;
      const int to = adjoint ? e.col : e.row;
      double* dst = out + sz(to) * sz(n);
      if (!written[sz(to)]) {
        block_filter(e.p, e.power, x + sz(from) * sz(n), dst, n, adjoint);
        written[sz(to)] = true;
      } else {
        block_filter(e.p, e.power, x + sz(from) * sz(n), tmp, n, adjoint);
        for (Eigen::Index t = 0; t < n; ++t) dst[t] += tmp[t];
      }
    }
    for (int c = 0; c < m_; ++c)
      if (!written[sz(c)]) std::fill(out + sz(c) * sz(n), out + sz(c + 1) * sz(n), 0.0);
  }

  void do_apply_G(const Vector& x, Vector& y) const override {
    y.resize(samples());
    filter(x.data(), y.data(), false);
  }

  // u_j = -zeta H_j H_j^T sum_i G_ij^T z_i: anti-causal G_ij, anti-causal H_j, causal H_j.
  void do_control(const Vector& z, Vector& u) const override {
    u.resize(samples());
    filter(z.data(), u.data(), true);
    for (int j = 0; j < m_; ++j) {
      double* uj = u.data() + sz(j) * sz(n_);
      if (has_h_[sz(j)]) {
        block_filter(h_[sz(j)], h_power_[sz(j)], uj, uj, n_, true);
        block_filter(h_[sz(j)], h_power_[sz(j)], uj, uj, n_, false, -zeta_);
      } else {
        for (Eigen::Index t = 0; t < n_; ++t) uj[t] *= -zeta_;
      }
    }
  }

  void do_solve_S(const Vector& v, Vector& y) const override {
    y.resize(samples());
    if (realisation_.nx == 0) {  // static F: S = blockdiag over time of Sigma
      const double* Sinv = gains_.Sinv_inf.data();
      for (Eigen::Index t = 0; t < n_; ++t)
        for (int i = 0; i < m_; ++i) {
          double s = 0.0;
          for (int l = 0; l < m_; ++l) s += Sinv[i * m_ + l] * v[l * n_ + t];
          y[i * n_ + t] = s;
        }
      return;
    }
    switch (m_) {
      case 1:
        SolvePasses<1>::run(realisation_, gains_, v.data(), y.data(), n_);
        break;
      case 2:
        uniform_or_general<2>(realisation_, gains_, v.data(), y.data(), n_);
        break;
      case 3:
        uniform_or_general<3>(realisation_, gains_, v.data(), y.data(), n_);
        break;
      case 4:
        SolvePasses<4>::run(realisation_, gains_, v.data(), y.data(), n_);
        break;
      default:
        SolvePasses<0>::run(realisation_, gains_, v.data(), y.data(), n_);
    }
  }

  /// |(G du)_i|^2 per output, delta_g^2 scaled: one row at a time into a scratch vector.
  void energies(const Vector& du, double* out) const {
    const Eigen::Index n = n_;
    double* row = scratch(1, n);
    double* tmp = scratch(0, n);
    for (int i = 0; i < m_; ++i) {
      out[i] = 0.0;
      if (delta_g_ == 0.0) continue;
      int count = 0;
      const Entry* only = nullptr;
      for (const Entry& e : entries_)
        if (e.row == i) {
          ++count;
          only = &e;
        }
      if (count == 0) continue;
      if (count == 1) {  // one entry: its energy without storing the output
        out[i] = delta_g_ * delta_g_ *
                 block_filter_energy(only->p, only->power, du.data() + sz(only->col) * sz(n), n);
        continue;
      }
      bool first = true;
      for (const Entry& e : entries_) {
        if (e.row != i) continue;
        const double* x = du.data() + sz(e.col) * sz(n);
        if (first) {
          block_filter(e.p, e.power, x, row, n, false);
          first = false;
        } else {
          block_filter(e.p, e.power, x, tmp, n, false);
          for (Eigen::Index t = 0; t < n; ++t) row[t] += tmp[t];
        }
      }
      double s = 0.0;
      for (Eigen::Index t = 0; t < n; ++t) s += row[t] * row[t];
      out[i] = delta_g_ * delta_g_ * s;
    }
  }

  double do_model_error_energy(const Vector& du) const override {
    std::array<double, 16> fixed{};
    std::vector<double> dynamic;
    double* e = fixed.data();
    if (m_ > 16) {
      dynamic.assign(sz(m_), 0.0);
      e = dynamic.data();
    }
    energies(du, e);
    double s = 0.0;
    for (int i = 0; i < m_; ++i) s += e[i];
    return s;
  }

  void do_model_error_energies(const Vector& du, Vector& out) const override {
    out.resize(m_);
    energies(du, out.data());
  }

  int m_;
  Eigen::Index n_;
  double zeta_, delta_g_;
  std::vector<Polynomials> h_;
  std::vector<bool> has_h_;
  std::vector<BlockPower> h_power_;
  std::vector<Entry> entries_;
  Realisation realisation_;
  Gains gains_;
};

}  // namespace

MimoLqOperatorPtr make_structured_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                                          Eigen::Index n) {
  if (!G.square()) {
    throw InvalidArgument("model is " + std::to_string(G.outputs()) + " x " +
                          std::to_string(G.inputs()) +
                          ", expected a square transfer matrix (one output per input)");
  }
  if (n < 2) throw InvalidArgument("samples n " + std::to_string(n) + " must be at least 2");
  weights.validate(G.inputs());
  return std::make_shared<const StructuredMimoLq>(G, weights, n);
}

}  // namespace ilc
