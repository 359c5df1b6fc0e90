"""The sweep's statistics over results rows: Table I per method, success by category, the
trials every method succeeded, and paired differences against a reference method, with
intervals that fit the design.

A row is a ``results.csv`` row as a dict of Python values (``store.record_to_row``). A trial is
identified across methods by ``(scenario, attempt)``: attempt ``a`` has the same seed, hence
the same disturbance and camera noise, for every method. Rows of one split only are paired
(``split``: a dev and a test attempt ``a`` are different trials).

Trials are correlated two ways: attempts of one scenario share its target motion and scene,
and attempt ``a`` of every scenario shares its camera noise (the trial seed is the scenario's
seed plus ``a``, every shipped scenario's seed is 0, and each frame's noise is drawn from that
seed and the frame's index). So the intervals of ``paired_difference`` resample scenarios and
attempts, each independently with replacement, a trial weighing the product of its scenario's
and its attempt's draws (``crossed_bootstrap_means``: the pigeonhole bootstrap of Owen (2007)
for a crossed design, mildly conservative); success is compared by McNemar's exact test on
the discordant trials (``mcnemar_exact``). A method is "first" on a metric only where its
interval against every other method excludes 0 in its favour (``first_on``).
"""
import dataclasses as dc
import math

import numpy as np

from dct_drake.suite import SCENARIO_CATEGORIES
from dct_drake.methods import METHOD_CATEGORIES
from dct_drake.sweep.split import DEFAULT_SPLIT, split_of
from dct_drake.sweep.store import ROW_KEYS

BASE_METRICS = frozenset({
    "success", "settled", "duration_s", "position_error_mm", "position_error_x_mm",
    "position_error_y_mm", "position_error_z_mm", "ape", "overshoot_oscillation", "band_exits",
    "overshoot_passes", "disturbance_end_s", "collision", "target_lost",
    "max_joint_speed_rad_s", "max_measured_joint_speed_rad_s", "realtime_factor",
    "sim_duration_s", "position_tolerance_m", "orientation_tolerance", "overshoot_band_m",
    # The trial's settings echoed in its record, not outcomes.
    "grasp_hold_s", "exit_cause_window_s", "metrics_version",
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


def split_of_rows(rows):
    """The one split of ``rows`` (``DEFAULT_SPLIT`` for none, or rows written before splits);
    raises ValueError when they mix splits, whose attempts are different trials."""
    splits = sorted({split_of(row) for row in rows})
    if len(splits) > 1:
        raise ValueError(f"the rows mix the splits {', '.join(splits)}: tabulate one split at "
                         "a time")
    return splits[0] if splits else DEFAULT_SPLIT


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
    reference; raises ValueError when ``rows`` hold no trial of ``reference`` or mix splits."""
    split_of_rows(rows)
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


# --- Paired differences, clustered by scenario. --------------------------------------------

PAIRED_METRICS = (
    "duration_s", "position_error_mm", "band_exits_controller", "overshoot_oscillation",
    "success")
"""The metrics of the paired-difference table, in its column order."""

SUCCESS_CONDITIONED = frozenset({
    "duration_s", "position_error_mm", "position_error_x_mm", "position_error_y_mm",
    "position_error_z_mm", "ape"})
"""Metrics Table I reports over successful trials only: on a failed trial the value is missing
(no settling time; an error that is not a grasp's), so a pair enters only when both trials
succeeded. Every other metric enters for trials that ran (did not raise) with a finite value;
``success`` for every paired trial (a trial that raised is a failure)."""

HIGHER_IS_BETTER = {
    "duration_s": False, "position_error_mm": False, "ape": False,
    "band_exits_controller": False, "band_exits": False, "overshoot_oscillation": False,
    "band_exits_after_disturbance": False, "goal_passes": False, "collision": False,
    "target_lost": False, "target_contact": False, "success": True, "settled": True,
    "tracking_error_mm": False, "tracking_error_max_mm": False,
}
"""Which way is better, per metric ``first_on`` knows; any other needs ``higher_is_better``."""


def metric_value(row, metric):
    """``row``'s value of ``metric`` as a float, or None where it does not count (see
    ``SUCCESS_CONDITIONED``): a trial that raised, a failed trial of a success-conditioned
    metric, a missing or non-finite value. ``success`` is 1.0 or 0.0 for every trial."""
    if metric == "success":
        return float(succeeded(row))
    if row.get("error") or (metric in SUCCESS_CONDITIONED and not succeeded(row)):
        return None
    value = row.get(metric)
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def paired_trials(rows, *, method, reference):
    """``(method row, reference row)`` of every trial (``trial_id``) both have, in trial order;
    raises ValueError when either has no trial or the rows mix splits."""
    split_of_rows(rows)
    mine = {trial_id(r): r for r in rows if r["method"] == method}
    theirs = {trial_id(r): r for r in rows if r["method"] == reference}
    for name, trials in ((method, mine), (reference, theirs)):
        if not trials:
            raise ValueError(f"method {name!r} has no trials")
    return [(mine[t], theirs[t]) for t in sorted(mine.keys() & theirs.keys())]


def cluster_bootstrap_means(values, clusters, *, n_boot, seed):
    """The mean of ``values`` over ``n_boot`` resamples of ``clusters`` (one label per value):
    each resample draws as many clusters as there are, with replacement, and every drawn
    cluster brings all its values, so the resample's mean is its drawn sums over its drawn
    counts. Deterministic for a given ``seed``; returns an (n_boot,) array."""
    values = np.asarray(values, dtype=float)
    _, index = np.unique(np.asarray(clusters), return_inverse=True)
    k = int(index.max()) + 1
    sums = np.bincount(index, weights=values, minlength=k)
    counts = np.bincount(index, minlength=k).astype(float)
    # How often each cluster is drawn in each resample: k draws among k equally likely.
    draws = np.random.default_rng(seed).multinomial(k, np.full(k, 1.0 / k), size=n_boot)
    return (draws @ sums) / (draws @ counts)


def crossed_bootstrap_means(values, rows, columns, *, n_boot, seed):
    """The mean of ``values`` over ``n_boot`` resamples of a crossed design: the labels of
    ``rows`` (e.g. scenarios) and of ``columns`` (attempts), one of each per value, are drawn
    independently, each as many times as it has labels, with replacement; a value weighs the
    product of its row's and its column's draw counts. With one column label this is
    ``cluster_bootstrap_means`` over the rows (the same draws for a given ``seed``). A
    resample whose drawn rows and columns meet in no value (possible only when values are
    missing from the grid) is drawn again. Deterministic for a given ``seed``; returns an
    (n_boot,) array.

    Written by hand: ``scipy.stats.bootstrap`` resamples independent observations (or
    paired ones), not the two crossed factors of this design, and it is two multinomials."""
    values = np.asarray(values, dtype=float)
    _, i = np.unique(np.asarray(rows), return_inverse=True)
    _, j = np.unique(np.asarray(columns), return_inverse=True)
    n_rows, n_columns = int(i.max()) + 1, int(j.max()) + 1
    rng = np.random.default_rng(seed)
    means = np.empty(0)
    while len(means) < n_boot:
        wanted = n_boot - len(means)
        row_draws = rng.multinomial(n_rows, np.full(n_rows, 1.0 / n_rows), size=wanted)
        column_draws = (rng.multinomial(n_columns, np.full(n_columns, 1.0 / n_columns),
                                        size=wanted) if n_columns > 1
                        else np.ones((wanted, 1), dtype=int))
        weights = (row_draws[:, i] * column_draws[:, j]).astype(float)
        total = weights.sum(axis=1)
        kept = total > 0
        means = np.concatenate([means, (weights[kept] @ values) / total[kept]])
    return means


def percentile_interval(samples, confidence):
    """The central ``confidence`` percentile interval of ``samples`` (low, high)."""
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(np.asarray(samples, dtype=float), [tail, 1.0 - tail])
    return float(low), float(high)


@dc.dataclass(frozen=True, kw_only=True)
class PairedDifference:
    """``metric`` of ``method`` minus ``reference``, paired trial by trial, with a bootstrap
    percentile interval over scenarios and attempts (``crossed_bootstrap_means``)."""

    method: str
    reference: str
    metric: str
    mean: float
    """Mean over the pairs of method minus reference (the metric's unit; for ``success`` a
    difference of success rates in [-1, 1]); NaN without pairs."""
    low: float
    """Interval bounds; NaN with fewer than 2 scenarios (one cannot show their spread)."""
    high: float
    confidence: float
    pairs: int
    """Trials both methods have a value of (``metric_value``)."""
    clusters: int
    """Scenarios among the pairs: what the bootstrap resamples, with the attempts."""
    attempts: int
    """Attempts among the pairs: the bootstrap's other factor."""
    dropped: int
    """Trials both methods have a row of, left out: a trial raised, a success-conditioned
    metric's trial failed, or a value is missing or not finite."""

    @property
    def excludes_zero(self):
        """Whether the interval lies on one side of 0 (False without an interval)."""
        return self.low > 0.0 or self.high < 0.0

    def in_favour(self, *, higher_is_better):
        """Whether the interval lies on ``method``'s better side of 0."""
        return self.low > 0.0 if higher_is_better else self.high < 0.0


def paired_difference(rows, *, method, reference, metric, n_boot=10000, seed=0,
                      confidence=0.95):
    """``metric`` of ``method`` minus ``reference`` over the trials both have a value of
    (``metric_value``: ``success`` over every paired trial, Dur. and PE over the trials both
    succeeded, other metrics over those both ran), with the percentile interval of
    ``n_boot`` resamples of scenarios and attempts (``crossed_bootstrap_means``, seeded by
    ``seed``). Raises ValueError for a method without trials, mixed splits, a confidence
    outside (0, 1) or ``n_boot`` < 1."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence {confidence} must be in (0, 1)")
    if n_boot < 1:
        raise ValueError(f"n_boot {n_boot} must be at least 1")
    trials = paired_trials(rows, method=method, reference=reference)
    differences, scenarios, attempts = [], [], []
    for mine, theirs in trials:
        a, b = metric_value(mine, metric), metric_value(theirs, metric)
        if a is not None and b is not None:
            differences.append(a - b)
            scenarios.append(mine["scenario"])
            attempts.append(int(mine["attempt"]))
    clusters = len(set(scenarios))
    mean = float(np.mean(differences)) if differences else math.nan
    low = high = math.nan
    if clusters >= 2:
        means = crossed_bootstrap_means(differences, scenarios, attempts, n_boot=n_boot,
                                        seed=seed)
        low, high = percentile_interval(means, confidence)
    return PairedDifference(
        method=method, reference=reference, metric=metric, mean=mean, low=low, high=high,
        confidence=confidence, pairs=len(differences), clusters=clusters,
        attempts=len(set(attempts)),
        dropped=len(trials) - len(differences),
    )


Z_95 = 1.96
"""The standard normal quantile of a central 95 % interval."""


def wilson_interval(successes, trials, z=Z_95):
    """The Wilson score interval (low, high) of a binomial proportion, in [0, 1]: unlike the
    normal one it stays inside [0, 1] and is not empty at 0 or ``trials`` successes, which
    small samples of a success rate often have. Raises ValueError without trials."""
    if trials <= 0:
        raise ValueError(f"trials {trials} must be at least 1")
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_p(b, c):
    """McNemar's exact two-sided p-value of ``b`` against ``c`` discordant trials:
    ``min(1, 2 P[X <= min(b, c)])``, X ~ Bin(b + c, 1/2); 1 when b + c = 0."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(b, c) + 1))
    return min(1.0, 2.0 * tail / 2**n)


@dc.dataclass(frozen=True, kw_only=True)
class McNemar:
    """Success of ``method`` against ``reference`` on the same trials: McNemar's exact test."""

    method: str
    reference: str
    pairs: int
    """Trials both methods have a row of."""
    b: int
    """Trials only ``method`` succeeded."""
    c: int
    """Trials only ``reference`` succeeded."""
    p_value: float


def mcnemar_exact(rows, *, method, reference):
    """McNemar's exact test of ``method``'s success against ``reference``'s over the paired
    trials (a trial that raised is a failure); see ``mcnemar_p``."""
    trials = paired_trials(rows, method=method, reference=reference)
    b = sum(1 for mine, theirs in trials if succeeded(mine) and not succeeded(theirs))
    c = sum(1 for mine, theirs in trials if succeeded(theirs) and not succeeded(mine))
    return McNemar(method=method, reference=reference, pairs=len(trials), b=b, c=c,
                   p_value=mcnemar_p(b, c))


def first_on(rows, *, method, metric, others=None, higher_is_better=None, n_boot=10000,
             seed=0, confidence=0.95):
    """Whether ``method`` is first on ``metric``: its paired interval against each of
    ``others`` (default: every other method in ``rows``) excludes 0 in its favour. False
    without others, or where an interval is missing. ``higher_is_better`` defaults to
    ``HIGHER_IS_BETTER[metric]``; raises ValueError for a metric not there."""
    if higher_is_better is None:
        if metric not in HIGHER_IS_BETTER:
            raise ValueError(f"metric {metric!r}: say whether higher is better")
        higher_is_better = HIGHER_IS_BETTER[metric]
    if others is None:
        others = _methods_of(rows, None)
    others = [m for m in others if m != method]
    return bool(others) and all(
        paired_difference(rows, method=method, reference=other, metric=metric, n_boot=n_boot,
                          seed=seed, confidence=confidence)
        .in_favour(higher_is_better=higher_is_better)
        for other in others)
