"""The sweep's Markdown tables: Table I, success by category, and against a reference method
an ablation table and the paired differences with their intervals.

``python -m dct_drake.sweep tables OUT/results.csv [--reference METHOD] [--split SPLIT]``
prints them again from a results.csv (e.g. a kept one, written before a table column existed).
"""

import argparse
import dataclasses as dc
import math
import sys

from dct_drake.sweep.split import DEV, SPLIT_HELP, SPLITS, TEST_SEED_OFFSET, split_of
from dct_drake.sweep.statistics import (
    EXTRA_HEADERS, HIGHER_IS_BETTER, PAIRED_METRICS, compare_to_reference, extra_metrics,
    crossed_bootstrap_means, first_on, mcnemar_exact, metric_value, paired_difference,
    percentile_interval, split_of_rows, success_by_category, summarize)


@dc.dataclass(frozen=True, kw_only=True)
class PairedColumn:
    """How the paired-difference table shows a metric."""

    header: str
    name: str
    """The metric's short name in the notes."""
    scale: float = 1.0
    """Shown value per metric unit (100 for a rate shown in percentage points)."""
    digits: int = 2


PAIRED_COLUMNS = {
    "duration_s": PairedColumn(header="Δ Dur. (s)", name="Dur."),
    "position_error_mm": PairedColumn(header="Δ PE (mm)", name="PE"),
    "band_exits_controller": PairedColumn(header="Δ Exits (ctrl.)", name="Exits (ctrl.)"),
    "overshoot_oscillation": PairedColumn(header="Δ OS/OC", name="OS/OC"),
    "success": PairedColumn(header="Δ SR (pp)", name="SR", scale=100.0, digits=1),
}
"""The paired metrics' columns; another metric is headed by its key."""


def _pm(mean, sd, digits):
    return "-" if math.isnan(mean) else f"{mean:.{digits}f} ± {sd:.{digits}f}"


def _signed_pm(mean, sd, digits):
    return "-" if math.isnan(mean) else f"{mean:+.{digits}f} ± {sd:.{digits}f}"


def _signed(value, digits):
    return "-" if math.isnan(value) else f"{value:+.{digits}f}"


def _number(value, digits):
    return "-" if math.isnan(value) else f"{value:.{digits}f}"


def format_table_one(rows, *, methods=None):
    """Markdown lines of Table I with its definitions (extra metric columns when present)."""
    summaries = summarize(rows, methods=methods)
    extras = extra_metrics(rows)
    headers = ["Method", "Cat.", "Att.", "Scen.", "Dur. (s)", "PE (mm)", "SR (%)", "OS/OC",
               "Dur. ∩ (s)", "PE ∩ (mm)", "n ∩"]
    headers += [EXTRA_HEADERS.get(key, key) for key in extras]
    lines = [
        "| " + " | ".join(headers) + " |",
        "|---|---|" + "---:|" * (len(headers) - 2),
    ]
    for s in summaries:
        cells = [
            s.method, s.category, str(s.attempts), str(s.scenarios),
            _pm(s.duration_mean_s, s.duration_sd_s, 1),
            _pm(s.position_error_mean_mm, s.position_error_sd_mm, 1),
            f"{100 * s.success_rate:.0f}",
            _number(s.overshoot_oscillation_mean, 1),
            _pm(s.common_duration_mean_s, s.common_duration_sd_s, 1),
            _pm(s.common_position_error_mean_mm, s.common_position_error_sd_mm, 1),
            str(s.common_trials),
        ]
        for key, kind in extras.items():
            value = s.extras[key]
            cells.append(_number(100 * value, 0) if kind == "rate" else _number(value, 2))
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Att.: trials per method (scenarios x attempts); Scen.: scenarios. Dur.: settling time "
        "(s, mean ± sample sd) and PE: final position error (mean |p_WGoal - p_WG| over the "
        "last second, mm), both over the successful trials only, as the paper reports them for "
        "successful grasps ('-' when none succeeded). SR: successful trials over all attempts "
        "(settled within tolerance, no collision, target never lost; a trial that raised counts "
        "as a failure). OS/OC: mean overshoot/oscillation count per trial over the trials that "
        "ran. Dur. ∩ and PE ∩: the same over the n ∩ trials (scenario, attempt) that every "
        "method of this table succeeded, so that no method's average leaves out the trials "
        "another one failed. Attempt a of a scenario has the same seed for every method (see "
        "Split).",
    ]
    if extras:
        described = ", ".join(
            f"{EXTRA_HEADERS.get(key, key)}: {'% of trials with' if kind == 'rate' else 'mean'}"
            f" `{key}`" for key, kind in extras.items())
        lines[-1] += f" {described} (per trial that ran and recorded it)."
    errors = sum(s.errors for s in summaries)
    if errors:
        lines += ["", f"{errors} trial(s) raised; see the error column of results.csv."]
    return lines, [s.method for s in summaries]


def format_headline_table(rows, *, methods=None, n_boot=10000, seed=0):
    """Markdown lines of Table I's essentials, for a README: per method SR with its 95 %
    bootstrap interval over scenarios and attempts (``n_boot`` resamples), Dur. and PE over the
    successes, the tracking error, the controller-caused band exits and OS/OC (per trial that
    ran). The full table and the paired differences are ``format_tables``'s."""
    summaries = summarize(rows, methods=methods)
    lines = ["| Method | SR (%) [95 %] | Dur. (s) | PE (mm) | Track. err. (mm) | "
             "Exits (ctrl.) | OS/OC |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for s in summaries:
        mine = [row for row in rows if row["method"] == s.method]
        low, high = percentile_interval(crossed_bootstrap_means(
            [metric_value(row, "success") for row in mine], [row["scenario"] for row in mine],
            [int(row["attempt"]) for row in mine], n_boot=n_boot, seed=seed), 0.95)
        lines.append(
            f"| {s.method} | {100 * s.success_rate:.0f} [{100 * low:.0f}, {100 * high:.0f}] "
            f"| {_pm(s.duration_mean_s, s.duration_sd_s, 1)} "
            f"| {_pm(s.position_error_mean_mm, s.position_error_sd_mm, 1)} "
            f"| {_number(s.extras.get('tracking_error_mm', math.nan), 1)} "
            f"| {_number(s.extras.get('band_exits_controller', math.nan), 2)} "
            f"| {_number(s.overshoot_oscillation_mean, 1)} |")
    lines += ["", f"{summaries[0].attempts if summaries else 0} trials per method "
              "(scenarios x attempts). SR's interval resamples scenarios and attempts "
              "(attempts of one scenario share its motion, and one attempt of every scenario "
              "its camera noise). Dur. and PE: mean ± sd over the successful trials; the exits "
              "and OS/OC: mean per trial."]
    return lines


def format_category_table(rows, *, methods):
    """Markdown lines of the success rate (%) per scenario category and method."""
    by_category = success_by_category(rows, methods=methods)
    lines = [
        "| Category | " + " | ".join(methods) + " |",
        "|---|" + "---:|" * len(methods),
    ]
    for category, cells in by_category.items():
        shown = []
        for method in methods:
            if method in cells:
                successes, attempts = cells[method]
                shown.append(f"{100 * successes / attempts:.0f} ({successes}/{attempts})")
            else:
                shown.append("-")
        lines.append(f"| {category} | " + " | ".join(shown) + " |")
    return lines


def format_ablation_table(rows, reference, *, methods=None):
    """Markdown lines of every method against ``reference``, paired by trial."""
    comparisons = compare_to_reference(rows, reference, methods=methods)
    lines = [
        f"| Method | SR (%) | SR {reference} (%) | Δ SR (pp) | n both | Δ Dur. (s) | "
        "Δ PE (mm) | Δ OS/OC |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in comparisons:
        lines.append(
            f"| {c.method} | {100 * c.success_rate:.0f} | {100 * c.reference_success_rate:.0f} "
            f"| {100 * (c.success_rate - c.reference_success_rate):+.0f} | {c.both_succeeded} "
            f"| {_signed_pm(c.duration_delta_mean_s, c.duration_delta_sd_s, 2)} "
            f"| {_signed_pm(c.position_error_delta_mean_mm, c.position_error_delta_sd_mm, 2)} "
            f"| {_signed(c.overshoot_oscillation_delta, 2)} |"
        )
    lines += [
        "",
        f"Each method against {reference} on the same trials (scenario, attempt, seed): SR over "
        f"the trials both have; Δ: method minus {reference}, mean ± sample sd of the per-trial "
        "differences, Dur. and PE over the n trials both succeeded, OS/OC over the trials both "
        "ran.",
    ]
    return lines


def _paired_cell(d, column):
    if math.isnan(d.mean):
        return f"- (0/{d.dropped})"

    def shown(value):
        return f"{column.scale * value:+.{column.digits}f}"

    mean = f"**{shown(d.mean)}**" if d.excludes_zero else shown(d.mean)
    interval = "" if math.isnan(d.low) else f" [{shown(d.low)}, {shown(d.high)}]"
    return f"{mean}{interval} ({d.pairs}/{d.pairs + d.dropped})"


def format_paired_table(rows, reference, *, methods=None, metrics=PAIRED_METRICS,
                        n_boot=10000, seed=0, confidence=0.95):
    """Markdown lines of every method's paired differences against ``reference`` on
    ``metrics`` (``paired_difference``: mean, bootstrap interval over scenarios and attempts,
    pairs),
    McNemar's exact test of success (``mcnemar_exact``), and which method of the table is first
    on each metric (``first_on``, among the table's methods)."""
    present = list(dict.fromkeys(row["method"] for row in rows))
    method_names = present if methods is None else [m for m in methods if m in present]
    columns = [PAIRED_COLUMNS.get(m, PairedColumn(header=m, name=m)) for m in metrics]
    lines = [
        "| Method | " + " | ".join(c.header for c in columns) + " | b / c | McNemar p |",
        "|---|" + "---:|" * (len(metrics) + 2),
    ]
    clusters = attempts = 0
    for method in method_names:
        if method == reference:
            continue
        cells = []
        for metric, column in zip(metrics, columns):
            d = paired_difference(rows, method=method, reference=reference, metric=metric,
                                  n_boot=n_boot, seed=seed, confidence=confidence)
            clusters = max(clusters, d.clusters)
            attempts = max(attempts, d.attempts)
            cells.append(_paired_cell(d, column))
        test = mcnemar_exact(rows, method=method, reference=reference)
        lines.append(f"| {method} | " + " | ".join(cells)
                     + f" | {test.b} / {test.c} | {test.p_value:.3g} |")
    firsts = []
    for metric, column in zip(metrics, columns):
        if metric not in HIGHER_IS_BETTER:
            continue
        first = [m for m in method_names
                 if first_on(rows, method=m, metric=metric, others=method_names,
                             n_boot=n_boot, seed=seed, confidence=confidence)]
        firsts.append(f"{column.name}: {', '.join(first) or 'none'}")
    percent = f"{100 * confidence:g} %"
    lines += [
        "",
        f"Each method minus {reference} on the same trials (scenario, attempt, seed): the mean "
        f"difference, its {percent} bootstrap interval ({n_boot} resamples of the "
        f"{clusters} scenarios and the {attempts} attempts, each independently with "
        f"replacement, a paired trial weighing its scenario's draws times its attempt's: one "
        f"attempt of every scenario shares its camera noise; no interval with fewer than 2 "
        f"scenarios) and (pairs used / "
        f"trials paired). Dur. and PE enter for the trials both succeeded (a failed trial has no "
        f"settling time, and its error is not a grasp's); the exits and OS/OC for the trials "
        f"both ran; SR for every paired trial (pp; a trial that raised is a failure). Bold: "
        f"the interval excludes 0. b / c: trials only the method / only {reference} "
        f"succeeded; McNemar p: exact two-sided binomial test of b against b + c.",
        "",
        f"First (the interval against every other method of the table excludes 0 in its "
        f"favour; lower is better but for SR): {'; '.join(firsts)}.",
    ]
    return lines


def split_line(rows):
    """The Markdown line that says which seeds the rows ran (``split_of_rows``)."""
    split = split_of_rows(rows)
    seeds = ("scenario seed + attempt" if split == DEV
             else f"scenario seed + {TEST_SEED_OFFSET} + attempt")
    return f"Split: **{split}** (seed = {seeds}, the same for every method)."


def format_tables(rows, *, methods=None, reference=None, n_boot=10000):
    """Markdown of Table I and the per-category success rates, with their definitions and the
    rows' split; with ``reference`` (a method name) also the ablation table and the paired
    differences (``format_paired_table``, ``n_boot`` resamples) against it. Raises ValueError
    for rows of several splits."""
    split = split_line(rows)
    table_one, method_names = format_table_one(rows, methods=methods)
    lines = ["# Tracking benchmark", "", split, "", *table_one]
    lines += ["", "## Success rate (%) by scenario category", ""]
    lines += format_category_table(rows, methods=method_names)
    if reference is not None:
        lines += ["", f"## Against {reference} (paired by trial)", ""]
        lines += format_ablation_table(rows, reference, methods=method_names)
        lines += ["", f"## Paired differences against {reference} (intervals by scenario and "
                  "attempt)", ""]
        lines += format_paired_table(rows, reference, methods=method_names, n_boot=n_boot)
    return "\n".join(lines) + "\n"


def add_tables_arguments(parser):
    """Adds the ``tables`` command's arguments to ``parser`` (``python -m dct_drake.sweep
    tables`` and ``dct-drake results tables``)."""
    parser.add_argument("results", help="results.csv of a bench run")
    parser.add_argument("--methods", default=None, help="comma-separated, in table order")
    parser.add_argument("--reference", default=None, metavar="METHOD",
                        help="add the ablation table and the paired differences against METHOD")
    parser.add_argument("--split", choices=SPLITS, default=None,
                        help="tabulate the rows of this split only (default: all rows, which "
                        "must be of one split); " + SPLIT_HELP)
    parser.add_argument("--headline", action="store_true",
                        help="only Table I's essentials (a README's table)")


def run_tables(args):
    """Prints the tables ``args`` (of ``add_tables_arguments``) ask for; returns 0, or 2 when
    the file cannot be read or tabulated."""
    from dct_drake.sweep.store import read_results_csv

    try:
        rows = read_results_csv(args.results)
    except OSError as e:
        print(f"{args.results}: {e.strerror}", file=sys.stderr)
        return 2
    if args.split is not None:
        rows = [row for row in rows if split_of(row) == args.split]
    methods = None if args.methods is None else [m.strip() for m in args.methods.split(",")]
    try:
        if args.headline:
            text = "\n".join([split_line(rows), "", *format_headline_table(
                rows, methods=methods)]) + "\n"
        else:
            text = format_tables(rows, methods=methods, reference=args.reference)
    except ValueError as e:
        print(f"{args.results}: {e}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


def tables_main(argv=None):
    """``python -m dct_drake.sweep tables``; returns 0, or 2 when the file cannot be read."""
    parser = argparse.ArgumentParser(
        prog="python -m dct_drake.sweep tables",
        description="Print the bench tables of a results.csv.")
    add_tables_arguments(parser)
    return run_tables(parser.parse_args(argv))
