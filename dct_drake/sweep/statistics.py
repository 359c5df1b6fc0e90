"""The sweep's statistics over results rows: Table I per method, success by category, the
trials every method succeeded, and paired differences against a reference method.

A row is a ``results.csv`` row as a dict of Python values (``store.record_to_row``). A trial is
identified across methods by ``(scenario, attempt)``: attempt ``a`` has the same seed, hence
the same disturbance and camera noise, for every method.
"""

import dataclasses as dc
import math

from dct_drake.suite import SCENARIO_CATEGORIES
from dct_drake.methods import METHOD_CATEGORIES
from dct_drake.sweep.store import ROW_KEYS

BASE_METRICS = frozenset({
    "success", "settled", "duration_s", "position_error_mm", "position_error_x_mm",
    "position_error_y_mm", "position_error_z_mm", "ape", "overshoot_oscillation", "band_exits",
    "overshoot_passes", "disturbance_end_s", "collision", "target_lost",
    "max_joint_speed_rad_s", "max_measured_joint_speed_rad_s", "realtime_factor",
    "sim_duration_s", "position_tolerance_m", "orientation_tolerance", "overshoot_band_m",
})
"""The metric columns Table I has always had in its records; those it does not show stay in
results.csv only. Any other metric column present in the rows is an extra column of Table I."""

EXTRA_HEADERS = {
    "success_p5mm": "SR 5 mm (%)",
    "success_p15mm": "SR 15 mm (%)",
    "success_ape003": "SR APE .03 (%)",
    "success_ape008": "SR APE .08 (%)",
    "tracking_error_mm": "Track. err. (mm)",
    "tracking_error_max_mm": "Track. max (mm)",
    "band_exits_after_disturbance": "Exits after dist.",
    "goal_passes": "Goal passes",
    "band_exits_target": "Exits (target)",
    "band_exits_controller": "Exits (ctrl.)",
    "target_contact": "Contact (%)",
}
"""Table I headers of the extra metrics we know; any other extra is headed by its key."""


def trial_id(row):
    """The trial across methods: ``(scenario, attempt)``."""
    return (row["scenario"], int(row["attempt"]))


def succeeded(row):
    return bool(row["success"]) and not row["error"]


def mean_sd(values):
    """Mean and sample standard deviation (n - 1; 0 for one value; NaN, NaN for none)."""
    values = list(values)
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    mean = sum(values) / n
    if n == 1:
        return mean, 0.0
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))


def _methods_of(rows, methods):
    present = list(dict.fromkeys(row["method"] for row in rows))
    if methods is None:
        return present
    return [m for m in methods if m in present]


def common_successes(rows, *, methods=None):
    """The trial ids (``trial_id``) that every one of ``methods`` (default: all in ``rows``)
    ran and succeeded."""
    methods = _methods_of(rows, methods)
    common = None
    for method in methods:
        ok = {trial_id(r) for r in rows if r["method"] == method and succeeded(r)}
        common = ok if common is None else common & ok
    return common or set()


def extra_metrics(rows):
    """The extra metric columns present in ``rows`` (not ``BASE_METRICS``, some value not
    None), in row order: ``{key: "rate" | "mean"}``, "rate" for booleans."""
    extras = {}
    for row in rows:
        for key, value in row.items():
            if key in ROW_KEYS or key in BASE_METRICS or value is None or key in extras:
                continue
            if isinstance(value, bool):
                extras[key] = "rate"
            elif isinstance(value, (int, float)):
                extras[key] = "mean"
    return extras


@dc.dataclass(kw_only=True)
class MethodSummary:
    """One line of Table I."""

    method: str
    category: str
    attempts: int
    """Trials of the method, those that raised included."""
    scenarios: int
    successes: int
    errors: int
    duration_mean_s: float
    """Settling time over the method's successful trials (s); NaN without any."""
    duration_sd_s: float
    position_error_mean_mm: float
    """Final position error over the method's successful trials (mm); NaN without any."""
    position_error_sd_mm: float
    success_rate: float
    """Successes over attempts, in [0, 1]."""
    overshoot_oscillation_mean: float
    """Mean OS/OC count per trial over the trials that ran (not those that raised)."""
    common_trials: int = 0
    """Trials (scenario, attempt) that every method of the table succeeded."""
    common_duration_mean_s: float = math.nan
    """Settling time over the ``common_trials`` (s): the same trials for every method."""
    common_duration_sd_s: float = math.nan
    common_position_error_mean_mm: float = math.nan
    common_position_error_sd_mm: float = math.nan
    extras: dict = dc.field(default_factory=dict)
    """Per extra metric (``extra_metrics``): the mean per trial that ran and has it, or for a
    boolean the fraction True; NaN when no trial has it."""


def summarize(rows, *, methods=None):
    """Table I, one MethodSummary per method (in ``methods`` order, default first seen)."""
    methods = _methods_of(rows, methods)
    common = common_successes(rows, methods=methods)
    extras = extra_metrics(rows)
    summaries = []
    for method in methods:
        mine = [row for row in rows if row["method"] == method]
        ok = [row for row in mine if succeeded(row)]
        ran = [row for row in mine if not row["error"]]
        shared = [row for row in ok if trial_id(row) in common]
        dur_mean, dur_sd = mean_sd(float(row["duration_s"]) for row in ok)
        pe_mean, pe_sd = mean_sd(float(row["position_error_mm"]) for row in ok)
        common_dur = mean_sd(float(row["duration_s"]) for row in shared)
        common_pe = mean_sd(float(row["position_error_mm"]) for row in shared)
        extra_values = {}
        for key in extras:
            values = [float(row[key]) for row in ran if row.get(key) is not None]
            extra_values[key] = sum(values) / len(values) if values else math.nan
        summaries.append(
            MethodSummary(
                method=method,
                category=METHOD_CATEGORIES.get(method, "other"),
                attempts=len(mine),
                scenarios=len({row["scenario"] for row in mine}),
                successes=len(ok),
                errors=len(mine) - len(ran),
                duration_mean_s=dur_mean,
                duration_sd_s=dur_sd,
                position_error_mean_mm=pe_mean,
                position_error_sd_mm=pe_sd,
                success_rate=len(ok) / len(mine),
                overshoot_oscillation_mean=(
                    sum(int(row["overshoot_oscillation"]) for row in ran) / len(ran)
                    if ran else math.nan
                ),
                common_trials=len(common),
                common_duration_mean_s=common_dur[0],
                common_duration_sd_s=common_dur[1],
                common_position_error_mean_mm=common_pe[0],
                common_position_error_sd_mm=common_pe[1],
                extras=extra_values,
            )
        )
    return summaries


def success_by_category(rows, *, methods=None):
    """``{category: {method: (successes, attempts)}}``, categories in table order."""
    if methods is None:
        methods = list(dict.fromkeys(row["method"] for row in rows))
    present = list(dict.fromkeys(row["category"] for row in rows))
    categories = [c for c in SCENARIO_CATEGORIES if c in present]
    categories += [c for c in present if c not in categories]
    table = {}
    for category in categories:
        table[category] = {}
        for method in methods:
            mine = [r for r in rows if r["category"] == category and r["method"] == method]
            if mine:
                table[category][method] = (sum(1 for r in mine if succeeded(r)), len(mine))
    return table


@dc.dataclass(kw_only=True)
class Comparison:
    """A method against the reference method, paired trial by trial (same scenario, attempt,
    seed). Differences are method minus reference."""

    method: str
    reference: str
    trials: int
    """Trials both methods have a row for."""
    success_rate: float
    """The method's successes over ``trials``."""
    reference_success_rate: float
    both_succeeded: int
    """Trials both succeeded: the pairs of the Dur. and PE differences."""
    duration_delta_mean_s: float
    duration_delta_sd_s: float
    position_error_delta_mean_mm: float
    position_error_delta_sd_mm: float
    overshoot_oscillation_delta: float
    """Mean OS/OC difference per trial over the trials both ran."""


def compare_to_reference(rows, reference, *, methods=None):
    """One ``Comparison`` per method of ``methods`` (default: all in ``rows``) but the
    reference; raises ValueError when ``rows`` hold no trial of ``reference``."""
    methods = _methods_of(rows, methods)
    by_id = {trial_id(r): r for r in rows if r["method"] == reference}
    if not by_id:
        raise ValueError(f"reference method {reference!r} has no trials")
    comparisons = []
    for method in methods:
        if method == reference:
            continue
        pairs = [(r, by_id[trial_id(r)]) for r in rows
                 if r["method"] == method and trial_id(r) in by_id]
        if not pairs:
            continue
        both = [(r, ref) for r, ref in pairs if succeeded(r) and succeeded(ref)]
        ran = [(r, ref) for r, ref in pairs if not r["error"] and not ref["error"]]
        dur = mean_sd(float(r["duration_s"]) - float(ref["duration_s"]) for r, ref in both)
        pe = mean_sd(float(r["position_error_mm"]) - float(ref["position_error_mm"])
                     for r, ref in both)
        comparisons.append(
            Comparison(
                method=method,
                reference=reference,
                trials=len(pairs),
                success_rate=sum(succeeded(r) for r, _ in pairs) / len(pairs),
                reference_success_rate=sum(succeeded(ref) for _, ref in pairs) / len(pairs),
                both_succeeded=len(both),
                duration_delta_mean_s=dur[0],
                duration_delta_sd_s=dur[1],
                position_error_delta_mean_mm=pe[0],
                position_error_delta_sd_mm=pe[1],
                overshoot_oscillation_delta=(
                    sum(int(r["overshoot_oscillation"]) - int(ref["overshoot_oscillation"])
                        for r, ref in ran) / len(ran) if ran else math.nan
                ),
            )
        )
    return comparisons
