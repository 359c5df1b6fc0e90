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

``--to-break`` searches instead, per method and axis of ``BREAK_AXES``, for the breaking
point: the lowest level whose success rate over N attempts (N >= 10, the same seeds for every
method and level) is below 90 % (``dct_drake.sweep.breaking``: a ladder up to the axis's
maximum, then bisection). Each round of levels is a batch of trials on the same engine and
store, so an interrupted search resumes and takes the same decisions; it writes
``breaking_points.csv``, ``breaking_levels.csv`` and ``breaking_points.png``.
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
from dct_drake.sweep.cli import report_interrupted, report_store_error, sigterm_interrupts
from dct_drake.sweep import breaking
from dct_drake.sweep.breaking import Axis
from dct_drake.sweep.split import DEFAULT_SPLIT, add_split_argument, trial_seed
from dct_drake.sweep.store import (
    OutputBusy, StoreError, locked_out_dir, save_figure, write_atomically, write_table)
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

EXTRINSIC_ANGLE_PER_M_RAD = math.radians(1.0) / 0.003
"""The hand-eye rotation error of ``extrinsic_bias_m`` per metre of its translation error
(rad/m): 1 deg per 3 mm, a calibration that is off in both together."""

SET_FAULTS = ("learned_sigma_px", "learned_correlation", "extrinsic_bias_m")
"""Fault axes made of ``("set", field, value)`` steps rather than an ``apply_fault``
transform."""


def fault_steps(axis, level):
    """The variant steps of fault ``axis`` at ``level``: ``("fault", axis, level)`` for an
    ``apply_fault`` axis; for ``learned_sigma_px`` and ``learned_correlation`` the
    ``learned_keypoints`` profile with its ``sigma_px`` (px) or AR(1) ``correlation`` at
    ``level``; for ``extrinsic_bias_m`` the hand-eye error ``level`` m with its angle
    (``EXTRINSIC_ANGLE_PER_M_RAD``), none at 0."""
    if axis in ("learned_sigma_px", "learned_correlation"):
        field = "sigma_px" if axis == "learned_sigma_px" else "correlation"
        return (("profile", "learned_keypoints"),
                ("set", f"perception.learned_keypoints.{field}", level))
    if axis == "extrinsic_bias_m":
        position, angle = ("null", "null") if float(level) == 0 else (
            level, round(float(level) * EXTRINSIC_ANGLE_PER_M_RAD, 6))
        return (("set", "perception.noise.extrinsic_bias_position_m", position),
                ("set", "perception.noise.extrinsic_bias_angle_rad", angle))
    return (("fault", axis, level),)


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
    """The sweep's ``TrialTask`` of each cell, in order. The variant is the fault
    (``fault_steps``), then the plant, without the steps that leave the base scenario
    unchanged (``drop_neutral``): cells that are the same trial get one key, and the engine
    runs that trial once."""
    from dct_drake.scenario import load_scenario

    bases, kept = {}, {}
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
        variant = fault_steps(task.axis, task.level)
        if task.plant is not None:
            variant += (("plant", task.plant),)
        if task.estimator is not None:
            variant += (("set", "estimator", task.estimator),)
        if (where, variant) not in kept:  # The attempts of a cell share its variant.
            kept[where, variant] = drop_neutral(loaded, variant)
        trials.append(TrialTask(
            scenario_path=str(resolved.path), scenario=resolved.name,
            category=resolved.category, digest=resolved.digest, method=task.method,
            attempt=task.seed, seed=task.seed, duration_s=task.duration_s,
            variant=kept[where, variant], method_source=task.method_source,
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


# --- To the breaking point (``--to-break``). -----------------------------------------------

BREAK_AXES = {axis.name: axis for axis in (
    Axis(name="dropout_rate", zero=0.0, start=0.25, maximum=0.95, growth="toward_max"),
    Axis(name="latency_s", zero=0.03, start=0.05, maximum=0.5, unit="s"),
    Axis(name="outlier_rate", zero=0.0, start=0.1, maximum=0.5),
    Axis(name="pixel_sigma_px", zero=0.5, start=1.0, maximum=10.0, unit="px"),
    Axis(name="learned_sigma_px", start=1.5, maximum=20.0, unit="px"),
    Axis(name="learned_correlation", start=0.5, maximum=0.99, growth="toward_max"),
    Axis(name="target_speed_x_limit", zero=0.0, start=0.5, maximum=4.0),
    Axis(name="target_step_m", zero=0.0, start=0.02, maximum=0.32, unit="m"),
    Axis(name="extrinsic_bias_m", zero=0.0, start=0.002, maximum=0.03, unit="m"),
)}
"""The axes of ``--to-break``, each from its zero (the shipped base scenario's own value: no
dropouts, its 30 ms latency and 0.5 px noise, no extra motion, an exact calibration; so the
zero levels are one trial, shared) up to its maximum. The learned detector's axes have no
zero: their base is another profile (``learned_keypoints`` at its defaults, 3 px and 0.8)."""

MIN_BREAK_ATTEMPTS = 10
"""Fewest attempts per level of ``--to-break``: with fewer, one failure is already below 90 %."""


@dc.dataclass(kw_only=True)
class BreakSummary:
    """What a ``--to-break`` search found and ran."""

    points: dict
    """``{(method, axis): BreakingPoint}`` of every search that finished, in search order."""
    incomplete: dict
    """``{(method, axis): why}`` of the searches stopped by trials that were not run (a broken
    worker, or ``stored_only``): a re-run resumes them."""
    partial: dict = dc.field(default_factory=dict)
    """``{(method, axis): breaking.SearchState}`` of the incomplete searches: the levels
    tested so far, the highest passing and the lowest failing one."""
    rows: list
    """The faults.csv-like row of every trial the searches read (``fault_row``)."""
    distinct: int = 0
    ran: int = 0
    rounds: int = 0


def run_to_break(scenario_path, methods, axes, *, attempts=MIN_BREAK_ATTEMPTS, seed=0,
                 duration_s=None, plant=None, estimator=None, split=DEFAULT_SPLIT,
                 out_dir=DEFAULT_OUT, executor=None, workers=None, stored_only=False):
    """Searches the breaking point of every method on every axis of ``axes`` (names of
    ``BREAK_AXES``), ``attempts`` trials per level (seeds ``trial_seed(seed, split, a)``, the
    same for every method and level), and writes ``breaking_points.csv`` (and its table,
    ``breaking_points.md``), ``breaking_levels.csv`` and ``breaking_points.png`` to
    ``out_dir``; returns a BreakSummary.

    The searches run in lockstep: each round gathers the next level of every unfinished
    search and runs those trials in one ``run_tasks`` batch (stored under ``OUT/trials``;
    equal trials, e.g. the shared zero level, run once). The decisions depend on the stored
    outcomes only, so a re-run after an interruption replays the rounds from the store and
    goes on where it stopped. A trial that raised counts as a failure. ``stored_only``: run
    nothing, replay the store and report how far each search got (an unfinished search is
    incomplete, with its bracket so far)."""
    out_dir = Path(out_dir)
    cells = [(method, axis) for method in methods for axis in axes]
    outcomes = {cell: {} for cell in cells}
    incomplete, rows, keys = {}, {}, set()
    summary = BreakSummary(points={}, incomplete=incomplete, rows=[])
    with locked_out_dir(out_dir):
        while True:
            wanted = {}
            for cell in cells:
                if cell not in incomplete:
                    level = breaking.next_level(BREAK_AXES[cell[1]], outcomes[cell])
                    if level is not None:
                        wanted[cell] = level
            if not wanted:
                break
            summary.rounds += 1
            tasks = {cell: make_tasks(scenario_path, [cell[0]], {cell[1]: (level,)},
                                      attempts=attempts, seed=seed, duration_s=duration_s,
                                      plant=plant, estimator=estimator, split=split)
                     for cell, level in wanted.items()}
            batch = trial_tasks([task for cell_tasks in tasks.values() for task in cell_tasks])
            trials = {cell: batch[k * attempts:(k + 1) * attempts]
                      for k, cell in enumerate(tasks)}
            run = run_tasks(batch, out_dir=out_dir, executor=executor, workers=workers,
                            name="faults --to-break", lock=False, stored_only=stored_only)
            summary.ran += run.ran
            for cell, level in wanted.items():
                lost = [run.lost.get(t.key, "not run") for t in trials[cell]
                        if t.key not in run.records]
                if lost:
                    incomplete[cell] = (f"{len(lost)} trial(s) at level {level} not run: "
                                        f"{lost[0]}")
                    continue
                cell_rows = [fault_row(task, run.records[trial.key])
                             for task, trial in zip(tasks[cell], trials[cell])]
                outcomes[cell][level] = (
                    sum(bool(row.get("success")) and not row["error"] for row in cell_rows),
                    len(cell_rows))
                for task, trial, row in zip(tasks[cell], trials[cell], cell_rows):
                    keys.add(trial.key)
                    rows[(task.method, task.axis, task.level, task.seed)] = row
    summary.points = {cell: breaking.breaking_point(BREAK_AXES[cell[1]], outcomes[cell])
                      for cell in cells if cell not in incomplete}
    summary.partial = {cell: breaking.search_state(BREAK_AXES[cell[1]], outcomes[cell])
                       for cell in incomplete}
    summary.rows, summary.distinct = list(rows.values()), len(keys)
    point_rows = breaking_point_rows(summary, methods, axes)
    write_table(out_dir / "breaking_points.csv", point_rows)
    write_table(out_dir / "breaking_levels.csv", breaking_level_rows(summary))
    write_atomically(out_dir / "breaking_points.md", lambda tmp: Path(tmp).write_text(
        breaking_points_markdown(point_rows)))
    write_breaking_figure(out_dir / "breaking_points.png", summary, methods, axes)
    return summary


def _level_columns(prefix, outcome):
    if outcome is None:
        return {f"{prefix}_level": None, f"{prefix}_successes": None,
                f"{prefix}_trials": None, f"{prefix}_sr": None, f"{prefix}_sr_low": None,
                f"{prefix}_sr_high": None}
    return {f"{prefix}_level": outcome.level, f"{prefix}_successes": outcome.successes,
            f"{prefix}_trials": outcome.trials, f"{prefix}_sr": round(outcome.rate, 4),
            f"{prefix}_sr_low": round(outcome.low, 4),
            f"{prefix}_sr_high": round(outcome.high, 4)}


def breaking_result(point):
    """The one-line reading of a BreakingPoint, e.g. ``breaks at 0.3 (passes 0.275)``,
    ``breaks at 0.03, the first level``, ``not broken up to 0.5``."""
    if not point.broken:
        return f"not broken up to {point.maximum:g}"
    if point.passing is None:
        return f"breaks at {point.breaking.level:g}, the first level"
    return f"breaks at {point.breaking.level:g} (passes {point.passing.level:g})"


def breaking_point_rows(summary, methods, axes):
    """The rows of ``breaking_points.csv``: per method and axis the breaking level (the first
    failing one; empty when not broken) and the last passing level, each with its successes,
    trials, success rate and 95 % Wilson interval, and the levels and trials the search
    ran."""
    rows = []
    for method in methods:
        for axis in axes:
            cell = (method, axis)
            row = {"method": method, "axis": axis, "unit": BREAK_AXES[axis].unit,
                   "maximum": BREAK_AXES[axis].maximum}
            point = summary.points.get(cell)
            if point is None:
                state = summary.partial.get(cell)
                row.update(result=f"incomplete: {summary.incomplete[cell]}", broken=None)
                if state is not None:
                    row.update(_level_columns("breaking", state.failing))
                    row.update(_level_columns("passing", state.passing))
                    row.update(levels_tested=len(state.tested),
                               trials=sum(t.trials for t in state.tested))
                rows.append(row)
                continue
            row.update(result=breaking_result(point), broken=point.broken)
            row.update(_level_columns("breaking", point.breaking))
            row.update(_level_columns("passing", point.passing))
            row.update(levels_tested=len(point.tested),
                       trials=sum(t.trials for t in point.tested))
            rows.append(row)
    return rows


def breaking_points_markdown(rows):
    """``breaking_points.csv``'s rows (dicts; the CSV's strings or the numbers) as a Markdown
    table: a row per axis, a column per method (in the rows' order). A cell is the breaking
    level (the lowest tested with success below 90 %) and, in parentheses, the last level
    that passed; "> max" when the maximum passed; "0 (first)" when the first level tested
    already failed; for a search not finished, "incomplete" and what it found so far
    ("passes 0.1", "passes 0.1, fails 0.4")."""
    def number(value):
        return None if value in (None, "") else float(value)

    def cell(row):
        breaking, passing = number(row.get("breaking_level")), number(row.get("passing_level"))
        if str(row.get("result", "")).startswith("incomplete"):
            found = ([] if passing is None else [f"passes {passing:g}"]) + (
                [] if breaking is None else [f"fails {breaking:g}"])
            return "incomplete" + (f": {', '.join(found)}" if found else "")
        if breaking is None:
            return f"> {number(row['maximum']):g}"
        return f"{breaking:g} ({'first' if passing is None else f'{passing:g}'})"

    methods = list(dict.fromkeys(row["method"] for row in rows))
    axes = list(dict.fromkeys(row["axis"] for row in rows))
    by_cell = {(row["method"], row["axis"]): row for row in rows}
    lines = ["| axis | " + " | ".join(f"`{m}`" for m in methods) + " |",
             "|---|" + "---:|" * len(methods)]
    for axis in axes:
        unit = next(row.get("unit", "") for row in rows if row["axis"] == axis)
        name = f"{axis} ({unit})" if unit else axis
        lines.append(f"| {name} | " + " | ".join(
            cell(by_cell[(m, axis)]) if (m, axis) in by_cell else "" for m in methods) + " |")
    return "\n".join(lines) + "\n"


def breaking_level_rows(summary):
    """The rows of ``breaking_levels.csv``: every level each search tested, in test order,
    with its successes, trials, success rate, Wilson interval, whether it passed and whether
    its search finished."""
    searches = [(cell, point.tested, True) for cell, point in summary.points.items()] + [
        (cell, state.tested, False) for cell, state in summary.partial.items()]
    return [
        {"method": method, "axis": axis, "order": k, "level": t.level,
         "successes": t.successes, "trials": t.trials, "sr": round(t.rate, 4),
         "sr_low": round(t.low, 4), "sr_high": round(t.high, 4), "passed": t.passed,
         "search_finished": finished}
        for (method, axis), tested, finished in searches
        for k, t in enumerate(tested)
    ]


def write_breaking_figure(path, summary, methods, axes):
    """The breaking level of each method on each axis, as a fraction of the axis's maximum:
    a dot at the breaking level with a line from the last passing one, a triangle at 1 for
    "not broken up to the maximum"; for an unfinished search, an open circle at its highest
    passing level so far (a dotted line to its lowest failing one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 1.0 + len(axes) * (0.25 + 0.07 * len(methods))))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    offsets = [0.0] if len(methods) == 1 else [
        0.7 * (j / (len(methods) - 1) - 0.5) for j in range(len(methods))]
    for i in range(1, len(axes)):
        ax.axhline(i - 0.5, color="0.85", lw=0.8)
    for j, method in enumerate(methods):
        color = colors[j % len(colors)]
        for i, axis in enumerate(axes):
            point = summary.points.get((method, axis))
            y = i + offsets[j]
            state = summary.partial.get((method, axis))
            if point is None and state is not None and state.passing is not None:
                maximum = BREAK_AXES[axis].maximum
                x = state.passing.level / maximum
                if state.failing is not None:
                    ax.plot([x, state.failing.level / maximum], [y, y], color=color, lw=1.0,
                            linestyle=":")
                ax.plot([x], [y], marker="o", markerfacecolor="none", color=color,
                        markersize=6, linestyle="none")
            if point is None:
                continue
            if not point.broken:
                ax.plot([1.0], [y], marker=">", color=color, markersize=7, linestyle="none")
                continue
            x = point.breaking.level / point.maximum
            if point.passing is not None:
                ax.plot([point.passing.level / point.maximum, x], [y, y], color=color, lw=1.5)
            ax.plot([x], [y], marker="o", color=color, markersize=6, linestyle="none")
        ax.plot([], [], marker="s", color=color, linestyle="none", label=method)
    ax.plot([], [], marker="o", color="gray", linestyle="-", label="breaks (from last pass)")
    ax.plot([], [], marker=">", color="gray", linestyle="none", label="not broken up to max")
    if summary.partial:
        ax.plot([], [], marker="o", markerfacecolor="none", color="gray", linestyle=":",
                label="unfinished: passes so far")
    ax.set_yticks(range(len(axes)), [
        f"{axis}\n(max {BREAK_AXES[axis].maximum:g} {BREAK_AXES[axis].unit})".replace(" )", ")")
        for axis in axes], fontsize="small")
    ax.set_ylim(len(axes) - 0.5, -0.5)
    ax.set_xlim(-0.02, 1.05)
    ax.set_xlabel("breaking level / axis maximum (success < 90 %)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize="x-small", loc="center left", bbox_to_anchor=(1.01, 0.5))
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
    parser.add_argument(
        "--attempts", type=int, default=None,
        help=f"seeds per level (default 1; with --to-break {MIN_BREAK_ATTEMPTS}, and no fewer)")
    parser.add_argument(
        "--to-break", action="store_true",
        help="search each method's breaking point on each axis (success below 90 %% over "
             "--attempts seeds; a ladder of levels, then bisection) instead of the matrix; "
             "writes breaking_points.csv and breaking_points.png; kinematic arm by default")
    parser.add_argument(
        "--axes", default=None,
        help="comma-separated fault axes (default: every axis of the matrix, or with "
             f"--to-break: {', '.join(BREAK_AXES)})")
    parser.add_argument(
        "--stored-only", action="store_true",
        help="with --to-break: run no trial; replay the searches over what --out holds and "
             "write their tables so far (an unfinished search is 'incomplete', with the "
             "levels it passed and failed)")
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
        help="arm model of every trial, overriding the scenario's robot.plant (default: "
             "kinematic, the fast one; dynamic: the PD-tracked arm, whose measured joint "
             "speeds the cap check then reads)")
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


def parse_axes(text, known):
    """The axis list of ``--axes`` (comma-separated names of ``known``); raises InputError
    for an unknown or an empty one."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        problem = f"unknown axis {', '.join(map(repr, unknown))}" if unknown else "empty"
        raise InputError(f"--axes: {problem}; choose from {', '.join(known)}")
    return list(dict.fromkeys(names))


def faults_main(args):
    """``dct-drake faults``: runs the matrix (or with ``--to-break`` the breaking-point
    search), prints the totals; exit 0 when it ran clean (no NaN, no cap violation, no error,
    every search finished), 1 otherwise, 2 on bad input."""
    from dct_drake.sweep.plan import BenchError, parse_methods
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario

    def fail(field, problem):
        raise InputError(f"--{field}: {problem}")

    to_break = getattr(args, "to_break", False)
    if args.attempts is None:
        args = argparse.Namespace(
            **{**vars(args), "attempts": MIN_BREAK_ATTEMPTS if to_break else 1})
    scenario = args.scenario or scenarios_dir() / DEFAULT_SCENARIO
    try:
        methods = parse_methods(args.methods)
        check_table(args, FAULTS_RANGES, fail)
        if to_break and args.attempts < MIN_BREAK_ATTEMPTS:
            fail("attempts", f"{args.attempts} is too few for --to-break; at least "
                             f"{MIN_BREAK_ATTEMPTS} (with fewer one failure is below 90 %)")
        if to_break and args.quick:
            fail("quick", "not with --to-break (choose the axes with --axes)")
        if getattr(args, "stored_only", False) and not to_break:
            fail("stored-only", "only with --to-break (the matrix's tables come with its run)")
        known = BREAK_AXES if to_break else QUICK_AXES if args.quick else FAULT_AXES
        axes = list(known) if getattr(args, "axes", None) is None else parse_axes(
            args.axes, known)
        if not Path(scenario).is_file():
            fail("scenario", f"{scenario}: file not found")
        load_scenario(scenario)  # A bad base scenario is refused before any trial.
        check_output_dir("--out", args.out)
        executor = make_executor(args.executor, workers=args.workers, address=args.address)
    except (BenchError, InputError) as e:
        print(f"dct-drake faults: {e}", file=sys.stderr)
        return 2
    split = getattr(args, "split", DEFAULT_SPLIT)
    start = time.perf_counter()
    try:
        with sigterm_interrupts():
            if to_break:
                summary = run_to_break(
                    scenario, methods, axes, attempts=args.attempts,
                    duration_s=args.duration, plant=args.plant or "kinematic",
                    estimator=args.estimator, split=split, out_dir=args.out,
                    executor=executor, stored_only=getattr(args, "stored_only", False))
            else:
                tasks = make_tasks(scenario, methods, {axis: known[axis] for axis in axes},
                                   attempts=args.attempts, duration_s=args.duration,
                                   plant=args.plant or "kinematic",
                                   estimator=args.estimator, split=split)
                summary = run_faults(tasks, out_dir=args.out, executor=executor)
    except (BenchError, OutputBusy) as e:  # e.g. a Dask scheduler out of reach, a busy --out
        print(f"dct-drake faults: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:  # Terminated too.
        return report_interrupted("faults", args.out, interrupt)
    except StoreError as e:  # E.g. a full disk.
        return report_store_error("faults", args.out, e)
    wall = time.perf_counter() - start
    if to_break:
        return _report_to_break(summary, methods, axes, wall=wall, out_dir=Path(args.out),
                                split=split)
    print(
        f"faults: {summary.trials} trials ({summary.distinct} distinct, {summary.ran} run now) "
        f"in {wall:.0f} s ({summary.cpu_time_s:.0f} s CPU in the trials); "
        f"NaN {summary.nan}, "
        f"cap violations {summary.cap_violations} (> 1 % over), errors {summary.errors}; "
        f"max measured speed {summary.max_measured_speed_over_cap:.4f} of the cap"
    )
    print(f"wrote {Path(args.out) / 'faults.csv'} and {Path(args.out) / 'success_vs_fault.png'} "
          f"({split} split)")
    clean = summary.nan == 0 and summary.cap_violations == 0 and summary.errors == 0
    return 0 if clean else 1


def _report_to_break(summary, methods, axes, *, wall, out_dir, split):
    """Prints a ``--to-break`` search's totals and one line per method and axis; returns the
    exit code."""
    totals = summarize(summary.rows)
    print(
        f"faults --to-break: {len(methods)} method(s) x {len(axes)} axis(es) in "
        f"{summary.rounds} round(s), {summary.distinct} distinct trials ({summary.ran} run "
        f"now) in {wall:.0f} s; NaN {totals.nan}, cap violations {totals.cap_violations} "
        f"(> 1 % over), errors {totals.errors}")
    for (method, axis), point in summary.points.items():
        shown = point.breaking if point.broken else point.passing
        print(f"  {method} {axis}: {breaking_result(point)} [SR {shown.successes}/"
              f"{shown.trials}, 95 % CI {100 * shown.low:.0f}-{100 * shown.high:.0f} %]")
    for (method, axis), why in summary.incomplete.items():
        state = summary.partial.get((method, axis))
        found = "" if state is None else "".join(
            f"; {word} {outcome.level:g} ({outcome.successes}/{outcome.trials})"
            for word, outcome in (("passes", state.passing), ("fails", state.failing))
            if outcome is not None)
        print(f"  {method} {axis}: incomplete: {why}{found}")
    print(f"wrote {out_dir / 'breaking_points.csv'}, {out_dir / 'breaking_levels.csv'} and "
          f"{out_dir / 'breaking_points.png'} ({split} split)")
    clean = totals.nan == 0 and totals.cap_violations == 0 and totals.errors == 0
    return 0 if clean and not summary.incomplete else 1


def main(argv=None):
    parser = argparse.ArgumentParser(prog="dct-drake faults", description=__doc__)
    add_faults_arguments(parser)
    return faults_main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
