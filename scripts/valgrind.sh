#!/usr/bin/env bash
# Memcheck through the C ABI of the packaged FMU's shared library: the robustness test
# binaries (which load binaries/linux64/PistonLubrication.so with libloading) run under
# valgrind with small sizes. Fails unless every run reports 0 errors and 0 bytes
# definitely lost. See docs/robustness.md for the sizes and the time it takes.
#
#   bash scripts/valgrind.sh                    # all five runs, about 5 minutes
#   VALGRIND_QUICK=1 bash scripts/valgrind.sh   # fuzz, blobs and memory, about 1.5 minutes (CI)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "valgrind is not installed" >&2; exit 2; }
cargo run --release -q -p fmu-build
out=target/valgrind
mkdir -p "$out"

binary() {
  local b
  b=$(cargo test --release --no-run --test "$1" 2>&1 |
    grep -o "target/release/deps/$1-[0-9a-f]*" | head -n 1) || true
  if [ -z "$b" ]; then
    echo "could not build the test binary $1:" >&2
    cargo test --release --no-run --test "$1" >&2 || true
    exit 1
  fi
  echo "$b"
}

status=0
run() { # name test-binary env... -- test args...
  local name=$1 bin; bin=$(binary "$2"); shift 2
  local envs=()
  while [ "$1" != "--" ]; do envs+=("$1"); shift; done; shift
  local log="$out/$name.log"
  local t0=$SECONDS
  env "${envs[@]}" valgrind --tool=memcheck --leak-check=full \
    --show-leak-kinds=definite --errors-for-leak-kinds=definite \
    --error-exitcode=99 --log-file="$log" \
    "$bin" --test-threads=1 "$@" >"$out/$name.out" 2>&1 || true
  local errors lost
  errors=$(grep -o "ERROR SUMMARY: [0-9,]* errors" "$log" | tail -n 1 | grep -o "[0-9,]*" | head -n 1 | tr -d ,)
  lost=$(grep -o "definitely lost: [0-9,]* bytes" "$log" | tail -n 1 | grep -o "[0-9,]*" | head -n 1 | tr -d ,)
  lost=${lost:-0}
  local passed; passed=$(grep -c "^test .* \.\.\. ok$" "$out/$name.out" || true)
  printf '%-12s %3d tests ok  %6s errors  %8s bytes definitely lost  %4d s\n' \
    "$name" "$passed" "${errors:-?}" "$lost" $((SECONDS - t0))
  if [ "${errors:-1}" != 0 ] || [ "$lost" != 0 ] || grep -q "FAILED\|panicked" "$out/$name.out"; then
    echo "  see $log and $out/$name.out" >&2
    status=1
  fi
}

# the shared library, extracted once (inflating it under memcheck is slow)
so="$out/PistonLubrication.so"
python3 - "$so" <<'PY'
import sys, zipfile
with zipfile.ZipFile("target/fmu/PistonLubrication.fmu") as z:
    open(sys.argv[1], "wb").write(z.read("binaries/linux64/PistonLubrication.so"))
PY
V="PISTON_UNDER_VALGRIND=1 ROBUSTNESS_QUICK=1 PISTON_FMU_SO=$PWD/$so"
# 40 sequences: fewer do not reach every exported function, which the test asserts (30
# stopped reaching a successful SetInteger when a fifth of the instances became
# mass-conserving ones).
run fuzz robustness_fuzz $V FUZZ_SEQUENCES=40 -- random_call_sequences
run blobs robustness_values $V -- truncated_bit_flipped
run memory robustness_memory $V ROBUSTNESS_DOSTEPS=200 --
if [ -z "${VALGRIND_QUICK:-}" ]; then
  run values robustness_values $V -- --skip truncated_bit_flipped --skip times --skip asperity
  run process robustness_process $V ROBUSTNESS_THREAD_STEPS=10 ROBUSTNESS_LOAD_STEPS=1 ROBUSTNESS_LOADS=20 --
fi
exit $status
