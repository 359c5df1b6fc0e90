"""faults.csv with one method's rows replaced by a re-run's, and its figure made again.

    python experiments/fault-matrix-kinematic-dev/merge_rerun.py BASE.csv RERUN.csv OUT_DIR

A row of RERUN (``dct-drake faults --methods M``) replaces BASE's row of the same method,
axis, level and seed; every method RERUN has must be re-run whole. Written here because
``dct-drake results merge`` merges results.csv rows, keyed by scenario and attempt, not the
fault matrix's.
"""

import csv
import sys
from pathlib import Path

from dct_drake.faults import summarize, write_figure


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def key(row):
    return row["method"], row["axis"], row["level"], row["seed"]


def typed(row):
    """A row as ``write_figure`` and ``summarize`` read it (the CSV holds text)."""
    out = dict(row, success=row["success"] == "True")
    try:
        out["level"] = float(row["level"])
    except ValueError:
        pass  # a scenario name (near_singular_start)
    ratio = row.get("max_measured_speed_over_cap")
    out["max_measured_speed_over_cap"] = float(ratio) if ratio else None
    return out


def main(base_path, rerun_path, out_dir):
    base, rerun = read_rows(base_path), read_rows(rerun_path)
    methods = {row["method"] for row in rerun}
    new = {key(row): row for row in rerun}
    merged = [new.pop(key(row)) if row["method"] in methods else row for row in base]
    if new:
        sys.exit(f"merge_rerun: re-run rows without a row in {base_path}: {list(new)[:3]}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fields = list(base[0]) + [k for k in rerun[0] if k not in base[0]]
    with open(out_dir / "faults.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, lineterminator="\r\n")
        writer.writeheader()
        writer.writerows(merged)
    rows = [typed(row) for row in merged]
    write_figure(out_dir / "success_vs_fault.png", rows)
    s = summarize(rows)
    print(f"merged: {len(merged)} rows ({len(rerun)} replaced); NaN {s.nan}, cap violations "
          f"{s.cap_violations} (> 1 % over), errors {s.errors}; max measured speed "
          f"{s.max_measured_speed_over_cap:.4f} of the cap")


if __name__ == "__main__":
    main(*sys.argv[1:4])
