#!/usr/bin/env bash
# The scripted compliance run a user can repeat: builds the FMU and its FMI Cross-Check
# tree, then runs every checker that is available and prints one table:
#   fmpy validate           fmpy.validation.validate_fmu (model description, binaries)
#   fmpy cross-check        the Cross-Check rules for the tree, then fmpy's importer
#                           simulates it and compares with the library's reference
#   fmusim (fmi-sim)        rust-fmi's simulator, `cargo install fmi-sim`, when on PATH
#   FMU Compliance Checker  fmuCheck.<platform> from the Modelica Association, when on PATH
# A checker that is not installed is "skipped" (docs/fmi.md says how to install each).
# Exit status 1 when any checker failed.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh >/dev/null || exit 1
py=target/venv/bin/python
out=target/compliance
rm -rf "$out"; mkdir -p "$out"
cargo run --release -q -p fmu-build -- --cross-check >"$out/build.log" 2>&1 || { cat "$out/build.log"; exit 1; }
fmu=target/fmu/PistonLubrication.fmu
dir=$(ls -d target/cross-check/fmus/2.0/cs/*/PistonLubrication/*/PistonLubrication | head -n 1)
ref="$dir/PistonLubrication_ref.csv"
inp="$dir/PistonLubrication_in.csv"
stop=$(awk -F', *' '$1=="StopTime"{print $2}' "$dir/PistonLubrication_ref.opt")
step=$(awk -F', *' '$1=="StepSize"{print $2}' "$dir/PistonLubrication_ref.opt")

declare -a rows
record() { rows+=("$(printf '%-24s %-8s %s' "$1" "$2" "$3")"); }

if "$py" -c "import sys; from fmpy.validation import validate_fmu; p = validate_fmu('$fmu'); print('\n'.join(p)); sys.exit(1 if p else 0)" >"$out/validate.log" 2>&1; then
  record "fmpy validate" pass "no problems"
else
  record "fmpy validate" fail "see $out/validate.log"
fi

if "$py" - "$dir" >"$out/rules.log" 2>&1 <<'PY'
import sys
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
problems = validate_test_fmu(sys.argv[1])
print("\n".join(problems))
sys.exit(1 if problems else 0)
PY
then
  if "$py" scripts/cross_check.py --fmus_dir target/cross-check/fmus --result_dir "$out/cross-check" >"$out/cross-check.log" 2>&1; then
    record "fmpy cross-check" pass "rules kept; simulated: passed"
  else
    record "fmpy cross-check" fail "see $out/cross-check.log"
  fi
else
  record "fmpy cross-check" fail "Cross-Check rules: see $out/rules.log"
fi

# simulate NAME LOG RESULT -- COMMAND...: run an importer, then compare its result with
# the reference as fmpy's cross-check does.
simulate() {
  local name=$1 log=$2 result=$3; shift 4
  if "$@" >"$log" 2>&1 && "$py" scripts/compare_result.py "$result" "$ref" >>"$log" 2>&1; then
    record "$name" pass "matches the reference"
  else
    record "$name" fail "see $log"
  fi
}

if command -v fmi-sim >/dev/null 2>&1; then
  simulate "fmusim (fmi-sim)" "$out/fmi-sim.log" "$out/fmi-sim.csv" -- \
    fmi-sim --model "$fmu" co-simulation -i "$inp" -o "$out/fmi-sim.csv" --ss "$step" -n 0 -f "$stop"
else
  record "fmusim (fmi-sim)" skipped "not on PATH (cargo install fmi-sim)"
fi

checker=""
for c in fmuCheck.linux64 fmuCheck.darwin64 fmuCheck.win64; do
  command -v "$c" >/dev/null 2>&1 && { checker=$c; break; }
done
if [ -n "$checker" ]; then
  simulate "FMU Compliance Checker" "$out/fmuCheck.log" "$out/fmuCheck.csv" -- \
    "$checker" -h "$step" -s "$stop" -i "$inp" -o "$out/fmuCheck.csv" "$fmu"
else
  record "FMU Compliance Checker" skipped "fmuCheck.<platform> not on PATH"
fi

printf '%-24s %-8s %s\n' "checker" "result" "detail"
printf '%s\n' "${rows[@]}"
printf '%s\n' "${rows[@]}" | awk '$0 ~ / fail /{bad=1} END{exit bad}'
