// The structured MIMO backend (issue 15): one KalmanIlc step (adaptive rule, scalar kappa) on a
// 3-axis coupled group at n = 1e3 ... 1e6 samples per axis, against three SISO steps
// (make_structured_lq per axis) of the same orders, plus the design and the step's operations
// one by one at n = 1e6. Goal of the issue: at n = 1e6, the group step within 3x of the three
// SISO steps.
//
// The group: each row i over one denominator A_i of order 3 (a lightly damped pair and a real
// pole, as a MIMO ARX model), diagonal numerators 0.1 q^-1 (1 + 0.5 q^-1), coupling
// 0.02 q^-1 / A_i; W_z = 1e3 I, H the paper's Butterworth (order 2, cutoff 0.2) on every input,
// delta_g = 0.5. F is realised with 5 states per row (15 in all). The SISO axes: G_ii with the
// same weights (F of order 5 each).
#include <benchmark/benchmark.h>

#include <cmath>

#include "ilc/ilc.hpp"
#include "ilc/mimo_lq.hpp"

namespace {

constexpr int kAxes = 3;

std::vector<double> row_denominator(int i) {
  const double r = 0.95 + 0.01 * i, th = 0.3 + 0.2 * i, p = 0.8 - 0.1 * i;
  const std::vector<double> pair{1.0, -2.0 * r * std::cos(th), r * r};
  return {pair[0], pair[1] - p, pair[2] - p * pair[1], -p * pair[2]};
}

ilc::TransferMatrix coupled() {
  std::vector<std::vector<ilc::TransferFunction>> rows;
  for (int i = 0; i < kAxes; ++i) {
    std::vector<ilc::TransferFunction> row;
    for (int j = 0; j < kAxes; ++j) {
      if (i == j) {
        row.emplace_back(std::vector<double>{0.0, 0.1, 0.05}, row_denominator(i));
      } else {
        row.emplace_back(std::vector<double>{0.0, 0.02}, row_denominator(i));
      }
    }
    rows.push_back(std::move(row));
  }
  return ilc::TransferMatrix(std::move(rows));
}

ilc::MimoLqWeights mimo_weights() {
  ilc::MimoLqWeights w;
  w.zeta = ilc::paper::zeta;
  w.H = {ilc::paper::weight_filter()};
  w.delta_g = ilc::paper::delta_g;
  return w;
}

ilc::LqWeights siso_weights() {
  ilc::LqWeights w;
  w.zeta = ilc::paper::zeta;
  w.H = ilc::paper::weight_filter();
  w.delta_g = ilc::paper::delta_g;
  return w;
}

void BM_MimoDesign(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const ilc::TransferMatrix G = coupled();
  for (auto _ : state) benchmark::DoNotOptimize(ilc::make_structured_mimo_lq(G, mimo_weights(), n));
}

void BM_MimoStep(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const ilc::KalmanIlc ilc(ilc::make_structured_mimo_lq(coupled(), mimo_weights(), n),
                           ilc::paper::kalman_options());
  ilc::LearningState s = ilc.initial_state();
  const ilc::Vector y = ilc::Vector::Random(kAxes * n);
  ilc::StepWorkspace ws;
  for (auto _ : state) benchmark::DoNotOptimize(ilc.step(s, y, nullptr, ws));
  state.counters["samples"] = static_cast<double>(kAxes * n);
}

void BM_SisoSteps(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const ilc::TransferMatrix G = coupled();
  std::vector<ilc::KalmanIlc> axes;
  std::vector<ilc::LearningState> states;
  std::vector<ilc::StepWorkspace> ws(kAxes);
  for (int i = 0; i < kAxes; ++i) {
    axes.emplace_back(ilc::make_structured_lq(G(i, i), siso_weights(), n),
                      ilc::paper::kalman_options());
    states.push_back(axes.back().initial_state());
  }
  const ilc::Vector y = ilc::Vector::Random(n);
  for (auto _ : state)
    for (int i = 0; i < kAxes; ++i)
      benchmark::DoNotOptimize(axes[static_cast<std::size_t>(i)].step(
          states[static_cast<std::size_t>(i)], y, nullptr, ws[static_cast<std::size_t>(i)]));
}

enum class Op { solve_S, control, model_error_energies, apply_G };

template <Op op>
void BM_MimoOp(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const ilc::MimoLqOperatorPtr lq = ilc::make_structured_mimo_lq(coupled(), mimo_weights(), n);
  const ilc::Vector x = ilc::Vector::Random(kAxes * n);
  ilc::Vector out(kAxes * n), e(kAxes);
  for (auto _ : state) {
    switch (op) {
      case Op::solve_S:
        lq->solve_S(x, out);
        break;
      case Op::control:
        lq->control(x, out);
        break;
      case Op::model_error_energies:
        lq->model_error_energies(x, e);
        break;
      case Op::apply_G:
        lq->apply_G(x, out);
        break;
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::DoNotOptimize(e.data());
  }
}

void sizes(benchmark::internal::Benchmark* b) {
  for (long n : {1000L, 10000L, 100000L, 1000000L}) b->Arg(n);
}

BENCHMARK(BM_MimoDesign)->Arg(1000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MimoStep)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SisoSteps)->Apply(sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MimoOp<Op::solve_S>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MimoOp<Op::control>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MimoOp<Op::model_error_energies>)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MimoOp<Op::apply_G>)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
