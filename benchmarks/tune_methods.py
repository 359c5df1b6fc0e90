"""Every method's gain swept on the dev split, both detector profiles, the same effort each.

Each method gets one parameter, three values around its shipped default, on the same dev trials
(``DEV_SCENARIOS`` x ``--attempts`` dev seeds x both profiles, kinematic arm, every method on
the shared filtered goal). The rule that picks a value was fixed before any trial ran: the
highest success rate over both profiles; ties (within one trial) go to the fewer
controller-caused band exits per trial, then to the shorter mean settling time of the
successful trials. The sweep runs on the bench's engine (``dct_drake.sweep``; each value is a
``("set", key, value)`` variant, stored under ``<out>/trials/``, resumable) and writes
``<out>/rows.csv`` (one row per trial) and ``<out>/choice.md`` (the summary per value and the
pick per method).

    python benchmarks/tune_methods.py --out out/tuning_dev [--attempts 2]
        [--methods pbvs ibvs ...] [--workers 2] [--split dev]
        [--commander drake --grid around-defaults]

``--split test`` is refused: tuning never reads test seeds. ``--commander`` tunes every
method for that commander (without it, each scenario's, which is how the shipped defaults
were tuned). ``--grid around-defaults`` re-tunes with the same effort around today's
defaults (``centred_grid``) instead of the first tuning's ``GRID``.
"""

import argparse
import math
from pathlib import Path
import sys

GRID = {
    "dct": ("dct_tracker.feedback_gain", (10.0, 20.0, 40.0)),
    "pbvs": ("baselines.pbvs_gain", (2.0, 4.0, 8.0)),
    "pbvs-ff": ("baselines.pbvs_ff_gain", (2.0, 4.0, 8.0)),
    "ibvs": ("baselines.ibvs_gain", (5.0, 10.0, 20.0)),
    "predictive": ("baselines.predictive_smoothness", (0.005, 0.02, 0.1)),
    "global-plan": ("baselines.global_plan_servo_gain", (2.0, 4.0, 8.0)),
}
"""method -> (the scenario field swept, its values): the default before tuning, half and
twice it (predictive's smoothness a quarter and five times: its cost is quadratic)."""

DEV_SCENARIOS = (
    "translation_fast_sideways", "translation_zigzag", "rotation_slow_yaw",
    "rotation_fast_reversal", "mixed_disturbance", "mixed_turn_and_step",
    "illumination_low_light", "background_distractors",
)
"""Two scenarios of each of the paper's four motion categories and one of each perception
condition, chosen by name before any trial ran."""

CENTRED_FACTORS = {"predictive": (0.2, 1.0, 5.0)}
"""A re-tuning's values are the shipped default times these factors (default: a half, one and
two; predictive's quadratic weight a fifth and five times, as in ``GRID``)."""


def centred_grid():
    """method -> (field, values): the same effort as ``GRID``, around the shipped defaults."""
    from dct_drake.scenario import BaselineGains, DctTrackerConfig

    defaults = {"dct_tracker": DctTrackerConfig(), "baselines": BaselineGains()}
    grid = {}
    for method, (key, _) in GRID.items():
        section, field = key.split(".")
        default = float(getattr(defaults[section], field))
        factors = CENTRED_FACTORS.get(method, (0.5, 1.0, 2.0))
        grid[method] = (key, tuple(float(f"{default * f:.6g}") for f in factors))
    return grid


PROFILES = ("marker", "learned_keypoints")


def tasks(methods, attempts, split, *, grid=GRID, commander=None):
    from dct_drake.models import resolve_scenario
    from dct_drake.sweep import make_tasks
    from dct_drake.sweep.plan import resolve_scenarios

    scenarios = resolve_scenarios([(resolve_scenario(name), None) for name in DEV_SCENARIOS])
    command = (("commander", commander),) if commander else ()
    out = []
    for method in methods:
        key, values = grid[method]
        variants = [(("plant", "kinematic"), ("profile", profile)) + command
                    + (("set", key, repr(value)),)
                    for profile in PROFILES for value in values]
        out += make_tasks(scenarios, [method], attempts, variants=variants, keep_series=False,
                          split=split)
    return out


def _value(task):
    return float(task.variant[-1][2])


def summarize(rows):
    """Per (method, value): trials, successes, exits per trial, mean Dur. of the successes."""
    table = {}
    for row in rows:
        entry = table.setdefault((row["method"], row["value"]), dict(n=0, ok=0, exits=0.0,
                                                                    dur=[]))
        entry["n"] += 1
        if row["success"]:
            entry["ok"] += 1
            entry["dur"].append(row["duration_s"])
        entry["exits"] += row["band_exits_controller"] or 0
    return table


def choose(table, method):
    """The value the fixed rule picks for ``method``."""
    entries = {value: e for (m, value), e in table.items() if m == method}
    best_ok = max(e["ok"] for e in entries.values())
    contenders = {v: e for v, e in entries.items() if e["ok"] >= best_ok - 1}

    def key(item):
        value, e = item
        mean_dur = sum(e["dur"]) / len(e["dur"]) if e["dur"] else math.inf
        return (e["exits"] / e["n"], mean_dur)

    return min(contenders.items(), key=key)[0]


def main():
    from dct_drake.sweep.runner import run_tasks
    from dct_drake.sweep.store import load_done, write_table

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/tuning_dev"))
    parser.add_argument("--attempts", type=int, default=2)
    parser.add_argument("--methods", nargs="+", default=list(GRID), choices=list(GRID))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--split", default="dev", choices=("dev", "test"))
    parser.add_argument("--commander", default=None, choices=("legacy", "drake"))
    parser.add_argument("--grid", default="first", choices=("first", "around-defaults"))
    args = parser.parse_args()
    if args.split != "dev":
        print("tune_methods.py: --split test is refused: tuning reads dev seeds only",
              file=sys.stderr)
        return 2
    grid = GRID if args.grid == "first" else centred_grid()
    todo = tasks(args.methods, args.attempts, args.split, grid=grid, commander=args.commander)
    run_tasks(todo, out_dir=args.out, workers=args.workers, name="tune")
    rows = []
    for task in todo:
        record = load_done(args.out, task)
        metrics = (record or {}).get("metrics") or {}
        rows.append({
            "method": task.method, "key": task.variant[-1][1], "value": _value(task),
            "profile": task.variant[1][1], "commander": args.commander or "scenario's",
            "scenario": task.scenario, "split": task.split,
            "attempt": task.attempt, "seed": task.seed,
            "error": (record or {}).get("error", "not run"),
            "success": bool(metrics.get("success")) and not (record or {}).get("error"),
            "duration_s": metrics.get("duration_s"),
            "position_error_mm": metrics.get("position_error_mm"),
            "band_exits_controller": metrics.get("band_exits_controller"),
            "overshoot_oscillation": metrics.get("overshoot_oscillation"),
            "tracking_error_mm": metrics.get("tracking_error_mm"),
        })
    write_table(args.out / "rows.csv", rows, columns=list(rows[0]))
    table = summarize(rows)
    commander = args.commander or "each scenario's"
    lines = [f"Dev split, {len(DEV_SCENARIOS)} scenarios x {args.attempts} attempts x "
             f"{len(PROFILES)} profiles per value, kinematic arm, the filtered goal, "
             f"commander: {commander}.", "",
             "| Method | Field | Value | SR (%) | Exits (ctrl.)/trial | Dur. of successes (s) |",
             "|---|---|---|---|---|---|"]
    for method in args.methods:
        key, values = grid[method]
        for value in values:
            e = table[(method, float(value))]
            dur = sum(e["dur"]) / len(e["dur"]) if e["dur"] else math.nan
            lines.append(f"| {method} | `{key}` | {value:g} | {100 * e['ok'] / e['n']:.0f} | "
                         f"{e['exits'] / e['n']:.2f} | {dur:.2f} |")
    lines += ["", "Picked by the fixed rule (highest SR; within one trial, fewer controller "
              "exits, then shorter Dur.):", ""]
    lines += [f"- {method}: `{grid[method][0]}` = {choose(table, method):g}"
              for method in args.methods]
    (args.out / "choice.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
