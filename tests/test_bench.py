"""The bench sweep: files, resuming, seeds, errors, and the Table I aggregation."""

import argparse
import csv
import math
from pathlib import Path

import pytest

from dct_drake import bench
from dct_drake.methods import METHODS

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _parse(argv):
    return bench.add_bench_arguments(argparse.ArgumentParser()).parse_args(argv)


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
    """The CI bench: 2 scenarios x every method x 1 attempt (1 s each)."""
    suite = _write_suite(
        tmp_path,
        [(SCENARIOS / "translation.yaml", "translation"),
         (SCENARIOS / "mixed_disturbance.yaml", "mixed")],
    )
    out = tmp_path / "out"
    methods = list(METHODS)
    argv = ["--suite", str(suite), "--methods", "all", "--attempts", "1",
            "--workers", "2", "--out", str(out), "--duration", "1.0"]
    assert bench.bench_main(_parse(argv)) == 0
    printed = capsys.readouterr()
    assert "| Method | Cat. | Att. | Scen. |" in printed.out
    assert f"[{2 * len(methods)}/{2 * len(methods)}]" in printed.err

    for name in ("results.csv", "table.md", "error_vs_time.png", "paths_3d.png",
                 "success_by_category.png"):
        assert (out / name).is_file(), name
    header, rows = _read_csv(out / "results.csv")
    assert header == list(bench.ROW_KEYS) + bench.metric_columns()
    assert {(r["scenario"], r["method"]) for r in rows} == {
        (s, m) for s in ("translation", "mixed_disturbance") for m in methods
    }
    for row in rows:
        assert row["error"] == ""
        assert float(row["sim_duration_s"]) == pytest.approx(1.0, abs=0.02)
        for column in header:
            if column in ("error", "duration_s"):
                continue
            assert row[column] != "", (row["method"], column)
        # An unsettled trial has no settling time; a settled one has a finite one.
        assert (row["duration_s"] == "") == (row["settled"] == "False")
    assert {r["category"] for r in rows if r["scenario"] == "mixed_disturbance"} == {"mixed"}

    table_lines = (out / "table.md").read_text().splitlines()
    for method in methods:
        (line,) = [l for l in table_lines if l.startswith(f"| {method} |")]
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert len(cells) == 8
        assert cells[1] == bench.METHOD_CATEGORIES[method]
        assert cells[2:4] == ["2", "2"]  # 2 attempts over 2 scenarios

    # The same arguments again: every trial is found done, none runs, the results stay.
    again = bench.run_bench(
        bench.resolve_scenarios([(e.file, e.category) for e in bench.load_suite(suite).scenarios],
                                duration_s=1.0),
        methods, attempts=1, workers=2, out_dir=out, duration_s=1.0,
    )
    n = 2 * len(methods)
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
    scenarios = bench.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                        duration_s=0.3)
    base_seed = scenarios[0].seed
    out = tmp_path / "out"
    summary = bench.run_bench(scenarios, ["dct", "ibvs"], attempts=2, workers=0, out_dir=out,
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

    # A trial that raised is recorded, not retried; a trial whose record is missing (as after
    # a kill) runs again, alone; a changed duration runs everything anew.
    (out / "trials" / "rotation" / "dct" / "1.json").unlink()
    resumed = bench.run_bench(scenarios, ["dct", "ibvs"], attempts=2, workers=0, out_dir=out,
                              duration_s=0.3)
    assert (resumed.ran, resumed.skipped, resumed.errors) == (1, 3, 1)
    assert [r["seed"] for r in resumed.rows] == [r["seed"] for r in summary.rows]
    longer = bench.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                     duration_s=0.4)
    rerun = bench.run_bench(longer, ["dct"], attempts=1, workers=0, out_dir=out, duration_s=0.4)
    assert (rerun.ran, rerun.skipped) == (1, 0)
    assert float(rerun.rows[0]["sim_duration_s"]) == pytest.approx(0.4, abs=0.02)


def test_bad_method_exits_2_naming_it(tmp_path, capsys):
    argv = ["--scenarios", str(SCENARIOS / "translation.yaml"), "--methods", "dct,nope",
            "--out", str(tmp_path)]
    assert bench.bench_main(_parse(argv)) == 2
    assert "unknown method(s) 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


def test_methods_list():
    assert bench.parse_methods("all") == list(METHODS)
    assert bench.parse_methods(" ibvs, dct ,ibvs") == ["ibvs", "dct"]
    assert set(bench.PAPER_METHODS) <= set(METHODS)
    assert set(bench.METHOD_CATEGORIES) == set(METHODS)


def test_suite_errors_name_file_and_entry(tmp_path):
    good = SCENARIOS / "translation.yaml"
    missing = _write_suite(tmp_path, [(good, "translation"), ("nowhere.yaml", "mixed")])
    with pytest.raises(bench.BenchError, match=r"suite.yaml: scenarios\[1\]\.file: "
                       r"\(nowhere.yaml\) file not found"):
        bench.load_suite(missing)

    category = _write_suite(tmp_path, [(good, "sideways")], name="category.yaml")
    with pytest.raises(bench.BenchError, match=r"category.yaml: scenarios\[0\]\.category: "
                       r"\('sideways'\) must be one of"):
        bench.load_suite(category)

    typo = tmp_path / "typo.yaml"
    typo.write_text(f"scenarios:\n  - {{file: {good}, category: mixed}}\n"
                    f"  - {{file: {good}, categroy: mixed}}\n")
    with pytest.raises(bench.BenchError, match=r"typo.yaml: scenarios\[1\]: .*categroy"):
        bench.load_suite(typo)

    empty = _write_suite(tmp_path, [], name="empty.yaml")
    with pytest.raises(bench.BenchError, match=r"empty.yaml: scenarios: the list is empty"):
        bench.load_suite(empty)

    twice = _write_suite(tmp_path, [(good, "translation"), (good, "mixed")], name="twice.yaml")
    entries = [(e.file, e.category) for e in bench.load_suite(twice).scenarios]
    with pytest.raises(bench.BenchError, match="scenario name 'translation' is also"):
        bench.resolve_scenarios(entries)


def _row(method, scenario, category, *, success, duration_s=None, pe=5.0, osoc=0, error=""):
    return {
        "method": method, "scenario": scenario, "category": category, "success": success,
        "duration_s": duration_s, "position_error_mm": None if error else pe,
        "overshoot_oscillation": None if error else osoc, "error": error,
    }


def test_table_aggregation_of_known_rows():
    rows = [
        _row("dct", "a", "mixed", success=True, duration_s=6.0, pe=3.0, osoc=0),
        _row("dct", "a", "mixed", success=True, duration_s=8.0, pe=5.0, osoc=1),
        _row("dct", "b", "rotation", success=True, duration_s=7.0, pe=4.0, osoc=0),
        _row("dct", "b", "rotation", success=False, pe=40.0, osoc=2),
        _row("ibvs", "a", "mixed", success=False, pe=30.0, osoc=3),
        _row("ibvs", "b", "rotation", success=False, error="RuntimeError: boom"),
    ]
    dct, ibvs = bench.summarize(rows)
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

    assert bench.success_by_category(rows) == {
        "rotation": {"dct": (1, 2), "ibvs": (0, 1)},
        "mixed": {"dct": (2, 2), "ibvs": (0, 1)},
    }
    text = bench.format_tables(rows)
    assert "| dct | ours | 4 | 2 | 7.0 ± 1.0 | 4.0 ± 1.0 | 75 | 0.8 |" in text
    assert "| ibvs | feature-guided servoing | 2 | 2 | - | - | 0 | 3.0 |" in text
    assert "| rotation | 50 (1/2) | 0 (0/1) |" in text
    assert "1 trial(s) raised" in text
