"""Each method on the drake commander against itself on the legacy one, paired trial by trial
(the same scenario and attempt), with the 95 % interval that resamples scenarios and attempts
(``dct_drake.sweep.statistics.paired_difference``): drake minus legacy of the success rate,
the controller-caused band exits per trial, and, over the trials both succeeded, the settling
time, the PE and the tracking error. Also each side's totals.

    python experiments/commander-attempts-dev/paired.py LEGACY.csv DRAKE.csv [DRAKE.csv ...]

``--labels REFERENCE CANDIDATE`` names the two sides otherwise (default: legacy drake), for
two runs of one commander; ``--attempts N`` keeps attempts 0 to N-1 of both (a run of more
attempts against one of fewer).
"""

import argparse

from dct_drake.sweep.statistics import paired_difference
from dct_drake.sweep.store import read_results_csv

METRICS = (("success", "SR (pts)", 100.0, "{:+.0f}"),
           ("band_exits_controller", "exits/trial", 1.0, "{:+.2f}"),
           ("duration_s", "Dur. (s)", 1.0, "{:+.2f}"),
           ("position_error_mm", "PE (mm)", 1.0, "{:+.2f}"),
           ("tracking_error_mm", "track. (mm)", 1.0, "{:+.2f}"))
"""(results.csv column, heading, factor, format of the difference)."""


def load(paths, commander, attempts=None):
    rows = []
    for path in paths:
        for row in read_results_csv(path):
            if attempts is not None and int(row["attempt"]) >= attempts:
                continue
            row["method"] = f"{row['method']}@{commander}"
            rows.append(row)
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("legacy")
    parser.add_argument("drake", nargs="+")
    parser.add_argument("--labels", nargs=2, default=("legacy", "drake"),
                        metavar=("REFERENCE", "CANDIDATE"))
    parser.add_argument("--attempts", type=int, default=None)
    args = parser.parse_args()
    ref, cand = args.labels
    rows = load([args.legacy], ref, args.attempts) + load(args.drake, cand, args.attempts)
    methods = sorted({r["method"].split("@")[0] for r in rows})
    header = ["method", "trials", f"SR {ref}", f"SR {cand}", f"exits {ref}", f"exits {cand}"]
    header += [f"{label} {cand} - {ref} [95 %]" for _, label, _, _ in METRICS]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for method in methods:
        sides = {c: [r for r in rows if r["method"] == f"{method}@{c}"] for c in (ref, cand)}
        if not all(sides.values()):
            continue
        cells = [f"`{method}`", str(len(sides[cand]))]
        cells += [str(sum(bool(r["success"]) for r in sides[c])) for c in sides]
        cells += [str(sum(int(r["band_exits_controller"]) for r in sides[c])) for c in sides]
        for metric, _, factor, form in METRICS:
            d = paired_difference(rows, method=f"{method}@{cand}", reference=f"{method}@{ref}",
                                  metric=metric)
            low, mean, high = (form.format(factor * x) for x in (d.low, d.mean, d.high))
            cells.append(f"{mean} [{low}, {high}]")
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
