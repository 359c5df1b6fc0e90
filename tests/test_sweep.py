"""The sweep (``dct-drake bench``): files, resuming, seeds, errors, executors, and the Table I
aggregation."""

import argparse
import csv
import dataclasses as dc
import json
import math
import os
from pathlib import Path
import warnings

import pytest

from dct_drake import sweep
from dct_drake.sweep import executors
from dct_drake.suite import SuiteError, load_suite
from dct_drake.sweep.cli import trial_variant
from dct_drake.methods import METHODS

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _parse(argv):
    return sweep.add_bench_arguments(argparse.ArgumentParser()).parse_args(argv)


def _write_suite(tmp_path, entries, name="suite.yaml"):
    lines = ["name: test_suite", "scenarios:"]
    lines += [f"  - {{file: {file}, category: {category}}}" for file, category in entries]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _read_csv(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def test_sweep_in_worker_pool_writes_everything_and_resumes(tmp_path, capsys):
    """The CI bench: 2 scenarios x every method x 1 attempt (0.3 s each: the pool's files
    and resume are under test, not the trials)."""
    suite = _write_suite(
        tmp_path,
        [(SCENARIOS / "translation.yaml", "translation"),
         (SCENARIOS / "mixed_disturbance.yaml", "mixed")],
    )
    out = tmp_path / "out"
    methods = list(METHODS)
    argv = ["--suite", str(suite), "--methods", "all", "--attempts", "1",
            "--workers", "2", "--out", str(out), "--duration", "0.3"]
    assert sweep.bench_main(_parse(argv)) == 0
    printed = capsys.readouterr()
    assert "| Method | Cat. | Att. | Scen. |" in printed.out
    assert f"[{2 * len(methods)}/{2 * len(methods)}]" in printed.err

    for name in ("results.csv", "table.md", "error_vs_time.png", "paths_3d.png",
                 "success_by_category.png"):
        assert (out / name).is_file(), name
    header, rows = _read_csv(out / "results.csv")
    assert header == list(sweep.ROW_KEYS) + sweep.metric_columns()
    assert {(r["scenario"], r["method"]) for r in rows} == {
        (s, m) for s in ("translation", "mixed_disturbance") for m in methods
    }
    for row in rows:
        assert row["error"] == ""
        assert row["estimator"] == METHODS[row["method"]].estimator, row["method"]
        assert float(row["sim_duration_s"]) == pytest.approx(0.3, abs=0.02)
        for column in header:
            # Empty when so: unsettled, no obstacle, and in 0.3 s the gripper does not reach the
            # band (no tracking window).
            if column in ("error", "duration_s", "min_obstacle_distance_m",
                          "tracking_error_mm", "tracking_error_max_mm"):
                continue
            assert row[column] != "", (row["method"], column)
        # Neither scenario has an obstacle: no obstacle distance to report.
        assert row["min_obstacle_distance_m"] == ""
        # An unsettled trial has no settling time; a settled one has a finite one.
        assert (row["duration_s"] == "") == (row["settled"] == "False")
    assert {r["category"] for r in rows if r["scenario"] == "mixed_disturbance"} == {"mixed"}

    table_lines = (out / "table.md").read_text().splitlines()
    (header_line,) = [l for l in table_lines if l.startswith("| Method | Cat. |")]
    headers = [c.strip() for c in header_line.strip("|").split("|")]
    assert headers[:11] == ["Method", "Cat.", "Att.", "Scen.", "Dur. (s)", "PE (mm)", "SR (%)",
                            "OS/OC", "Dur. ∩ (s)", "PE ∩ (mm)", "n ∩"]
    for method in methods:
        (line,) = [l for l in table_lines if l.startswith(f"| {method} |")]
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert len(cells) == len(headers)
        assert cells[1] == sweep.METHOD_CATEGORIES[method]
        assert cells[2:4] == ["2", "2"]  # 2 attempts over 2 scenarios

    # The same arguments again: every trial is found done, none runs, the results stay.
    again = sweep.run_bench(
        sweep.resolve_scenarios([(e.file, e.category) for e in load_suite(suite).scenarios],
                                duration_s=0.3),
        methods, attempts=1, workers=2, out_dir=out, duration_s=0.3,
        variant=trial_variant(_parse(argv)),
    )
    n = 2 * len(methods)
    # The bench's default arm is the kinematic one: every record says so.
    records = [json.loads(p.read_text()) for p in (out / "trials").glob("*/*/*.json")]
    assert len(records) == n
    assert all(r["variant"] == [["plant", "kinematic"]] and r["plant"] == "kinematic"
               for r in records)
    assert (again.ran, again.skipped, again.total) == (0, n, n)
    assert _read_csv(out / "results.csv")[1] == rows


def test_in_process_sweep_seeds_errors_and_invalidation(tmp_path, monkeypatch):
    from dct_drake import trial

    real_simulate = trial.simulate_trial

    def simulate_or_raise(scenario, method, *, seed=None):
        if method == "ibvs" and seed == scenario.seed + 1:
            raise RuntimeError("injected failure\nsecond line")
        return real_simulate(scenario, method, seed=seed)

    monkeypatch.setattr(trial, "simulate_trial", simulate_or_raise)
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                        duration_s=0.3)
    base_seed = scenarios[0].seed
    out = tmp_path / "out"
    summary = sweep.run_bench(scenarios, ["dct", "ibvs"], attempts=2, workers=0, out_dir=out,
                              duration_s=0.3)
    assert (summary.ran, summary.skipped, summary.errors) == (4, 0, 1)
    _, rows = _read_csv(out / "results.csv")
    assert [(r["method"], int(r["attempt"]), int(r["seed"])) for r in rows] == [
        ("dct", 0, base_seed), ("dct", 1, base_seed + 1),
        ("ibvs", 0, base_seed), ("ibvs", 1, base_seed + 1),
    ]
    (failed,) = [r for r in rows if r["error"]]
    assert (failed["method"], failed["attempt"]) == ("ibvs", "1")
    assert failed["error"] == "RuntimeError: injected failure second line"
    assert failed["success"] == "False" and failed["position_error_mm"] == ""
    assert "1 trial(s) raised" in (out / "table.md").read_text()
    # The tables come back the same from results.csv (floats, None, booleans round-trip).
    assert sweep.format_tables(sweep.read_results_csv(out / "results.csv"),
                               methods=["dct", "ibvs"]) == (out / "table.md").read_text()

    # A trial that raised is recorded, not retried; a trial whose record is missing (as after
    # a kill) runs again, alone; a changed duration runs everything anew.
    (out / "trials" / "rotation" / "dct" / "1.json").unlink()
    resumed = sweep.run_bench(scenarios, ["dct", "ibvs"], attempts=2, workers=0, out_dir=out,
                              duration_s=0.3)
    assert (resumed.ran, resumed.skipped, resumed.errors) == (1, 3, 1)
    assert [r["seed"] for r in resumed.rows] == [r["seed"] for r in summary.rows]
    longer = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                     duration_s=0.4)
    rerun = sweep.run_bench(longer, ["dct"], attempts=1, workers=0, out_dir=out, duration_s=0.4)
    assert (rerun.ran, rerun.skipped) == (1, 0)
    assert float(rerun.rows[0]["sim_duration_s"]) == pytest.approx(0.4, abs=0.02)


def test_bad_method_exits_2_naming_it(tmp_path, capsys):
    argv = ["--scenarios", str(SCENARIOS / "translation.yaml"), "--methods", "dct,nope",
            "--out", str(tmp_path)]
    assert sweep.bench_main(_parse(argv)) == 2
    assert "unknown method(s) 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


def test_methods_list():
    assert sweep.parse_methods("all") == list(METHODS)
    assert sweep.parse_methods(" ibvs, dct ,ibvs") == ["ibvs", "dct"]
    assert set(sweep.PAPER_METHODS) <= set(METHODS)
    assert set(sweep.METHOD_CATEGORIES) == set(METHODS)


def test_suite_errors_name_file_and_entry(tmp_path):
    good = SCENARIOS / "translation.yaml"
    missing = _write_suite(tmp_path, [(good, "translation"), ("nowhere.yaml", "mixed")])
    with pytest.raises(SuiteError, match=r"suite.yaml: scenarios\[1\]\.file: "
                       r"\(nowhere.yaml\) file not found"):
        load_suite(missing)

    category = _write_suite(tmp_path, [(good, "sideways")], name="category.yaml")
    with pytest.raises(SuiteError, match=r"category.yaml: scenarios\[0\]\.category: "
                       r"\('sideways'\) must be one of"):
        load_suite(category)

    typo = tmp_path / "typo.yaml"
    typo.write_text(f"scenarios:\n  - {{file: {good}, category: mixed}}\n"
                    f"  - {{file: {good}, categroy: mixed}}\n")
    with pytest.raises(SuiteError, match=r"typo.yaml: scenarios\[1\]: .*categroy"):
        load_suite(typo)

    empty = _write_suite(tmp_path, [], name="empty.yaml")
    with pytest.raises(SuiteError, match=r"empty.yaml: scenarios: the list is empty"):
        load_suite(empty)

    twice = _write_suite(tmp_path, [(good, "translation"), (good, "mixed")], name="twice.yaml")
    entries = [(e.file, e.category) for e in load_suite(twice).scenarios]
    with pytest.raises(sweep.BenchError, match="scenario name 'translation' is also"):
        sweep.resolve_scenarios(entries)


def _row(method, scenario, category, *, success, attempt=0, duration_s=None, pe=5.0, osoc=0,
         error="", **extra):
    return {
        "method": method, "scenario": scenario, "category": category, "attempt": attempt,
        "success": success, "duration_s": duration_s, "position_error_mm": None if error else pe,
        "overshoot_oscillation": None if error else osoc, "error": error, **extra,
    }


def test_table_aggregation_of_known_rows():
    rows = [
        _row("dct", "a", "mixed", success=True, attempt=0, duration_s=6.0, pe=3.0, osoc=0),
        _row("dct", "a", "mixed", success=True, attempt=1, duration_s=8.0, pe=5.0, osoc=1),
        _row("dct", "b", "rotation", success=True, attempt=0, duration_s=7.0, pe=4.0, osoc=0),
        _row("dct", "b", "rotation", success=False, attempt=1, pe=40.0, osoc=2),
        _row("ibvs", "a", "mixed", success=False, pe=30.0, osoc=3),
        _row("ibvs", "b", "rotation", success=False, error="RuntimeError: boom"),
    ]
    dct, ibvs = sweep.summarize(rows)
    assert (dct.method, dct.category, dct.attempts, dct.scenarios, dct.successes) == (
        "dct", "ours", 4, 2, 3)
    # Dur. and PE over the 3 successes: sample sd of (6, 8, 7) and (3, 5, 4) is 1.
    assert dct.duration_mean_s == pytest.approx(7.0)
    assert dct.duration_sd_s == pytest.approx(1.0)
    assert dct.position_error_mean_mm == pytest.approx(4.0)
    assert dct.position_error_sd_mm == pytest.approx(1.0)
    assert dct.success_rate == pytest.approx(0.75)
    assert dct.overshoot_oscillation_mean == pytest.approx(0.75)  # (0 + 1 + 0 + 2) / 4
    assert (ibvs.attempts, ibvs.successes, ibvs.errors) == (2, 0, 1)
    assert math.isnan(ibvs.duration_mean_s) and math.isnan(ibvs.position_error_mean_mm)
    assert ibvs.overshoot_oscillation_mean == pytest.approx(3.0)  # The raised trial left out.
    # ibvs succeeded nowhere, so no trial is common to both methods.
    assert dct.common_trials == ibvs.common_trials == 0
    assert math.isnan(dct.common_duration_mean_s)

    assert sweep.success_by_category(rows) == {
        "rotation": {"dct": (1, 2), "ibvs": (0, 1)},
        "mixed": {"dct": (2, 2), "ibvs": (0, 1)},
    }
    text = sweep.format_tables(rows)
    assert "| dct | ours | 4 | 2 | 7.0 ± 1.0 | 4.0 ± 1.0 | 75 | 0.8 | - | - | 0 |" in text
    assert "| ibvs | feature-guided servoing | 2 | 2 | - | - | 0 | 3.0 | - | - | 0 |" in text
    assert "| rotation | 50 (1/2) | 0 (0/1) |" in text
    assert "1 trial(s) raised" in text
    # Without extra metrics in the rows, no extra column.
    assert "| Method | Cat. | Att. | Scen. | Dur. (s) | PE (mm) | SR (%) | OS/OC | Dur. ∩ (s) " \
        "| PE ∩ (mm) | n ∩ |\n" in text


def _three_methods():
    """dct, pbvs, global-plan on trials (a, 0), (a, 1), (b, 0), (b, 1). All three succeeded
    (a, 0) and (b, 0) only: pbvs failed (a, 1), global-plan raised on (b, 1)."""
    def row(method, scenario, attempt, duration_s, pe, osoc=0, success=True, **extra):
        return _row(method, scenario, "mixed", success=success, attempt=attempt,
                    duration_s=duration_s if success else None, pe=pe, osoc=osoc, **extra)

    return [
        row("dct", "a", 0, 4.0, 1.0), row("dct", "a", 1, 6.0, 3.0),
        row("dct", "b", 0, 5.0, 2.0), row("dct", "b", 1, 9.0, 9.0),
        row("pbvs", "a", 0, 3.0, 2.0, osoc=1), row("pbvs", "a", 1, None, 50.0, osoc=2,
                                                    success=False),
        row("pbvs", "b", 0, 7.0, 4.0), row("pbvs", "b", 1, 2.0, 1.0),
        row("global-plan", "a", 0, 8.0, 6.0), row("global-plan", "a", 1, 1.0, 1.0),
        row("global-plan", "b", 0, 6.0, 2.0),
        _row("global-plan", "b", "mixed", success=False, attempt=1, error="RuntimeError: x"),
    ]


def test_common_success_averages_by_hand():
    rows = _three_methods()
    assert sweep.common_successes(rows) == {("a", 0), ("b", 0)}
    # Two methods only: dct and pbvs share (a, 0), (b, 0), (b, 1).
    assert sweep.common_successes(rows, methods=["dct", "pbvs"]) == {
        ("a", 0), ("b", 0), ("b", 1)}
    dct, pbvs, plan = sweep.summarize(rows)
    # dct over its own 4 successes: Dur. (4, 6, 5, 9), PE (1, 3, 2, 9).
    assert dct.duration_mean_s == pytest.approx(6.0)
    assert dct.duration_sd_s == pytest.approx(math.sqrt(14 / 3))
    assert dct.position_error_mean_mm == pytest.approx(3.75)
    # Over the 2 common trials: dct (4, 5) and (1, 2); pbvs (3, 7) and (2, 4); global-plan
    # (8, 6) and (6, 2).
    assert dct.common_trials == pbvs.common_trials == plan.common_trials == 2
    assert (dct.common_duration_mean_s, dct.common_duration_sd_s) == pytest.approx(
        (4.5, math.sqrt(0.5)))
    assert (dct.common_position_error_mean_mm, dct.common_position_error_sd_mm) == (
        pytest.approx((1.5, math.sqrt(0.5))))
    assert (pbvs.common_duration_mean_s, pbvs.common_duration_sd_s) == pytest.approx(
        (5.0, math.sqrt(8.0)))
    assert (pbvs.common_position_error_mean_mm, pbvs.common_position_error_sd_mm) == (
        pytest.approx((3.0, math.sqrt(2.0))))
    assert (plan.common_duration_mean_s, plan.common_position_error_mean_mm) == pytest.approx(
        (7.0, 4.0))
    text = sweep.format_tables(rows)
    assert "| dct | ours | 4 | 2 | 6.0 ± 2.2 | 3.8 ± 3.6 | 100 | 0.0 | 4.5 ± 0.7 | 1.5 ± 0.7 " \
        "| 2 |" in text
    assert "| pbvs | pose servoing | 4 | 2 | 4.0 ± 2.6 | 2.3 ± 1.5 | 75 | 0.8 | 5.0 ± 2.8 " \
        "| 3.0 ± 1.4 | 2 |" in text
    # The table of a subset of methods takes the trials common to that subset.
    (dct_only, pbvs_only) = sweep.summarize(rows, methods=["dct", "pbvs"])
    assert dct_only.common_trials == 3
    assert dct_only.common_duration_mean_s == pytest.approx(6.0)  # (4, 5, 9)


def test_extra_metric_columns_when_present():
    rows = _three_methods()
    # Records from a newer metrics version carry extra keys; one older record lacks them.
    for row, passes, contact in zip(rows, [0, 2, 1, 1, 3, 0, 0, 0],
                                    [False, False, True, False, True, True, False, False]):
        row.update(goal_passes=passes, target_contact=contact, my_new_count=1)
    rows[0]["my_new_count"] = None
    text = sweep.format_tables(rows)
    lines = {line.split("|")[1].strip(): line for line in text.splitlines()
             if line.startswith("| ")}
    assert lines["Method"].endswith("| n ∩ | Goal passes | Contact (%) | my_new_count |")
    # dct: passes (0, 2, 1, 1) -> 1.00, contact 1 of 4 -> 25 %, my_new_count over 3 trials.
    assert lines["dct"].endswith("| 2 | 1.00 | 25 | 1.00 |")
    # pbvs: passes (3, 0, 0, 0) -> 0.75, contact 2 of 4 -> 50 %.
    assert lines["pbvs"].endswith("| 2 | 0.75 | 50 | 1.00 |")
    # global-plan has no extra values (and one trial raised): '-'.
    assert lines["global-plan"].endswith("| 2 | - | - | - |")
    assert "`goal_passes`" in text and "% of trials with `target_contact`" in text


def test_success_tolerances_and_tracking_error_reach_results_csv_and_table_one(tmp_path):
    import numpy as np

    from dct_drake.metrics import TrialLog, compute_metrics

    def record(attempt, error_m, *, metrics=True):
        t = np.arange(300) / 100.0
        p_WG = np.zeros((300, 3))
        p_WG[:, 0] = np.where(t < 0.5, 0.05, error_m)
        eye = np.broadcast_to(np.eye(3), (300, 3, 3))
        log = TrialLog(t=t, p_WG=p_WG, R_WG=eye, p_WGoal=np.zeros((300, 3)), R_WGoal=eye)
        values = compute_metrics(log, disturbance_end_s=1.0).to_dict()
        if not metrics:  # A record of the metrics before these fields.
            for key in ("success_p5mm", "success_p15mm", "success_ape003", "success_ape008",
                        "tracking_error_mm", "tracking_error_max_mm"):
                del values[key]
        return {"scenario": "a", "category": "mixed", "method": "dct", "attempt": attempt,
                "seed": attempt, "wall_time_s": 1.0, "error": "", "metrics": values}

    # 7 mm and 3 mm at rest, 3 mm again in an older record.
    rows = [sweep.record_to_row(record(0, 0.007)), sweep.record_to_row(record(1, 0.003)),
            sweep.record_to_row(record(2, 0.003, metrics=False))]
    assert (rows[0]["success_p5mm"], rows[0]["success_p15mm"]) == (False, True)
    assert rows[0]["tracking_error_mm"] == pytest.approx(7.0)
    assert rows[2]["success_p5mm"] is None and rows[2]["tracking_error_mm"] is None
    sweep.write_results_csv(tmp_path / "results.csv", rows)
    back = sweep.read_results_csv(tmp_path / "results.csv")
    assert [r["success_p5mm"] for r in back] == [False, True, None]
    assert back[1]["tracking_error_max_mm"] == pytest.approx(3.0)
    lines = {line.split("|")[1].strip(): line for line in sweep.format_tables(back).splitlines()
             if line.startswith("| ")}
    headers = [h.strip() for h in lines["Method"].split("|")]
    for header in ("SR 5 mm (%)", "SR 15 mm (%)", "SR APE .03 (%)", "SR APE .08 (%)",
                   "Track. err. (mm)", "Track. max (mm)"):
        assert header in headers
    cells = dict(zip(headers, (c.strip() for c in lines["dct"].split("|"))))
    # Over the two trials that recorded them: 5 mm 1 of 2, tracking (7 + 3) / 2 mm.
    assert (cells["SR (%)"], cells["SR 5 mm (%)"], cells["SR 15 mm (%)"]) == ("100", "50", "100")
    assert cells["Track. err. (mm)"] == "5.00"


def test_ablation_table_against_a_reference():
    rows = _three_methods()
    pbvs, plan = sweep.compare_to_reference(rows, "dct")
    assert (pbvs.method, pbvs.reference, pbvs.trials, pbvs.both_succeeded) == (
        "pbvs", "dct", 4, 3)
    assert (pbvs.success_rate, pbvs.reference_success_rate) == (0.75, 1.0)
    # Paired differences pbvs - dct over (a, 0), (b, 0), (b, 1): Dur. (-1, 2, -7), PE (1, 2, -8).
    assert (pbvs.duration_delta_mean_s, pbvs.duration_delta_sd_s) == pytest.approx(
        (-2.0, math.sqrt(21.0)))
    assert (pbvs.position_error_delta_mean_mm, pbvs.position_error_delta_sd_mm) == (
        pytest.approx((-5 / 3, math.sqrt(91 / 3))))
    assert pbvs.overshoot_oscillation_delta == pytest.approx(0.75)  # (1 + 2) / 4
    assert (plan.trials, plan.both_succeeded, plan.success_rate) == (4, 3, 0.75)
    assert plan.overshoot_oscillation_delta == pytest.approx(0.0)  # over the 3 that ran
    text = sweep.format_tables(rows, reference="dct")
    assert "## Against dct (paired by trial)" in text
    assert "| pbvs | 75 | 100 | -25 | 3 | -2.00 ± 4.58 | -1.67 ± 5.51 | +0.75 |" in text
    assert "## Against" not in sweep.format_tables(rows)
    with pytest.raises(ValueError, match="'nope' has no trials"):
        sweep.compare_to_reference(rows, "nope")


def _stored(out):
    """Every stored record of a sweep folder, by (scenario, method, attempt), with the series."""
    import json

    import numpy as np

    stored = {}
    for path in sorted((out / "trials").glob("*/*/*.json")):
        record = json.loads(path.read_text())
        series = path.with_suffix(".npz")
        if series.is_file():
            with np.load(series) as data:
                record["series"] = {key: data[key] for key in data.files}
        stored[(record["scenario"], record["method"], record["attempt"])] = record
    return stored


def _comparable(record):
    """A record without what depends on the machine's speed: the wall and CPU times and the
    real-time factor (simulated over wall time)."""
    record = dict(record)
    del record["wall_time_s"], record["cpu_time_s"]
    record["metrics"] = {k: v for k, v in record["metrics"].items() if k != "realtime_factor"}
    record.pop("series", None)
    return record


def test_dask_cluster_gives_the_local_pools_records_and_resumes(tmp_path):
    """Three trials on a LocalCluster of 2 worker processes and on the local pool of 2: the
    same records, metrics bit for bit (JSON floats are exact), and the same plot series."""
    pytest.importorskip("distributed")
    import numpy as np

    scenarios = sweep.resolve_scenarios([(SCENARIOS / "mixed_disturbance.yaml", "mixed")],
                                        duration_s=0.4)
    methods = ["dct", "pbvs", "ibvs"]
    local = sweep.run_bench(scenarios, methods, attempts=1, workers=2, out_dir=tmp_path / "local",
                            duration_s=0.4)
    dask_out = tmp_path / "dask"
    remote = sweep.run_bench(scenarios, methods, attempts=1, out_dir=dask_out, duration_s=0.4,
                             executor=sweep.DaskExecutor(workers=2))
    assert (local.ran, remote.ran, remote.errors, remote.not_run) == (3, 3, 0, 0)
    by_local, by_dask = _stored(tmp_path / "local"), _stored(dask_out)
    assert set(by_local) == set(by_dask) == {("mixed_disturbance", m, 0) for m in methods}
    for key in by_local:
        assert _comparable(by_dask[key]) == _comparable(by_local[key]), key
        assert by_dask[key]["metrics"]["position_error_mm"] > 0.0
        for name, values in by_local[key]["series"].items():
            np.testing.assert_array_equal(by_dask[key]["series"][name], values)
    assert remote.table_md == local.table_md
    # The local cluster's workers run without Dask's profiler and fast monitors (they slowed
    # a trial by a quarter).
    with sweep.DaskExecutor(workers=2) as executor:
        settings = list(executor.client.run(executors._worker_settings).values())
    assert settings == [executors.DASK_WORKER_CONFIG] * 2
    assert settings[0]["distributed.worker.profile.enabled"] is False

    # Resumable as the local pool: nothing runs again; a lost record runs again, alone.
    again = sweep.run_bench(scenarios, methods, attempts=1, out_dir=dask_out, duration_s=0.4,
                            executor=sweep.DaskExecutor(workers=2))
    assert (again.ran, again.skipped) == (0, 3)
    # This time on a running scheduler, reached by its address (as `--address` does).
    (dask_out / "trials" / "mixed_disturbance" / "pbvs" / "0.json").unlink()
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        # That cluster's worker runs Dask's profiler (the default): said, not refused.
        with pytest.warns(RuntimeWarning, match="PROFILE__ENABLED=False"):
            resumed = sweep.run_bench(
                scenarios, methods, attempts=1, out_dir=dask_out, duration_s=0.4,
                executor=sweep.DaskExecutor(address=cluster.scheduler_address))
    assert (resumed.ran, resumed.skipped) == (1, 2)
    assert _comparable(_stored(dask_out)[("mixed_disturbance", "pbvs", 0)]) == _comparable(
        by_local[("mixed_disturbance", "pbvs", 0)])


SCHEDULER_POLLS = 600
"""How often the Dask-cluster test looks for the scheduler's file before it gives up."""


def _dask_cluster_of_processes(folder, workers):
    """``(scheduler, worker)`` processes as a cluster is started by hand (``dask scheduler``,
    then ``dask worker`` with ``workers`` one-thread processes), on free ports; returns them
    with the scheduler's address once every worker has joined."""
    import subprocess
    import sys
    import time

    dask = Path(sys.executable).parent / "dask"
    scheduler_file = folder / "scheduler.json"
    scheduler = subprocess.Popen(
        [str(dask), "scheduler", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(scheduler_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder)
    worker = subprocess.Popen(
        [str(dask), "worker", "--scheduler-file", str(scheduler_file), "--nworkers",
         str(workers), "--nthreads", "1", "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder,
        env=os.environ | executors.DASK_WORKER_ENVIRONMENT)
    from distributed import Client

    # Polled, not timed: a scheduler that exits without its file fails the test at once, one
    # that hangs after SCHEDULER_POLLS polls of 0.2 s.
    for _ in range(SCHEDULER_POLLS):
        if scheduler_file.is_file():
            break
        assert scheduler.poll() is None, f"the scheduler exited ({scheduler.returncode})"
        time.sleep(0.2)
    else:
        pytest.fail("the scheduler wrote no scheduler file")
    address = json.loads(scheduler_file.read_text())["address"]
    with Client(address, timeout=60) as client:
        client.wait_for_workers(workers, timeout=120)
    return scheduler, worker, address


@pytest.mark.closed_loop
def test_a_cluster_of_separate_processes_runs_the_sweep_as_the_local_pool(tmp_path):
    """A scheduler and two workers started as separate processes (as on a real cluster):
    the trials' records equal those run in this process, bit for bit."""
    pytest.importorskip("distributed")
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "mixed_disturbance.yaml", "mixed")],
                                        duration_s=0.4)
    methods = ["dct", "pbvs"]
    here = sweep.run_bench(scenarios, methods, attempts=1, workers=0,
                           out_dir=tmp_path / "here", duration_s=0.4)
    scheduler, worker, address = _dask_cluster_of_processes(tmp_path, 2)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            remote = sweep.run_bench(scenarios, methods, attempts=1,
                                     out_dir=tmp_path / "remote", duration_s=0.4,
                                     executor=sweep.DaskExecutor(address=address))
    finally:
        for process in (worker, scheduler):
            process.terminate()
        for process in (worker, scheduler):
            process.wait(timeout=60)
    assert (here.ran, remote.ran, remote.errors, remote.not_run) == (2, 2, 0, 0)
    # Workers started as the docs say run without Dask's profiler: no warning.
    assert not [w for w in caught if "profiler" in str(w.message)]
    by_here, by_remote = _stored(tmp_path / "here"), _stored(tmp_path / "remote")
    assert set(by_here) == set(by_remote) == {("mixed_disturbance", m, 0) for m in methods}
    for key in by_here:
        assert _comparable(by_remote[key]) == _comparable(by_here[key]), key


def test_a_variant_reaches_the_trial_and_keys_the_records(tmp_path, monkeypatch):
    from dct_drake import trial

    real_simulate = trial.simulate_trial
    seen = []

    def simulate(scenario, method, *, seed=None):
        seen.append(scenario.robot.plant)
        return real_simulate(scenario, method, seed=seed)

    monkeypatch.setattr(trial, "simulate_trial", simulate)
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                        duration_s=0.2)
    out = tmp_path / "out"
    kinematic = (("plant", "kinematic"),)
    first = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2, variant=kinematic)
    assert first.ran == 1 and seen == ["kinematic"]
    assert (out / "trials" / "rotation+plant=kinematic" / "dct" / "0.json").is_file()
    same = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                           duration_s=0.2, variant=kinematic)
    assert (same.ran, same.skipped) == (0, 1)
    # Another variant (or none) is another trial, with its own record beside the first.
    other = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2)
    assert (other.ran, other.skipped) == (1, 0) and seen[-1] == "dynamic"
    assert (out / "trials" / "rotation" / "dct" / "0.json").is_file()
    again = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2, variant=kinematic)
    assert (again.ran, again.skipped) == (0, 1)


def test_a_variant_with_many_overrides_is_stored_under_a_short_folder_and_resumes(tmp_path):
    """Six overrides made a folder name over 255 bytes, which the file system refused."""
    from dct_drake.sweep.store import MAX_FOLDER_BYTES, trial_folder, trial_name

    scenarios = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                        duration_s=0.2)
    variant = (("plant", "kinematic"), ("profile", "learned_keypoints")) + tuple(
        ("set", key, value) for key, value in (
            ("dct_tracker.feedback_gain", "10"), ("baselines.pbvs_gain", "4"),
            ("baselines.pbvs_ff_gain", "2"), ("baselines.ibvs_gain", "2.5"),
            ("baselines.predictive_smoothness", "0.5"),
            ("baselines.global_plan_servo_gain", "8"))) + (("commander", "legacy"),)
    assert len(trial_name("rotation", variant).encode()) > 255
    folder = trial_folder("rotation", variant)
    assert len(folder.encode()) <= MAX_FOLDER_BYTES and "~" in folder
    assert folder != trial_folder("rotation", variant[:-1] + (("set", "x.y", "9"),))
    assert trial_folder("rotation", variant[:1]) == "rotation+plant=kinematic"
    out = tmp_path / "out"
    first = sweep.run_bench(scenarios, ["pbvs"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2, variant=variant)
    assert (first.ran, first.errors, first.not_run) == (1, 0, 0)
    record = json.loads((out / "trials" / folder / "pbvs" / "0.json").read_text())
    assert record["variant"] == [list(step) for step in variant]
    again = sweep.run_bench(scenarios, ["pbvs"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2, variant=variant)
    assert (again.ran, again.skipped) == (0, 1)


def test_worker_with_another_scenario_loses_the_trial_unrecorded(tmp_path, capsys):
    import dataclasses

    (scenario,) = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                          duration_s=0.2)
    stale = dataclasses.replace(scenario, digest="0" * 16)
    out = tmp_path / "out"
    summary = sweep.run_bench([stale], ["dct"], attempts=1, workers=0, out_dir=out,
                              duration_s=0.2)
    assert (summary.ran, summary.not_run, summary.rows) == (0, 1, [])
    assert "ScenarioMismatch" in capsys.readouterr().err
    assert not (out / "trials" / "rotation" / "dct" / "0.json").exists()


def test_executor_options_are_checked(tmp_path, capsys):
    base = ["--scenarios", str(SCENARIOS / "translation.yaml"), "--out", str(tmp_path)]
    assert sweep.bench_main(_parse(base + ["--address", "tcp://127.0.0.1:1"])) == 2
    assert "--address: only with --executor dask" in capsys.readouterr().err
    assert sweep.bench_main(_parse(base + ["--methods", "dct", "--reference", "pbvs"])) == 2
    assert "--reference: ('pbvs') must be one of --methods" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        _parse(base + ["--executor", "ray"])
    assert not (tmp_path / "results.csv").exists()


def test_old_bench_module_keeps_its_names():
    from dct_drake import bench, suite

    assert bench.run_bench is sweep.run_bench and bench.bench_main is sweep.bench_main
    assert bench.load_suite is suite.load_suite
    assert bench.SCENARIO_CATEGORIES == suite.SCENARIO_CATEGORIES
    assert issubclass(bench.BenchError, suite.SuiteError)


def test_records_of_older_metric_definitions_are_run_again(tmp_path):
    from dct_drake.metrics import METRICS_VERSION
    from dct_drake.sweep.store import load_done, store_record
    from dct_drake.sweep.tasks import TrialTask

    task = TrialTask(scenario_path="s.yaml", scenario="s", category="mixed", digest="d",
                     method="dct", attempt=0, seed=3, duration_s=None)
    record = {"scenario": "s", "method": "dct", "attempt": 0, "seed": 3,
              "scenario_digest": "d", "options": {}, "error": None, "wall_time_s": 1.0,
              "metrics": {"metrics_version": METRICS_VERSION, "success": True}}
    store_record(tmp_path, dict(record))
    assert load_done(tmp_path, task)["metrics"]["success"] is True
    record["metrics"] = {"metrics_version": METRICS_VERSION - 1, "success": True}
    store_record(tmp_path, dict(record))
    assert load_done(tmp_path, task) is None


def test_override_flags_become_set_steps_keyed_apart_and_checked(tmp_path, capsys):
    from dct_drake.scenario import load_scenario
    from dct_drake.sweep.store import record_path
    from dct_drake.sweep.tasks import TrialTask

    args = _parse(["--plant", "scenario", "--override",
                   "perception.noise.extrinsic_bias_position_m=0.003", "--override",
                   "perception.noise.extrinsic_bias_angle_rad=0.0175"])
    variant = trial_variant(args)
    assert variant == (("set", "perception.noise.extrinsic_bias_position_m", "0.003"),
                       ("set", "perception.noise.extrinsic_bias_angle_rad", "0.0175"))
    scenario = load_scenario(SCENARIOS / "mixed_disturbance.yaml")
    biased = sweep.apply_variant(scenario, variant)
    assert biased.perception.noise.extrinsic_bias_position_m == 0.003
    assert biased.perception.noise.extrinsic_bias_angle_rad == 0.0175
    assert scenario.perception.noise.extrinsic_bias_position_m is None
    task = TrialTask(scenario_path="s.yaml", scenario="s", category="mixed", digest="d",
                     method="dct", attempt=0, seed=3, duration_s=None, variant=variant[:1])
    assert record_path(tmp_path, *task.key) == (
        tmp_path / "trials" / "s+set=perception.noise.extrinsic_bias_position_m=0.003" / "dct"
        / "0.json")
    # An override that sets the scenario's own value is the base trial; one that changes it
    # is not.
    assert sweep.drop_neutral(scenario, (
        ("set", "perception.noise.pixel_sigma_px", "0.5"),
        ("set", "perception.noise.extrinsic_bias_angle_rad", "0.0175"))) == (
        ("set", "perception.noise.extrinsic_bias_angle_rad", "0.0175"),)
    # A bad field or value is refused before any trial, naming it.
    for override, needle in (("perception.noise.extrinsic_bias_position_m=0.5",
                              "perception.noise.extrinsic_bias_position_m"),
                             ("perception.noise.no_such_field=1", "no_such_field"),
                             ("no_equals_sign", "KEY=VALUE")):
        argv = ["--scenarios", str(SCENARIOS / "translation.yaml"), "--methods", "dct",
                "--workers", "0", "--out", str(tmp_path / "out"), "--override", override]
        assert sweep.bench_main(_parse(argv)) == 2
        error = capsys.readouterr().err
        assert needle in error and "\n" not in error.strip(), error
    assert not (tmp_path / "out" / "trials").exists()


def test_plant_and_profile_flags_become_the_trials_variant():
    args = _parse(["--plant", "dynamic", "--profile", "learned_keypoints"])
    assert trial_variant(args) == (("plant", "dynamic"), ("profile", "learned_keypoints"))
    # The bench runs the kinematic arm unless told otherwise; 'scenario' keeps each file's.
    assert trial_variant(_parse([])) == (("plant", "kinematic"),)
    assert trial_variant(_parse(["--plant", "scenario"])) == ()


def test_a_variant_is_plain_data_keyed_apart_from_the_base_trial(tmp_path):
    from dct_drake.scenario import load_scenario
    from dct_drake.sweep.store import record_path
    from dct_drake.sweep.tasks import TrialTask
    from dct_drake.sweep.variants import VariantError, as_variant

    base = TrialTask(scenario_path="s.yaml", scenario="s", category="mixed", digest="d",
                     method="dct", attempt=0, seed=3, duration_s=None)
    # From a record's JSON lists back to the task's tuples, the same key.
    faulted = dc.replace(base, variant=[["fault", "dropout_rate", 0.5]])
    assert faulted.variant == (("fault", "dropout_rate", 0.5),)
    assert faulted.key == ("s", "dct", 0, (("fault", "dropout_rate", 0.5),)) != base.key
    assert record_path(tmp_path, *base.key) == tmp_path / "trials" / "s" / "dct" / "0.json"
    assert record_path(tmp_path, *faulted.key) == (
        tmp_path / "trials" / "s+fault=dropout_rate=0.5" / "dct" / "0.json")
    with pytest.raises(VariantError, match="kind must be one of"):
        as_variant([("colour", "red")])
    with pytest.raises(VariantError, match="takes 2 argument"):
        as_variant([("fault", "dropout_rate")])
    # A step that leaves the scenario as it is goes: no dropouts and the shipped 0.5 px are
    # the base trial, no latency is not (the shipped camera delivers 30 ms late).
    scenario = load_scenario(SCENARIOS / "mixed_disturbance.yaml")
    assert sweep.drop_neutral(scenario, (
        ("fault", "dropout_rate", 0.0), ("noise", 0.5), ("fault", "latency_s", 0.0),
        ("plant", "dynamic"))) == (("fault", "latency_s", 0.0),)


def test_the_cluster_recipe_sets_every_dask_worker_setting():
    """docs/sweeps.md's `dask worker` recipe exports each of ``DASK_WORKER_ENVIRONMENT``."""
    recipe = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    for name, value in executors.DASK_WORKER_ENVIRONMENT.items():
        assert f"{name}={value}" in recipe, name
