// One measurement for scripts/scaling-table.sh, run in a fresh process per (backend, n) so that
// the peak resident set size belongs to that size alone:
//
//   bench_scaling_probe <dense|structured> <n> [steps] [paper|heavy] [keep]
//
// Prints one line of key=value pairs: the design time, the per-trial step time of Algorithm 1
// (KalmanIlc, adaptive rule; median over `steps` steps, CPU time of this thread and wall time),
// the peak RSS (getrusage ru_maxrss) and the RSS before anything of size n was allocated.
// Not a Google Benchmark: one process per size is the point.
//
// `keep` tunes glibc's allocator for this process so that freed blocks stay mapped
// (M_MMAP_MAX = 0: all blocks from the heap; M_TRIM_THRESHOLD = -1: the heap is never trimmed), so
// that temporaries are reused instead of being page-faulted in again every trial. Before the step
// became allocation-free (commit 30d0b54) this made the difference between 68 ms and 20 ms at
// n = 1e6 on the VM of docs/structured-backend.md; now the two modes agree.
#include <malloc.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "designs.hpp"
#include "ilc/ilc.hpp"

namespace {

long peak_rss_bytes() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_maxrss * 1024L;  // kilobytes on Linux
}

long current_rss_bytes() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * 4096L;
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

using bench::Design;

Design make_design(const std::string& name) {
  return name == "heavy" ? bench::heavy() : bench::paper();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s <dense|structured> <n> [steps] [paper|heavy]\n", argv[0]);
    return 2;
  }
  const std::string backend = argv[1];
  const Eigen::Index n = std::atol(argv[2]);
  const int steps = argc > 3 ? std::atoi(argv[3]) : 5;
  const Design d = make_design(argc > 4 ? argv[4] : "paper");
  const bool keep = argc > 5 && std::string(argv[5]) == "keep";
  if (keep) {
    mallopt(M_MMAP_MAX, 0);  // every block from the heap, none mapped separately
    mallopt(M_TRIM_THRESHOLD, -1);
  }
  const long baseline = current_rss_bytes();

  const double c0 = thread_cpu_seconds(), w0 = wall_seconds();
  const ilc::LqOperatorPtr lq =
      backend == "dense" ? ilc::make_dense_lq(d.G, d.w, n) : ilc::make_structured_lq(d.G, d.w, n);
  const double design_cpu = thread_cpu_seconds() - c0, design_wall = wall_seconds() - w0;

  const ilc::KalmanIlc ilc(lq, ilc::paper::kalman_options());
  ilc::LearningState state = ilc.initial_state();
  ilc::StepWorkspace workspace;  // lent from step to step: the step allocates nothing
  ilc::Vector y(n);
  for (Eigen::Index t = 0; t < n; ++t) y[t] = std::sin(0.001 * static_cast<double>(t)) + 0.1;
  std::vector<double> cpu, wall;
  for (int k = 0; k < steps; ++k) {
    const double c1 = thread_cpu_seconds(), w1 = wall_seconds();
    const ilc::TrialReport r = ilc.step(state, y, nullptr, workspace);
    cpu.push_back(thread_cpu_seconds() - c1);
    wall.push_back(wall_seconds() - w1);
    if (!std::isfinite(*r.kappa)) return 1;
  }
  const long peak = peak_rss_bytes();
  std::printf(
      "backend=%s n=%ld malloc=%s design_ms_cpu=%.4g design_ms_wall=%.4g step_ms_cpu=%.4g "
      "step_ms_wall=%.4g "
      "peak_rss=%ld baseline_rss=%ld bytes_per_sample=%.1f\n",
      backend.c_str(), static_cast<long>(n), keep ? "keep" : "default", 1e3 * design_cpu,
      1e3 * design_wall, 1e3 * median(cpu), 1e3 * median(wall), peak, baseline,
      static_cast<double>(peak - baseline) / static_cast<double>(n));
  return 0;
}
