"""The results page's Table I rows from a results.csv (``dct-drake results rows``): per method Dur.,
PE and final APE over its successful trials, SR with its 95 % Wilson interval, whole-trial
OS/OC split into the target's and the controller's exits, and Dur. and PE over the trials every
listed method succeeded (``dct_drake.sweep.statistics.summarize``, the bench's statistics)."""

import math
import statistics

from dct_drake.sweep import statistics as sweep_statistics
from dct_drake.sweep.statistics import Z_95, succeeded, summarize
from dct_drake.sweep.store import read_results_csv


def wilson_interval(successes, trials, z=Z_95):
    """The Wilson score interval of a binomial proportion, in percent
    (``statistics.wilson_interval``)."""
    lo, hi = sweep_statistics.wilson_interval(successes, trials, z)
    return 100 * lo, 100 * hi


def _pm(mean, sd, digits):
    return "-" if math.isnan(mean) else f"{mean:.{digits}f} ± {sd:.{digits}f}"


def table_rows(rows, methods):
    """The markdown table (lines) of ``methods`` over result ``rows``."""
    lines = ["| Method | Trials | Dur. (s) | PE (mm) | APE | SR (%) [95 % CI] | OS/OC | "
             "exits: target / ctrl. | Dur. ∩ (s) | PE ∩ (mm) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    summaries = summarize(rows, methods=methods)
    for s in summaries:
        ok = [row for row in rows if row["method"] == s.method and succeeded(row)]
        ape = statistics.mean(float(row["ape"]) for row in ok) if ok else math.nan
        lo, hi = wilson_interval(s.successes, s.attempts)
        exits = (f"{s.extras.get('band_exits_target', math.nan):.2f} / "
                 f"{s.extras.get('band_exits_controller', math.nan):.2f}")
        lines.append(
            f"| `{s.method}` | {s.attempts} | {_pm(s.duration_mean_s, s.duration_sd_s, 1)} | "
            f"{_pm(s.position_error_mean_mm, s.position_error_sd_mm, 2)} | {ape:.4f} | "
            f"{100 * s.success_rate:.1f} [{lo:.0f}-{hi:.0f}] | "
            f"{s.overshoot_oscillation_mean:.2f} | {exits} | "
            f"{_pm(s.common_duration_mean_s, s.common_duration_sd_s, 1)} | "
            f"{_pm(s.common_position_error_mean_mm, s.common_position_error_sd_mm, 2)} |")
    lines.append(f"\n∩: the {summaries[0].common_trials} trials every listed method succeeded")
    return lines


def table_rows_main(args):
    rows = read_results_csv(args.results)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    print("\n".join(table_rows(rows, methods)))
    return 0
