// Dense reference backend: design (O(n^3), one LU of S per design) and one between-trial step
// of Algorithm 1 (O(n^2)) at n = 250, 1000, 4000.
#include "ilc/ilc.hpp"

#include <benchmark/benchmark.h>

namespace {

ilc::LqWeights paper_weights() {
  ilc::LqWeights w;
  w.zeta = 1e3;
  w.H = ilc::butterworth(2, 0.2);
  w.delta_g = 0.5;
  return w;
}

const ilc::TransferFunction kModel({0.0, 0.1}, {1.0, -0.9});

void BM_DenseDesign(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  for (auto _ : state) benchmark::DoNotOptimize(ilc::make_dense_lq(kModel, paper_weights(), n));
  state.SetComplexityN(n);
}
BENCHMARK(BM_DenseDesign)->Arg(250)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_DenseStep(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const ilc::KalmanIlc ilc(ilc::make_dense_lq(kModel, paper_weights(), n), ilc::KalmanOptions{});
  ilc::LearningState s = ilc.initial_state();
  const ilc::Vector y = ilc::Vector::Random(n);
  for (auto _ : state) {
    ilc::LearningState work = s;
    benchmark::DoNotOptimize(ilc.step(work, y));
  }
}
BENCHMARK(BM_DenseStep)->Arg(250)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
