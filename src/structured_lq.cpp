// The O(n) structured backend of the LQ design (docs/structured-backend.md).
//
// With filter-based weights W_z = zeta I, W_u^-1 = H H^T, Delta_G = delta_g I and the series
// system F = G H (lifted: lower-triangular Toeplitz, F = G H exactly, since products of lifted
// LTI systems are lifted LTI systems), the operators of (12), (13) and Section III are
//   apply_G(x)             = G x                                      causal filtering
//   control(z)             = -W_u^-1 G^T W_z z = -zeta H H^T G^T z    anti-causal, then causal
//   model_error_energy(du) = |G Delta_G du|^2 = delta_g^2 |G du|^2
//   solve_S(v)             = (I + zeta F F^T)^-1 v                     Kalman factorisation
//
// The solve: S = I + zeta F F^T is the covariance of v = F w + e, w ~ white(zeta), e ~ white(1).
// With the observable canonical realisation (A, B, C = e_1^T, D) of F and x(0) = 0, the one-step
// Kalman predictor started from P_0 = 0 gives the innovations eps = L^-1 v, L unit lower
// triangular, and S = L diag(Sigma) L^T, so S^-1 v = L^-T (Sigma^-1 eps):
//   forward  (eps = L^-1 v):   eps_t = v_t - C xh_t,  xh_{t+1} = A xh_t + K_t eps_t,  xh_0 = 0
//   backward (y = L^-T s):     s_t = eps_t / Sigma_t,
//                              y_t = s_t + K_t^T lam_t,  lam_{t-1} = A^T lam_t - C^T y_t,
//                              lam_{n-1} = 0
// The Riccati recursion (Joseph form, symmetric and positive semi-definite by construction)
//   Sigma_t = C P_t C^T + zeta D^2 + 1
//   K_t     = (A P_t C^T + zeta B D) / Sigma_t
//   P_{t+1} = Abar_t P_t Abar_t^T + zeta (B - K_t D)(B - K_t D)^T + K_t K_t^T,  Abar_t = A - K_t C
// depends only on the design and is run once, in the constructor, in quadruple precision (see
// RiccatiReal). (K_t, Sigma_t) are stored until they are stationary (see kBlock), then one
// constant pair.
//
// Every time-invariant pass (the filters, and the solve after its stored gains) runs
// block-parallel (block_filter.hpp: 16 chains side by side, start states A^L x + e), with A^L
// computed here, once per design.
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <string>
#include <vector>

#include "block_filter.hpp"
#include "filter_kernels.hpp"
#include "ilc/lq.hpp"
#include "structured_update.hpp"

namespace ilc {
namespace {

using detail::block_filter;
using detail::block_filter_energy;
using detail::BlockPower;
using detail::convolve;
using detail::dispatch;
using detail::kMaxFixedOrder;
using detail::kMaxFusedOrder;
using detail::padded;
using detail::Polynomials;

/// The Riccati recursion runs in quadruple precision where the compiler has it (__float128:
/// GCC and Clang on x86-64, software arithmetic), else in long double. In companion coordinates
/// P_t can be far larger than C P_t C^T (clustered poles, nearly cancelling poles and zeros), and
/// the update loses digits to cancellation: up to ~1e-8 relative in double, ~1e-9 in 80-bit
/// long double for a 4th-order Butterworth H at cutoff 0.02; quadruple precision leaves the
/// stored (double) gains exact to rounding in every case tested.
#if defined(__SIZEOF_FLOAT128__) && !defined(ILC_NO_FLOAT128)
__extension__ typedef __float128 RiccatiReal;
#else
typedef long double RiccatiReal;
#endif

/// Stationarity: once per block of kBlock steps, the largest relative change per step of
/// (P_t, K_t, Sigma_t) in the block, c_b, is compared with kStationaryTolerance. The changes
/// decay like rho^(2t) (rho the spectral radius of the stationary closed loop Abar), so the sum of
/// all later changes is at most c_b / (1 - rho^2): below double rounding for rho <= 0.9999.
constexpr int kBlock = 64;
constexpr double kStationaryTolerance = 1e-20;

// ---------------------------------------------------------------------------------------------
// The Kalman factorisation of S = I + zeta F F^T.
// ---------------------------------------------------------------------------------------------

/// The observable canonical realisation of F, in the coordinates of filter_kernel:
///   A = [-a | shift], A(i,0) = -a_{i+1}, A(i,i+1) = 1;  B_i = b_{i+1} - a_{i+1} b0;  C = e_1^T;
///   D = b0.
/// Gain storage: the time-varying gains K_t (m each) and 1/Sigma_t for t < stored(), then the
/// constant stationary pair.
struct Factorisation {
  int m = 0;
  std::vector<double> a;          ///< a_1 .. a_m
  std::vector<double> gains;      ///< K_t, row t of a stored() x m row-major array
  std::vector<double> inv_sigma;  ///< 1 / Sigma_t, t < stored()
  std::vector<double> gain_inf;   ///< K_t for t >= stored()
  std::vector<double> c_inf;      ///< a + gain_inf, the first column of -Abar for t >= stored()
  double inv_sigma_inf = 1.0;
  BlockPower forward_power;   ///< A^L of the stationary forward pass (block_filter.hpp)
  BlockPower backward_power;  ///< ... and of the stationary backward pass
  Eigen::Index stored() const { return static_cast<Eigen::Index>(inv_sigma.size()); }

  template <class Real>
  void append(const std::vector<Real>& K, Real sigma) {
    assert(static_cast<int>(K.size()) == m);
    for (int i = 0; i < m; ++i)
      gains.push_back(static_cast<double>(K[static_cast<std::size_t>(i)]));
    inv_sigma.push_back(static_cast<double>(1 / sigma));
  }

  /// The last stored pair becomes the stationary one.
  void finish() {
    assert(stored() > 0);
    gain_inf.assign(gains.end() - m, gains.end());
    c_inf.resize(static_cast<std::size_t>(m));
    for (std::size_t i = 0; i < c_inf.size(); ++i) c_inf[i] = a[i] + gain_inf[i];
    inv_sigma_inf = inv_sigma.back();
    gains.shrink_to_fit();
    inv_sigma.shrink_to_fit();
  }
};

template <class Real>
Real abs_value(Real x) {
  return x < 0 ? -x : x;
}

/// The Riccati recursion of the one-step predictor for F = (A, B, C = e_1^T, D), P_0 = 0:
///   Sigma_t = P_t(0,0) + zeta D^2 + 1,  K_t = (A P_t e_1 + zeta B D) / Sigma_t,
///   P_{t+1} = Abar P_t Abar^T + zeta r r^T + K_t K_t^T,  Abar = A - K_t e_1^T, r = B - K_t D
/// (Joseph form). P is m x m row-major; no allocation per step.
template <class Real>
class RiccatiRecursion {
 public:
  RiccatiRecursion(const Polynomials& f, Real zeta)
      : m_(f.m),
        zeta_(zeta),
        D_(f.b[0]),
        a_(f.a.begin() + 1, f.a.end()),
        B_(size(m_)),
        P_(size(m_) * size(m_), 0),
        AP_(P_.size()),
        Pn_(P_.size()),
        K_(size(m_)),
        c_(size(m_)),
        r_(size(m_)) {
    assert(m_ >= 1);
    for (int i = 0; i < m_; ++i) B_[size(i)] = f.b[size(i) + 1] - a_[size(i)] * D_;
  }

  /// Sigma_t and K_t from P_t, then P_t <- P_{t+1}. Afterwards sigma() and K() are those of t,
  /// norm_p() = |P_{t+1}|_F^2 and norm_dp() = |P_{t+1} - P_t|_F^2.
  void step() {
    const int m = m_;
    sigma_ = P_[idx(0, 0)] + zeta_ * D_ * D_ + 1;
    for (int i = 0; i < m; ++i) {
      const Real next = i + 1 < m ? P_[idx(i + 1, 0)] : 0;
      K_[size(i)] = (next - a_[size(i)] * P_[idx(0, 0)] + zeta_ * B_[size(i)] * D_) / sigma_;
    }
    // Abar's first column is -c, c_i = a_{i+1} + K_i, the rest a shift.
    for (int i = 0; i < m; ++i) {
      c_[size(i)] = a_[size(i)] + K_[size(i)];
      r_[size(i)] = B_[size(i)] - K_[size(i)] * D_;
    }
    for (int i = 0; i < m; ++i)  // AP = Abar P
      for (int j = 0; j < m; ++j)
        AP_[idx(i, j)] = (i + 1 < m ? P_[idx(i + 1, j)] : 0) - c_[size(i)] * P_[idx(0, j)];
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j <= i; ++j) {  // (Abar P Abar^T)_ij = AP_i,j+1 - c_j AP_i,0
        Pn_[idx(i, j)] = (j + 1 < m ? AP_[idx(i, j + 1)] : 0) - c_[size(j)] * AP_[idx(i, 0)] +
                         zeta_ * r_[size(i)] * r_[size(j)] + K_[size(i)] * K_[size(j)];
      }
    }
    norm_p_ = 0;
    norm_dp_ = 0;
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j <= i; ++j) {  // symmetrise from the lower triangle
        const Real v = Pn_[idx(i, j)];
        const Real w = i == j ? 1 : 2;
        norm_dp_ += w * (v - P_[idx(i, j)]) * (v - P_[idx(i, j)]);
        norm_p_ += w * v * v;
        P_[idx(i, j)] = v;
        P_[idx(j, i)] = v;
      }
    }
  }

  Real sigma() const { return sigma_; }
  const std::vector<Real>& K() const { return K_; }
  Real norm_p() const { return norm_p_; }
  Real norm_dp() const { return norm_dp_; }

 private:
  static std::size_t size(int i) { return static_cast<std::size_t>(i); }
  std::size_t idx(int i, int j) const { return size(i) * size(m_) + size(j); }

  int m_;
  Real zeta_, D_;
  std::vector<Real> a_, B_;
  std::vector<Real> P_, AP_, Pn_;
  std::vector<Real> K_, c_, r_;
  Real sigma_ = 0, norm_p_ = 0, norm_dp_ = 0;
};

/// Stationarity of (P_t, K_t, Sigma_t): once per block of kBlock steps, the largest squared
/// relative change per step in the block is compared with kStationaryTolerance^2.
template <class Real>
class StationarityMonitor {
 public:
  explicit StationarityMonitor(int m) : K_prev_(static_cast<std::size_t>(m), 0) {}

  /// Observes step t; true when the block ending at t was stationary.
  bool observe(Eigen::Index t, const RiccatiRecursion<Real>& r) {
    const std::vector<Real>& K = r.K();
    Real norm_k = 0, norm_dk = 0;
    for (std::size_t i = 0; i < K.size(); ++i) {
      norm_k = std::max(norm_k, abs_value(K[i]));
      norm_dk = std::max(norm_dk, abs_value(K[i] - K_prev_[i]));
    }
    const Real sigma = r.sigma();
    const Real dsigma = (sigma - sigma_prev_) / sigma;
    const Real change =
        std::max({r.norm_p() > 0 ? r.norm_dp() / r.norm_p() : Real(0),
                  norm_k > 0 ? (norm_dk / norm_k) * (norm_dk / norm_k) : Real(0), dsigma * dsigma});
    if (t > 0) block_change_ = std::max(block_change_, change);
    K_prev_ = K;
    sigma_prev_ = sigma;
    if ((t + 1) % kBlock != 0) return false;
    if (block_change_ <= Real(kStationaryTolerance) * Real(kStationaryTolerance)) return true;
    block_change_ = 0;
    return false;
  }

 private:
  std::vector<Real> K_prev_;
  Real sigma_prev_ = 0;
  Real block_change_ = 0;  // squared relative change
};

/// A^L of the stationary forward and backward passes of the solve (block_filter.hpp).
template <int M>
struct SolvePowers {
  static void run(Factorisation& f) {
    f.forward_power = detail::make_block_power(
        detail::KalmanForwardStep<M>(f.gain_inf.data(), f.c_inf.data(), f.inv_sigma_inf));
    f.backward_power =
        detail::make_block_power(detail::KalmanBackwardStep<M>(f.gain_inf.data(), f.c_inf.data()));
  }
};
template <>
struct SolvePowers<0> {
  static void run(Factorisation&) {}  // orders above kMaxFixedOrder: serial
};

Factorisation factorise(const Polynomials& f, double zeta_in, Eigen::Index n) {
  using Real = RiccatiReal;
  const int m = f.m;
  const Real zeta = zeta_in;
  Factorisation fac;
  fac.m = m;
  fac.a.assign(f.a.begin() + 1, f.a.end());

  if (m == 0) {  // static gain: S = (1 + zeta D^2) I
    const Real D = f.b[0];
    fac.inv_sigma_inf = static_cast<double>(1 / (1 + zeta * D * D));
    return fac;
  }

  RiccatiRecursion<Real> riccati(f, zeta);
  StationarityMonitor<Real> monitor(m);
  fac.gains.reserve(static_cast<std::size_t>(std::min<Eigen::Index>(n, 4096)) *
                    static_cast<std::size_t>(m));
  fac.inv_sigma.reserve(static_cast<std::size_t>(std::min<Eigen::Index>(n, 4096)));
  for (Eigen::Index t = 0; t < n; ++t) {
    riccati.step();
    fac.append(riccati.K(), riccati.sigma());
    if (!std::isfinite(static_cast<double>(riccati.norm_p()))) {
      throw InvalidArgument(
          "model G: the Riccati recursion of the structured backend overflowed at sample " +
          std::to_string(t) + "; expected a stable G (or at least F = G H detectable)");
    }
    if (monitor.observe(t, riccati)) break;
  }
  fac.finish();
  dispatch<SolvePowers>(m, fac);
  return fac;
}

/// y = S^-1 v (y and v may be the same array): the forward innovations pass and the backward
/// adjoint pass.
template <int M>
void solve_kernel(const Factorisation& f, const double* v, double* y, Eigen::Index n) {
  const int m = M > 0 ? M : f.m;
  constexpr int fixed = M > 0 ? M : 1;
  std::array<double, fixed> x_fixed{};
  std::vector<double> x_dynamic;
  double* x = x_fixed.data();
  if (M == 0) {
    x_dynamic.assign(m, 0.0);
    x = x_dynamic.data();
  }
  const double* a = f.a.data();
  const Eigen::Index T = std::min(f.stored(), n);

  // Forward, with Abar_t = A - K_t C (first column -c_t, c_t = a + K_t, a shift above):
  //   eps_t = v_t - xh_0,  y_t = s_t = eps_t / Sigma_t,  xh <- Abar_t xh + K_t v_t,
  // each new entry written as (xh_{i+1} + K_i v_t) - c_i xh_0 so that the loop-carried
  // dependency is a single multiply-add.
  const auto forward = [&](Eigen::Index t, const double* K, const double* c, double inv_sigma) {
    const double x0 = x[0];
    const double vt = v[t];
    for (int i = 0; i + 1 < m; ++i) x[i] = (x[i + 1] + K[i] * vt) - c[i] * x0;
    x[m - 1] = K[m - 1] * vt - c[m - 1] * x0;
    y[t] = (vt - x0) * inv_sigma;
  };
  std::array<double, fixed> c_fixed{};
  std::vector<double> c_dynamic;
  double* c = c_fixed.data();
  if (M == 0) {
    c_dynamic.assign(m, 0.0);
    c = c_dynamic.data();
  }
  for (Eigen::Index t = 0; t < T; ++t) {
    const double* K = &f.gains[static_cast<std::size_t>(t) * m];
    for (int i = 0; i < m; ++i) c[i] = a[i] + K[i];
    forward(t, K, c, f.inv_sigma[t]);
  }
  if constexpr (M > 0) {  // the stationary rest: block-parallel, the same recursion
    const detail::KalmanForwardStep<M> step(f.gain_inf.data(), f.c_inf.data(), f.inv_sigma_inf);
    detail::block_run<false>(step, f.forward_power, v + T, y + T, n - T, 1, x);
  } else {
    for (Eigen::Index t = T; t < n; ++t)
      forward(t, f.gain_inf.data(), f.c_inf.data(), f.inv_sigma_inf);
  }

  // Backward (the transpose of the forward map): lam_{n-1} = 0,
  //   y_t = s_t + K_t^T lam,  lam <- Abar_t^T lam - C^T s_t, i.e.
  //   lam_0 <- -s_t - sum_i c_i lam_i,  lam_i <- lam_{i-1} (i >= 1),
  // summed from the oldest entry so that the loop-carried dependency is one multiply-add.
  double* lam = x;
  for (int i = 0; i < m; ++i) lam[i] = 0.0;
  const auto backward = [&](Eigen::Index t, const double* K, const double* c) {
    const double st = y[t];
    double yt = st;
    for (int i = 0; i < m; ++i) yt += K[i] * lam[i];
    double acc = -st;
    for (int i = m - 1; i > 0; --i) acc -= c[i] * lam[i];
    for (int i = m - 1; i > 0; --i) lam[i] = lam[i - 1];
    lam[0] = acc - c[0] * lam[0];
    y[t] = yt;
  };
  if constexpr (M > 0) {
    const detail::KalmanBackwardStep<M> step(f.gain_inf.data(), f.c_inf.data());
    detail::block_run<false>(step, f.backward_power, y + (n - 1), y + (n - 1), n - T, -1, lam);
  } else {
    for (Eigen::Index t = n - 1; t >= T; --t) backward(t, f.gain_inf.data(), f.c_inf.data());
  }
  for (Eigen::Index t = T - 1; t >= 0; --t) {
    const double* K = &f.gains[static_cast<std::size_t>(t) * m];
    for (int i = 0; i < m; ++i) c[i] = a[i] + K[i];
    backward(t, K, c);
  }
}

template <int M>
struct Solve {
  static void run(const Factorisation& f, const double* v, double* y, Eigen::Index n) {
    solve_kernel<M>(f, v, y, n);
  }
};

// ---------------------------------------------------------------------------------------------
// The fused step (structured_update.hpp): three passes over one combined state each, with the
// arithmetic of the operations one by one (solve_kernel, block_filter and the vector expressions
// of KalmanIlc::do_step), sample for sample.
// ---------------------------------------------------------------------------------------------

using detail::Df2tStep;
using detail::KalmanBackwardStep;
using detail::KalmanForwardStep;
using detail::Lanes;

/// The innovations pass with its input formed on the fly: v = kappa (z - z_hat), out = S-scaled
/// innovations eps / Sigma.
template <int MF>
struct ForwardPass {
  static constexpr int kOrder = MF;
  KalmanForwardStep<MF> step;
  double kappa;
  const double* z;
  const double* z_hat;
  double* out;

  template <class V, bool Write>
  ILC_ALWAYS_INLINE void operator()(V* x, Eigen::Index at, Eigen::Index stride, V& value) const {
    V zt, zh;
    Lanes<V>::gather(zt, z + at, stride);
    Lanes<V>::gather(zh, z_hat + at, stride);
    const V v = kappa * (zt - zh);
    step(x, v, value);
    if constexpr (Write) Lanes<V>::scatter(value, out + at, stride);
  }
};

/// Anti-causal: the adjoint pass of the solve (state lam, MF), z_next = y + z_hat, then G^T
/// (MG) and H^T (MH) on z_next. Reads the scaled innovations from z_next and overwrites them;
/// writes H^T G^T z_next into w.
template <int MF, int MG, int MH>
struct BackwardPass {
  static constexpr int kOrder = MF + MG + MH;
  KalmanBackwardStep<MF> back;
  Df2tStep<MG> g;
  Df2tStep<MH> h;
  const double* z_hat;
  double* z_next;
  double* w;

  template <class V, bool Write>
  ILC_ALWAYS_INLINE void operator()(V* s, Eigen::Index at, Eigen::Index stride, V& value) const {
    V st, zh;
    Lanes<V>::gather(st, z_next + at, stride);
    V y;
    back(s, st, y);
    Lanes<V>::gather(zh, z_hat + at, stride);
    const V zn = y + zh;
    if constexpr (Write) Lanes<V>::scatter(zn, z_next + at, stride);
    V gz;
    g(s + MF, zn, gz);
    h(s + MF + MG, gz, value);
    if constexpr (Write) Lanes<V>::scatter(value, w + at, stride);
  }
};

/// Causal: u = -zeta H w (in place in u), du = u - u_base, and G du, whose squares the energy
/// pass sums.
template <int MH, int MG>
struct FinalPass {
  static constexpr int kOrder = MH + MG;
  Df2tStep<MH> h;  // scale -zeta
  Df2tStep<MG> g;  // scale 1
  const double* u_base;
  double* u;

  template <class V, bool Write>
  ILC_ALWAYS_INLINE void operator()(V* s, Eigen::Index at, Eigen::Index stride, V& value) const {
    V wt, base;
    Lanes<V>::gather(wt, u + at, stride);
    V ut;
    h(s, wt, ut);
    if constexpr (Write) Lanes<V>::scatter(ut, u + at, stride);
    Lanes<V>::gather(base, u_base + at, stride);
    const V du = ut - base;
    g(s + MH, du, value);
  }
};

/// A^L of the fused backward and final passes of one design.
struct FusedPowers {
  BlockPower backward, final_pass;
};

// ---------------------------------------------------------------------------------------------

class StructuredLq final : public LqOperator {
 public:
  StructuredLq(const TransferFunction& G, const LqWeights& w, Eigen::Index n)
      : n_(n),
        has_h_(w.H.has_value()),
        zeta_(w.zeta),
        delta_g_(w.delta_g),
        g_(padded(G.num(), G.den())),
        h_(w.H ? padded(w.H->num(), w.H->den()) : padded({1.0}, {1.0})),
        f_(series(g_, h_)),
        g_power_(detail::df2t_block_power(g_)),
        h_power_(detail::df2t_block_power(h_)),
        fac_(factorise(f_, zeta_, n)) {
    if (has_h_ && fac_.m == g_.m + h_.m) fused_ = fused_for(g_.m, h_.m);
    if (fused_.run) fused_powers_ = fused_.powers(*this);
  }

  /// structured_update.hpp; false when the orders have no fused passes.
  bool kalman_update(double kappa, const Vector& z, const Vector& z_hat, const Vector* u_base,
                     Vector& z_next, Vector& u_next, double& energy) const {
    if (!fused_.run) return false;
    assert(z.size() == n_ && z_hat.size() == n_ && (!u_base || u_base->size() == n_));
    z_next.resize(n_);
    u_next.resize(n_);
    assert(z_next.data() != z.data() && z_next.data() != z_hat.data());
    assert(u_next.data() != z.data() && u_next.data() != z_hat.data());
    assert(!u_base || (u_base->data() != z_next.data() && u_base->data() != u_next.data()));
    energy = fused_.run(*this, kappa, z.data(), z_hat.data(), u_base ? u_base->data() : nullptr,
                        z_next.data(), u_next.data());
    return true;
  }

  Eigen::Index samples() const override { return n_; }
  Backend backend() const override { return Backend::structured; }

  // LqOperator has checked the lengths (the kernels work on raw arrays); values are not
  // scanned (the algorithms validate their signals once per step).
  void do_apply_G(const Vector& x, Vector& y) const override {
    assert(x.size() == n_);
    y.resize(n_);
    block_filter(g_, g_power_, x.data(), y.data(), n_, false);
  }

  // -zeta H H^T G^T z as three passes. Not one anti-causal pass with F = G H (H^T G^T = F^T):
  // F in one direct form of order m_G + m_H is the worse conditioned recursion (for the order-8
  // design of bench_structured, 1.8e-10 relative against 6.4e-14 for the cascade, both against a
  // long-double cascade at n = 1e5).
  void do_control(const Vector& z_hat, Vector& u) const override {
    assert(z_hat.size() == n_);
    u.resize(n_);
    if (has_h_) {
      block_filter(g_, g_power_, z_hat.data(), u.data(), n_, true);
      block_filter(h_, h_power_, u.data(), u.data(), n_, true);
      block_filter(h_, h_power_, u.data(), u.data(), n_, false, -zeta_);
    } else {
      block_filter(g_, g_power_, z_hat.data(), u.data(), n_, true, -zeta_);
    }
  }

  void do_solve_S(const Vector& v, Vector& y) const override {
    assert(v.size() == n_);
    y.resize(n_);
    if (fac_.m == 0) {
      y = fac_.inv_sigma_inf * v;
    } else {
      dispatch<Solve>(fac_.m, fac_, v.data(), y.data(), n_);
    }
  }

  double do_model_error_energy(const Vector& du) const override {
    assert(du.size() == n_);
    if (delta_g_ == 0.0) return 0.0;
    return delta_g_ * delta_g_ * block_filter_energy(g_, g_power_, du.data(), n_);
  }

 private:
  static Polynomials series(const Polynomials& g, const Polynomials& h) {
    return padded(convolve(g.b, h.b), convolve(g.a, h.a));
  }

  /// The fused step for G of order MG and H of order MH (F of order MG + MH); returns the energy.
  template <int MG, int MH>
  static double fused_run(const StructuredLq& lq, double kappa, const double* z,
                          const double* z_hat, const double* u_base, double* z_next, double* u) {
    constexpr int MF = MG + MH;
    const Factorisation& f = lq.fac_;
    const Eigen::Index n = lq.n_;
    const Eigen::Index T = std::min(f.stored(), n);
    const double* a = f.a.data();
    double c[MF];
    // (1) the innovations of kappa (z - z_hat): time-varying gains, then the stationary rest.
    double x[MF] = {};
    for (Eigen::Index t = 0; t < T; ++t) {
      const double* K = &f.gains[static_cast<std::size_t>(t) * MF];
      for (int i = 0; i < MF; ++i) c[i] = a[i] + K[i];
      const ForwardPass<MF> pass{
          KalmanForwardStep<MF>(K, c, f.inv_sigma[static_cast<std::size_t>(t)]), kappa, z, z_hat,
          z_next};
      double y;
      pass.template operator()<double, true>(x, t, 0, y);
    }
    const ForwardPass<MF> forward{
        KalmanForwardStep<MF>(f.gain_inf.data(), f.c_inf.data(), f.inv_sigma_inf), kappa, z + T,
        z_hat + T, z_next + T};
    detail::pass_run<false>(forward, f.forward_power, n - T, 1, x);
    // (2) anti-causal: the adjoint pass, + z_hat, G^T, H^T; the stationary part first.
    const Df2tStep<MG> g(lq.g_, 1.0);
    const Df2tStep<MH> h(lq.h_, 1.0);
    double s[MF + MG + MH] = {};
    const BackwardPass<MF, MG, MH> backward{
        KalmanBackwardStep<MF>(f.gain_inf.data(), f.c_inf.data()),
        g,
        h,
        z_hat + (n - 1),
        z_next + (n - 1),
        u + (n - 1)};
    detail::pass_run<false>(backward, lq.fused_powers_.backward, n - T, -1, s);
    for (Eigen::Index t = T - 1; t >= 0; --t) {
      const double* K = &f.gains[static_cast<std::size_t>(t) * MF];
      for (int i = 0; i < MF; ++i) c[i] = a[i] + K[i];
      const BackwardPass<MF, MG, MH> pass{KalmanBackwardStep<MF>(K, c), g, h, z_hat, z_next, u};
      double y;
      pass.template operator()<double, true>(s, t, 0, y);
    }
    // (3) causal: u = -zeta H w, and the energy of G (u - u_base).
    if (!u_base || lq.delta_g_ == 0.0) {
      block_filter(lq.h_, lq.h_power_, u, u, n, false, -lq.zeta_);
      return 0.0;
    }
    double sf[MH + MG] = {};
    const FinalPass<MH, MG> final_pass{Df2tStep<MH>(lq.h_, -lq.zeta_), g, u_base, u};
    return lq.delta_g_ * lq.delta_g_ *
           detail::pass_run<true>(final_pass, lq.fused_powers_.final_pass, n, 1, sf);
  }

  /// A^L of the fused backward and final passes (the forward pass is the solve's).
  template <int MG, int MH>
  static FusedPowers fused_powers(const StructuredLq& lq) {
    constexpr int MF = MG + MH;
    const Factorisation& f = lq.fac_;
    double zero = 0.0;  // the zero input; the passes never write while A^L is computed
    const Df2tStep<MG> g(lq.g_, 1.0);
    FusedPowers p;
    p.backward = detail::make_pass_power(
        BackwardPass<MF, MG, MH>{KalmanBackwardStep<MF>(f.gain_inf.data(), f.c_inf.data()), g,
                                 Df2tStep<MH>(lq.h_, 1.0), &zero, &zero, nullptr});
    p.final_pass =
        detail::make_pass_power(FinalPass<MH, MG>{Df2tStep<MH>(lq.h_, -lq.zeta_), g, &zero, &zero});
    return p;
  }

  struct FusedKernels {
    double (*run)(const StructuredLq&, double, const double*, const double*, const double*, double*,
                  double*) = nullptr;
    FusedPowers (*powers)(const StructuredLq&) = nullptr;
  };
  template <int MG, int MH>
  static FusedKernels fused_kernels() {
    return {&fused_run<MG, MH>, &fused_powers<MG, MH>};
  }
  template <int MG>
  static FusedKernels fused_h(int mh) {
    switch (mh) {
      case 1:
        return fused_kernels<MG, 1>();
      case 2:
        return fused_kernels<MG, 2>();
      case 3:
        return fused_kernels<MG, 3>();
      case 4:
        return fused_kernels<MG, 4>();
    }
    return {};
  }
  static FusedKernels fused_for(int mg, int mh) {
    static_assert(kMaxFusedOrder == 4, "the switches below cover orders 1 .. 4");
    switch (mg) {
      case 1:
        return fused_h<1>(mh);
      case 2:
        return fused_h<2>(mh);
      case 3:
        return fused_h<3>(mh);
      case 4:
        return fused_h<4>(mh);
    }
    return {};
  }

  Eigen::Index n_;
  bool has_h_;
  double zeta_;
  double delta_g_;
  Polynomials g_;
  Polynomials h_;
  Polynomials f_;  // F = G H
  BlockPower g_power_, h_power_;
  Factorisation fac_;
  FusedKernels fused_;  // empty: no fused step for these orders
  FusedPowers fused_powers_;
};

}  // namespace

bool detail::structured_kalman_update(const LqOperator& lq, double kappa, const Vector& z,
                                      const Vector& z_hat, const Vector* u_base, Vector& z_next,
                                      Vector& u_next, double& energy) {
  const auto* structured = dynamic_cast<const StructuredLq*>(&lq);
  return structured && structured->kalman_update(kappa, z, z_hat, u_base, z_next, u_next, energy);
}

LqOperatorPtr make_structured_lq(const TransferFunction& G, const LqWeights& weights,
                                 Eigen::Index n) {
  require(n >= 2, "n", static_cast<double>(n), "at least 2 samples for the structured backend");
  const auto explicit_matrix = [](const char* name) {
    return InvalidArgument(std::string("weights.") + name +
                           " is an explicit matrix, but the structured backend needs filter-based "
                           "weights (W_z = zeta I, W_u^-1 = H H^T, Delta_G = delta_g I); leave " +
                           name + " empty or use Backend::dense");
  };
  if (weights.W_z) throw explicit_matrix("W_z");
  if (weights.W_u_inv) throw explicit_matrix("W_u_inv");
  if (weights.Delta_G) throw explicit_matrix("Delta_G");
  weights.validate(n);
  return std::make_shared<const StructuredLq>(G, weights, n);
}

}  // namespace ilc
