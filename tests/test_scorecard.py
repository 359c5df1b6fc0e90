"""The scorecard of the paper's claims (``dct_drake.results.scorecard``) on hand-made rows: a
claim is confirmed, contradicted or not shown by where its paired intervals lie, and
untestable where the table lacks what it needs."""

import argparse

import pytest

from dct_drake.results import scorecard as sc
from dct_drake.sweep.store import write_results_csv

SCENARIOS = ("s0", "s1", "s2", "s3")


def _rows(per_method, attempts=3):
    """Rows of every method in ``per_method`` ({method: field overrides, a callable of
    (scenario index, attempt) or a constant per field}) on 4 scenarios x ``attempts``."""
    rows = []
    for method, fields in per_method.items():
        for i, scenario in enumerate(SCENARIOS):
            for a in range(attempts):
                row = {"scenario": scenario, "category": "mixed", "method": method,
                       "attempt": a, "seed": a, "error": "", "success": True,
                       "duration_s": 5.0, "position_error_mm": 2.0,
                       "band_exits_controller": 1, "overshoot_oscillation": 1,
                       "tracking_error_mm": 5.0, "tracking_error_max_mm": 8.0,
                       "collision": False}
                for key, value in fields.items():
                    row[key] = value(i, a) if callable(value) else value
                if not row["success"]:
                    row["duration_s"] = None
                rows.append(row)
    return rows


def _verdict(rows, text_start, *, obstacles=False):
    tables = [] if obstacles else [("t", rows)]
    obstacle_tables = [("t", rows)] if obstacles else []
    for claim, verdicts in sc.judge_claims(tables, obstacle_tables=obstacle_tables, n_boot=2000):
        if claim.text.startswith(text_start):
            return verdicts["t"]
    raise AssertionError(f"no claim starts with {text_start!r}")


def _spread(base, step):
    """A per-trial value around ``base`` that differs by scenario and attempt (so intervals
    have a width)."""
    return lambda i, a: base + step * (i - 1.5) + 0.1 * a


def test_lower_error_than_every_baseline_is_confirmed_and_one_better_baseline_contradicts():
    ours = {"position_error_mm": _spread(1.0, 0.1)}
    worse = {"position_error_mm": _spread(3.0, 0.1)}
    rows = _rows({"dct": ours, "pbvs": worse, "ibvs": worse})
    v = _verdict(rows, "High-precision")
    assert v.status == sc.CONFIRMED
    # The evidence names each comparison and its mean: 1.0 - 3.0 = -2.00 mm.
    assert "PE dct − pbvs -2.00" in v.evidence and "PE dct − ibvs -2.00" in v.evidence

    rows = _rows({"dct": ours, "pbvs": worse, "ibvs": {"position_error_mm": _spread(0.5, 0.1)}})
    assert _verdict(rows, "High-precision").status == sc.CONTRADICTED


def test_an_interval_across_zero_is_not_shown():
    # dct is better on two scenarios and worse on two: the clustered interval contains 0.
    rows = _rows({"dct": {"band_exits_controller": lambda i, a: 0 if i < 2 else 3},
                  "pbvs": {"band_exits_controller": 1}})
    v = _verdict(rows, "Reduced oscillation and overshoot over the baselines: fewer band")
    assert v.status == sc.NOT_SHOWN


def test_success_claim_reports_mcnemar_counts():
    # pbvs fails half the trials, alternating over scenarios and attempts, dct none:
    # b / c = 8 / 0, p = 2 / 2**8. A resample avoids every failure only by drawing even
    # scenarios and odd attempts alone (or the reverse): 2 / 256 < 2.5 %.
    rows = _rows({"dct": {}, "pbvs": {"success": lambda i, a: (i + a) % 2 == 1}}, attempts=4)
    v = _verdict(rows, "Higher success rate")
    assert "pbvs b/c 8/0 p=0.0078" in v.evidence
    assert v.status == sc.CONFIRMED
    # Failing attempt 0 of every scenario is one draw of that attempt's camera noise: the
    # interval, resampling attempts too, reaches 0.
    rows = _rows({"dct": {}, "pbvs": {"success": lambda i, a: a != 0}})
    v = _verdict(rows, "Higher success rate")
    assert "pbvs b/c 4/0 p=0.12" in v.evidence and v.status == sc.NOT_SHOWN


def test_paper_accuracy_is_judged_on_the_mean_over_successes():
    rows = _rows({"dct": {"position_error_mm": _spread(3.0, 0.2)}})
    v = _verdict(rows, "Tracking accuracy of 4 mm")
    assert v.status == sc.CONFIRMED and "mean PE 3.10 mm over 12" in v.evidence
    rows = _rows({"dct": {"position_error_mm": 4.5}})
    assert _verdict(rows, "Tracking accuracy of 4 mm").status == sc.CONTRADICTED


def test_baseline_specific_claims_compare_that_baseline_with_ours():
    rows = _rows({"dct": {"duration_s": _spread(5.0, 0.1), "band_exits_controller": 0},
                  "ibvs": {"duration_s": _spread(4.0, 0.1),
                           "band_exits_controller": lambda i, a: 2 + a},
                  "global-plan": {"duration_s": _spread(7.0, 0.1),
                                  "tracking_error_max_mm": lambda i, a: 12.0 if a == 0 else 6.0}})
    assert _verdict(rows, "RTMPose4VSG (our `ibvs`) responds faster").status == sc.CONFIRMED
    assert _verdict(rows, "RTMPose4VSG (our `ibvs`) oscillates more than ours: more band"
                    ).status == sc.CONFIRMED
    # Whole-trial OS/OC is the same (1) for both: no difference to show.
    assert _verdict(rows, "RTMPose4VSG (our `ibvs`) oscillates more than ours: more overshoot"
                    ).status == sc.NOT_SHOWN
    assert _verdict(rows, "The OMPL planners (our `global-plan`) respond more slowly"
                    ).status == sc.CONFIRMED
    # global-plan's peak error is 12 mm in attempt 0 of each scenario, 6 mm in the two others;
    # ours 8 mm in each: the same mean, though 4 of its trials peak above 10 mm and none of ours
    # (the interval spans the attempts' draws: 6 - 8 to 12 - 8 mm).
    v = _verdict(rows, "The OMPL planners (our `global-plan`) have larger errors")
    assert v.status == sc.NOT_SHOWN
    assert "+0.00 [-2.00, +4.00] mm" in v.evidence and "global-plan 4/12, dct 0/12" in v.evidence
    # predictive is absent from this table.
    assert _verdict(rows, "TSCTO").status == sc.UNTESTABLE


def test_obstacle_avoidance_counts_collisions_on_the_obstacle_tables():
    rows = _rows({"dct": {}, "pbvs": {"collision": lambda i, a: a == 0}})
    v = _verdict(rows, "Dynamic obstacle avoidance", obstacles=True)
    assert v.status == sc.CONFIRMED and "pbvs 4/12" in v.evidence
    rows = _rows({"dct": {"collision": lambda i, a: i == 0 and a == 0}})
    assert _verdict(rows, "Dynamic obstacle avoidance", obstacles=True).status == sc.CONTRADICTED
    # Without obstacle tables the claim is listed as untestable.
    lines = sc.format_scorecard([("t", rows)], n_boot=100)
    assert any(line.startswith("| Dynamic obstacle avoidance |") and sc.UNTESTABLE in line
               for line in lines)


def test_scorecard_command_reads_labelled_results_and_refuses_a_bad_label(tmp_path, capsys):
    path = tmp_path / "results.csv"
    write_results_csv(path, _rows({"dct": {}, "pbvs": {"position_error_mm": 3.0}}))
    args = argparse.Namespace(table=[f"marker={path}"], obstacles=None, out=tmp_path / "s.md")
    assert sc.scorecard_main(args) == 0
    text = (tmp_path / "s.md").read_text()
    assert "| marker | **" in text
    args = argparse.Namespace(table=[str(path)], obstacles=None, out=None)
    assert sc.scorecard_main(args) == 2
    assert "expected LABEL=PATH" in capsys.readouterr().err


@pytest.mark.parametrize("missing", ["nowhere.csv"])
def test_scorecard_command_names_a_missing_file(tmp_path, capsys, missing):
    args = argparse.Namespace(table=[f"t={tmp_path / missing}"], obstacles=None, out=None)
    assert sc.scorecard_main(args) == 2
    assert "file not found" in capsys.readouterr().err
