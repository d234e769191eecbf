#!/usr/bin/env bash
# The whole test suite, as CI runs it: setup, formatting, lints, the FMU build,
# Rust tests (unit, integration through the packaged FMU) and Python tests with fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export CARGO_TERM_COLOR=never
echo "== set-up detection against fixture folders"
bash tests/setup/detect_test.sh
echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy"
cargo clippy --release --workspace --all-targets -- -D warnings
echo "== build the FMU and its FMI Cross-Check tree"
cargo run --release -q -p fmu-build -- --cross-check
echo "== cargo test"
cargo test --release --workspace
echo "== valgrind memcheck through the C ABI (quick set)"
VALGRIND_QUICK=1 bash scripts/valgrind.sh
echo "== the README's main command: the reference engine through the FMU until periodic"
cargo run --release -q --example fmu_cycle -- --fmu target/fmu/PistonLubrication.fmu --out target/results-ci --quiet
echo "== pytest (fmpy)"
PISTON_CYCLE_CSV=target/results-ci/cycle.csv target/venv/bin/python -m pytest -q tests/python
