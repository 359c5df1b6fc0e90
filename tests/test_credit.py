"""The credit table (``dct_drake.results.credit``): the filter's gain per method and ours over
the best filtered baseline, on hand-made rows whose differences are known."""

import pytest

from dct_drake.results.credit import best_baseline, credit_rows, format_credit_table


def _row(method, scenario, attempt, estimator, *, success=True, duration_s=5.0, pe=2.0,
         exits=0):
    return {"scenario": scenario, "category": "mixed", "method": method, "attempt": attempt,
            "seed": attempt, "estimator": estimator, "error": "", "success": success,
            "duration_s": duration_s if success else None, "position_error_mm": pe,
            "band_exits_controller": exits, "overshoot_oscillation": exits}


def _runs():
    """3 scenarios x 2 attempts. On the filtered goal pbvs's PE is 1 mm lower in every trial
    than on the raw one and its exits 2 fewer; ibvs fails one raw trial it succeeds filtered;
    dct beats pbvs by 0.5 s in every trial."""
    filtered, raw = [], []
    for scenario in ("a", "b", "c"):
        for attempt in (0, 1):
            filtered += [_row("pbvs", scenario, attempt, "filtered", pe=1.0, exits=0),
                         _row("ibvs", scenario, attempt, "filtered", duration_s=6.0),
                         _row("dct", scenario, attempt, "filtered", duration_s=4.5)]
            raw += [_row("pbvs", scenario, attempt, "raw", pe=2.0, exits=2),
                    _row("ibvs", scenario, attempt, "raw", duration_s=6.0,
                         success=not (scenario == "a" and attempt == 0)),
                    _row("dct", scenario, attempt, "raw", duration_s=4.5)]
    return filtered, raw


def test_the_credit_table_shows_what_the_filter_and_ours_buy():
    filtered, raw = _runs()
    text = format_credit_table(filtered, raw, methods=["dct", "pbvs", "ibvs"], n_boot=500)
    lines = text.splitlines()
    (pbvs,) = [line for line in lines if line.startswith("| pbvs | pbvs (raw) |")]
    # Every pair differs by exactly -1 mm and -2 exits: the interval is that number too.
    assert "**-1.00** [-1.00, -1.00] (6/6)" in pbvs
    assert "**-2.00** [-2.00, -2.00] (6/6)" in pbvs
    (ibvs,) = [line for line in lines if line.startswith("| ibvs | ibvs (raw) |")]
    # One trial in 6 only the filtered run succeeds: +16.7 pp, McNemar b / c = 1 / 0, p = 1.
    assert "+16.7" in ibvs and "| 1 / 0 | 1 |" in ibvs
    # The best filtered baseline: both at SR 100 %, pbvs (5.0 s) before ibvs (6.0 s).
    assert "over the best filtered baseline (pbvs:" in text
    (ours,) = [line for line in lines if line.startswith("| dct | pbvs |")]
    assert "**-0.50** [-0.50, -0.50] (6/6)" in ours


def test_the_best_baseline_is_the_highest_success_rate_then_the_faster():
    filtered, _ = _runs()
    slow_but_sure = [dict(r, method="x", duration_s=9.0) for r in filtered
                     if r["method"] == "pbvs"]
    fast_but_failing = [dict(r, method="y", duration_s=1.0,
                             success=r["scenario"] != "a") for r in filtered
                        if r["method"] == "pbvs"]
    assert best_baseline(slow_but_sure + fast_but_failing, candidates=["x", "y"]) == "x"
    assert best_baseline(filtered, candidates=["ibvs", "pbvs"]) == "pbvs"


def test_runs_of_the_wrong_estimator_are_refused():
    filtered, raw = _runs()
    with pytest.raises(ValueError, match="the raw run has rows of estimator filtered"):
        credit_rows(filtered, filtered)
    old = [dict(r, estimator="") for r in raw]
    with pytest.raises(ValueError, match=r"estimator \(none\)"):
        credit_rows(filtered, old)


def test_the_command_reads_two_results_files(tmp_path, capsys):
    from dct_drake.cli import main
    from dct_drake.sweep.store import write_table

    filtered, raw = _runs()
    write_table(tmp_path / "filtered.csv", filtered)
    write_table(tmp_path / "raw.csv", raw)
    out = tmp_path / "credit.md"
    assert main(["results", "credit", str(tmp_path / "filtered.csv"), str(tmp_path / "raw.csv"),
                 "--methods", "dct,pbvs,ibvs", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == out.read_text() and "| pbvs | pbvs (raw) |" in printed
    assert main(["results", "credit", str(tmp_path / "raw.csv"),
                 str(tmp_path / "raw.csv")]) == 2
    assert "estimator raw" in capsys.readouterr().err


def test_our_own_variants_are_not_the_best_baseline_and_the_command_leaves_out_other_methods(
        tmp_path, capsys):
    import argparse

    from dct_drake.results.credit import credit_main
    from dct_drake.sweep.store import write_results_csv

    filtered, raw = _runs()
    # dct-keypoint (ours, category "ours") is the fastest; dct-paper reads the raw goal even
    # in the filtered run, as in a Table I run.
    for scenario in ("a", "b", "c"):
        for attempt in (0, 1):
            filtered += [_row("dct-keypoint", scenario, attempt, "filtered", duration_s=3.0),
                         _row("dct-paper", scenario, attempt, "raw", duration_s=7.0)]
            raw.append(_row("dct-keypoint", scenario, attempt, "raw", duration_s=3.0))
    text = format_credit_table(filtered, [r for r in raw], n_boot=200,
                               methods=["dct", "dct-keypoint", "pbvs", "ibvs"])
    assert "best filtered baseline (pbvs:" in text
    write_results_csv(tmp_path / "filtered.csv", filtered)
    write_results_csv(tmp_path / "raw.csv", raw)
    args = argparse.Namespace(filtered=tmp_path / "filtered.csv", raw=tmp_path / "raw.csv",
                              methods="dct,pbvs,ibvs", ours="dct", out=None)
    assert credit_main(args) == 0, capsys.readouterr().err
    assert "dct-paper" not in capsys.readouterr().out


def test_the_best_baseline_is_picked_from_every_baseline_of_the_filtered_run():
    # predictive has no raw run and is not among --methods, but it is the faster baseline
    # at the same SR: the pick must not miss it.
    filtered, raw = _runs()
    filtered += [dict(r, method="predictive", duration_s=4.0) for r in filtered
                 if r["method"] == "pbvs"]
    text = format_credit_table(filtered, raw, methods=["dct", "pbvs", "ibvs"], n_boot=200)
    assert "best filtered baseline (predictive: of pbvs, ibvs, predictive," in text
    (ours,) = [line for line in text.splitlines() if line.startswith("| dct | predictive |")]
    assert "**+0.50** [+0.50, +0.50] (6/6)" in ours
    assert "| predictive | predictive (raw) |" not in text
