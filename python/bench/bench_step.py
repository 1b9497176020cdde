"""One between-trial step of Algorithm 1 from Python against the same step in C++.

The design is bench/designs.hpp's `paper` (model (19), zeta = 1e3, H 2nd-order Butterworth at
0.2, delta_g = 0.5, default KalmanOptions) on the structured backend, stepped on a fixed random
signal while the state keeps learning, as BM_StructuredStep<paper> does. With --cpp, the C++
benchmark runs in alternation with the Python timing (several rounds, since the machine is
shared) and the ratio of the medians is printed, for wall-clock and for CPU time (the
thread's own, less disturbed by other processes on a shared machine).

Run: PYTHONPATH=build/python python3 python/bench/bench_step.py [--n 1000000]
       [--cpp build/bench/bench_structured] [--rounds 5] [--steps 20] [--min-time 2]
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np

import ilc


def python_step_ms(n, steps):
    G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
    w = ilc.LqWeights(zeta=1e3, H=ilc.butterworth(2, 0.2), delta_g=0.5)
    alg = ilc.KalmanIlc(ilc.make_lq(G, w, n, backend="structured"), ilc.KalmanOptions())
    s = alg.initial_state()
    y = np.random.default_rng(1).uniform(-1.0, 1.0, n)
    for _ in range(3):  # warm up: the state's buffers reach their size
        alg.step(s, y)
    wall, cpu = [], []
    for _ in range(steps):
        t0, c0 = time.perf_counter(), time.thread_time()
        alg.step(s, y)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(wall), 1e3 * statistics.median(cpu)


def cpp_step_ms(exe, n, min_time):
    # --benchmark_min_time long enough for steady state: with the default 0.5 s at n = 1e6 each
    # repetition is ~20 steps right after the design, and measures ~20 % slower per step.
    out = subprocess.run([exe, f"--benchmark_filter=BM_StructuredStep<paper>/{n}$", "--benchmark_format=json",
                          f"--benchmark_min_time={min_time}",
                          "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true"],
                         capture_output=True, text=True, check=True).stdout
    runs = json.loads(out)["benchmarks"]
    median = next(b for b in runs if b.get("aggregate_name") == "median")
    scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[median["time_unit"]]
    return median["real_time"] * scale, median["cpu_time"] * scale


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cpp", help="build/bench/bench_structured, to compare")
    ap.add_argument("--min-time", type=float, default=2.0, help="the C++ benchmark's --benchmark_min_time (s)")
    a = ap.parse_args()
    py, cpp = [], []
    for r in range(a.rounds):
        py.append(python_step_ms(a.n, a.steps))
        line = f"round {r}: Python step {py[-1][0]:.2f} ms wall, {py[-1][1]:.2f} ms CPU"
        if a.cpp:
            cpp.append(cpp_step_ms(a.cpp, a.n, a.min_time))
            line += f"; C++ step {cpp[-1][0]:.2f} ms wall, {cpp[-1][1]:.2f} ms CPU"
        print(line, flush=True)
    for i, what in enumerate(("wall", "CPU")):
        p = statistics.median(x[i] for x in py)
        text = f"n = {a.n}: {what} time per step, median of {a.rounds} rounds: Python {p:.2f} ms"
        if a.cpp:
            c = statistics.median(x[i] for x in cpp)
            text += f", C++ {c:.2f} ms, Python / C++ = {p / c:.3f}"
        print(text)


if __name__ == "__main__":
    main()
