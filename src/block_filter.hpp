// Internal: block-parallel evaluation of a linear time-invariant recursion. Not installed.
//
// A recursion of order M, state s (M values), input x, output y, one sample per step:
//   s(t+1) = A s(t) + B x(t),   y(t) = C s(t) + D x(t)
// is serial: each step waits for the previous one (~3 ns per sample, the latency of a few
// multiply-adds). Cut the signal into chunks of kLanes sub-blocks of L = kSubBlock samples and
// run the kLanes sub-blocks of a chunk side by side (independent chains in SIMD registers):
//   pass 1:  every sub-block from the zero state, keeping only its end state e_j;
//   combine: the true start state of sub-block j is x_j = A^L x_{j-1} + e_{j-1} (x_0 the state
//            at the start of the chunk), M^2 multiply-adds per sub-block;
//   pass 2:  every sub-block again, now from its true start state x_j, writing the outputs.
// Pass 2 is the serial recursion itself, operation for operation, from a start state that
// differs from the serial one only by rounding (A^L x + e instead of L single steps); the chunk
// (kLanes * L samples, 129 kB) is still in cache when pass 2 reads it. A^L is computed once per
// design (BlockPower) by running the recursion itself L steps from each unit state, so it is
// what the serial recursion does to a state in L steps. Samples after the last whole chunk run
// serially, and so does everything when A^L is not finite (a strongly unstable recursion).
//
// A Step is a struct with `static constexpr int kOrder = M` and
//   template <class V> void operator()(V* s, const V& x, V& y) const
// which advances the state s by one sample of input x and sets the output y; it must be linear
// in (s, x). V is double (the serial tail, and A^L), Pack2 (two lanes: SSE2, the x86-64
// baseline, else two scalars) or Avx4 (four lanes, compiled for AVX and chosen at run time when
// the processor has it). Every lane type does the same IEEE operations lane by lane (add, sub,
// mul; no fused multiply-add), and the chunking is the same for all, so the results do not
// depend on the processor.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "filter_kernels.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && defined(__x86_64__) && !defined(ILC_NO_AVX)
#include <immintrin.h>
#endif

namespace ilc::detail {

#if defined(__GNUC__)
#define ILC_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define ILC_ALWAYS_INLINE inline
#endif

/// Two lanes of doubles with +, -, * lane by lane (no fused multiply-add, so each lane rounds
/// exactly as the scalar code does): SSE2 where the target has it (all x86-64), else two scalars.
#if defined(__SSE2__)
struct Pack2 {
  __m128d v;
  static Pack2 load(const double* lo, const double* hi) {
    return {_mm_loadh_pd(_mm_load_sd(lo), hi)};
  }
  void store(double* lo, double* hi) const {
    _mm_storel_pd(lo, v);
    _mm_storeh_pd(hi, v);
  }
  static Pack2 zero() { return {_mm_setzero_pd()}; }
  double lo() const { return _mm_cvtsd_f64(v); }
  double hi() const { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
  static Pack2 make(double lo, double hi) { return {_mm_set_pd(hi, lo)}; }
};
inline Pack2 operator+(Pack2 x, Pack2 y) { return {_mm_add_pd(x.v, y.v)}; }
inline Pack2 operator-(Pack2 x, Pack2 y) { return {_mm_sub_pd(x.v, y.v)}; }
inline Pack2 operator-(Pack2 x) { return {_mm_sub_pd(_mm_setzero_pd(), x.v)}; }
inline Pack2 operator*(Pack2 x, Pack2 y) { return {_mm_mul_pd(x.v, y.v)}; }
inline Pack2 operator*(double c, Pack2 x) { return {_mm_mul_pd(_mm_set1_pd(c), x.v)}; }
inline Pack2 operator*(Pack2 x, double c) { return {_mm_mul_pd(x.v, _mm_set1_pd(c))}; }
#else
struct Pack2 {
  double v0, v1;
  static Pack2 load(const double* lo, const double* hi) { return {*lo, *hi}; }
  void store(double* lo, double* hi) const {
    *lo = v0;
    *hi = v1;
  }
  static Pack2 zero() { return {0.0, 0.0}; }
  double lo() const { return v0; }
  double hi() const { return v1; }
  static Pack2 make(double lo, double hi) { return {lo, hi}; }
};
inline Pack2 operator+(Pack2 x, Pack2 y) { return {x.v0 + y.v0, x.v1 + y.v1}; }
inline Pack2 operator-(Pack2 x, Pack2 y) { return {x.v0 - y.v0, x.v1 - y.v1}; }
inline Pack2 operator-(Pack2 x) { return {-x.v0, -x.v1}; }
inline Pack2 operator*(Pack2 x, Pack2 y) { return {x.v0 * y.v0, x.v1 * y.v1}; }
inline Pack2 operator*(double c, Pack2 x) { return {c * x.v0, c * x.v1}; }
inline Pack2 operator*(Pack2 x, double c) { return {x.v0 * c, x.v1 * c}; }
#endif
inline Pack2& operator+=(Pack2& x, Pack2 y) { return x = x + y; }
inline Pack2& operator-=(Pack2& x, Pack2 y) { return x = x - y; }

/// Loads, stores and lane access of the lane types.
template <class V>
struct Lanes;
template <>
struct Lanes<Pack2> {
  static constexpr int kWidth = 2;
  static void gather(Pack2& v, const double* p, Eigen::Index stride) {
    v = Pack2::load(p, p + stride);
  }
  static void scatter(const Pack2& v, double* p, Eigen::Index stride) { v.store(p, p + stride); }
  static double get(const Pack2& v, int i) { return i == 0 ? v.lo() : v.hi(); }
  static void make(Pack2& v, const double* x) { v = Pack2::make(x[0], x[1]); }
  static void zero(Pack2& v) { v = Pack2::zero(); }
};

#if defined(__GNUC__) && defined(__x86_64__) && !defined(ILC_NO_AVX)
/// Four lanes (GNU vector extension); the passes that use it are compiled for AVX and chosen at
/// run time when the processor has it (block_run). Lane by lane the same IEEE operations as
/// Pack2 (the target has no FMA, so nothing is contracted): the results are identical.
#define ILC_BLOCK_AVX 1
typedef double Avx4 __attribute__((vector_size(32)));
template <>
struct Lanes<Avx4> {
  static constexpr int kWidth = 4;
  static void gather(Avx4& v, const double* p, Eigen::Index stride) {
    v = Avx4{p[0], p[stride], p[2 * stride], p[3 * stride]};
  }
  // Lane by lane from the two halves in registers (element stores of the GNU vector went through
  // the stack, ~10 % of a fused pass).
  __attribute__((target("avx"))) static void scatter(const Avx4& v, double* p,
                                                     Eigen::Index stride) {
    const __m256d x = reinterpret_cast<const __m256d&>(v);
    const __m128d lo = _mm256_castpd256_pd128(x);
    const __m128d hi = _mm256_extractf128_pd(x, 1);
    _mm_storel_pd(p, lo);
    _mm_storeh_pd(p + stride, lo);
    _mm_storel_pd(p + 2 * stride, hi);
    _mm_storeh_pd(p + 3 * stride, hi);
  }
  static double get(const Avx4& v, int i) { return v[i]; }
  static void make(Avx4& v, const double* x) { v = Avx4{x[0], x[1], x[2], x[3]}; }
  static void zero(Avx4& v) { v = Avx4{0.0, 0.0, 0.0, 0.0}; }
};
#endif

/// Independent chains evaluated side by side (kLanes / width packs of the lane type): the same
/// for every lane type, so that the results do not depend on the processor.
constexpr int kLanes = 16;
/// Samples per chain and chunk (L). Not a power of two: the kLanes chains read addresses L apart,
/// and a stride of 2^k bytes would put them all in one cache set (measured: 8x slower at 1024).
constexpr Eigen::Index kSubBlock = 1032;
/// Samples per chunk.
constexpr Eigen::Index kChunk = kLanes * kSubBlock;
/// At most this many state vectors of a pass are advanced side by side (pass_chunks).
constexpr int kLiveStates = 12;

/// A^L of a recursion, row-major M x M; empty when not finite (then block_run is serial).
/// Entries below the smallest normal double are set to 0: they would only add subnormal
/// products (far below the rounding of any output) and make the combine step slow.
struct BlockPower {
  int m = 0;
  std::vector<double> power;
  bool usable() const { return !power.empty(); }
};

/// One scalar lane: the serial samples of a pass (after the last whole chunk) and its A^L.
template <>
struct Lanes<double> {
  static constexpr int kWidth = 1;
  static void gather(double& v, const double* p, Eigen::Index) { v = *p; }
  static void scatter(double v, double* p, Eigen::Index) { *p = v; }
  static double get(double v, int) { return v; }
  static void make(double& v, const double* x) { v = x[0]; }
  static void zero(double& v) { v = 0.0; }
};

// ---------------------------------------------------------------------------------------------
// Passes. A pass is a recursion that reads its own inputs and writes its own outputs, so that
// several cascaded recursions (and the vector arithmetic between them) run as one block pass,
// over one combined state, reading and writing each n-vector once. A pass has
//   static constexpr int kOrder = M;
//   template <class V, bool Write>
//   void operator()(V* s, Eigen::Index at, Eigen::Index stride, V& value) const
// which, for the lanes at samples at, at + stride, ... (at and stride count in the direction of
// the pass, already multiplied by it), loads its inputs there, advances s by one sample, stores its
// outputs there when Write, and sets `value`, whose square an energy pass sums. It must be
// linear in (s, inputs). StepPass makes one from a Step with one input and one output array.
// ---------------------------------------------------------------------------------------------

/// A Step reading in[at] and, when Store, writing out[at].
template <class Step, bool Store = true>
struct StepPass {
  static constexpr int kOrder = Step::kOrder;
  Step step;
  const double* in;
  double* out;

  template <class V, bool Write>
  ILC_ALWAYS_INLINE void operator()(V* s, Eigen::Index at, Eigen::Index stride, V& value) const {
    V x;
    Lanes<V>::gather(x, in + at, stride);
    step(s, x, value);
    if constexpr (Write && Store) Lanes<V>::scatter(value, out + at, stride);
  }
};

/// A^L of a pass: the pass itself run L steps from each unit state with zero input (`zero_pass`
/// must read zeros at index 0 and is never asked to write).
template <class Pass>
BlockPower make_pass_power(const Pass& zero_pass) {
  constexpr int M = Pass::kOrder;
  BlockPower p;
  p.m = M;
  p.power.resize(static_cast<std::size_t>(M) * M);
  for (int c = 0; c < M; ++c) {
    double s[M] = {};
    s[c] = 1.0;
    for (Eigen::Index k = 0; k < kSubBlock; ++k) {
      double y;
      zero_pass.template operator()<double, false>(s, 0, 0, y);
    }
    for (int r = 0; r < M; ++r) {
      if (!std::isfinite(s[r])) {
        p.power.clear();
        return p;
      }
      p.power[static_cast<std::size_t>(r) * M + c] =
          std::abs(s[r]) < std::numeric_limits<double>::min() ? 0.0 : s[r];
    }
  }
  return p;
}

/// A^L by running the recursion itself L steps from each unit state with zero input.
template <class Step>
BlockPower make_block_power(const Step& step) {
  static const double zero = 0.0;
  return make_pass_power(StepPass<Step, false>{step, &zero, nullptr});
}

/// The whole chunks of pass_run with lane type V; returns the energy of their outputs (Energy)
/// and leaves `cur` at the state after them.
template <class V, bool Energy, class Pass>
ILC_ALWAYS_INLINE double pass_chunks(const Pass& pass,
                                     const double (&power)[Pass::kOrder][Pass::kOrder],
                                     Eigen::Index chunks, Eigen::Index dir,
                                     double (&cur)[Pass::kOrder]) {
  constexpr int M = Pass::kOrder;
  constexpr int W = Lanes<V>::kWidth;
  constexpr int P = kLanes / W;
  static_assert(P * W == kLanes, "whole packs");
  // Packs run side by side in groups of G, G M <= kLiveStates (at least one pack), so that their
  // states stay in the 16 vector registers: a fused pass of order 6 over all four AVX packs
  // (24 state vectors) spilled to the stack. Lanes are independent, so the grouping changes the
  // order of memory accesses only, never a result.
  constexpr int G = std::max(1, std::min(P, kLiveStates / M));
  V pack_energy[P];
  for (int q = 0; q < P; ++q) Lanes<V>::zero(pack_energy[q]);
  const Eigen::Index stride = dir * kSubBlock;  // between the lanes' samples at one step
  for (Eigen::Index chunk = 0; chunk < chunks; ++chunk) {
    const Eigen::Index base = chunk * kChunk * dir;
    V s[P][M];  // pack q holds lanes q W .. q W + W - 1
    for (int q = 0; q < P; ++q)
      for (int r = 0; r < M; ++r) Lanes<V>::zero(s[q][r]);
    for (int g = 0; g < P; g += G) {  // pass 1
      for (Eigen::Index k = 0; k < kSubBlock; ++k) {
        const Eigen::Index at = base + k * dir;
        for (int q = g; q < std::min(g + G, P); ++q) {
          V y;
          pass.template operator()<V, false>(s[q], at + q * W * stride, stride, y);
        }
      }
    }
    double e[kLanes][M];  // the zero-state end states, lane by lane
    for (int q = 0; q < P; ++q)
      for (int r = 0; r < M; ++r)
        for (int i = 0; i < W; ++i) e[q * W + i][r] = Lanes<V>::get(s[q][r], i);
    double start[M][kLanes];  // combine: x_j = A^L x_{j-1} + e_{j-1}
    for (int r = 0; r < M; ++r) start[r][0] = cur[r];
    for (int j = 1; j < kLanes; ++j) {
      for (int r = 0; r < M; ++r) {
        double v = e[j - 1][r];
        for (int c = 0; c < M; ++c) v += power[r][c] * start[c][j - 1];
        start[r][j] = v;
      }
    }
    for (int q = 0; q < P; ++q)
      for (int r = 0; r < M; ++r) Lanes<V>::make(s[q][r], &start[r][q * W]);
    for (int g = 0; g < P; g += G) {  // pass 2
      for (Eigen::Index k = 0; k < kSubBlock; ++k) {
        const Eigen::Index at = base + k * dir;
        for (int q = g; q < std::min(g + G, P); ++q) {
          V y;
          pass.template operator()<V, true>(s[q], at + q * W * stride, stride, y);
          if constexpr (Energy) pack_energy[q] += y * y;
        }
      }
    }
    for (int r = 0; r < M; ++r) cur[r] = Lanes<V>::get(s[P - 1][r], W - 1);
  }
  double lane_energy[kLanes];  // summed in lane order, whatever the lane type
  for (int q = 0; q < P; ++q)
    for (int i = 0; i < W; ++i) lane_energy[q * W + i] = Lanes<V>::get(pack_energy[q], i);
  double energy = 0.0;
  for (int j = 0; j < kLanes; ++j) energy += lane_energy[j];
  return energy;
}

#if defined(ILC_BLOCK_AVX)
template <bool Energy, class Pass>
__attribute__((target("avx"))) double pass_chunks_avx(
    const Pass& pass, const double (&power)[Pass::kOrder][Pass::kOrder], Eigen::Index chunks,
    Eigen::Index dir, double (&cur)[Pass::kOrder]) {
  return pass_chunks<Avx4, Energy>(pass, power, chunks, dir, cur);
}

inline bool have_avx() {
  static const bool avx = __builtin_cpu_supports("avx");
  return avx;
}
#endif

/// Which lane type block_run uses: the widest the processor has, or (for the tests) a given one.
enum class LaneType { automatic, pack2, avx4 };

/// True when block_run can use the AVX lanes on this processor.
inline bool avx_lanes_available() {
#if defined(ILC_BLOCK_AVX)
  return have_avx();
#else
  return false;
#endif
}

/// Runs the pass over the len samples at 0, dir, ..., (len-1) dir (dir = +1 or -1) from the
/// M-vector `state`, which is left at the state after the last sample; the pass writes its
/// outputs. With Energy, returns the sum of the squares of the pass's values (summed lane by lane
/// in the lanes' order, then the serial tail), else 0. The result does not depend on the lane
/// type.
template <bool Energy, class Pass>
double pass_run(const Pass& pass_in, const BlockPower& pw, Eigen::Index len, Eigen::Index dir,
                double* state, LaneType lanes = LaneType::automatic) {
  constexpr int M = Pass::kOrder;
  const Pass pass = pass_in;  // a local copy: its coefficients cannot alias the outputs
  double cur[M];
  for (int r = 0; r < M; ++r) cur[r] = state[r];
  double energy = 0.0;
  const Eigen::Index chunks = pw.usable() ? len / kChunk : 0;
  if (chunks > 0) {
    double power[M][M];
    for (int r = 0; r < M; ++r)
      for (int c = 0; c < M; ++c) power[r][c] = pw.power[static_cast<std::size_t>(r) * M + c];
#if defined(ILC_BLOCK_AVX)
    const bool avx = lanes == LaneType::avx4 || (lanes == LaneType::automatic && have_avx());
    if (avx) {
      energy = pass_chunks_avx<Energy>(pass, power, chunks, dir, cur);
    } else {
      energy = pass_chunks<Pack2, Energy>(pass, power, chunks, dir, cur);
    }
#else
    (void)lanes;
    energy = pass_chunks<Pack2, Energy>(pass, power, chunks, dir, cur);
#endif
  }
  for (Eigen::Index k = chunks * kChunk; k < len; ++k) {  // after the last whole chunk: serially
    double y;
    pass.template operator()<double, true>(cur, k * dir, 0, y);
    if constexpr (Energy) energy += y * y;
  }
  for (int r = 0; r < M; ++r) state[r] = cur[r];
  return energy;
}

/// Runs the recursion over the len samples in[0], in[dir], ..., in[(len-1) dir] (dir = +1 or -1)
/// from the M-vector `state`, which is left at the state after the last sample. With Energy
/// false, writes out[k dir] = y(k) and returns 0 (out may be in); with Energy true, writes
/// nothing and returns the sum of y(k)^2. The result does not depend on the lane type.
template <bool Energy, class Step>
double block_run(const Step& step, const BlockPower& pw, const double* in, double* out,
                 Eigen::Index len, Eigen::Index dir, double* state,
                 LaneType lanes = LaneType::automatic) {
  return pass_run<Energy>(StepPass<Step, !Energy>{step, in, out}, pw, len, dir, state, lanes);
}

/// Direct form II transposed of order M with the arithmetic of filter_kernel (filter_kernels.hpp):
///   w = b0 x + s_1,  s_i <- b_i x - a_i w + s_{i+1},  y = scale w.
template <int M>
struct Df2tStep {
  static constexpr int kOrder = M;
  double b[M + 1];
  double a[M + 1];
  double scale = 1.0;

  template <class Poly>
  Df2tStep(const Poly& p, double scale_in) : scale(scale_in) {
    for (int i = 0; i <= M; ++i) {
      b[i] = p.b[static_cast<std::size_t>(i)];
      a[i] = p.a[static_cast<std::size_t>(i)];
    }
  }

  template <class V>
  ILC_ALWAYS_INLINE void operator()(V* s, const V& x, V& y) const {
    const V w = b[0] * x + s[0];
    for (int i = 0; i + 1 < M; ++i) s[i] = b[i + 1] * x - a[i + 1] * w + s[i + 1];
    s[M - 1] = b[M] * x - a[M] * w;
    y = scale * w;
  }
};

/// The stationary forward (innovations) pass of the Kalman solve (structured_lq.cpp), with its
/// arithmetic: x0 = xh_1, xh_i <- (xh_{i+1} + K_i v) - c_i x0, y = (v - x0) / Sigma.
template <int M>
struct KalmanForwardStep {
  static constexpr int kOrder = M;
  double K[M];
  double c[M];
  double inv_sigma = 1.0;

  KalmanForwardStep(const double* K_in, const double* c_in, double inv_sigma_in)
      : inv_sigma(inv_sigma_in) {
    for (int i = 0; i < M; ++i) {
      K[i] = K_in[i];
      c[i] = c_in[i];
    }
  }

  template <class V>
  ILC_ALWAYS_INLINE void operator()(V* x, const V& v, V& y) const {
    const V x0 = x[0];
    for (int i = 0; i + 1 < M; ++i) x[i] = (x[i + 1] + K[i] * v) - c[i] * x0;
    x[M - 1] = K[M - 1] * v - c[M - 1] * x0;
    y = (v - x0) * inv_sigma;
  }
};

/// The stationary backward (adjoint) pass of the Kalman solve, with its arithmetic:
///   y = s + K^T lam,  lam_1 <- -s - sum_{i>=2} c_i lam_i - c_1 lam_1,  lam_i <- lam_{i-1}.
template <int M>
struct KalmanBackwardStep {
  static constexpr int kOrder = M;
  double K[M];
  double c[M];

  KalmanBackwardStep(const double* K_in, const double* c_in) {
    for (int i = 0; i < M; ++i) {
      K[i] = K_in[i];
      c[i] = c_in[i];
    }
  }

  template <class V>
  ILC_ALWAYS_INLINE void operator()(V* lam, const V& s, V& y) const {
    V yt = s;
    for (int i = 0; i < M; ++i) yt += K[i] * lam[i];
    V acc = -s;
    for (int i = M - 1; i > 0; --i) acc -= c[i] * lam[i];
    for (int i = M - 1; i > 0; --i) lam[i] = lam[i - 1];
    lam[0] = acc - c[0] * lam[0];
    y = yt;
  }
};

// ---------------------------------------------------------------------------------------------
// Block-parallel direct-form-II-transposed filtering, the drop-in for filter() and
// filter_energy() of filter_kernels.hpp when A^L has been computed (df2t_block_power). Orders
// above kMaxFixedOrder, and a BlockPower that is not usable, run the serial kernels.
// ---------------------------------------------------------------------------------------------

template <int M>
struct Df2tPower {
  static BlockPower run(const Polynomials& p) { return make_block_power(Df2tStep<M>(p, 1.0)); }
};
template <>
struct Df2tPower<0> {
  static BlockPower run(const Polynomials&) { return {}; }
};

/// A^L of the filter p's recursion (it depends on the denominator only); empty for m = 0 and for
/// orders above kMaxFixedOrder.
inline BlockPower df2t_block_power(const Polynomials& p) {
  if (p.m == 0) return {};
  return dispatch<Df2tPower>(p.m, p);
}

template <int M>
struct BlockFilter {
  static double run(const Polynomials& p, const BlockPower& pw, const double* in, double* out,
                    Eigen::Index n, bool reverse, double scale, bool energy) {
    double s[M] = {};
    const Df2tStep<M> step(p, scale);
    if (energy) return block_run<true>(step, pw, in, nullptr, n, 1, s);
    if (reverse) {
      block_run<false>(step, pw, in + (n - 1), out + (n - 1), n, -1, s);
    } else {
      block_run<false>(step, pw, in, out, n, 1, s);
    }
    return 0.0;
  }
};
template <>
struct BlockFilter<0> {
  static double run(const Polynomials& p, const BlockPower&, const double* in, double* out,
                    Eigen::Index n, bool reverse, double scale, bool energy) {
    if (energy) return filter_energy(p, in, n);
    filter(p, in, out, n, reverse, scale);
    return 0.0;
  }
};

/// out = scale * F in (reverse: scale * F^T in), as filter(); out may be in.
inline void block_filter(const Polynomials& p, const BlockPower& pw, const double* in, double* out,
                         Eigen::Index n, bool reverse, double scale = 1.0) {
  if (p.m == 0) {
    filter(p, in, out, n, reverse, scale);
    return;
  }
  dispatch<BlockFilter>(p.m, p, pw, in, out, n, reverse, scale, false);
}

/// |F x|^2, as filter_energy().
inline double block_filter_energy(const Polynomials& p, const BlockPower& pw, const double* x,
                                  Eigen::Index n) {
  if (p.m == 0) return filter_energy(p, x, n);
  return dispatch<BlockFilter>(p.m, p, pw, x, nullptr, n, false, 1.0, true);
}

}  // namespace ilc::detail
