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
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <string>
#include <vector>

#include "ilc/lq.hpp"

namespace ilc {
namespace {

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

/// Largest model order with an unrolled (fixed-size) kernel; larger orders use a generic loop.
constexpr int kMaxFixedOrder = 12;

std::vector<double> convolve(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> c(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}

/// Coefficients of b(q^-1)/a(q^-1) padded to a common length m + 1, a0 = 1.
struct Polynomials {
  int m = 0;
  std::vector<double> b;  ///< b0 .. bm
  std::vector<double> a;  ///< a0 = 1, a1 .. am
};

Polynomials padded(const std::vector<double>& num, const std::vector<double>& den) {
  Polynomials p;
  p.m = static_cast<int>(std::max(num.size(), den.size())) - 1;
  p.b.assign(p.m + 1, 0.0);
  p.a.assign(p.m + 1, 0.0);
  const double a0 = den[0];
  for (std::size_t i = 0; i < num.size(); ++i) p.b[i] = num[i] / a0;
  for (std::size_t i = 0; i < den.size(); ++i) p.a[i] = den[i] / a0;
  return p;
}

// ---------------------------------------------------------------------------------------------
// Filtering kernels (direct form II transposed), zero initial state, out = scale * (filter in).
// `in` and `out` may be the same array. The state lives in a fixed-size array for
// M <= kMaxFixedOrder (M = 0 selects the generic loop).
//   causal:      y(t) = b0 x(t) + s_1,  s_i <- b_i x(t) - a_i y(t) + s_{i+1}   (t = 0 .. n-1)
//   anti-causal: the same recursion run from t = n-1 down to 0, which is G^T = J G J.
// ---------------------------------------------------------------------------------------------

/// The m + 1 state values of a direct-form-II-transposed filter, zero: on the stack for a fixed
/// order M > 0, on the heap for the generic kernel (M = 0).
template <int M>
class FilterState {
 public:
  explicit FilterState(int m) {
    if (M == 0) dynamic_.assign(static_cast<std::size_t>(m) + 1, 0.0);
  }
  double* data() { return M == 0 ? dynamic_.data() : fixed_.data(); }

 private:
  std::array<double, (M > 0 ? M : 1) + 1> fixed_{};
  std::vector<double> dynamic_;
};

template <int M, bool Reverse>
void filter_kernel(const Polynomials& p, const double* in, double* out, Eigen::Index n,
                   double scale) {
  const int m = M > 0 ? M : p.m;
  FilterState<M> state(m);
  double* s = state.data();
  const double* b = p.b.data();
  const double* a = p.a.data();
  // s[i] holds s_{i+1}, i = 0 .. m-1; s[m] = 0.
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index t = Reverse ? n - 1 - k : k;
    const double xt = in[t];
    const double yt = b[0] * xt + s[0];
    for (int i = 0; i < m; ++i) s[i] = b[i + 1] * xt - a[i + 1] * yt + s[i + 1];
    out[t] = scale * yt;
  }
}

/// Sum of squares of the causal filter output, without storing it.
template <int M>
double filter_energy_kernel(const Polynomials& p, const double* x, Eigen::Index n) {
  const int m = M > 0 ? M : p.m;
  FilterState<M> state(m);
  double* s = state.data();
  const double* b = p.b.data();
  const double* a = p.a.data();
  double energy = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    const double xt = x[t];
    const double yt = b[0] * xt + s[0];
    for (int i = 0; i < m; ++i) s[i] = b[i + 1] * xt - a[i + 1] * yt + s[i + 1];
    energy += yt * yt;
  }
  return energy;
}

// Dispatch on the order: fixed-size kernels for m = 0 .. kMaxFixedOrder, generic otherwise.
template <template <int> class Kernel, int M = 1, class... Args>
auto dispatch(int m, Args&&... args) {
  if constexpr (M > kMaxFixedOrder) {
    return Kernel<0>::run(std::forward<Args>(args)...);
  } else {
    if (m == M) return Kernel<M>::run(std::forward<Args>(args)...);
    return dispatch<Kernel, M + 1>(m, std::forward<Args>(args)...);
  }
}

template <int M>
struct Filter {
  static void run(const Polynomials& p, const double* in, double* out, Eigen::Index n, bool reverse,
                  double scale) {
    if (reverse) {
      filter_kernel<M, true>(p, in, out, n, scale);
    } else {
      filter_kernel<M, false>(p, in, out, n, scale);
    }
  }
};

template <int M>
struct FilterEnergy {
  static double run(const Polynomials& p, const double* x, Eigen::Index n) {
    return filter_energy_kernel<M>(p, x, n);
  }
};

/// out = scale * F in (reverse: scale * F^T in).
void filter(const Polynomials& p, const double* in, double* out, Eigen::Index n, bool reverse,
            double scale = 1.0) {
  if (p.m == 0) {
    const double g = scale * p.b[0];
    for (Eigen::Index t = 0; t < n; ++t) out[t] = g * in[t];
    return;
  }
  dispatch<Filter>(p.m, p, in, out, n, reverse, scale);
}

double filter_energy(const Polynomials& p, const double* x, Eigen::Index n) {
  if (p.m == 0) {
    double e = 0.0;
    for (Eigen::Index t = 0; t < n; ++t) e += x[t] * x[t];
    return p.b[0] * p.b[0] * e;
  }
  return dispatch<FilterEnergy>(p.m, p, x, n);
}

// ---------------------------------------------------------------------------------------------
// The Kalman factorisation of S = I + zeta F F^T.
// ---------------------------------------------------------------------------------------------

/// The observable canonical realisation of F, in the coordinates of filter_kernel:
///   A = [-a | shift], A(i,0) = -a_{i+1}, A(i,i+1) = 1;  B_i = b_{i+1} - a_{i+1} b0;  C = e_1^T;
///   D = b0.
/// The time-varying gains K_t (m each) and 1/Sigma_t for t < stored(), then constant ones.
struct Factorisation {
  int m = 0;
  std::vector<double> a;          ///< a_1 .. a_m
  std::vector<double> gains;      ///< K_t, row t of a stored() x m row-major array
  std::vector<double> inv_sigma;  ///< 1 / Sigma_t, t < stored()
  std::vector<double> gain_inf;   ///< K_t for t >= stored()
  std::vector<double> c_inf;      ///< a + gain_inf, the first column of -Abar for t >= stored()
  double inv_sigma_inf = 1.0;
  Eigen::Index stored() const { return static_cast<Eigen::Index>(inv_sigma.size()); }
};

template <class Real>
Real abs_value(Real x) {
  return x < 0 ? -x : x;
}

Factorisation factorise(const Polynomials& f, double zeta_in, Eigen::Index n) {
  using Real = RiccatiReal;
  const int m = f.m;
  const Real zeta = zeta_in;
  Factorisation fac;
  fac.m = m;
  fac.a.assign(f.a.begin() + 1, f.a.end());
  const Real D = f.b[0];
  std::vector<Real> a(fac.a.begin(), fac.a.end()), B(m);
  for (int i = 0; i < m; ++i) B[i] = f.b[i + 1] - a[i] * D;

  if (m == 0) {  // static gain: S = (1 + zeta D^2) I
    fac.inv_sigma_inf = static_cast<double>(1 / (1 + zeta * D * D));
    return fac;
  }

  // P (m x m, row-major), work arrays; no allocation inside the loop.
  const auto idx = [m](int i, int j) { return static_cast<std::size_t>(i) * m + j; };
  std::vector<Real> P(static_cast<std::size_t>(m) * m, 0.0), AP(P.size()), Pn(P.size());
  std::vector<Real> K(m), K_prev(m, 0.0), c(m), r(m);
  Real sigma_prev = 0;
  Real block_change = 0;  // squared relative change
  fac.gains.reserve(static_cast<std::size_t>(std::min<Eigen::Index>(n, 4096)) * m);
  fac.inv_sigma.reserve(static_cast<std::size_t>(std::min<Eigen::Index>(n, 4096)));

  for (Eigen::Index t = 0; t < n; ++t) {
    // Sigma_t = P_00 + zeta D^2 + 1,  K_t = (A P e_1 + zeta B D) / Sigma_t.
    const Real sigma = P[idx(0, 0)] + zeta * D * D + 1;
    for (int i = 0; i < m; ++i) {
      const Real next = i + 1 < m ? P[idx(i + 1, 0)] : 0;
      K[i] = (next - a[i] * P[idx(0, 0)] + zeta * B[i] * D) / sigma;
    }
    for (int i = 0; i < m; ++i) fac.gains.push_back(static_cast<double>(K[i]));
    fac.inv_sigma.push_back(static_cast<double>(1 / sigma));

    // Joseph form: P' = Abar P Abar^T + zeta r r^T + K K^T, Abar = A - K e_1^T (its first
    // column is -c, c_i = a_{i+1} + K_i, the rest a shift), r = B - K D.
    for (int i = 0; i < m; ++i) {
      c[i] = a[i] + K[i];
      r[i] = B[i] - K[i] * D;
    }
    for (int i = 0; i < m; ++i)  // AP = Abar P
      for (int j = 0; j < m; ++j)
        AP[idx(i, j)] = (i + 1 < m ? P[idx(i + 1, j)] : 0) - c[i] * P[idx(0, j)];
    Real norm_p = 0, norm_dp = 0;
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j <= i; ++j) {  // (Abar P Abar^T)_ij = AP_i,j+1 - c_j AP_i,0
        const Real v = (j + 1 < m ? AP[idx(i, j + 1)] : 0) - c[j] * AP[idx(i, 0)] +
                       zeta * r[i] * r[j] + K[i] * K[j];
        Pn[idx(i, j)] = v;
      }
    }
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j <= i; ++j) {  // symmetrise from the lower triangle
        const Real v = Pn[idx(i, j)];
        const Real w = i == j ? 1 : 2;
        norm_dp += w * (v - P[idx(i, j)]) * (v - P[idx(i, j)]);
        norm_p += w * v * v;
        P[idx(i, j)] = v;
        P[idx(j, i)] = v;
      }
    }
    if (!std::isfinite(static_cast<double>(norm_p))) {
      throw InvalidArgument(
          "model G: the Riccati recursion of the structured backend overflowed at sample " +
          std::to_string(t) + "; expected a stable G (or at least F = G H detectable)");
    }

    // Stationarity of (P_t, K_t, Sigma_t): squared relative change per step.
    Real norm_k = 0, norm_dk = 0;
    for (int i = 0; i < m; ++i) {
      norm_k = std::max(norm_k, abs_value(K[i]));
      norm_dk = std::max(norm_dk, abs_value(K[i] - K_prev[i]));
    }
    const Real dsigma = (sigma - sigma_prev) / sigma;
    const Real change =
        std::max({norm_p > 0 ? norm_dp / norm_p : Real(0),
                  norm_k > 0 ? (norm_dk / norm_k) * (norm_dk / norm_k) : Real(0), dsigma * dsigma});
    if (t > 0) block_change = std::max(block_change, change);
    K_prev = K;
    sigma_prev = sigma;
    if ((t + 1) % kBlock == 0) {
      if (block_change <= Real(kStationaryTolerance) * Real(kStationaryTolerance)) break;
      block_change = 0;
    }
  }
  fac.gain_inf.assign(fac.gains.end() - m, fac.gains.end());
  fac.c_inf.resize(m);
  for (int i = 0; i < m; ++i) fac.c_inf[i] = fac.a[i] + fac.gain_inf[i];
  fac.inv_sigma_inf = fac.inv_sigma.back();
  fac.gains.shrink_to_fit();
  fac.inv_sigma.shrink_to_fit();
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
  for (Eigen::Index t = T; t < n; ++t)
    forward(t, f.gain_inf.data(), f.c_inf.data(), f.inv_sigma_inf);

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
  for (Eigen::Index t = n - 1; t >= T; --t) backward(t, f.gain_inf.data(), f.c_inf.data());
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

class StructuredLq final : public LqOperator {
 public:
  StructuredLq(const TransferFunction& G, const LqWeights& w, Eigen::Index n)
      : n_(n),
        has_h_(w.H.has_value()),
        zeta_(w.zeta),
        delta_g_(w.delta_g),
        g_(padded(G.num(), G.den())),
        h_(w.H ? padded(w.H->num(), w.H->den()) : padded({1.0}, {1.0})),
        fac_(factorise(series(g_, h_), zeta_, n)) {}

  Eigen::Index samples() const override { return n_; }
  Backend backend() const override { return Backend::structured; }

  // LqOperator has checked the lengths (the kernels work on raw arrays); values are not
  // scanned (the algorithms validate their signals once per step).
  void do_apply_G(const Vector& x, Vector& y) const override {
    assert(x.size() == n_);
    y.resize(n_);
    filter(g_, x.data(), y.data(), n_, false);
  }

  void do_control(const Vector& z_hat, Vector& u) const override {  // -zeta H H^T G^T z
    assert(z_hat.size() == n_);
    u.resize(n_);
    if (has_h_) {
      filter(g_, z_hat.data(), u.data(), n_, true);
      filter(h_, u.data(), u.data(), n_, true);
      filter(h_, u.data(), u.data(), n_, false, -zeta_);
    } else {
      filter(g_, z_hat.data(), u.data(), n_, true, -zeta_);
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
    return delta_g_ * delta_g_ * filter_energy(g_, du.data(), n_);
  }

 private:
  static Polynomials series(const Polynomials& g, const Polynomials& h) {
    return padded(convolve(g.b, h.b), convolve(g.a, h.a));
  }

  Eigen::Index n_;
  bool has_h_;
  double zeta_;
  double delta_g_;
  Polynomials g_;
  Polynomials h_;
  Factorisation fac_;
};

}  // namespace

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
