// Structured (O(n)) backend: the design (Riccati recursion until stationary) and one
// between-trial step of Algorithm 1 (KalmanIlc, adaptive rule) at n = 1e3 ... 1e6, plus 1e7
// under the name prefix Huge/ (about 0.6 GB; leave it out with --benchmark_filter=-Huge).
// Two designs: the paper's (G order 1, H 2nd-order Butterworth: F of order 3) and a heavy one
// (G order 4 lightly damped, H 4th-order Butterworth: F of order 8). The dense backend is in
// bench_dense.cpp.
#include <benchmark/benchmark.h>

#include <cmath>

#include "designs.hpp"

namespace {

using bench::Design;
using bench::heavy;
using bench::paper;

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
  const ilc::KalmanIlc ilc(ilc::make_structured_lq(d.G, d.w, n), ilc::paper::kalman_options());
  ilc::LearningState s = ilc.initial_state();
  const ilc::Vector y = ilc::Vector::Random(n);
  ilc::StepWorkspace ws;  // lent from step to step, as a controller would: no allocation
  for (auto _ : state)
    benchmark::DoNotOptimize(ilc.step(s, y, nullptr, ws));  // the state keeps learning
  state.SetComplexityN(n);
}

// The step's operations one by one. The step itself (without an applied input) does not call
// them: it runs three fused block passes with the same arithmetic (src/structured_update.hpp),
// plus the finiteness checks and the norms of z.
enum class Op { solve_S, control, model_error_energy, apply_G };

template <Design (*Make)(), Op op>
void BM_StructuredOp(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Design d = Make();
  const ilc::LqOperatorPtr lq = ilc::make_structured_lq(d.G, d.w, n);
  const ilc::Vector x = ilc::Vector::Random(n);
  ilc::Vector out(n);
  for (auto _ : state) {
    switch (op) {
      case Op::solve_S:
        lq->solve_S(x, out);
        break;
      case Op::control:
        lq->control(x, out);
        break;
      case Op::model_error_energy:
        benchmark::DoNotOptimize(lq->model_error_energy(x));
        break;
      case Op::apply_G:
        lq->apply_G(x, out);
        break;
    }
    benchmark::DoNotOptimize(out.data());
  }
}

void sizes(benchmark::internal::Benchmark* b) {
  for (long n : {1000L, 10000L, 100000L, 1000000L}) b->Arg(n);
}

BENCHMARK(BM_StructuredDesign<paper>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredDesign<heavy>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredStep<paper>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredStep<heavy>)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<paper, Op::solve_S>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<paper, Op::control>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<paper, Op::model_error_energy>)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<paper, Op::apply_G>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<heavy, Op::solve_S>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StructuredOp<heavy, Op::control>)->Arg(1000000)->Unit(benchmark::kMillisecond);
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
