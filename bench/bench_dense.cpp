// Dense reference backend: design (O(n^3): S = I + zeta F F^T and its Cholesky factors, once
// per design) and one between-trial step of Algorithm 1 (O(n^2)) at n = 250, 1000, 4000.
#include <benchmark/benchmark.h>

#include "designs.hpp"

namespace {

void BM_DenseDesign(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const bench::Design d = bench::paper();
  for (auto _ : state) benchmark::DoNotOptimize(ilc::make_dense_lq(d.G, d.w, n));
  state.SetComplexityN(n);
}
BENCHMARK(BM_DenseDesign)
    ->Arg(250)
    ->Arg(1000)
    ->Arg(4000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

void BM_DenseStep(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const bench::Design d = bench::paper();
  const ilc::KalmanIlc ilc(ilc::make_dense_lq(d.G, d.w, n), ilc::paper::kalman_options());
  ilc::LearningState s = ilc.initial_state();
  const ilc::Vector y = ilc::Vector::Random(n);
  ilc::StepWorkspace ws;  // lent from step to step, as a controller would: no allocation
  for (auto _ : state)
    benchmark::DoNotOptimize(ilc.step(s, y, nullptr, ws));  // the state keeps learning
}
BENCHMARK(BM_DenseStep)->Arg(250)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
