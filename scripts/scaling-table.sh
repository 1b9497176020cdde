#!/usr/bin/env bash
# Prints a markdown table of design time, per-trial step time and peak memory against n for the
# dense and the structured LQ backends (docs/structured-backend.md). Each (backend, n) runs in a
# fresh process (bench/bench_scaling_probe.cpp), so the peak RSS is that size's alone.
#
#   scripts/scaling-table.sh [build-dir]
#
# Environment:
#   DENSE_MAX   largest n for the dense backend (default 10000: ~4 GB and about two minutes of
#               design; 10^5 would need ~400 GB)
#   MAX_EXP     largest power of ten for the structured backend (default 7)
#   DESIGN      paper (F of order 3, default) or heavy (F of order 8)
#
# Times are CPU time of the measuring thread (the machine may be shared; wall time is printed
# by the probe too). "step, default malloc" is what a process gets out of the box; "step, keep"
# is the same step with glibc told to keep freed memory mapped (M_MMAP_MAX = 0, no trimming),
# which removes the page faults of the step's fresh temporaries.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$here/build-structured}
dense_max=${DENSE_MAX:-10000}
max_exp=${MAX_EXP:-7}
design=${DESIGN:-paper}
probe=$build/bench/bench_scaling_probe

if [[ ! -x $probe ]]; then
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release -DILC_BUILD_APP=OFF -DILC_BUILD_ROBOT=OFF >/dev/null
  cmake --build "$build" --target bench_scaling_probe -j2 >/dev/null
fi

field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<"$2"; }

steps_for() {
  local n=$1
  if [[ $2 == dense ]] && ((n >= 10000)); then echo 1; elif [[ $2 == dense ]]; then echo 3;
  elif ((n >= 10000000)); then echo 3; else echo 9; fi
}

echo "| n | backend | design (ms) | step (ms), default malloc | step (ms), keep | peak RSS (MB) | bytes / sample |"
echo "|---:|---|---:|---:|---:|---:|---:|"
for ((e = 2; e <= max_exp; ++e)); do
  n=$((10 ** e))
  for backend in dense structured; do
    if [[ $backend == dense ]] && ((n > dense_max)); then
      # The measured dense peak is about 4.6 n^2 doubles (G, H, F, S and its factor).
      est=$(awk -v n="$n" 'BEGIN { printf "%.3g", 4.6 * n * n * 8 / 1e9 }')
      if awk -v e="$est" 'BEGIN { exit !(e <= 8) }'; then
        echo "| $n | dense | not run (DENSE_MAX=$dense_max; needs ~${est} GB) | | | | |"
      else
        echo "| $n | dense | does not fit in 8 GB (needs ~${est} GB) | | | | |"
      fi
      continue
    fi
    steps=$(steps_for "$n" "$backend")
    a=$("$probe" "$backend" "$n" "$steps" "$design")
    if [[ $backend == dense ]]; then
      keep="—"  # O(n^2) per step: the allocator does not matter, and the design is slow to repeat
    else
      keep=$(field step_ms_cpu "$("$probe" "$backend" "$n" "$steps" "$design" keep)")
    fi
    peak=$(field peak_rss "$a")
    bps=$(field bytes_per_sample "$a")
    if ((n < 10000)); then bps="(${bps}; RSS baseline dominates)"; fi
    printf "| %s | %s | %s | %s | %s | %.1f | %s |\n" "$n" "$backend" \
      "$(field design_ms_cpu "$a")" "$(field step_ms_cpu "$a")" "$keep" \
      "$(awk -v p="$peak" 'BEGIN { print p / 1e6 }')" "$bps"
  done
done
