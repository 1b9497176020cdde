#!/usr/bin/env bash
# Installs the dependencies, builds the tool and runs the main job: the paper's robot
# experiment in simulation, written to results/irb1400/ (report.md, CSV, JSON, PNG).
# Extra arguments go to `ilc experiment` (see `ilc experiment --help`).
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target ilc_cli
./build/apps/ilc/ilc experiment "$@"
