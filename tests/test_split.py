"""The dev/test split of the trial seeds (``dct_drake.sweep.split``): the mapping, the flags of
``bench``, ``faults`` and ``run`` reaching the seeds, and the split in the stored identity."""

import argparse
import json
import math
from pathlib import Path

import pytest

from dct_drake import faults, sweep
from dct_drake.cli import main
from dct_drake.models import scenarios_dir
from dct_drake.sweep import cli as sweep_cli
from dct_drake.sweep.split import (
    TEST_SEED_OFFSET, add_split_argument, split_of, trial_seed)
from dct_drake.metrics import METRICS_VERSION
from dct_drake.sweep.store import (
    BadRecord, load_done, read_results_csv, record_path, record_to_row, store_record,
    write_table)
from dct_drake.sweep.tasks import TrialTask

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def test_dev_is_the_old_seed_and_test_is_offset_and_disjoint():
    for scenario_seed in (0, 7):
        assert [trial_seed(scenario_seed, "dev", a) for a in range(3)] == [
            scenario_seed, scenario_seed + 1, scenario_seed + 2]
        assert trial_seed(scenario_seed, "test", 2) == scenario_seed + 1_000_002
    assert TEST_SEED_OFFSET == 1_000_000
    # Disjoint over every allowed attempt: the largest dev seed is below the smallest test one.
    assert trial_seed(0, "dev", TEST_SEED_OFFSET - 1) < trial_seed(0, "test", 0)
    dev = {trial_seed(3, "dev", a) for a in range(2000)}
    test = {trial_seed(3, "test", a) for a in range(2000)}
    assert len(dev) == len(test) == 2000 and not dev & test
    for attempt in (-1, TEST_SEED_OFFSET):
        with pytest.raises(ValueError, match="out of range"):
            trial_seed(0, "test", attempt)
    with pytest.raises(ValueError, match="choose from dev, test"):
        trial_seed(0, "train", 0)
    with pytest.raises(ValueError, match="above"):
        trial_seed(2**31 - 10, "test", 0)


def test_every_method_gets_the_splits_seed_of_an_attempt():
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation"),
                                         (SCENARIOS / "translation.yaml", "translation")])
    methods = ["dct", "pbvs", "ibvs"]
    for split, offset in (("dev", 0), ("test", TEST_SEED_OFFSET)):
        tasks = sweep.make_tasks(scenarios, methods, 3, split=split)
        assert len(tasks) == 2 * 3 * 3 and {t.split for t in tasks} == {split}
        by_trial = {}
        for task in tasks:
            by_trial.setdefault((task.scenario, task.attempt), set()).add(task.seed)
        seeds = {s.name: s.seed for s in scenarios}
        assert by_trial == {(name, a): {seeds[name] + offset + a}
                            for name in seeds for a in range(3)}
    # The default is dev: the seeds of every sweep before the split.
    assert [t.seed for t in sweep.make_tasks(scenarios[:1], ["dct"], 2)] == [
        scenarios[0].seed, scenarios[0].seed + 1]


def test_the_split_flag_defaults_to_dev_and_refuses_others():
    parser = add_split_argument(argparse.ArgumentParser())
    assert parser.parse_args([]).split == "dev"
    assert parser.parse_args(["--split", "test"]).split == "test"
    with pytest.raises(SystemExit):
        parser.parse_args(["--split", "train"])
    assert "1000000" in parser.format_help()


def _bench_args(argv):
    return sweep.add_bench_arguments(argparse.ArgumentParser()).parse_args(argv)


def test_bench_split_flag_reaches_the_tasks_seeds(tmp_path, monkeypatch, capsys):
    seen = {}

    def fake_run_bench(scenarios, methods, **kwargs):
        seen["tasks"] = sweep.make_tasks(scenarios, methods, kwargs["attempts"],
                                         split=kwargs["split"])
        return sweep.BenchSummary(out_dir=kwargs["out_dir"], total=0, ran=0, skipped=0,
                                  errors=0)

    monkeypatch.setattr(sweep_cli, "run_bench", fake_run_bench)
    argv = ["--scenarios", str(SCENARIOS / "rotation.yaml"), "--methods", "dct,pbvs",
            "--attempts", "2", "--out", str(tmp_path)]
    assert sweep.bench_main(_bench_args(argv + ["--split", "test"])) == 0
    assert "(test split)" in capsys.readouterr().out
    assert sorted((t.method, t.seed, t.split) for t in seen["tasks"]) == [
        ("dct", 1_000_000, "test"), ("dct", 1_000_001, "test"),
        ("pbvs", 1_000_000, "test"), ("pbvs", 1_000_001, "test")]
    assert sweep.bench_main(_bench_args(argv)) == 0
    assert sorted(t.seed for t in seen["tasks"]) == [0, 0, 1, 1]


def test_faults_split_flag_reaches_the_trials_seeds(tmp_path, monkeypatch):
    seen = {}

    def fake_run_faults(tasks, *, out_dir, executor):
        seen["trials"] = faults.trial_tasks(tasks)
        return faults.FaultsSummary(trials=0, errors=0, nan=0, cap_violations=0,
                                    max_measured_speed_over_cap=math.nan, rows=[])

    monkeypatch.setattr(faults, "run_faults", fake_run_faults)
    argv = ["faults", "--methods", "pbvs", "--quick", "--attempts", "2", "--workers", "0",
            "--out", str(tmp_path)]
    assert main(argv + ["--split", "test"]) == 0
    trials = seen["trials"]
    assert len(trials) == 2 * len(faults.QUICK_AXES)
    assert {(t.seed, t.attempt, t.split) for t in trials} == {
        (1_000_000, 1_000_000, "test"), (1_000_001, 1_000_001, "test")}
    # The test trial's record has its own folder beside the dev one of the same cell.
    dev = faults.trial_tasks(faults.make_tasks(
        scenarios_dir() / faults.DEFAULT_SCENARIO, ["pbvs"], faults.QUICK_AXES))
    assert {t.seed for t in dev} == {0}
    assert record_path(tmp_path, *trials[0].key).parent.parent.name.endswith("+test")
    assert main(argv) == 0
    assert {t.seed for t in seen["trials"]} == {0, 1}


class _Stop(Exception):
    pass


def test_run_split_and_attempt_choose_the_benchs_seed(tmp_path, monkeypatch, capsys):
    from dct_drake import trial

    seeds = []

    def fake_simulate(scenario, method, *, seed=None, **kwargs):
        seeds.append(seed)
        raise _Stop

    monkeypatch.setattr(trial, "simulate_trial", fake_simulate)
    run = ["run", "rotation", "--out", str(tmp_path / "o"), "--no-plots"]
    for extra in (["--split", "test", "--attempt", "3"], ["--split", "test"],
                  ["--attempt", "2"], ["--seed", "5"], []):
        with pytest.raises(_Stop):
            main(run + extra)
    assert seeds == [1_000_003, 1_000_000, 2, 5, None]
    assert main(run + ["--seed", "5", "--split", "test"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(run + ["--attempt", "1000000"]) == 2
    assert "--attempt" in capsys.readouterr().err
    assert len(seeds) == 5  # Refused before any trial.


def _record(split=None, seed=0):
    record = {"scenario": "s", "category": "mixed", "method": "dct", "attempt": 0,
              "seed": seed, "scenario_digest": "d", "variant": [["plant", "kinematic"]],
              "error": "", "wall_time_s": 1.0,
              "metrics": {"success": False, "metrics_version": METRICS_VERSION}}
    if split is not None:
        record["split"] = split
    return record


def test_dev_and_test_records_of_one_trial_coexist_and_old_ones_read_as_dev(tmp_path):
    dev = TrialTask(scenario_path="s.yaml", scenario="s", category="mixed", digest="d",
                    method="dct", attempt=0, seed=0, duration_s=None,
                    variant=(("plant", "kinematic"),))
    test = TrialTask(scenario_path="s.yaml", scenario="s", category="mixed", digest="d",
                     method="dct", attempt=0, seed=TEST_SEED_OFFSET, duration_s=None,
                     variant=(("plant", "kinematic"),), split="test")
    assert dev.key == ("s", "dct", 0, (("plant", "kinematic"),))
    assert test.key == dev.key + ("test",)
    assert record_path(tmp_path, *test.key) == (
        tmp_path / "trials" / "s+plant=kinematic+test" / "dct" / "0.json")
    # A record written before splits (no split field) is the dev trial's.
    store_record(tmp_path, _record())
    assert load_done(tmp_path, dev)["seed"] == 0
    assert load_done(tmp_path, test) is None
    store_record(tmp_path, _record("test", seed=TEST_SEED_OFFSET))
    assert load_done(tmp_path, test)["seed"] == TEST_SEED_OFFSET
    assert load_done(tmp_path, dev)["seed"] == 0  # not overwritten
    rows = [record_to_row(json.loads(p.read_text()))
            for p in sorted((tmp_path / "trials").glob("*/*/*.json"))]
    assert [row["split"] for row in rows] == ["dev", "test"]
    assert list(rows[0])[:7] == ["scenario", "category", "method", "estimator", "split",
                                "attempt", "seed"]
    # A record whose split is not the task's is not its trial, whatever its place and seed:
    # the resume sets it aside (``BadRecord``).
    record_path(tmp_path, *dev.key).write_text(json.dumps(_record("test", seed=0)))
    with pytest.raises(BadRecord, match="split 'test', not 'dev'"):
        load_done(tmp_path, dev)


def test_results_rows_carry_the_split_and_old_tables_read_as_dev(tmp_path):
    row = record_to_row(_record() | {"split": "test"})
    sweep.write_results_csv(tmp_path / "results.csv", [row])
    (back,) = read_results_csv(tmp_path / "results.csv")
    assert back["split"] == "test" and split_of(back) == "test"
    write_table(tmp_path / "old.csv", [{"scenario": "s", "method": "dct", "attempt": 0}])
    (old,) = read_results_csv(tmp_path / "old.csv")
    assert "split" not in old and split_of(old) == "dev"


def test_a_test_trial_runs_with_its_seed_beside_the_dev_one(tmp_path):
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "rotation.yaml", "rotation")],
                                        duration_s=0.2)
    out = tmp_path / "out"
    dev = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                          duration_s=0.2)
    test = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                           duration_s=0.2, split="test")
    assert (dev.ran, test.ran) == (1, 1)
    assert [(r["split"], r["seed"]) for r in test.rows] == [("test", TEST_SEED_OFFSET)]
    records = {p.parent.parent.name: json.loads(p.read_text())
               for p in (out / "trials").glob("*/*/*.json")}
    assert {name: (r["split"], r["seed"]) for name, r in records.items()} == {
        "rotation": ("dev", 0), "rotation+test": ("test", TEST_SEED_OFFSET)}
    # Each split resumes from its own record.
    again = sweep.run_bench(scenarios, ["dct"], attempts=1, workers=0, out_dir=out,
                            duration_s=0.2)
    assert (again.ran, again.skipped) == (0, 1) and again.rows[0]["split"] == "dev"


def test_merge_refuses_a_test_rerun_into_a_dev_sweep(tmp_path, capsys):
    from dct_drake.results.merge import merge_rows

    dev = [record_to_row(_record())]
    test = [record_to_row(_record("test", seed=TEST_SEED_OFFSET))]
    merged, replaced, added = merge_rows(dev, [dict(dev[0], wall_time_s=2.0)])
    assert (len(merged), replaced, added) == (1, 1, 0)
    with pytest.raises(ValueError, match="mix the splits dev, test"):
        merge_rows(dev, test)
    sweep.write_results_csv(tmp_path / "dev.csv", dev)
    sweep.write_results_csv(tmp_path / "test.csv", test)
    assert main(["results", "merge", str(tmp_path / "dev.csv"), str(tmp_path / "test.csv"),
                 "--out", str(tmp_path / "merged.csv")]) == 2
    assert "mix the splits" in capsys.readouterr().err
    assert not (tmp_path / "merged.csv").exists()
