"""Two benches side by side: per method, SR, mean Dur. and PE of the successful trials, mean
OS/OC and median wall time, over the trials (method, scenario, attempt) of NEW that OLD has
too; with ``--trials METHOD`` also that method's trials one by one and how many of them
changed: success, Dur. (equal to the digit) and PE (by more than ``PE_CHANGE_MM`` either
way, over the trials both succeeded).

    python benchmarks/compare_results.py OLD/results.csv NEW/results.csv [--trials dct]
"""

import argparse
import csv
import math
import statistics

PE_CHANGE_MM = 0.01


def load(path):
    with open(path, newline="") as f:
        return {(r["method"], r["scenario"], r["attempt"]): r for r in csv.DictReader(f)}


def number(text):
    try:
        return float(text)
    except ValueError:
        return math.nan


def mean(values):
    values = list(values)
    return statistics.mean(values) if values else math.nan


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--trials", default=None, metavar="METHOD")
    args = parser.parse_args()
    old, new = load(args.old), load(args.new)
    shared = [key for key in new if key in old]
    for method in dict.fromkeys(key[0] for key in shared):
        for label, rows in (("old", old), ("new", new)):
            trials = [rows[key] for key in shared if key[0] == method]
            ok = [r for r in trials if r["success"] == "True"]
            print(f"{method:<12} {label} n={len(trials)} SR {100 * len(ok) / len(trials):5.1f} "
                  f"Dur {mean(number(r['duration_s']) for r in ok):.2f} "
                  f"PE {mean(number(r['position_error_mm']) for r in ok):.3f} "
                  f"OS {mean(number(r['overshoot_oscillation']) for r in trials):.2f} "
                  f"wall {statistics.median(number(r['wall_time_s']) for r in trials):.1f}")
    if args.trials:
        for key in sorted(k for k in shared if k[0] == args.trials):
            o, n = old[key], new[key]
            print(f"  {key[1]:<28} attempt {key[2]}: old {o['success']:<5} "
                  f"{number(o['duration_s']):5.2f} s {number(o['position_error_mm']):.2f} mm | "
                  f"new {n['success']:<5} {number(n['duration_s']):5.2f} s "
                  f"{number(n['position_error_mm']):.2f} mm")
        trials = [(old[k], new[k]) for k in shared if k[0] == args.trials]
        both = [(o, n) for o, n in trials if o["success"] == n["success"] == "True"]
        change = [number(n["position_error_mm"]) - number(o["position_error_mm"])
                  for o, n in both]
        flipped = sum(o["success"] != n["success"] for o, n in trials)
        same_dur = sum(o["duration_s"] == n["duration_s"] for o, n in trials)
        lower = sum(c < -PE_CHANGE_MM for c in change)
        higher = sum(c > PE_CHANGE_MM for c in change)
        print(f"{args.trials}: success changed in {flipped} of {len(trials)}; Dur. equal in "
              f"{same_dur}; PE lower by > {PE_CHANGE_MM} mm in {lower}, higher in {higher} "
              f"of {len(both)} (largest drop {-min(change, default=0.0):.2f} mm)")


if __name__ == "__main__":
    main()
