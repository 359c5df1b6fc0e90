"""The credit table: what the shared goal filter buys each method, and what the DCT buys over
the best filtered baseline.

Two runs of the same trials (same scenarios, attempts and split; one with the filtered goal,
one with ``--estimator raw``) are paired trial by trial (``statistics.paired_difference``:
bootstrap intervals over scenarios and attempts; ``mcnemar_exact`` on success). The raw
run's methods are renamed ``"<method> (raw)"`` so both fit one table.

- *What the filter buys*: each method on the filtered goal minus itself on the raw goal.
- *What ours buys*: ``ours`` minus the best filtered baseline, the baseline picked by a rule
  fixed before any table: the highest success rate, then the shorter mean settling time over
  its successful trials. Every baseline of the filtered run is a candidate, whether or not
  the raw run has it: restricting the pick to the methods of the first part would let a
  missing raw run hide the strongest baseline.
"""

import math

from dct_drake.methods import is_baseline
from dct_drake.sweep.statistics import mcnemar_exact, paired_difference, succeeded
from dct_drake.sweep.tables import PAIRED_COLUMNS, PairedColumn, _paired_cell

RAW_SUFFIX = " (raw)"

CREDIT_METRICS = ("duration_s", "position_error_mm", "band_exits_controller", "success")
"""The credit table's columns: Dur., PE, controller-caused exits, SR."""


def credit_rows(filtered, raw):
    """The rows of both runs in one list, the raw run's methods renamed ``"<m> (raw)"``.
    Raises ValueError when a run's rows name another estimator (rows without one, written
    before the shared estimator, are refused too: what they read is not known)."""
    for rows, wanted in ((filtered, "filtered"), (raw, "raw")):
        others = sorted({row.get("estimator") or "(none)" for row in rows} - {wanted})
        if others:
            raise ValueError(f"the {wanted} run has rows of estimator {', '.join(others)}")
    return list(filtered) + [dict(row, method=row["method"] + RAW_SUFFIX) for row in raw]


def best_baseline(rows, *, candidates):
    """The candidate with the highest success rate; ties go to the shorter mean settling time
    of its successful trials, then to the name."""
    def key(method):
        mine = [row for row in rows if row["method"] == method]
        ok = [row for row in mine if succeeded(row)]
        rate = len(ok) / len(mine) if mine else 0.0
        durations = [float(row["duration_s"]) for row in ok if row["duration_s"] is not None]
        mean = sum(durations) / len(durations) if durations else math.inf
        return (-rate, mean, method)

    present = [m for m in candidates if any(row["method"] == m for row in rows)]
    if not present:
        raise ValueError("no candidate baseline has trials")
    return min(present, key=key)


def _row(rows, method, reference, metrics, n_boot, seed):
    cells = []
    for metric in metrics:
        column = PAIRED_COLUMNS.get(metric, PairedColumn(header=metric, name=metric))
        d = paired_difference(rows, method=method, reference=reference, metric=metric,
                              n_boot=n_boot, seed=seed)
        cells.append(_paired_cell(d, column))
    test = mcnemar_exact(rows, method=method, reference=reference)
    return f"| {method} | {reference} | " + " | ".join(cells) + \
        f" | {test.b} / {test.c} | {test.p_value:.3g} |"


def format_credit_table(filtered, raw, *, methods, ours="dct", metrics=CREDIT_METRICS,
                        n_boot=10000, seed=0):
    """The credit table (markdown) of the two runs' rows for ``methods``; ``ours`` is
    compared with the best baseline of the filtered run, among all its baselines (those
    without a raw run too: the comparison needs none)."""
    candidates = [m for m in dict.fromkeys(row["method"] for row in filtered)
                  if m != ours and is_baseline(m)]
    best = best_baseline(filtered, candidates=candidates)
    # The rows of ``methods`` (and the best) only: a Table I run also holds dct-paper, on
    # the raw goal.
    filtered = [row for row in filtered if row["method"] in methods or row["method"] == best]
    raw = [row for row in raw if row["method"] in methods]
    rows = credit_rows(filtered, raw)
    headers = [PAIRED_COLUMNS.get(m, PairedColumn(header=m, name=m)).header for m in metrics]
    head = ["| Method | Against | " + " | ".join(headers) + " | b / c | McNemar p |",
            "|---|---|" + "---:|" * (len(metrics) + 2)]
    lines = ["What the shared goal filter buys each method (filtered minus raw):", ""] + head
    for method in methods:
        if any(r["method"] == method for r in filtered) and any(
                r["method"] == method for r in raw):
            lines.append(_row(rows, method, method + RAW_SUFFIX, metrics, n_boot, seed))
    lines += ["", f"What {ours} buys over the best filtered baseline ({best}: of "
              f"{', '.join(candidates)}, the highest SR, then the shorter mean Dur. of its "
              "successes):", ""] + head
    lines.append(_row(rows, ours, best, metrics, n_boot, seed))
    lines += ["", "Each cell: the mean paired difference, its 95 % bootstrap interval over "
              f"scenarios and attempts ({n_boot} resamples), (pairs used / trials paired); "
              "bold where the "
              "interval excludes 0. b / c: trials only the first / only the second succeeded; "
              "McNemar's exact two-sided p."]
    return "\n".join(lines) + "\n"


def credit_main(args):
    """``dct-drake results credit FILTERED RAW``: prints the credit table (and writes it to
    ``--out`` when given); 0, or 2 on rows that do not fit."""
    import sys

    from dct_drake.sweep.store import read_results_csv

    filtered, raw = read_results_csv(args.filtered), read_results_csv(args.raw)
    methods = args.methods.split(",") if args.methods else list(
        dict.fromkeys(row["method"] for row in filtered))
    try:
        text = format_credit_table(filtered, raw, methods=methods, ours=args.ours)
    except ValueError as error:
        print(f"dct-drake results credit: {error}", file=sys.stderr)
        return 2
    print(text, end="")
    if args.out is not None:
        args.out.write_text(text)
    return 0
