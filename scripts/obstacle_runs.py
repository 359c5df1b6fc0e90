"""Obstacle scenarios x methods x seeds: success, collisions and the smallest robot-vs-
environment clearance (replayed from the logged joint positions on the planning model).

    nice .venv/bin/python scripts/obstacle_runs.py [--seeds 0 1] [--methods ...] [--scenarios ...]
        [--moving] [--plant kinematic] [--split dev|test]
    .venv/bin/python scripts/obstacle_runs.py --table out/moving/dct out/moving/baselines

``--moving`` runs the moving-obstacle scenes (``MOVING_SCENARIOS``, with ``dct-no-coupling``
among the methods); each row then also has ``min_obstacle_distance_mm`` (the trial's own
SceneGraph clearance to every obstacle, at the control rate, on the moving pose) and the
safety layer's ``obstacle_proximity`` ticks. The replayed clearance uses the planning model,
which holds a moving obstacle at its pose as written. ``--seeds`` are attempts, seeded as
``dct-drake bench`` seeds them on ``--split`` (dev, the default: scenario seed + attempt).
"""

import argparse
import json

import numpy as np

from dct_drake.methods.predictive_obstacle import ClearanceModel
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.sweep.split import add_split_argument, trial_seed
from dct_drake.trial import simulate_trial

SCENARIOS = ("obstacle_arc", "obstacle_beam", "obstacle_low_wall", "obstacle_tall_wall")
METHODS = ("dct", "predictive", "predictive-obstacle", "global-plan", "global-plan-opt")
MOVING_SCENARIOS = ("obstacle_moving_swing", "obstacle_moving_slide", "obstacle_moving_stop",
                    "obstacle_moving_leave")
MOVING_METHODS = ("dct", "dct-no-coupling", "predictive-obstacle", "global-plan-opt",
                  "global-plan", "pbvs", "ibvs")


def min_clearance_m(scenario, q_log, stride=10):
    """Smallest robot-vs-environment signed distance over every ``stride``-th logged q (m)."""
    model = ClearanceModel(scenario, influence=1.0)
    return min(model.min_distance(q) for q in q_log[::stride])


def table(folders, by_scenario=False):
    """A markdown table per method (``by_scenario``: per method and scenario) from the trial
    records (``trials/*/*/*.json``) that ``dct-drake bench --out FOLDER`` stored in
    ``folders``, or from a bench's results.csv given instead of a folder: trials, SR,
    collision-free share and the smallest and median per-trial minimum obstacle distance
    (mm)."""
    from pathlib import Path

    from dct_drake.sweep.store import read_results_csv

    def key(trial):
        return (f"`{trial['method']}` {trial['scenario']}" if by_scenario
                else f"`{trial['method']}`")

    rows = {}
    for folder in folders:
        if Path(folder).suffix == ".csv":
            for row in read_results_csv(folder):
                if row["success"] is not None and row["environment_collision"] is not None:
                    rows.setdefault(key(row), []).append(row)
            continue
        for path in sorted(Path(folder).glob("trials/*/*/*.json")):
            record = json.loads(path.read_text())
            m = record.get("metrics")
            if not m:
                continue
            rows.setdefault(key(record), []).append(m)
    lines = ["| method | trials | SR | collision-free | min distance (mm) | median of trial "
             "minima (mm) |", "|---|---:|---:|---:|---:|---:|"]
    for method, ms in rows.items():
        n = len(ms)
        ok = sum(bool(m["success"]) for m in ms)
        free = sum(not m["environment_collision"] for m in ms)
        d = [1e3 * m["min_obstacle_distance_m"] for m in ms
             if m.get("min_obstacle_distance_m") is not None]
        lines.append(f"| {method} | {n} | {ok}/{n} ({100 * ok / n:.0f} %) | {free}/{n} | "
                     f"{min(d):.1f} | {float(np.median(d)):.1f} |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--table", nargs="+", metavar="BENCH_OUT", default=None,
                        help="print the per-method table of these bench output folders")
    parser.add_argument("--by-scenario", action="store_true",
                        help="with --table: one row per method and scenario")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                        help="attempts, seeded as on --split")
    add_split_argument(parser)
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--scenarios", nargs="+", default=None)
    parser.add_argument("--moving", action="store_true", help="the moving-obstacle scenes")
    parser.add_argument("--plant", choices=("dynamic", "kinematic"), default=None)
    args = parser.parse_args()
    if args.table:
        print(table(args.table, by_scenario=args.by_scenario))
        return
    if args.scenarios is None:
        args.scenarios = list(MOVING_SCENARIOS if args.moving else SCENARIOS)
    if args.moving and args.methods == list(METHODS):
        args.methods = list(MOVING_METHODS)
    for name in args.scenarios:
        scenario = load_scenario(scenarios_dir() / f"{name}.yaml")
        nq = len(scenario.robot.initial_q)
        for method in args.methods:
            for attempt in args.seeds:
                seed = trial_seed(scenario.seed, args.split, attempt)
                result = simulate_trial(scenario, method, seed=seed, plant=args.plant)
                m = result.metrics
                clearance = min_clearance_m(scenario, result.series["robot_state"][:, :nq])
                ticks = (result.safety or {}).get("ticks") or {}
                moving = {} if m.min_obstacle_distance_m is None else dict(
                    min_obstacle_distance_mm=round(1e3 * m.min_obstacle_distance_m, 1),
                    obstacle_proximity_ticks=ticks.get("obstacle_proximity"))
                print(json.dumps(dict(
                    scenario=name, method=method, seed=seed, success=bool(m.success),
                    environment_collision=bool(m.environment_collision),
                    collision=bool(m.collision), target_contact=bool(m.target_contact),
                    target_lost=bool(m.target_lost), settling_s=round(m.duration_s, 2),
                    min_clearance_mm=round(1e3 * clearance, 1), **moving)), flush=True)


if __name__ == "__main__":
    main()
