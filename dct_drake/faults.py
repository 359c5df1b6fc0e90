"""``dct-drake faults``: every method against a matrix of faults, with the safety totals.

Each fault axis is swept one at a time from a shipped base scenario (the others stay at the
scenario's values): frame dropouts, latency, keypoint outliers, pixel noise, the target's
speed up to twice the arm's Cartesian limit, the target leaving the camera's view and coming
back, and starts near a singularity or a joint limit. A fault is a scenario transform
(``apply_fault`` in ``dct_drake.sweep.variants``: ``dataclasses.replace`` on the loaded
scenario, so it works for any plant the trial runs), not a YAML file.

The matrix runs on the sweep's engine: each cell (method, axis, level, seed, split) is a
``TrialTask`` whose variant is the fault (then the ``--plant``), run by the sweep's executors
(``--executor local`` or ``dask``) and stored, resumable, under ``OUT/trials/``. A level that
leaves the base scenario unchanged (e.g. no dropouts, or the scenario's own pixel noise) is the
base trial: it runs once and fills the cell of every axis that has it. A trial that raises is
an error row. Over the whole matrix the command reports the NaN count (commanded, measured or
logged), the samples over the joint speed cap by more than 1 % (commanded at the control rate,
measured at the plant rate) and the errors, and writes ``faults.csv`` and
``success_vs_fault.png`` from the stored records.
"""

import argparse
import dataclasses as dc
import math
from pathlib import Path
import sys
import time

from dct_drake.estimators import ESTIMATORS
from dct_drake.scenario import PLANT_MODES
from dct_drake.sweep.executors import EXECUTORS, make_executor
from dct_drake.sweep.plan import duration_override, resolve_scenarios
from dct_drake.sweep.runner import run_tasks
from dct_drake.sweep.cli import report_interrupted, report_store_error
from dct_drake.sweep.split import DEFAULT_SPLIT, add_split_argument, trial_seed
from dct_drake.sweep.store import OutputBusy, StoreError, save_figure, write_table
from dct_drake.sweep.tasks import TrialTask, run_trial_task
from dct_drake.sweep.variants import (  # noqa: F401 (the transforms' former home)
    CARTESIAN_SPEED_LIMIT_M_S, VariantError, apply_fault, drop_neutral, self_motion_start)
from dct_drake.validation import Bound, InputError, Rule, check_output_dir, check_table

FAULT_AXES = {
    "dropout_rate": (0.0, 0.1, 0.25, 0.5),
    "latency_s": (0.0, 0.05, 0.1, 0.15),
    "outlier_rate": (0.0, 0.05, 0.1, 0.2),
    "pixel_sigma_px": (0.5, 1.0, 2.0, 4.0),
    "target_speed_x_limit": (0.5, 1.0, 1.5, 2.0),
    "leave_view_m": (0.1, 0.2, 0.3),
    "near_singular_start": ("obstacle_beam", "obstacle_arc", "obstacle_low_wall"),
    "near_limit_rad": (0.08, 0.04, 0.02),
}
"""The fault levels of the default matrix, per axis (units in the name)."""

QUICK_AXES = {
    "dropout_rate": (0.5,),
    "pixel_sigma_px": (4.0,),
    "target_speed_x_limit": (2.0,),
    "near_singular_start": ("obstacle_low_wall",),
}
"""``--quick``: the worst level of a few axes."""

DEFAULT_METHODS = ("dct", "dct-keypoint", "ibvs", "pbvs", "pbvs-ff", "predictive", "global-plan")
DEFAULT_SCENARIO = "mixed_disturbance.yaml"
DEFAULT_DURATION_S = 8.0
"""Simulated time per trial (s): the base scenario's disturbance ends at 5 s."""
DEFAULT_OUT = Path("out") / "faults"

FaultsError = VariantError
"""A bad fault (an unknown axis); the message names it."""


# --- The matrix on the sweep's engine. -----------------------------------------------------


@dc.dataclass(frozen=True, kw_only=True)
class FaultTask:
    """One cell of the matrix; plain data only."""

    scenario_path: str
    axis: str
    level: object
    """A number, or a scenario name for ``near_singular_start``."""
    method: str
    seed: int
    """The trial's seed, also the attempt number of its stored record."""
    duration_s: float | None
    plant: str | None = None
    """``robot.plant`` for the trial (``dynamic`` or ``kinematic``); None: the scenario's."""
    estimator: str | None = None
    """The goal estimate every method reads (``filtered`` or ``raw``); None: each method's."""
    method_source: str = ""
    """The import string the worker resolves ``method`` from (``TrialTask.method_source``)."""
    split: str = DEFAULT_SPLIT
    """The seed split of ``seed`` (``dct_drake.sweep.split``); part of the stored identity."""


def make_tasks(scenario_path, methods, axes, *, attempts=1, seed=0, duration_s=None,
               plant=None, estimator=None, split=DEFAULT_SPLIT):
    """One task per method, axis level and attempt, with seed ``trial_seed(seed, split,
    attempt)`` (``seed + attempt`` on the dev split)."""
    from dct_drake.methods import method_source

    sources = {method: method_source(method) for method in methods}
    return [
        FaultTask(
            scenario_path=str(scenario_path), axis=axis, level=level, method=method,
            seed=trial_seed(seed, split, a), duration_s=duration_s, plant=plant,
            estimator=estimator, split=split,
            method_source="" if sources[method] == method else sources[method],
        )
        for axis, levels in axes.items()
        for level in levels
        for method in methods
        for a in range(attempts)
    ]


def trial_tasks(tasks):
    """The sweep's ``TrialTask`` of each cell, in order. The variant is the fault, then the
    plant, without the steps that leave the base scenario unchanged (``drop_neutral``): cells
    that are the same trial get one key, and the engine runs that trial once."""
    from dct_drake.scenario import load_scenario

    bases = {}
    trials = []
    for task in tasks:
        where = (task.scenario_path, task.duration_s)
        if where not in bases:
            (resolved,) = resolve_scenarios([(task.scenario_path, None)],
                                            duration_s=task.duration_s)
            loaded = load_scenario(task.scenario_path,
                                   overrides=duration_override(task.duration_s))
            bases[where] = resolved, loaded
        resolved, loaded = bases[where]
        variant = (("fault", task.axis, task.level),)
        if task.plant is not None:
            variant += (("plant", task.plant),)
        if task.estimator is not None:
            variant += (("set", "estimator", task.estimator),)
        trials.append(TrialTask(
            scenario_path=str(resolved.path), scenario=resolved.name,
            category=resolved.category, digest=resolved.digest, method=task.method,
            attempt=task.seed, seed=task.seed, duration_s=task.duration_s,
            variant=drop_neutral(loaded, variant), method_source=task.method_source,
            split=task.split,
        ))
    return trials


SAFETY_KEYS = (
    "max_measured_joint_speed_rad_s", "max_measured_speed_over_cap",
    "max_commanded_speed_over_cap", "measured_cap_violations", "commanded_cap_violations",
    "nan_measured", "nan_commanded",
)
"""The safety summary's entries that are columns of faults.csv."""


def fault_row(task, record, *, lost=""):
    """The faults.csv row (dict) of a cell from its trial's stored record (None: the trial
    was lost, for the reason ``lost``). A trial that raised has its ``error`` and
    ``traceback`` and no outcome columns."""
    row = {
        "method": task.method, "axis": task.axis, "level": task.level, "scenario": "",
        "plant": "", "estimator": "", "seed": task.seed, "error": "", "traceback": "",
    }
    if record is None:
        row["error"] = f"not run: {lost}"
        return row
    row["scenario"], row["plant"] = record["scenario"], record.get("plant", "")
    row["estimator"] = record.get("estimator", "")
    row["error"], row["traceback"] = record["error"], record.get("traceback", "")
    m = record["metrics"]
    if m is not None and not record["error"]:
        row.update(
            success=m["success"], settled=m["settled"],
            position_error_mm=m["position_error_mm"], collision=m["collision"],
            target_lost=m["target_lost"],
        )
        safety = record["safety"]
        for key in SAFETY_KEYS:
            row[key] = safety[key]
        row["nan_logged"] = record["nan_logged"]
        for reason, ticks in (safety["ticks"] or {}).items():
            row[f"ticks_{reason}"] = ticks
    row["wall_time_s"] = record["wall_time_s"]
    row["cpu_time_s"] = record.get("cpu_time_s")
    return row


def run_fault_task(task):
    """Runs one cell in this process (nothing stored); returns its faults.csv row."""
    (trial,) = trial_tasks([task])
    return fault_row(task, run_trial_task(trial))


@dc.dataclass(kw_only=True)
class FaultsSummary:
    """The totals over the matrix."""

    trials: int
    """Cells of the matrix (rows of faults.csv)."""
    errors: int
    nan: int
    """Non-finite samples: commanded, measured (plant rate) and every logged series."""
    cap_violations: int
    """Samples with a joint speed above its cap by more than 1 %, commanded or measured."""
    max_measured_speed_over_cap: float
    rows: list
    distinct: int = 0
    """Distinct trials behind the cells (a shared base trial is one)."""
    ran: int = 0
    """Trials simulated by this run (the others were stored already)."""
    cpu_time_s: float = 0.0
    """CPU time of the distinct trials (s)."""


def summarize(rows):
    def total(key):
        return sum(int(row.get(key) or 0) for row in rows)

    ratios = [row["max_measured_speed_over_cap"] for row in rows
              if row.get("max_measured_speed_over_cap") is not None]
    return FaultsSummary(
        trials=len(rows),
        errors=sum(1 for row in rows if row["error"]),
        nan=total("nan_logged") + total("nan_measured"),
        cap_violations=total("measured_cap_violations") + total("commanded_cap_violations"),
        max_measured_speed_over_cap=max(ratios, default=math.nan),
        rows=rows,
    )


def run_faults(tasks, *, workers=None, out_dir=DEFAULT_OUT, executor=None):
    """Runs the cells' trials on the sweep's engine (``executor``, by default a local pool of
    ``workers`` processes; 0 runs them here), resuming from the records in ``out_dir``;
    writes ``faults.csv`` and ``success_vs_fault.png`` there; returns a FaultsSummary."""
    out_dir = Path(out_dir)
    trials = trial_tasks(tasks)
    run = run_tasks(trials, out_dir=out_dir, executor=executor, workers=workers,
                    name="faults")
    rows = [fault_row(task, run.records.get(trial.key), lost=run.lost.get(trial.key, ""))
            for task, trial in zip(tasks, trials)]
    write_table(out_dir / "faults.csv", rows, exclude=("traceback",))
    write_figure(out_dir / "success_vs_fault.png", rows)
    summary = summarize(rows)
    summary.distinct, summary.ran = run.total, run.ran
    summary.cpu_time_s = sum(float(r.get("cpu_time_s") or 0.0) for r in run.records.values())
    return summary


def success_rates(rows):
    """``{axis: {method: [(level, rate), ...]}}``; an error row counts as a failure."""
    table = {}
    for row in rows:
        cell = table.setdefault(row["axis"], {}).setdefault(row["method"], {})
        ok, n = cell.get(row["level"], (0, 0))
        cell[row["level"]] = (ok + int(bool(row.get("success")) and not row["error"]), n + 1)
    return {
        axis: {m: [(lv, ok / n) for lv, (ok, n) in c.items()] for m, c in methods.items()}
        for axis, methods in table.items()
    }


def write_figure(path, rows):
    """Success rate against the fault level, one panel per axis, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = success_rates(rows)
    if not rates:
        return None
    cols = min(4, len(rates))
    nrows = math.ceil(len(rates) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.6 * cols, 3.0 * nrows), squeeze=False)
    for ax, (axis, methods) in zip(axes.flat, rates.items()):
        for j, (method, points) in enumerate(methods.items()):
            levels, values = zip(*points)
            if all(isinstance(level, str) for level in levels):
                ax.set_xticks(range(len(levels)), levels, rotation=20, fontsize="small")
                levels = range(len(levels))
            # Shrinking markers keep coinciding points of several methods visible.
            ax.plot(levels, [100 * v for v in values], marker="o", markersize=10 - j,
                    alpha=0.8, label=method)
        ax.set_xlabel(axis)
        ax.set_ylabel("success (%)")
        ax.set_ylim(-5, 105)
    for ax in list(axes.flat)[len(rates):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize="x-small")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


# --- Command line. -------------------------------------------------------------------------


def add_faults_arguments(parser):
    """Adds the ``dct-drake faults`` options to ``parser``."""
    parser.add_argument(
        "--methods", default=",".join(DEFAULT_METHODS),
        help="comma-separated methods, or 'all' (default: %(default)s)",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument(
        "--quick", action="store_true", help="a handful of trials: the worst level of 4 axes"
    )
    parser.add_argument(
        "--scenario", type=Path, default=None,
        help=f"base scenario YAML (default: the shipped {DEFAULT_SCENARIO})",
    )
    parser.add_argument("--attempts", type=int, default=1, help="seeds per level (default 1)")
    add_split_argument(parser)
    parser.add_argument(
        "--duration", type=float, default=DEFAULT_DURATION_S,
        help="simulated time per trial (s, default %(default)s)",
    )
    parser.add_argument("--workers", type=int, default=None, help="worker processes (0: none)")
    parser.add_argument(
        "--executor", choices=EXECUTORS, default="local",
        help="where trials run: 'local' (a process pool) or 'dask' (a Dask cluster at "
             "--address, else a local one), as for dct-drake bench (default: %(default)s)")
    parser.add_argument(
        "--address", default=None, metavar="tcp://HOST:PORT",
        help="the Dask scheduler of --executor dask")
    parser.add_argument(
        "--plant", choices=PLANT_MODES, default=None,
        help="arm model of every trial, overriding the scenario's robot.plant (default: the "
             "scenario's; the shipped one is dynamic)")
    parser.add_argument(
        "--estimator", choices=ESTIMATORS, default=None,
        help="the goal estimate every method reads (default: each method's own)")


MAX_WORKERS = 64


def _check_workers(args):
    if args.workers is not None and not 0 <= args.workers <= MAX_WORKERS:
        return "workers", f"{args.workers} is out of range; allowed [0, {MAX_WORKERS}]"
    return None


FAULTS_RANGES = [
    Bound("attempts", 1, 100, integer=True, why="seeds per level"),
    Bound("duration", 0.1, 60.0, "s", why="simulated time per trial"),
    Rule("workers", _check_workers, f"[0, {MAX_WORKERS}], or omitted"),
]
"""The ``faults`` flags' ranges (checked before any trial runs)."""


def faults_main(args):
    """``dct-drake faults``: runs the matrix, prints the totals; exit 0 when the matrix ran
    clean (no NaN, no cap violation, no error), 1 otherwise, 2 on bad input."""
    from dct_drake.sweep.plan import BenchError, parse_methods
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario

    def fail(field, problem):
        raise InputError(f"--{field}: {problem}")

    scenario = args.scenario or scenarios_dir() / DEFAULT_SCENARIO
    try:
        methods = parse_methods(args.methods)
        check_table(args, FAULTS_RANGES, fail)
        if not Path(scenario).is_file():
            fail("scenario", f"{scenario}: file not found")
        load_scenario(scenario)  # A bad base scenario is refused before any trial.
        check_output_dir("--out", args.out)
        executor = make_executor(args.executor, workers=args.workers, address=args.address)
    except (BenchError, InputError) as e:
        print(f"dct-drake faults: {e}", file=sys.stderr)
        return 2
    axes = QUICK_AXES if args.quick else FAULT_AXES
    tasks = make_tasks(scenario, methods, axes, attempts=args.attempts,
                       duration_s=args.duration, plant=args.plant, estimator=args.estimator,
                       split=getattr(args, "split", DEFAULT_SPLIT))
    start = time.perf_counter()
    try:
        summary = run_faults(tasks, out_dir=args.out, executor=executor)
    except (BenchError, OutputBusy) as e:  # e.g. a Dask scheduler out of reach, a busy --out
        print(f"dct-drake faults: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return report_interrupted("faults", args.out)
    except StoreError as e:  # E.g. a full disk.
        return report_store_error("faults", args.out, e)
    wall = time.perf_counter() - start
    print(
        f"faults: {summary.trials} trials ({summary.distinct} distinct, {summary.ran} run now) "
        f"in {wall:.0f} s ({summary.cpu_time_s:.0f} s CPU in the trials); "
        f"NaN {summary.nan}, "
        f"cap violations {summary.cap_violations} (> 1 % over), errors {summary.errors}; "
        f"max measured speed {summary.max_measured_speed_over_cap:.4f} of the cap"
    )
    print(f"wrote {Path(args.out) / 'faults.csv'} and {Path(args.out) / 'success_vs_fault.png'} "
          f"({getattr(args, 'split', DEFAULT_SPLIT)} split)")
    clean = summary.nan == 0 and summary.cap_violations == 0 and summary.errors == 0
    return 0 if clean else 1


def main(argv=None):
    parser = argparse.ArgumentParser(prog="dct-drake faults", description=__doc__)
    add_faults_arguments(parser)
    return faults_main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
