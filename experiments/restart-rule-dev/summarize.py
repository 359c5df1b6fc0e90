"""The goal filter's restart-rule variants side by side, from the stores of run.sh.

    python experiments/restart-rule-dev/summarize.py STORE [STORE ...]

Per store (its folder name after ``restart_rule_dev_``), commander and method: successes,
controller-caused band exits per trial, OS/OC per trial, mean settling time and mean PE
over the successful trials, and the mean tracking error while the target moves. Paired
against the same store's legacy row, over the trials both succeeded: the settling time's
mean difference.
"""

import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def commander_of(row):
    parts = dict(p.split("=", 1) for p in row.get("variant", "").split("+") if "=" in p)
    return parts.get("commander", "default")


def mean(values):
    return statistics.fmean(values) if values else float("nan")


def main(stores):
    print("| variant | commander | method | SR | ctrl. exits | OS/OC | Dur. (s) | PE (mm) "
          "| track. err. (mm) |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for store in map(Path, stores):
        name = store.name.removeprefix("restart_rule_dev_")
        with open(store / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        cells = defaultdict(list)
        for row in rows:
            cells[(commander_of(row), row["method"])].append(row)
        for (commander, method), trials in sorted(cells.items()):
            won = [r for r in trials if r["success"] == "True"]
            print(f"| {name} | {commander} | `{method}` | {len(won)}/{len(trials)} "
                  f"| {mean([float(r['band_exits_controller']) for r in trials]):.2f} "
                  f"| {mean([float(r['overshoot_oscillation']) for r in trials]):.2f} "
                  f"| {mean([float(r['duration_s']) for r in won]):.2f} "
                  f"| {mean([float(r['position_error_mm']) for r in won]):.2f} "
                  f"| {mean([float(r['tracking_error_mm']) for r in trials]):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
