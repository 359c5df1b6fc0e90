"""Tabulates the detour-margin sweep and picks the margin by the rule fixed before it ran:
the most successes; then the fewest trials with a collision; then the shortest mean settling
time of the successes; a tie left after that goes to the default then in force (4 cm).

    python experiments/detour-margin-dev/pick.py out/detour_margin_* --csv results.csv
"""

import argparse
from pathlib import Path
import statistics

from dct_drake.sweep.statistics import succeeded
from dct_drake.sweep.store import read_results_csv, write_table

DEFAULT_M = 0.04


def _margin(folder):
    return float(Path(folder).name.rsplit("_", 1)[1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", help="bench --out folders, out/detour_margin_<m>")
    parser.add_argument("--csv", type=Path, required=True, help="all rows, with a margin column")
    args = parser.parse_args()
    rows, summary = [], []
    for folder in sorted(args.folders, key=_margin):
        margin = _margin(folder)
        mine = [dict(row, detour_margin_m=margin)
                for row in read_results_csv(Path(folder) / "results.csv")]
        rows += mine
        ok = [r for r in mine if succeeded(r)]
        collided = sum(bool(r["collision"]) for r in mine)
        durations = [r["duration_s"] for r in ok]
        clearance = min(r["min_obstacle_distance_m"] for r in mine)
        summary.append((margin, len(ok), len(mine), collided,
                        statistics.mean(durations) if durations else float("inf"), clearance))
    write_table(args.csv, rows)
    best = min(summary, key=lambda s: (-s[1], s[3], round(s[4], 2), s[0] != DEFAULT_M, s[0]))
    print("| margin (m) | SR | collisions | Dur. (s) | min. clearance (mm) |")
    print("|---:|---:|---:|---:|---:|")
    for margin, ok, n, collided, duration, clearance in summary:
        mark = " **(chosen)**" if margin == best[0] else ""
        print(f"| {margin:.2f}{mark} | {ok}/{n} | {collided} | {duration:.2f} | "
              f"{1000 * clearance:.1f} |")
    print(f"\nchosen: {best[0]:.2f} m (most successes, then fewest collisions, then the "
          "shorter mean Dur. to 0.01 s, then the default)")


if __name__ == "__main__":
    main()
