#!/usr/bin/env bash
# Installs the dependencies, builds everything with warnings as errors, runs the whole test
# suite, then builds and runs it again under AddressSanitizer and UndefinedBehaviorSanitizer,
# then fuzzes the file readers for a bounded time (ILC_FUZZ_SECONDS each, default 60).
# This is the README's test command and what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
jobs=$(nproc)
# Ninja for a new build directory: the objects of a target compile while the libraries it links
# are still being built (Make waits for each dependency target), which keeps both cores busy
# through the library. A directory configured before (by scripts/run.sh, or by hand as in the
# README) keeps its generator: CMake refuses to change it.
configure() {
  local dir=$1
  shift
  local generator=()
  [ -f "$dir/CMakeCache.txt" ] || generator=(-G Ninja)
  cmake -S . -B "$dir" "${generator[@]}" "$@"
}

configure build -DCMAKE_BUILD_TYPE=Release -DILC_WERROR=ON
cmake --build build -j"$jobs"
ctest --test-dir build --output-on-failure -j"$jobs"
# --- Python (issue 12): ctest ran the pytest suite as python_tests; fail if the bindings were
# left out (no interpreter with numpy, no pybind11), so the suite cannot silently not run.
if ! ctest --test-dir build -N -R '^python_tests$' | grep -q 'Total Tests: 1$'; then
  echo "test.sh: python_tests is not registered: the Python bindings were not configured" >&2
  exit 1
fi
# --- end of the Python block

# -g1: line tables only, enough for the sanitizers' file:line stack traces, and a lighter
# compile and link than full debug information.
configure build-sanitize -DCMAKE_BUILD_TYPE=Debug -DILC_WERROR=ON -DILC_SANITIZE=ON \
  -DILC_BUILD_BENCHMARKS=OFF -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1"
cmake --build build-sanitize -j"$jobs"
# -LE install: the find-package test builds its own, unsanitised copy of the library from
# scratch (two minutes); the Release stage above has run it.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-sanitize --output-on-failure -j"$jobs" -LE install

# ---- fuzz: begin (issue 9) -------------------------------------------------------------------
# libFuzzer harnesses (fuzz/) of the CSV and .npy readers, the job parser and the store loader, built with
# Debian's clang in their own directory with ASan and UBSan, each run for ILC_FUZZ_SECONDS
# (default 60) from the seed corpus in fuzz/corpus/, the four at once. A crash fails the script.
# -O1 -g1: the harnesses need the sanitizers and line tables, not -O2's compile time or full
# debug information.
configure build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer" \
  -DILC_BUILD_FUZZ=ON -DILC_BUILD_TESTS=OFF -DILC_BUILD_BENCHMARKS=OFF -DILC_BUILD_EXAMPLES=OFF -DILC_BUILD_ROBOT=OFF
cmake --build build-fuzz -j"$jobs" --target fuzz_csv fuzz_job fuzz_store fuzz_npy
ctest --test-dir build-fuzz -L fuzz --output-on-failure -j4
# ---- fuzz: end -------------------------------------------------------------------------------
