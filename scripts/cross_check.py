"""Runs fmpy's FMI Cross-Check importer (`python -m fmpy.cross_check --simulate`) on a
Cross-Check tree and reports each FMU's verdict (passed / failed / rejected).

    python scripts/cross_check.py --fmus_dir target/cross-check/fmus --result_dir R

It is fmpy's own run with one change: the result picture is not drawn. fmpy draws it with
plotly (plus kaleido for the PNG), and plotly refuses its layout for a model with more than
17 outputs (ours has 19: "Vertical spacing cannot be greater than (1 / (rows - 1))"),
which would end the run after the verdict is written. Exit status 0 when every FMU
passed, 1 otherwise."""

import argparse
import runpy
import sys
from pathlib import Path

import fmpy.cross_check.cross_check as fmpy_cross_check


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus_dir", required=True)
    parser.add_argument("--result_dir", required=True)
    parser.add_argument("--report", default=None, help="HTML report (default: RESULT_DIR/report.html)")
    args = parser.parse_args()
    results = Path(args.result_dir)
    results.mkdir(parents=True, exist_ok=True)
    report = args.report or str(results / "report.html")
    fmpy_cross_check.plot_result = lambda *a, **k: None
    sys.argv = ["fmpy.cross_check", "--fmus_dir", args.fmus_dir, "--simulate",
                "--result_dir", str(results), "--report", report]
    runpy.run_module("fmpy.cross_check", run_name="__main__")
    verdicts = {}
    for name in ("passed", "failed", "rejected"):
        for p in results.rglob(name):
            verdicts[str(p.parent.relative_to(results))] = name
    if not verdicts:
        print("cross-check: no FMU was checked")
        return 1
    for where, verdict in sorted(verdicts.items()):
        print(f"cross-check: {verdict:8} {where}")
    return 0 if all(v == "passed" for v in verdicts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
