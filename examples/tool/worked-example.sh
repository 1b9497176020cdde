#!/usr/bin/env bash
# The README's worked example, as a test: ten trials of the simulated machine (example 2)
# with one `ilc update` between each, then checks that both axes learned down to the noise.
# Usage: worked-example.sh ILC MACHINE
set -euo pipefail
ilc=$1 machine=$2
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$ilc" init "$here/job.yaml" --store arm.db --out u.csv >/dev/null
for k in 0 1 2 3 4 5 6 7 8 9; do
  "$machine" u.csv y.csv --seed "$k"
  "$ilc" update --store arm.db --measured y.csv --out u.csv >/dev/null
done
"$ilc" history --store arm.db --json > history.json
# |z|_2 of trial 0 is ~1.06; the noise alone is sqrt(500 * 5e-5) = 0.158.
# Only the standard library is needed: any python3 will do (PYTHON overrides).
"${PYTHON:-python3}" - history.json <<'PY'
import json, sys
rows = json.load(open(sys.argv[1]))
assert len(rows) == 20, len(rows)
for axis in ("joint1", "joint2"):
    first = next(r for r in rows if r["axis"] == axis and r["iteration"] == 0)
    last = next(r for r in rows if r["axis"] == axis and r["iteration"] == 9)
    assert first["norm_2"] > 1.0, first
    assert last["norm_2"] < 0.2, last
kappa = [r["kappa"] for r in rows if r["axis"] == "joint1"]
assert kappa[0] > 0.999 and all(a > b for a, b in zip(kappa, kappa[1:])), kappa
print("worked example: |z|_2", [round(r["norm_2"], 3) for r in rows if r["axis"] == "joint1"])
PY
