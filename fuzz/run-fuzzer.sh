#!/bin/sh
# run-fuzzer.sh HARNESS SECONDS WORK_DIR SEED_DIR
# Runs one libFuzzer harness for $ILC_FUZZ_SECONDS (if set) or SECONDS, starting from the seed
# corpus in SEED_DIR (read only). Inputs that reach new code go to WORK_DIR/corpus, a crashing
# input to WORK_DIR/artifacts/. Exits non-zero on a crash, a sanitizer report, a leak or an
# uncaught exception; prints libFuzzer's final statistics (stat::number_of_executed_units).
set -eu
harness=$1
seconds=${ILC_FUZZ_SECONDS:-$2}
work=$3
seeds=$4
mkdir -p "$work/corpus" "$work/artifacts"
# A smaller quarantine than the default 256 MB: the store harness allocates a lot per input and
# runs 1.6 times faster with it.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:quarantine_size_mb=32}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
exec "$harness" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$work/artifacts/" "$work/corpus" "$seeds"
