// Constrained ILC (constrained.hpp): one between-trial step with the QP solved to a KKT
// residual of 1e-9, structured backend, against n (1e3 ... 1e6) and against
// the number of active constraints (the bound u_max = -u_min a fraction of the unconstrained peak;
// both designs at n = 1e5). Counters: the solver's products with Q^-1 (FISTA iterations,
// conjugate-gradient iterations of the active-set step and the power iteration for the step size),
// the residual reached, the active samples. See docs/algorithms.md.
//
// Problems: trial 0 (u_0 = 0) with the error z_0 = d, d five periods of a sine of amplitude 1
// (one period in BM_ConstrainedLqOnePeriod).
//  - norm_optimal on the paper's G (motor 1) with error_weight 1, change_weight 1;
//  - the paper's LQ design (zeta 1e3, H 2nd-order Butterworth at 0.2) in ConstrainedKalmanIlc.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <numbers>

#include "ilc/constrained.hpp"
#include "ilc/paper.hpp"

namespace {

enum class Design { norm_optimal, lq };

ilc::Vector disturbance(Eigen::Index n, int periods = 5) {
  ilc::Vector d(n);
  for (Eigen::Index t = 0; t < n; ++t)
    d[t] = std::sin(2.0 * periods * std::numbers::pi * static_cast<double>(t) /
                    static_cast<double>(n));
  return d;
}

std::unique_ptr<ilc::LearningAlgorithm> make(Design design, Eigen::Index n, ilc::InputConstraints c,
                                             ilc::QpOptions o = {}) {
  const ilc::TransferFunction G = ilc::paper::motor_model(1);
  if (design == Design::norm_optimal)
    return std::make_unique<ilc::ConstrainedNormOptimalIlc>(G, n, ilc::NormOptimalWeights{}, c,
                                                            ilc::Backend::structured, o);
  return std::make_unique<ilc::ConstrainedKalmanIlc>(
      G, ilc::paper::lq_weights(), n, ilc::paper::kalman_options(), c, ilc::Backend::structured, o);
}

/// The step from trial 0 with |u| bounded by `fraction` of the unconstrained optimum's peak.
void run(benchmark::State& state, Design design, Eigen::Index n, double fraction,
         ilc::QpOptions options = {}, int periods = 5) {
  const ilc::Vector z = disturbance(n, periods);
  const auto unconstrained = make(design, n, {});
  ilc::LearningState probe = unconstrained->initial_state();
  unconstrained->step(probe, z);
  const double bound = fraction * probe.u.lpNorm<Eigen::Infinity>();
  const auto alg = make(design, n, {.u_min = -bound, .u_max = bound}, options);
  const ilc::LearningState s0 = alg->initial_state();
  ilc::StepWorkspace ws;
  // Plain numbers out of the loop (GCC 12 warns, wrongly, that a TrialReport's optionals copied
  // out of it may be uninitialised).
  double iterations = -1.0, residual = -1.0, active = -1.0;
  for (auto _ : state) {
    ilc::LearningState s = s0;
    const ilc::TrialReport report = alg->step(s, z, nullptr, ws);
    iterations = static_cast<double>(report.solver_iterations.value_or(-1));
    residual = report.solver_residual.value_or(-1.0);
    active = static_cast<double>(report.active_constraints.value_or(-1));
    benchmark::DoNotOptimize(s.u.data());
  }
  state.counters["iterations"] = iterations;
  state.counters["residual"] = residual;
  state.counters["active"] = active;
  state.SetComplexityN(n);
}

template <Design design>
void BM_ConstrainedVsN(benchmark::State& state) {
  run(state, design, state.range(0), 0.7);
}

/// The paper's LQ design at 10^6 within the tool's default budget (300 products with Q^-1 there,
/// docs/job-file.md): whether the update's QP is solved to 1e-9 within it.
void BM_ConstrainedLqAtTheToolsBudget(benchmark::State& state) {
  run(state, Design::lq, state.range(0), 0.7, {.max_iterations = 300});
}

/// One period of the sine and the bound at half the peak: two active runs of a third of the
/// trial each (3.3e4 samples at 1e5, 3.3e5 at 1e6), the longest runs of these benchmarks.
void BM_ConstrainedLqOnePeriod(benchmark::State& state) {
  run(state, Design::lq, state.range(0), 0.5, {.max_iterations = 3000}, 1);
}

template <Design design, long n>
void BM_ConstrainedVsActive(benchmark::State& state) {
  run(state, design, n, static_cast<double>(state.range(0)) / 100.0);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (long n : {1000L, 10000L, 100000L, 1000000L}) b->Arg(n);
}

void lq_sizes(benchmark::internal::Benchmark* b) {
  // 10^6: active runs of ~5e4 samples, which the active-set step resolves only with its
  // double-double passes (docs/algorithms.md).
  for (long n : {1000L, 10000L, 100000L, 1000000L}) b->Arg(n);
}

void fractions(benchmark::internal::Benchmark* b) {
  for (long percent : {110L, 95L, 80L, 60L, 40L, 20L}) b->Arg(percent);
}

BENCHMARK(BM_ConstrainedVsN<Design::norm_optimal>)
    ->Name("BM_ConstrainedNormOptimal")
    ->Apply(sizes)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedVsN<Design::lq>)
    ->Name("BM_ConstrainedLq")
    ->Apply(lq_sizes)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedLqAtTheToolsBudget)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedLqOnePeriod)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedVsActive<Design::norm_optimal, 100000>)
    ->Name("BM_ConstrainedNormOptimalVsBoundPercent")
    ->Apply(fractions)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedVsActive<Design::lq, 100000>)
    ->Name("BM_ConstrainedLqVsBoundPercent")
    ->Apply(fractions)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
