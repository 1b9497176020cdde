#!/usr/bin/env bash
# Times `ilc update` end to end (read the signal file, load the state from the store, one
# learning step per axis, one SQLite transaction, write the output atomically) at n samples per
# axis and several axes, with CSV in and out and with .npy in and out; then `ilc export` of one
# trial as CSV, .npy and .mat, and `ilc prune`. Reports wall and CPU time and the peak RSS of
# each command (/usr/bin/time) and the store bytes each trial adds. Generates its own job and
# data in a scratch directory.
#
#   scripts/bench-update.sh [N=1000000] [AXES=3] [ILC=build/apps/ilc/ilc] [OTHER]
#
# With a second executable OTHER (a previous build), both then learn on one store, CSV and then
# .npy, alternating update by update (ROUNDS updates each): on a machine whose speed drifts from
# minute to minute, the figures that compare two builds.
#
# Each kind of update runs ROUNDS times (ILC_BENCH_ROUNDS, default 3; every round a new trial
# with new data) and the minimum and the median are printed: on a shared machine the minimum
# is the figure to compare. ILC_NO_HUGEPAGES=1 is passed through to ilc; ILC_TIMING=1 adds the
# phases of the last CSV and the last .npy update.
set -euo pipefail
n=${1:-1000000}
axes=${2:-3}
rounds=${ILC_BENCH_ROUNDS:-3}
root="$(cd "$(dirname "$0")/.." && pwd)"
ilc=${3:-}
if [[ -z "$ilc" ]]; then
  for cand in "$root/build/apps/ilc/ilc" "$root/build-app/apps/ilc/ilc"; do
    [[ -x "$cand" ]] && ilc="$cand" && break
  done
fi
[[ -x "$ilc" ]] || { echo "bench-update: no ilc executable found; build the ilc_cli target or pass its path" >&2; exit 1; }
[[ -x /usr/bin/time ]] || { echo "bench-update: needs /usr/bin/time (Debian package time) for CPU time and peak RSS" >&2; exit 1; }
ilc=$(realpath "$ilc")
other=${4:-}
if [[ -n "$other" ]]; then
  [[ -x "$other" ]] || { echo "bench-update: OTHER $other is not an executable" >&2; exit 1; }
  other=$(realpath "$other")
fi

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

# Measured data of one trial: a smooth error plus pseudo-noise, 17 significant digits.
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

# One command under /usr/bin/time: appends "wall user sys rss_kB" to the file $1; its output
# goes to log, a failure stops the script.
timed_with() {
  local exe=$1 into=$2
  shift 2
  /usr/bin/time -o t.txt -f "%e %U %S %M" "$exe" "$@" >>log 2>&1 ||
    { echo "bench-update: $exe $* failed:" >&2; tail -5 log >&2; exit 1; }
  tail -1 t.txt >>"$into"
}
timed() { timed_with "$ilc" "$@"; }
# "min 0.31 s (median 0.35 s) wall, CPU 0.30 user + 0.10 sys, peak RSS 231 MB" of a file of
# timed() lines (the CPU and RSS of the fastest run; the largest RSS of all runs).
summary() {
  sort -n "$1" | awk '{ w[NR] = $1; u[NR] = $2; s[NR] = $3; if ($4 > rss) rss = $4 }
    END { m = (NR % 2) ? w[(NR + 1) / 2] : (w[NR / 2] + w[NR / 2 + 1]) / 2;
          printf "min %.3f s (median %.3f s of %d) wall, CPU %.2f user + %.2f sys, peak RSS %d MB",
                 w[1], m, NR, u[1], s[1], rss / 1024 }'
}
size() { stat -c %s "$1"; }
mb() { awk -v b="$1" 'BEGIN { printf "%.2f MB", b / 1e6 }'; }

for ((k = 0; k <= rounds; k++)); do gen $((k + 1)) "y$k.csv"; done

# CSV in and out. Trial 0 stores its applied input (u0); later trials refer to the last output.
timed t_init.txt init job.yaml --store s.db --out u0.csv
s_init=$(size s.db)
timed t_first.txt update --store s.db --measured y0.csv --out u.csv
s_prev=$(size s.db)
s_first=$((s_prev - s_init))
: >grow.txt
for ((k = 1; k <= rounds; k++)); do
  [[ -n "${ILC_TIMING:-}" && $k == "$rounds" ]] && echo "--- phases of CSV update trial $k" >>log
  timed t_csv.txt update --store s.db --measured "y$k.csv" --out u.csv
  s=$(size s.db)
  echo $((s - s_prev)) >>grow.txt
  s_prev=$s
done
timed t_dup.txt update --store s.db --measured "y$rounds.csv" --out u_dup.csv

# Export of trial 1 in each format (the CSV and the binary exports: same trial, same files).
for ((r = 0; r < rounds; r++)); do
  timed t_export_csv.txt export --store s.db --iteration 1 --out "e_csv$r" --format csv
  timed t_export_npy.txt export --store s.db --iteration 1 --out "e_npy$r" --format npy
  timed t_export_mat.txt export --store s.db --iteration 1 --out "e_mat$r" --format mat
done
export_bytes() { du -cb "$1"/* | tail -1 | cut -f1; }

# .npy in and out: a second store with the same job learns from the same measured data, as
# .npy files (exported from the first store, so each is the bits of its CSV).
for ((k = 0; k <= rounds; k++)); do
  "$ilc" export --store s.db --iteration $k --out "y_npy$k" --format npy >>log 2>&1
done
timed t_init_b.txt init job.yaml --store b.db --out u0.npy
timed t_first_b.txt update --store b.db --measured y_npy0/measured.npy --out u.npy
for ((k = 1; k <= rounds; k++)); do
  [[ -n "${ILC_TIMING:-}" && $k == "$rounds" ]] && echo "--- phases of .npy update trial $k" >>log
  timed t_npy.txt update --store b.db --measured "y_npy$k/measured.npy" --out u.npy
done
# The same input bits give the same output bits in both formats.
"$ilc" export --store b.db --iteration "$rounds" --out cmp_b --format csv >>log 2>&1
"$ilc" export --store s.db --iteration "$rounds" --out cmp_a --format csv >>log 2>&1
cmp -s cmp_a/u_next.csv cmp_b/u_next.csv && same="the same bits" || same="DIFFERENT bits"

# ilc and OTHER on one store, alternating: trial 0 by ilc, then OTHER, ilc, OTHER, ... The
# measured file of trial k is the pattern with @ replaced by k.
alternate() {
  local fmt=$1 store=$2 pattern=$3
  : >"t_ab_ilc_$fmt.txt"
  : >"t_ab_other_$fmt.txt"
  "$ilc" init job.yaml --store "$store" --out "u_ab0.$fmt" >>log 2>&1
  "$ilc" update --store "$store" --measured "${pattern//@/0}" --out "u_ab.$fmt" >>log 2>&1
  for ((k = 1; k <= 2 * rounds; k++)); do
    if ((k % 2)); then
      timed_with "$other" "t_ab_other_$fmt.txt" update --store "$store" --measured "${pattern//@/$k}" --out "u_ab.$fmt"
    else
      timed_with "$ilc" "t_ab_ilc_$fmt.txt" update --store "$store" --measured "${pattern//@/$k}" --out "u_ab.$fmt"
    fi
  done
}
if [[ -n "$other" ]]; then
  for ((k = 0; k <= 2 * rounds; k++)); do gen $((k + 101)) "ab$k.csv"; done
  alternate csv ab_csv.db "ab@.csv"
  for ((k = 0; k <= 2 * rounds; k++)); do
    "$ilc" export --store ab_csv.db --iteration $k --out "ab_npy$k" --format npy >>log 2>&1
  done
  alternate npy ab_npy.db "ab_npy@/measured.npy"
fi

s_before_prune=$(size s.db)
timed t_prune.txt prune --store s.db --keep-signals 1
s_pruned=$(size s.db)

echo "ilc update, n = $n samples x $axes axes ($ilc)"
echo "  machine             $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)${ILC_NO_HUGEPAGES:+, ILC_NO_HUGEPAGES=$ILC_NO_HUGEPAGES}"
echo "  measured CSV        $(mb "$(size y0.csv)"), output CSV $(mb "$(size u.csv)"), output .npy $(mb "$(size u.npy)")"
echo "  store bytes         after init $(mb "$s_init"); trial 0 adds $(mb "$s_first") (applied = u0, stored)"
echo "                      each later trial adds $(sort -n grow.txt | head -1 | xargs -I{} awk -v b={} 'BEGIN { printf "%.4f MB", b / 1e6 }') .. $(sort -n grow.txt | tail -1 | xargs -I{} awk -v b={} 'BEGIN { printf "%.4f MB", b / 1e6 }') (applied = the last output: by reference)"
echo "                      signals of a trial: $(mb $((3 * 8 * n * axes))) = 3 signals x 8 bytes x n x axes (measured, u, z_hat)"
echo "  ilc init            $(summary t_init.txt)"
echo "  update, CSV         $(summary t_csv.txt)   <- between trials, CSV in and out"
echo "  update, .npy        $(summary t_npy.txt)   <- between trials, .npy in and out"
echo "  update trial 0      CSV $(summary t_first.txt)"
echo "  duplicate submit    $(summary t_dup.txt)   (rewrites the last output without recording)"
echo "  export, CSV         $(summary t_export_csv.txt)   ($(mb "$(export_bytes e_csv0)") in $(ls e_csv0 | wc -l) files)"
echo "  export, .npy        $(summary t_export_npy.txt)   ($(mb "$(export_bytes e_npy0)"))"
echo "  export, .mat        $(summary t_export_mat.txt)   ($(mb "$(export_bytes e_mat0)"))"
echo "  prune --keep 1      $(summary t_prune.txt)   (store $(mb "$s_before_prune") -> $(mb "$s_pruned"))"
echo "  u_$((rounds + 1)) from .npy and from CSV: $same"
[[ -n "$other" ]] && {
  echo "  on one store, alternating update by update with $other:"
  echo "    update, CSV   this  $(summary t_ab_ilc_csv.txt)"
  echo "                  other $(summary t_ab_other_csv.txt)"
  echo "    update, .npy  this  $(summary t_ab_ilc_npy.txt)"
  echo "                  other $(summary t_ab_other_npy.txt)"
}
phases() { awk -v m="$1" 'index($0, m) == 1 { on = 1; next } on && /timing/ { print } on && /in place/ { exit }' log | sed 's/^ilc: timing: /    /'; }
[[ -n "${ILC_TIMING:-}" ]] && {
  echo "  phases of the last CSV update (ILC_TIMING):"
  phases "--- phases of CSV"
  echo "  phases of the last .npy update (ILC_TIMING):"
  phases "--- phases of .npy"
}
true
