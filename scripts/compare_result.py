"""Compares a simulation result CSV with a Cross-Check reference the way fmpy's
cross-check does (fmpy.util.validate_result: a band of 10 % of each signal's range
around the reference, only inside the reference's time span). Prints the share of
outliers; exit status 0 when there are none.

    python scripts/compare_result.py RESULT.csv REFERENCE.csv"""

import sys

from fmpy.util import read_csv, validate_result


def main(result_csv, reference_csv):
    result = read_csv(result_csv)
    reference = read_csv(reference_csv)
    common = [n for n in reference.dtype.names[1:] if n in result.dtype.names]
    if not common:
        print(f"compare: no reference variable in {result_csv}")
        return 1
    rel_out = validate_result(result=result, reference=reference)
    print(f"compare: {len(common)} signals, largest outlier share {100 * rel_out:.1f} %")
    return 0 if rel_out == 0 else 1


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
