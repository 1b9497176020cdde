// The signal files' number formatter (numbers.cpp: write_number, Dragonbox digits in
// std::to_chars's layout) against std::to_chars itself, on the values an export writes: 17-digit
// signals in [-1, 1] and the time column t * 0.001. Items per second = numbers per second.
#include <benchmark/benchmark.h>

#include <charconv>
#include <random>
#include <vector>

#include "numbers.hpp"

namespace {

std::vector<double> values(bool time_column) {
  std::vector<double> v(1 << 16);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = time_column ? static_cast<double>(i) * 0.001 : unit(rng);
  return v;
}

template <bool kToChars>
void BM_Format(benchmark::State& state) {
  const std::vector<double> v = values(state.range(0) != 0);
  std::vector<char> out(v.size() * 32);
  for (auto _ : state) {
    char* p = out.data();
    for (double x : v) {
      if constexpr (kToChars)
        p = std::to_chars(p, p + 32, x).ptr;
      else
        p = ilc::app::write_number(p, x);
    }
    benchmark::DoNotOptimize(p);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * v.size()));
}

}  // namespace

// Arg 0: signals in [-1, 1]; arg 1: the time column.
BENCHMARK(BM_Format<true>)->Name("BM_ToChars")->Arg(0)->Arg(1);
BENCHMARK(BM_Format<false>)->Name("BM_WriteNumber")->Arg(0)->Arg(1);
BENCHMARK_MAIN();
