// Internal: the filtering kernels shared by TransferFunction (system.cpp) and the structured
// LQ backend (structured_lq.cpp). Not installed.
//
// Direct form II transposed with zero initial state, out = scale * (filter in); `in` and `out`
// may be the same array:
//   causal:      y(t) = b0 x(t) + s_1,  s_i <- b_i x(t) - a_i y(t) + s_{i+1}   (t = 0 .. n-1)
//   anti-causal: the same recursion run from t = n-1 down to 0, which is G^T = J G J.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cassert>
#include <utility>
#include <vector>

namespace ilc::detail {

/// Largest model order with an unrolled (fixed-size) kernel; larger orders use a generic loop.
constexpr int kMaxFixedOrder = 12;

inline std::vector<double> convolve(const std::vector<double>& a, const std::vector<double>& b) {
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

inline Polynomials padded(const std::vector<double>& num, const std::vector<double>& den) {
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
inline void filter(const Polynomials& p, const double* in, double* out, Eigen::Index n,
                   bool reverse, double scale = 1.0) {
  if (p.m == 0) {
    const double g = scale * p.b[0];
    for (Eigen::Index t = 0; t < n; ++t) out[t] = g * in[t];
    return;
  }
  dispatch<Filter>(p.m, p, in, out, n, reverse, scale);
}

inline double filter_energy(const Polynomials& p, const double* x, Eigen::Index n) {
  if (p.m == 0) {
    double e = 0.0;
    for (Eigen::Index t = 0; t < n; ++t) e += x[t] * x[t];
    return p.b[0] * p.b[0] * e;
  }
  return dispatch<FilterEnergy>(p.m, p, x, n);
}

}  // namespace ilc::detail
