// Structured (O(n)) backend: the design (Riccati recursion until stationary) and one
// between-trial step of Algorithm 1 (KalmanIlc, adaptive rule) at n = 1e3 ... 1e6, plus 1e7
// under the name prefix Huge/ (about 0.6 GB; leave it out with --benchmark_filter=-Huge).
// Two designs: the paper's (G order 1, H 2nd-order Butterworth: F of order 3) and a heavy one
// (G order 4 lightly damped, H 4th-order Butterworth: F of order 8). The dense backend is in
// bench_dense.cpp.
#include "ilc/ilc.hpp"

#include <benchmark/benchmark.h>

#include <cmath>

namespace {

struct Design {
  ilc::TransferFunction G;
  ilc::LqWeights w;
};

Design paper() {
  Design d{ilc::TransferFunction({0.0, 0.1}, {1.0, -0.9}), {}};
  d.w.zeta = 1e3;
  d.w.H = ilc::butterworth(2, 0.2);
  d.w.delta_g = 0.5;
  return d;
}

Design heavy() {
  // Two lightly damped pole pairs (|p| = 0.99 and 0.95), b0 = 0.
  const double r1 = 0.99, r2 = 0.95;
  const std::vector<double> p1{1.0, -2.0 * r1 * std::cos(0.2), r1 * r1};
  const std::vector<double> p2{1.0, -2.0 * r2 * std::cos(0.7), r2 * r2};
  std::vector<double> den(5, 0.0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) den[i + j] += p1[i] * p2[j];
  Design d{ilc::TransferFunction({0.0, 0.02, 0.01, -0.005, 0.002}, den), {}};
  d.w.zeta = 1e5;
  d.w.H = ilc::butterworth(4, 0.1);
  d.w.delta_g = 0.3;
  return d;
}

template <Design (*Make)()>
void BM_StructuredDesign(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Design d = Make();
  for (auto _ : state) benchmark::DoNotOptimize(ilc::make_structured_lq(d.G, d.w, n));
  state.SetComplexityN(n);
}

template <Design (*Make)()>
void BM_StructuredStep(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Design d = Make();
  const ilc::KalmanIlc ilc(ilc::make_structured_lq(d.G, d.w, n), ilc::KalmanOptions{});
  ilc::LearningState s = ilc.initial_state();
  const ilc::Vector y = ilc::Vector::Random(n);
  for (auto _ : state) benchmark::DoNotOptimize(ilc.step(s, y));  // the state keeps learning
  state.SetComplexityN(n);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (long n : {1000L, 10000L, 100000L, 1000000L}) b->Arg(n);
}

BENCHMARK(BM_StructuredDesign<paper>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredDesign<heavy>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredStep<paper>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredStep<heavy>)->Apply(sizes)->Unit(benchmark::kMillisecond);
// n = 1e7 (about 0.6 GB for the step): only these with --benchmark_filter=Huge, none with -Huge.
BENCHMARK(BM_StructuredDesign<paper>)
    ->Name("Huge/BM_StructuredDesign<paper>")
    ->Arg(10000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_StructuredStep<paper>)
    ->Name("Huge/BM_StructuredStep<paper>")
    ->Arg(10000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
