"""The FMI Cross-Check tree written by `cargo run --release -p fmu-build -- --cross-check`
(issue 15): it follows the Cross-Check repository's rules, fmpy's cross-check marks it
`passed`, a deliberately wrong reference is marked `failed`, and fmpy's simulation
reproduces the library's reference bit for bit."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

ROOT = Path(__file__).resolve().parents[2]
TREE = ROOT / "target" / "cross-check"
MODEL = "PistonLubrication"


def model_dir(root):
    dirs = list((root / "fmus" / "2.0" / "cs").glob(f"*/{MODEL}/*/{MODEL}"))
    assert len(dirs) == 1, dirs
    return dirs[0]


@pytest.fixture(scope="module")
def tree():
    if not TREE.is_dir():
        pytest.fail(f"{TREE} is missing: cargo run --release -p fmu-build -- --cross-check")
    return TREE


def run_cross_check(fmus_root, tmp_path):
    """fmpy's cross-check with --simulate (scripts/cross_check.py: the same run without the
    result picture); returns the verdict files it wrote."""
    results = tmp_path / "results"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "cross_check.py"), "--fmus_dir",
         str(fmus_root / "fmus"), "--result_dir", str(results)],
        cwd=tmp_path, capture_output=True, text=True)
    print(proc.stdout[-2000:], proc.stderr[-2000:])
    verdicts = sorted(p.name for p in results.rglob("*") if p.name in ("passed", "failed", "rejected"))
    assert proc.returncode == (0 if verdicts == ["passed"] else 1), proc.stderr
    return verdicts


def test_tree_follows_the_cross_check_rules(tree):
    d = model_dir(tree)
    assert d.relative_to(tree).parts[:5] == ("fmus", "2.0", "cs", "linux64", MODEL)
    names = sorted(p.name for p in d.iterdir())
    assert names == sorted([f"{MODEL}.fmu", f"{MODEL}_ref.opt", f"{MODEL}_in.csv",
                            f"{MODEL}_ref.csv", "ReadMe.txt"])
    # the repository's own validation: sizes, strict model description, _ref.opt, CSV names
    assert validate_test_fmu(str(d)) == []
    assert (d / f"{MODEL}.fmu").stat().st_size <= 10e6
    md = read_model_description(str(d / f"{MODEL}.fmu"), validate=True, validate_variable_names=True)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    opts = read_ref_opt_file(str(d / f"{MODEL}_ref.opt"))
    assert opts["StartTime"] == 0.0 and opts["RelTol"] == 1e-5
    for name, variables in [("_in.csv", inputs), ("_ref.csv", outputs)]:
        path = d / f"{MODEL}{name}"
        assert path.stat().st_size <= 1e6
        header = path.read_text().splitlines()[0].split(",")
        assert header[0] == '"time"' and all(h.startswith('"') and h.endswith('"') for h in header)
        traj = read_csv(str(path), variable_names=variables)  # every variable, and only those
        assert len(traj) <= 1000
        assert np.all(np.diff(traj["time"]) > 0)
    ref = read_csv(str(d / f"{MODEL}_ref.csv"))
    assert list(ref.dtype.names[1:]) == outputs  # every output of the model
    inp = read_csv(str(d / f"{MODEL}_in.csv"))
    assert inp["time"][0] == 0.0 and abs(inp["time"][-1] - opts["StopTime"]) < 1e-12
    # the reference is one 720 deg cycle at 1680 rpm, the last of the run
    cycle = 4 * np.pi / (1680 * np.pi / 30)
    assert abs(ref["time"][-1] - opts["StopTime"]) < 1e-12
    assert abs(ref["time"][-1] - ref["time"][0] - cycle) < 1e-12
    assert abs(ref["crankAngle"][-1] - ref["crankAngle"][0] - 4 * np.pi) < 1e-9
    # ... and periodic: e_t, e_b close on themselves within 1 % of the 50 um clearance
    for name in ["eccentricityTop", "eccentricityBottom"]:
        assert abs(ref[name][-1] - ref[name][0]) < 0.01 * 50e-6, name
    assert np.max(np.abs(ref["sideForce"])) > 1000.0  # the case exercises the model


def test_fmpy_simulation_reproduces_the_library_reference_bit_for_bit(tree):
    """fmpy's cross-check simulates with these arguments (fmpy.cross_check.__main__)."""
    d = model_dir(tree)
    opts = read_ref_opt_file(str(d / f"{MODEL}_ref.opt"))
    ref = read_csv(str(d / f"{MODEL}_ref.csv"))
    res = simulate_fmu(str(d / f"{MODEL}.fmu"), validate=False, step_size=opts["StepSize"],
                       stop_time=opts["StopTime"], input=read_csv(str(d / f"{MODEL}_in.csv")),
                       output=list(ref.dtype.names[1:]))
    i = int(np.searchsorted(res["time"], ref["time"][0]))
    last = res[i:]
    assert len(last) == len(ref)
    assert np.array_equal(last["time"], ref["time"])
    for name in ref.dtype.names[1:]:
        assert np.array_equal(last[name], ref[name]), name


def test_fmpy_cross_check_marks_it_passed(tree, tmp_path):
    assert run_cross_check(tree, tmp_path) == ["passed"]


def test_a_wrong_reference_is_marked_failed(tree, tmp_path):
    wrong = tmp_path / "wrong"
    shutil.copytree(tree / "fmus", wrong / "fmus")
    path = model_dir(wrong) / f"{MODEL}_ref.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    j = header.index('"sideForce"')
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        cells[j] = repr(-float(cells[j]))  # the side force with the wrong sign
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")
    assert run_cross_check(wrong, tmp_path) == ["failed"]
