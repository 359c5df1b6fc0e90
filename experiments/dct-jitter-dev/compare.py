"""Result CSVs side by side: per (set, commander, method) the successes, the sum of the
controller-caused band exits, and medians over the successes of the settling time, the PE
and the tracking error (mm). Each ``--set LABEL CSV [CSV ...]`` names a set of bench
``results.csv`` files; a row's commander is read from its ``variant`` column
(``commander=...``), else from the file's name (``results_legacy.csv``). ``--safety STORE
...`` adds, per method of those bench stores, the commander's stops per trial (ticks its
solver found no solution) and the largest measured joint speed over its cap (with the
samples more than 1 % over it).

    python experiments/dct-jitter-dev/compare.py --methods dct,dct-keypoint --set "as before" \
      experiments/commander-retuned-dev/learned_keypoints/results_{legacy,drake}.csv \
      --set "no feed-forward" experiments/dct-jitter-dev/results_learned_keypoints.csv
"""

import argparse
import csv
import json
import re
import statistics
from pathlib import Path


def rows(path, methods):
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if methods and row["method"] not in methods:
                continue
            commander = re.search(r"commander=(\w+)", row.get("variant") or "") or re.search(
                r"results_(legacy|drake)", path)
            yield commander.group(1), row


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--set", nargs="+", action="append", required=True,
                        metavar=("LABEL", "CSV"))
    parser.add_argument("--methods", default="", help="comma-separated (default: all)")
    parser.add_argument("--safety", nargs="+", default=[], metavar="STORE")
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    cells = {}
    for label, *paths in args.set:
        for path in paths:
            for commander, row in rows(path, methods):
                cells.setdefault((label, commander, row["method"]), []).append(row)
    order = {label: i for i, (label, *_) in enumerate(args.set)}
    print("| set | commander | method | SR | ctrl. exits | Dur. (s) | PE (mm) | track. (mm) |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    for key in sorted(cells, key=lambda k: (k[2], order[k[0]], k[1])):
        trials = cells[key]
        ok = [r for r in trials if r["success"] == "True"]

        def median(column):
            values = [float(r[column]) for r in ok if r[column] not in ("", "inf")]
            return f"{statistics.median(values):.2f}" if values else "–"

        exits = sum(int(r["band_exits_controller"]) for r in trials)
        print(f"| {key[0]} | {key[1]} | `{key[2]}` | {len(ok)}/{len(trials)} | {exits} | "
              f"{median('duration_s')} | {median('position_error_mm')} | "
              f"{median('tracking_error_mm')} |")
    if args.safety:
        safety_table(args.safety)


def safety_table(stores):
    by_method = {}
    for store in stores:
        for path in sorted(Path(store).glob("trials/*/*/*.json")):
            record = json.loads(path.read_text())
            by_method.setdefault(record["method"], []).append(record["safety"])
    print()
    print("| method | trials | stops/trial | max speed/cap (samples > 1 %) |")
    print("|---|---:|---:|---:|")
    for method, records in sorted(by_method.items()):
        stops = statistics.mean((r["ticks"] or {}).get("solver_failure", 0) for r in records)
        over = max(r["max_measured_speed_over_cap"] for r in records)
        violations = sum(r["measured_cap_violations"] for r in records)
        print(f"| `{method}` | {len(records)} | {stops:.1f} | {over:.3f} ({violations}) |")


if __name__ == "__main__":
    main()
