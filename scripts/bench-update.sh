#!/usr/bin/env bash
# Times one `ilc update` end to end (read the CSV, load the state from the store, one learning
# step per axis in parallel, one SQLite transaction, write the CSV atomically) at n samples
# per axis and several axes, then `ilc export` of one trial and `ilc prune`; reports the peak
# RSS of each and the store bytes each trial adds. Generates its own job and data in a scratch
# directory.
#
#   scripts/bench-update.sh [N=1000000] [AXES=3] [ILC=build/apps/ilc/ilc]
set -euo pipefail
n=${1:-1000000}
axes=${2:-3}
root="$(cd "$(dirname "$0")/.." && pwd)"
ilc=${3:-}
if [[ -z "$ilc" ]]; then
  for cand in "$root/build/apps/ilc/ilc" "$root/build-app/apps/ilc/ilc"; do
    [[ -x "$cand" ]] && ilc="$cand" && break
  done
fi
[[ -x "$ilc" ]] || { echo "bench-update: no ilc executable found; build the ilc_cli target or pass its path" >&2; exit 1; }
ilc=$(realpath "$ilc")

dir=$(mktemp -d "${TMPDIR:-/tmp}/ilc-bench-XXXXXX")
[[ -n "${ILC_BENCH_KEEP:-}" ]] && echo "keeping $dir" >&2 || trap 'rm -rf "$dir"' EXIT
cd "$dir"

{
  echo "samples: $n"
  echo "sample_time: 0.001"
  echo "axes:"
  for ((a = 1; a <= axes; a++)); do
    cat <<AXIS
  - name: joint$a
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    p0: 1.0e4
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5
    backend: auto
AXIS
  done
} > job.yaml

# Measured data of two trials: a smooth error plus pseudo-noise, 17 significant digits.
gen() {
  awk -v n="$n" -v axes="$axes" -v seed="$1" 'BEGIN {
    srand(seed);
    h = "joint1"; for (a = 2; a <= axes; a++) h = h ",joint" a; print h;
    for (t = 0; t < n; t++) {
      line = "";
      for (a = 1; a <= axes; a++) {
        v = sin(t * 0.0001 * a) * exp(-t / n) + 0.01 * (rand() - 0.5);
        line = line (a > 1 ? "," : "") sprintf("%.17g", v);
      }
      print line;
    }
  }' > "$2"
}
gen 1 y0.csv
gen 2 y1.csv

# Wall-clock seconds of one command (and its CPU time when /usr/bin/time exists); its output
# goes to log, a failure stops the script.
timed() {
  local start end cpu=""
  start=$(date +%s.%N)
  if [[ -x /usr/bin/time ]]; then
    /usr/bin/time -o cpu.txt -f "%U %S %M" "$ilc" "$@" >>log 2>&1 || { echo "bench-update: ilc $* failed:" >&2; cat log >&2; exit 1; }
    cpu=$(awk '{ printf " (CPU %.2f s user + %.2f s sys, peak RSS %d MB)", $1, $2, $3 / 1024 }' cpu.txt)
  else
    "$ilc" "$@" >>log 2>&1 || { echo "bench-update: ilc $* failed:" >&2; cat log >&2; exit 1; }
  fi
  end=$(date +%s.%N)
  awk -v a="$start" -v b="$end" -v c="$cpu" 'BEGIN { printf "%.3f s%s", b - a, c }'
}
size() { stat -c %s "$1"; }
t_init=$(timed init job.yaml --store s.db --out u0.csv)
s_init=$(size s.db)
t_u0=$(timed update --store s.db --measured y0.csv --out u1.csv)
s_0=$(size s.db)
t_u1=$(timed update --store s.db --measured y1.csv --out u2.csv)
s_1=$(size s.db)
t_dup=$(timed update --store s.db --measured y1.csv --out u2b.csv)
gen 3 y2.csv
t_u2=$(timed update --store s.db --measured y2.csv --out u3.csv)
s_2=$(size s.db)
t_export=$(timed export --store s.db --iteration 1 --out exported)
t_prune=$(timed prune --store s.db --keep-signals 1)
s_pruned=$(size s.db)

mb() { awk -v b="$1" 'BEGIN { printf "%.2f MB", b / 1e6 }'; }
echo "ilc update, n = $n samples x $axes axes ($ilc)"
echo "  measured CSV        $(mb "$(size y0.csv)"), output CSV $(mb "$(size u1.csv)")"
echo "  store bytes         after init $(mb "$s_init"); trial 0 adds $(mb $((s_0 - s_init))) (applied = u0 stored), trial 1 adds $(mb $((s_1 - s_0))), trial 2 adds $(mb $((s_2 - s_1))) (applied = the last output: by reference)"
echo "  signals per trial   $(mb $((3 * 8 * n * axes))) = 3 signals x 8 bytes x n x axes (measured, u, z_hat)"
echo "  machine             $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo "  ilc init            ${t_init}"
echo "  ilc update trial 0  ${t_u0}"
echo "  ilc update trial 1  ${t_u1}   <- one update between trials"
echo "  duplicate submit    ${t_dup}   (rewrites u_2 without recording)"
echo "  ilc update trial 2  ${t_u2}"
echo "  ilc export trial 1  ${t_export}   (4 CSV files)"
echo "  ilc prune --keep 1  ${t_prune}   (store $(mb "$s_2") -> $(mb "$s_pruned"))"
[[ -n "${ILC_TIMING:-}" ]] && { echo "  phases (ILC_TIMING):"; grep 'timing' log | sed 's/^ilc: timing: /    /'; }
true
