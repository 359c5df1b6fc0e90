"""The scorecard: each claim of the paper's abstract, contributions and results, judged on our
tables with the paired statistics every table uses.

A claim is judged per table (a ``results.csv``: a profile's Table I, or the obstacle suite) from
paired differences against ``dct`` (``statistics.paired_difference``: bootstrap 95 %
intervals over scenarios and attempts; ``mcnemar_exact`` on success):

- **confirmed**: every comparison the claim makes has its interval on the claimed side of 0;
- **contradicted**: at least one has its interval on the other side;
- **not shown**: neither (some interval contains 0);
- **untestable here**: the table lacks what the claim needs (a method, a metric, obstacles),
  or the claim is about the real arm.

The claims are our paraphrases; the paper's method names map to ours as the methods registry
says (RTMPose4VSG: ``ibvs``; TSCTO: ``predictive``; OMPL-CHOMP/STOMP: ``global-plan``).
"""

import dataclasses as dc
import math
from typing import Callable

from dct_drake.methods import is_baseline
from dct_drake.sweep.statistics import (
    HIGHER_IS_BETTER, mcnemar_exact, metric_value, paired_difference, succeeded)

OURS = "dct"

CONFIRMED, CONTRADICTED, NOT_SHOWN, UNTESTABLE = (
    "confirmed", "contradicted", "not shown", "untestable here")

PAPER_PE_MM = 4.0
"""The paper's stated accuracy of its method (its results section and Table I: 4.0 mm)."""

LARGE_ERROR_MM = 10.0
"""The paper says some of the OMPL planners' errors exceed this while tracking."""

_UNITS = {"duration_s": "s", "position_error_mm": "mm", "band_exits_controller": "",
          "overshoot_oscillation": "", "success": "pp", "tracking_error_mm": "mm",
          "tracking_error_max_mm": "mm"}
_NAMES = {"duration_s": "Dur.", "position_error_mm": "PE", "band_exits_controller": "exits (ctrl.)",
          "overshoot_oscillation": "OS/OC", "success": "SR", "tracking_error_mm": "track. err.",
          "tracking_error_max_mm": "peak track. err."}


@dc.dataclass(frozen=True, kw_only=True)
class Verdict:
    status: str
    evidence: str


@dc.dataclass(frozen=True, kw_only=True)
class Claim:
    text: str
    """Our paraphrase of the claim."""
    source: str
    """Where the paper makes it."""
    judge: Callable
    """``judge(rows, n_boot) -> Verdict``."""
    obstacles: bool = False
    """Judged on the obstacle tables (True) or on Table I's (False)."""


def _methods(rows):
    return set(row["method"] for row in rows)


def _baselines(rows):
    """The baselines every comparative claim is judged against: those in the table (in its
    order), by ``is_baseline``."""
    return [m for m in dict.fromkeys(row["method"] for row in rows) if is_baseline(m)]


def _has_metric(rows, metric):
    return metric == "success" or any(row.get(metric) is not None for row in rows)


def _shown(d):
    scale = 100.0 if d.metric == "success" else 1.0
    unit = _UNITS.get(d.metric, "")
    interval = ("" if math.isnan(d.low)
                else f" [{scale * d.low:+.2f}, {scale * d.high:+.2f}]")
    return (f"{_NAMES.get(d.metric, d.metric)} {d.method} − {d.reference} "
            f"{scale * d.mean:+.2f}{interval}{(' ' + unit) if unit else ''}")


def _side(d, *, method_better, higher_is_better):
    """+1 when the interval shows ``d.method`` better (``method_better``) or worse (not), -1
    when it shows the opposite, 0 when it contains 0 or is missing."""
    if math.isnan(d.low):
        return 0
    favour = d.in_favour(higher_is_better=higher_is_better)
    against = d.in_favour(higher_is_better=not higher_is_better)
    if not (favour or against):
        return 0
    return 1 if favour == method_better else -1


def _combine(sides, evidence, missing=None):
    if missing:
        return Verdict(status=UNTESTABLE, evidence=missing)
    if any(s < 0 for s in sides):
        status = CONTRADICTED
    elif sides and all(s > 0 for s in sides):
        status = CONFIRMED
    else:
        status = NOT_SHOWN
    return Verdict(status=status, evidence="; ".join(evidence))


def _pairwise(rows, comparisons, n_boot):
    """Verdict of ``comparisons``: (method, reference, metric, method_better) each."""
    present = _methods(rows)
    for method, reference, metric, _ in comparisons:
        for name in (method, reference):
            if name not in present:
                return Verdict(status=UNTESTABLE, evidence=f"no `{name}` trials in this table")
        if not _has_metric(rows, metric):
            return Verdict(status=UNTESTABLE, evidence=f"no `{metric}` column in this table")
    sides, evidence = [], []
    for method, reference, metric, method_better in comparisons:
        d = paired_difference(rows, method=method, reference=reference, metric=metric,
                              n_boot=n_boot)
        sides.append(_side(d, method_better=method_better,
                           higher_is_better=HIGHER_IS_BETTER.get(metric, False)))
        evidence.append(_shown(d))
    return _combine(sides, evidence)


def _ours_better_than_every_baseline(metrics):
    def judge(rows, n_boot):
        baselines = _baselines(rows)
        if not baselines:
            return Verdict(status=UNTESTABLE, evidence="no baseline trials in this table")
        return _pairwise(rows, [(OURS, b, m, True) for m in metrics for b in baselines], n_boot)
    return judge


def _success_over_every_baseline(rows, n_boot):
    verdict = _ours_better_than_every_baseline(("success",))(rows, n_boot)
    if verdict.status == UNTESTABLE:
        return verdict
    tests = [mcnemar_exact(rows, method=OURS, reference=b)
             for b in _baselines(rows)]
    exact = ", ".join(f"{t.reference} b/c {t.b}/{t.c} p={t.p_value:.2g}" for t in tests)
    return Verdict(status=verdict.status, evidence=f"{verdict.evidence}; McNemar: {exact}")


def _paper_accuracy(rows, n_boot):
    values = [metric_value(row, "position_error_mm") for row in rows if row["method"] == OURS]
    values = [v for v in values if v is not None]
    if not values:
        return Verdict(status=UNTESTABLE, evidence=f"no successful `{OURS}` trial")
    mean = sum(values) / len(values)
    status = CONFIRMED if mean <= PAPER_PE_MM else CONTRADICTED
    return Verdict(status=status, evidence=(
        f"`{OURS}` mean PE {mean:.2f} mm over {len(values)} successful trials "
        f"(the paper: {PAPER_PE_MM:.1f} mm)"))


def _baseline_against_ours(baseline, metric, baseline_better):
    """A claim about one baseline against ours on one metric."""
    def judge(rows, n_boot):
        return _pairwise(rows, [(baseline, OURS, metric, baseline_better)], n_boot)
    return judge


def _count_above(rows, method, metric, threshold):
    mine = [row for row in rows if row["method"] == method and not row["error"]]
    return sum(1 for row in mine if (row.get(metric) or 0.0) > threshold), len(mine)


def _larger_peak_errors(rows, n_boot):
    verdict = _pairwise(rows, [("global-plan", OURS, "tracking_error_max_mm", False)], n_boot)
    if verdict.status == UNTESTABLE:
        return verdict
    counts = []
    for method in ("global-plan", OURS):
        above, ran = _count_above(rows, method, "tracking_error_max_mm", LARGE_ERROR_MM)
        counts.append(f"{method} {above}/{ran}")
    return Verdict(status=verdict.status, evidence=(
        f"{verdict.evidence}; trials whose tracking error peaked above "
        f"{LARGE_ERROR_MM:.0f} mm: {', '.join(counts)}"))


def _obstacle_avoidance(rows, n_boot):
    if OURS not in _methods(rows):
        return Verdict(status=UNTESTABLE, evidence=f"no `{OURS}` trials in this table")
    mine = [row for row in rows if row["method"] == OURS]
    collided = sum(1 for row in mine if row.get("collision"))
    ok = sum(1 for row in mine if succeeded(row))
    status = CONFIRMED if collided == 0 else CONTRADICTED
    others = []
    for b in _baselines(rows):  # every one of them has trials in this table
        theirs = [row for row in rows if row["method"] == b]
        others.append(f"{b} {sum(1 for r in theirs if r.get('collision'))}/{len(theirs)}")
    return Verdict(status=status, evidence=(
        f"`{OURS}` collided in {collided}/{len(mine)} trials, succeeded in {ok}/{len(mine)}; "
        f"collisions of the baselines: {', '.join(others) or 'none run'}"))


def _real_arm(rows, n_boot):
    return Verdict(status=UNTESTABLE, evidence=(
        "the paper's numbers are from a real Gen3 over 150 attempts per method; ours are "
        "simulated"))


CLAIMS = (
    Claim(text="High-precision convergence compared with the state of the art: a lower final "
          "position error than every baseline", source="abstract",
          judge=_ours_better_than_every_baseline(("position_error_mm",))),
    Claim(text="Lower error while tracking the moving target than every baseline",
          source="results (Fig. 6D tracking error)",
          judge=_ours_better_than_every_baseline(("tracking_error_mm",))),
    Claim(text="Reduced oscillation and overshoot over the baselines: fewer band exits caused "
          "by the controller", source="contributions; conclusions",
          judge=_ours_better_than_every_baseline(("band_exits_controller",))),
    Claim(text="Reduced oscillation and overshoot over the baselines: fewer overshoot and "
          "oscillation events over the whole trial (the paper's OS/OC)",
          source="contributions; Table I",
          judge=_ours_better_than_every_baseline(("overshoot_oscillation",))),
    Claim(text="Higher success rate than the baselines", source="contributions; Table I",
          judge=_success_over_every_baseline),
    Claim(text="Tracking accuracy of 4 mm", source="results; Table I",
          judge=_paper_accuracy),
    Claim(text="RTMPose4VSG (our `ibvs`) responds faster than ours", source="results",
          judge=_baseline_against_ours("ibvs", "duration_s", True)),
    Claim(text="RTMPose4VSG (our `ibvs`) oscillates more than ours: more band exits caused by "
          "the controller", source="results",
          judge=_baseline_against_ours("ibvs", "band_exits_controller", False)),
    Claim(text="RTMPose4VSG (our `ibvs`) oscillates more than ours: more overshoot and "
          "oscillation events over the whole trial", source="results",
          judge=_baseline_against_ours("ibvs", "overshoot_oscillation", False)),
    Claim(text="TSCTO (our `predictive`) overshoots more than ours: band exits caused by the "
          "controller", source="results; Table I",
          judge=_baseline_against_ours("predictive", "band_exits_controller", False)),
    Claim(text="TSCTO (our `predictive`) overshoots more than ours: overshoot and oscillation "
          "events over the whole trial", source="results; Table I",
          judge=_baseline_against_ours("predictive", "overshoot_oscillation", False)),
    Claim(text="The OMPL planners (our `global-plan`) respond more slowly than ours",
          source="results", judge=_baseline_against_ours("global-plan", "duration_s", False)),
    Claim(text="The OMPL planners (our `global-plan`) have larger errors while tracking, some "
          "above 10 mm", source="results", judge=_larger_peak_errors),
    Claim(text="Dynamic obstacle avoidance", source="abstract; ablation",
          judge=_obstacle_avoidance, obstacles=True),
    Claim(text="Table I's absolute numbers (Dur. 7.0 s, PE 4.0 mm, SR 87 %, OS/OC 0)",
          source="Table I", judge=_real_arm),
)


def judge_claims(tables, *, obstacle_tables=(), n_boot=10000):
    """``[(claim, {label: Verdict})]`` for ``tables`` and ``obstacle_tables``, ``(label,
    rows)`` pairs: a claim is judged on the obstacle tables or on the others
    (``Claim.obstacles``)."""
    judged = []
    for claim in CLAIMS:
        on = obstacle_tables if claim.obstacles else tables
        judged.append((claim, {label: claim.judge(rows, n_boot) for label, rows in on}))
    return judged


def format_scorecard(tables, *, obstacle_tables=(), n_boot=10000):
    """Markdown lines of the scorecard (``judge_claims``)."""
    lines = ["| Claim | Paper | Table | Verdict | Evidence (ours minus baseline, 95 % interval) |",
             "|---|---|---|---|---|"]
    for claim, verdicts in judge_claims(tables, obstacle_tables=obstacle_tables, n_boot=n_boot):
        if not verdicts:
            lines.append(f"| {claim.text} | {claim.source} | - | {UNTESTABLE} | no table given |")
        for label, v in verdicts.items():
            lines.append(f"| {claim.text} | {claim.source} | {label} | **{v.status}** "
                         f"| {v.evidence} |")
    lines += [
        "",
        f"Confirmed: every comparison's 95 % interval ({n_boot} resamples of scenarios and "
        "attempts) "
        "lies on the claimed side of 0; contradicted: at least one lies on the other side; not "
        "shown: neither. Dur. and PE over the trials both methods succeeded; exits and OS/OC "
        "over the trials both ran; SR over every paired trial.",
    ]
    return lines


def _labelled(flag, values):
    pairs = []
    for value in values or ():
        label, sep, path = value.partition("=")
        if not sep or not label or not path:
            raise ValueError(f"{flag} {value!r}: expected LABEL=PATH")
        pairs.append((label, path))
    return pairs


def scorecard_main(args):
    """``dct-drake results scorecard``; returns 0, or 2 for a file that cannot be read."""
    import sys
    from pathlib import Path

    from dct_drake.sweep.store import read_results_csv

    try:
        tables = _labelled("--table", args.table)
        obstacles = _labelled("--obstacles", args.obstacles)
    except ValueError as e:
        print(f"results scorecard: {e}", file=sys.stderr)
        return 2
    loaded = {}
    for label, path in tables + obstacles:
        if not Path(path).is_file():
            print(f"results scorecard: {label}={path}: file not found", file=sys.stderr)
            return 2
        loaded[(label, path)] = read_results_csv(path)
    try:
        lines = format_scorecard([(label, loaded[(label, path)]) for label, path in tables],
                                 obstacle_tables=[(label, loaded[(label, path)])
                                                  for label, path in obstacles])
    except ValueError as e:
        print(f"results scorecard: {e}", file=sys.stderr)
        return 2
    text = "\n".join(lines) + "\n"
    if args.out is not None:
        Path(args.out).write_text(text)
    print(text, end="")
    return 0
