#!/usr/bin/env bash
# Installs the dependencies, builds the experiment and runs the main job: the paper's robot
# experiment in simulation, with the paper's design and the paper's design procedure, written to
# results/irb1400/ (report.md, CSV, JSON, PNG). Extra arguments go to ilc-experiment (see
# `build/robot/ilc-experiment --help`; `ilc experiment ARGS` runs the same program).
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DILC_BUILD_ROBOT=ON >/dev/null
cmake --build build -j"$(nproc)" --target ilc_experiment
./build/robot/ilc-experiment "$@"
