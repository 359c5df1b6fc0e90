"""The two commanders side by side, per profile, from a bench store of run.sh.

    python experiments/commander-suite-dev/summarize.py PROFILE STORE [STORE ...] [--dest DIR]

Splits the stores' results.csv by the ``commander=`` part of their variants into
DIR/results_legacy.csv and DIR/results_drake.csv, and writes DIR/commanders.md (DIR: PROFILE
beside this file unless given; several stores: one per commander, e.g. each at its own gains):
per method SR, controller-caused band exits, OS/OC and settling time (over the trials both
commanders succeeded) of each commander, the stops (ticks the commander's solver found no
solution, from the stored trials' safety counts), the largest measured joint speed over the
cap, and the cap's violations.
"""

import argparse
import csv
import json
import statistics
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).parent
COMMANDERS = ("legacy", "drake")


def commander_of(variant):
    return dict(part.split("=", 1) for part in variant.split("+") if "=" in part)["commander"]


def main(profile, *stores, dest=None):
    stores = [Path(store) for store in stores]
    fields, rows = None, []
    for store in stores:
        with open(store / "results.csv", newline="") as f:
            reader = csv.DictReader(f)
            store_rows = list(reader)
        if "variant" not in reader.fieldnames:
            # One commander in the store: the bench wrote no variant column.
            record = json.loads(next((store / "trials").glob("*/*/*.json")).read_text())
            for row in store_rows:
                row["variant"] = f"commander={record['commander']}"
        fields = fields or list(store_rows[0])
        rows += store_rows
    dest = HERE / profile if dest is None else Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for commander in COMMANDERS:
        with open(dest / f"results_{commander}.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
            writer.writeheader()
            writer.writerows(r for r in rows if commander_of(r["variant"]) == commander)
    safety = {}
    for path in (p for store in stores for p in (store / "trials").glob("*/*/*.json")):
        record = json.loads(path.read_text())
        safety[(record["scenario"], record["method"], record["commander"],
                record["attempt"])] = record["safety"]
    by = defaultdict(dict)
    for r in rows:
        by[r["method"]][(r["scenario"], int(r["attempt"]), commander_of(r["variant"]))] = r
    lines = [
        f"# The two commanders, {profile}, dev split",
        "",
        "| method | SR legacy | SR drake | ctrl. exits legacy | ctrl. exits drake | OS/OC legacy"
        " | OS/OC drake | Dur. legacy (s) | Dur. drake (s) | n both | stops/trial legacy"
        " | stops/trial drake | max speed/cap legacy | max speed/cap drake |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for method, trials in by.items():
        keys = sorted({(s, a) for s, a, _ in trials})
        cells = {c: [trials[(s, a, c)] for s, a in keys if (s, a, c) in trials]
                 for c in COMMANDERS}
        both = [(s, a) for s, a in keys
                if all(trials.get((s, a, c), {}).get("success") == "True" for c in COMMANDERS)]
        row = [method]
        row += [f"{sum(r['success'] == 'True' for r in cells[c])}/{len(cells[c])}"
                for c in COMMANDERS]
        row += [f"{sum(float(r['band_exits_controller'] or 0) for r in cells[c]):.0f}"
                for c in COMMANDERS]
        row += [f"{statistics.mean(float(r['overshoot_oscillation'] or 0) for r in cells[c]):.2f}"
                for c in COMMANDERS]
        row += [f"{statistics.mean(float(trials[(s, a, c)]['duration_s']) for s, a in both):.2f}"
                if both else "-" for c in COMMANDERS]
        row.append(str(len(both)))
        for c in COMMANDERS:
            ticks = [safety[(s, method, c, a)]["ticks"].get("solver_failure", 0)
                     for s, a in keys if (s, method, c, a) in safety]
            row.append(f"{statistics.mean(ticks):.1f}" if ticks else "-")
        for c in COMMANDERS:
            over = [safety[(s, method, c, a)]["max_measured_speed_over_cap"]
                    for s, a in keys if (s, method, c, a) in safety]
            violations = sum(safety[(s, method, c, a)]["measured_cap_violations"]
                             for s, a in keys if (s, method, c, a) in safety)
            row.append(f"{max(over):.3f} ({violations})" if over else "-")
        lines.append("| " + " | ".join(row) + " |")
    lines += [
        "",
        "SR: successes / trials; ctrl. exits: the sum of the controller-caused band exits;"
        " OS/OC: whole-trial band exits per trial; Dur.: mean settling time over the n trials"
        " both commanders succeeded; stops/trial: ticks the commander's QP had no solution"
        " (the command dropped to zero); max speed/cap: the largest measured joint speed over"
        " its cap in any trial (samples more than 1 % over it).",
    ]
    (dest / "commanders.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile")
    parser.add_argument("stores", nargs="+")
    parser.add_argument("--dest", default=None)
    args = parser.parse_args()
    main(args.profile, *args.stores, dest=args.dest)
