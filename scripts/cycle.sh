#!/usr/bin/env bash
# The README's main command: build the FMU, then run the reference engine through it
# (fmi crate importer) cycle after cycle until the secondary motion is periodic; write
# that last 720° cycle to results/cycle.csv with plots and summary.json, print a table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== build the FMU"
cargo run --release -q -p fmu-build
echo "== the reference engine through the FMU until periodic"
cargo run --release -q --example fmu_cycle -- --fmu target/fmu/PistonLubrication.fmu --out results "$@"
