"""The restart-rule settings side by side, from the bench stores of run.sh.

    python experiments/restart-rule-dev/summarize.py ROOT NAME...

Reads ROOT/NAME/results.csv for every NAME and prints one Markdown row per setting, commander
and method: successes, the sum of controller-caused band exits, whole-trial band exits per
trial (OS/OC), mean settling time over the successes, mean final position error (PE) and mean
tracking error.
"""

import csv
import statistics
import sys
from pathlib import Path


def commander_of(variant):
    return dict(part.split("=", 1) for part in variant.split("+") if "=" in part)["commander"]


def mean_of(rows, field, digits):
    values = [float(r[field]) for r in rows if r.get(field) not in (None, "")]
    return f"{statistics.mean(values):.{digits}f}" if values else "-"


def main(root, *names):
    lines = [
        "| setting | commander | method | SR | ctrl. exits | OS/OC | Dur. (s) | PE (mm) "
        "| track. err. (mm) |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in names:
        with open(Path(root) / name / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        cells = {}
        for r in rows:
            cells.setdefault((commander_of(r["variant"]), r["method"]), []).append(r)
        for (commander, method), cell in sorted(cells.items()):
            wins = [r for r in cell if r["success"] == "True"]
            exits = sum(float(r["band_exits_controller"] or 0) for r in cell)
            lines.append(
                f"| {name} | {commander} | {method} | {len(wins)}/{len(cell)} | {exits:.0f} "
                f"| {mean_of(cell, 'overshoot_oscillation', 2)} "
                f"| {mean_of(wins, 'duration_s', 2)} | {mean_of(wins, 'position_error_mm', 2)} "
                f"| {mean_of(cell, 'tracking_error_mm', 2)} |")
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:])
