"""``dct-drake faults --to-break``: the axes as scenario transforms, the lockstep search on a
fake engine (resumed after an interruption), and the command on a tiny search."""

import csv
import math

import numpy as np
import pytest

from dct_drake import faults
from dct_drake.cli import main
from dct_drake.models import scenarios_dir
from dct_drake.scenario import Step, load_scenario
from dct_drake.sweep.breaking import ladder
from dct_drake.sweep.runner import SweepRun
from dct_drake.sweep.variants import apply_variant

BASE = scenarios_dir() / "mixed_disturbance.yaml"


@pytest.fixture(scope="module")
def base():
    return load_scenario(BASE)


def test_every_axis_runs_from_its_start_to_the_issues_maximum():
    maxima = {axis: faults.BREAK_AXES[axis].maximum for axis in faults.BREAK_AXES}
    assert maxima == {
        "dropout_rate": 0.95, "latency_s": 0.5, "outlier_rate": 0.5, "pixel_sigma_px": 10.0,
        "learned_sigma_px": 20.0, "learned_correlation": 0.99, "target_speed_x_limit": 4.0,
        "target_step_m": 0.32, "extrinsic_bias_m": 0.03}
    for axis in faults.BREAK_AXES.values():
        assert ladder(axis)[-1] == axis.maximum


def test_the_set_axes_change_the_fields_they_name(base):
    sigma = apply_variant(base, faults.fault_steps("learned_sigma_px", 6.0)).perception
    assert (sigma.profile, sigma.learned_keypoints.sigma_px) == ("learned_keypoints", 6.0)
    rho = apply_variant(base, faults.fault_steps("learned_correlation", 0.95)).perception
    assert (rho.profile, rho.learned_keypoints.correlation) == ("learned_keypoints", 0.95)
    assert rho.learned_keypoints.sigma_px == 3.0  # the profile's own
    noise = apply_variant(base, faults.fault_steps("extrinsic_bias_m", 0.006)).perception.noise
    assert noise.extrinsic_bias_position_m == 0.006
    assert noise.extrinsic_bias_angle_rad == pytest.approx(math.radians(2.0), abs=1e-6)
    # The hardest level is inside the scenario's ranges (0.2 rad): 10 deg at 30 mm.
    worst = apply_variant(base, faults.fault_steps("extrinsic_bias_m", 0.03)).perception.noise
    assert worst.extrinsic_bias_angle_rad == pytest.approx(math.radians(10.0), abs=1e-6)


def test_the_step_axis_jumps_the_target_sideways_at_one_second(base):
    stepped = faults.apply_fault(base, "target_step_m", 0.16)
    (added,) = stepped.target.motion[len(base.target.motion):]
    assert isinstance(added, Step) and added.t == 1.0
    np.testing.assert_array_equal(added.translation, [0.0, 0.16, 0.0])


def test_every_zero_level_is_the_one_base_trial():
    """No dropouts, the base's 30 ms latency and 0.5 px noise, no extra motion, an exact
    calibration: all one trial per method and seed."""
    zeros = {name: axis.zero for name, axis in faults.BREAK_AXES.items()
             if axis.zero is not None}
    assert len(zeros) == 7
    tasks = [task for name, zero in zeros.items()
             for task in faults.make_tasks(BASE, ["pbvs"], {name: (zero,)}, attempts=2,
                                           plant="kinematic")]
    keys = {trial.key for trial in faults.trial_tasks(tasks)}
    assert {key[3] for key in keys} == {(("plant", "kinematic"),)}
    assert len(keys) == 2  # two seeds
    first = faults.trial_tasks(faults.make_tasks(BASE, ["pbvs"], {"latency_s": (0.05,)},
                                                 plant="kinematic"))[0]
    assert first.variant == (("fault", "latency_s", 0.05), ("plant", "kinematic"))


# --- The search on a fake engine: success when the latency is below a threshold. --------


def _level(variant):
    for step in variant:
        if step[0] == "fault":
            return float(step[2])
    return 0.03  # the base scenario's latency


class FakeEngine:
    """Stands in for ``run_tasks``: a trial succeeds when its latency is below
    ``thresholds[method]``, but seed 9, which fails from 0.8 of it (so 9 of 10 passes
    there); its records persist across runs, as the store's do."""

    def __init__(self, thresholds, *, interrupt_at_round=None):
        self.thresholds, self.interrupt_at_round = thresholds, interrupt_at_round
        self.stored, self.simulated, self.rounds = {}, [], 0

    def __call__(self, trials, *, out_dir, executor, workers, name, lock, stored_only=False):
        assert lock is False  # run_to_break holds the folder's lock over every round.
        self.rounds += 1
        if self.rounds == self.interrupt_at_round:
            raise KeyboardInterrupt
        ran, lost = 0, {}
        for trial in trials:
            if trial.key not in self.stored and stored_only:
                lost[trial.key] = "not in the store"
            elif trial.key not in self.stored:
                level, threshold = _level(trial.variant), self.thresholds[trial.method]
                success = level < (0.8 * threshold if trial.seed == 9 else threshold)
                self.stored[trial.key] = _record(trial, success)
                self.simulated.append((trial.method, level, trial.seed))
                ran += 1
        keys = {trial.key for trial in trials} - set(lost)
        return SweepRun(records={k: self.stored[k] for k in keys}, lost=lost,
                        total=len(keys) + len(lost), ran=ran, skipped=len(keys) - ran)


def _record(trial, success):
    safety = {key: 0 for key in faults.SAFETY_KEYS}
    safety.update(max_measured_joint_speed_rad_s=0.5, max_measured_speed_over_cap=0.5,
                  ticks={})
    return {"scenario": trial.scenario, "plant": "kinematic", "estimator": "filtered",
            "error": "", "nan_logged": 0, "wall_time_s": 0.0, "cpu_time_s": 0.0,
            "metrics": {"success": success, "settled": success, "position_error_mm": 1.0,
                        "collision": False, "target_lost": False},
            "safety": safety}


def _search(tmp_path, monkeypatch, engine, **kwargs):
    monkeypatch.setattr(faults, "run_tasks", engine)
    return faults.run_to_break(BASE, ["pbvs", "dct"], ["latency_s"], attempts=10,
                               plant="kinematic", out_dir=tmp_path, **kwargs)


def _csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_the_lockstep_search_brackets_each_methods_threshold(tmp_path, monkeypatch):
    engine = FakeEngine({"pbvs": 0.3, "dct": 1.0})
    summary = _search(tmp_path, monkeypatch, engine)
    pbvs, dct = summary.points[("pbvs", "latency_s")], summary.points[("dct", "latency_s")]
    # pbvs: 0.03 .. 0.2 pass (0.2 < 0.8 x 0.3 too), 0.4 fails; bisection 0.3 (fails),
    # 0.25 (9 of 10: seed 9 fails from 0.24, so it passes), 0.275 (passes, 9 of 10).
    assert [(t.level, t.successes) for t in pbvs.tested] == [
        (0.03, 10), (0.05, 10), (0.1, 10), (0.2, 10), (0.4, 0), (0.3, 0), (0.25, 9),
        (0.275, 9)]
    assert not dct.broken and [t.level for t in dct.tested] == [0.03, *ladder(
        faults.BREAK_AXES["latency_s"])]
    # Rounds: the longer search's levels, each with both methods until dct is done.
    assert engine.rounds == len(pbvs.tested) == 8
    assert summary.distinct == len(engine.simulated) == 10 * (8 + 6)
    rows = {row["method"]: row for row in _csv(tmp_path / "breaking_points.csv")}
    assert rows["pbvs"]["result"] == "breaks at 0.3 (passes 0.275)"
    assert (rows["pbvs"]["breaking_level"], rows["pbvs"]["passing_level"]) == ("0.3", "0.275")
    assert (rows["pbvs"]["passing_successes"], rows["pbvs"]["passing_trials"]) == ("9", "10")
    # Wilson 95 % of 9 of 10: [0.5958, 0.9821]; of 0 of 10: [0, 0.2775].
    assert (rows["pbvs"]["passing_sr_low"], rows["pbvs"]["passing_sr_high"]) == (
        "0.5958", "0.9821")
    assert (rows["pbvs"]["breaking_sr_low"], rows["pbvs"]["breaking_sr_high"]) == ("0.0", "0.2775")
    assert (rows["pbvs"]["levels_tested"], rows["pbvs"]["trials"]) == ("8", "80")
    assert rows["dct"]["result"] == "not broken up to 0.5" and rows["dct"]["broken"] == "False"
    assert rows["dct"]["breaking_level"] == "" and rows["dct"]["passing_level"] == "0.5"
    levels = _csv(tmp_path / "breaking_levels.csv")
    assert [r["level"] for r in levels if r["method"] == "pbvs"] == [
        "0.03", "0.05", "0.1", "0.2", "0.4", "0.3", "0.25", "0.275"]
    assert (tmp_path / "breaking_points.png").stat().st_size > 5_000
    # The table: a row per axis, a column per method; the breaking level, then the last pass.
    assert (tmp_path / "breaking_points.md").read_text() == (
        "| axis | `pbvs` | `dct` |\n"
        "|---|---:|---:|\n"
        "| latency_s (s) | 0.3 (0.275) | > 0.5 |\n")


def test_the_results_command_makes_the_same_table_from_the_csv(tmp_path, monkeypatch,
                                                                  capsys):
    _search(tmp_path, monkeypatch, FakeEngine({"pbvs": 0.3, "dct": 1.0}))
    table = tmp_path / "table.md"
    assert main(["results", "breaking", str(tmp_path / "breaking_points.csv"),
                 "--out", str(table)]) == 0
    assert capsys.readouterr().out == table.read_text() == (
        tmp_path / "breaking_points.md").read_text()
    levels = tmp_path / "breaking_levels.csv"  # another table: refused, its columns named
    assert main(["results", "breaking", str(levels)]) == 2
    err = capsys.readouterr().err
    assert f"{levels}: no column(s) breaking_level, maximum, passing_level" in err


def test_an_interrupted_search_resumes_to_the_same_result(tmp_path, monkeypatch):
    whole = _search(tmp_path / "whole", monkeypatch, FakeEngine({"pbvs": 0.3, "dct": 0.12}))
    engine = FakeEngine({"pbvs": 0.3, "dct": 0.12}, interrupt_at_round=4)
    with pytest.raises(KeyboardInterrupt):
        _search(tmp_path / "cut", monkeypatch, engine)
    assert len(engine.simulated) == 3 * 20  # three rounds stored, of both methods
    engine.rounds, engine.interrupt_at_round = 0, None
    resumed = _search(tmp_path / "cut", monkeypatch, engine)
    assert resumed.points == whole.points
    assert len(engine.simulated) == whole.distinct  # nothing run twice
    assert _csv(tmp_path / "cut" / "breaking_points.csv") == _csv(
        tmp_path / "whole" / "breaking_points.csv")


def test_a_paused_search_reports_how_far_each_method_got(tmp_path, monkeypatch):
    """Stopped after 5 rounds, replayed with ``stored_only``: pbvs has passed 0.2, failed 0.4
    and bisects next, dct has passed 0.4 and needs 0.5; nothing runs, both are incomplete
    with their brackets so far, and a resume finishes them as an unbroken search does."""
    engine = FakeEngine({"pbvs": 0.3, "dct": 1.0}, interrupt_at_round=6)
    with pytest.raises(KeyboardInterrupt):
        _search(tmp_path, monkeypatch, engine)
    engine.rounds, engine.interrupt_at_round, simulated = 0, None, len(engine.simulated)
    paused = _search(tmp_path, monkeypatch, engine, stored_only=True)
    assert len(engine.simulated) == simulated == 5 * 20 and not paused.points
    assert set(paused.incomplete) == {("pbvs", "latency_s"), ("dct", "latency_s")}
    pbvs, dct = paused.partial[("pbvs", "latency_s")], paused.partial[("dct", "latency_s")]
    assert (pbvs.passing.level, pbvs.failing.level, pbvs.next_level) == (0.2, 0.4, 0.3)
    assert (dct.passing.level, dct.failing, dct.next_level) == (0.4, None, 0.5)
    rows = {row["method"]: row for row in _csv(tmp_path / "breaking_points.csv")}
    assert rows["pbvs"]["result"].startswith("incomplete: 10 trial(s) at level 0.3 not run")
    assert (rows["pbvs"]["passing_level"], rows["pbvs"]["breaking_level"]) == ("0.2", "0.4")
    assert (rows["pbvs"]["levels_tested"], rows["pbvs"]["trials"]) == ("5", "50")
    assert (rows["dct"]["passing_level"], rows["dct"]["breaking_level"]) == ("0.4", "")
    assert (tmp_path / "breaking_points.md").read_text().splitlines()[-1] == (
        "| latency_s (s) | incomplete: passes 0.2, fails 0.4 | incomplete: passes 0.4 |")
    levels = _csv(tmp_path / "breaking_levels.csv")
    assert len(levels) == 10 and {r["search_finished"] for r in levels} == {"False"}
    finished = _search(tmp_path, monkeypatch, engine)
    assert not finished.incomplete and finished.points[("pbvs", "latency_s")].breaking.level == 0.3
    assert len(engine.simulated) == 10 * (8 + 6)


def test_stored_only_runs_nothing_and_is_for_the_search_alone(tmp_path, capsys):
    argv = ["faults", "--to-break", "--methods", "pbvs", "--axes", "target_step_m",
            "--duration", "0.3", "--workers", "0", "--stored-only", "--out", str(tmp_path)]
    assert main(argv) == 1  # Incomplete: nothing stored yet.
    out, err = capsys.readouterr()
    assert "pbvs target_step_m: incomplete: 10 trial(s) at level 0.0 not run" in out
    assert "10 trial(s) not in" in err and not list(tmp_path.glob("trials/*/*/*.json"))
    assert main(["faults", "--stored-only", "--out", str(tmp_path)]) == 2
    assert "--stored-only: only with --to-break" in capsys.readouterr().err


# --- The command. ---------------------------------------------------------------------------


def test_to_break_refuses_fewer_than_ten_attempts_and_the_quick_matrix(tmp_path, capsys):
    assert main(["faults", "--to-break", "--attempts", "5", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--attempts: 5 is too few for --to-break; at least 10" in err
    assert err.count("\n") == 1
    assert main(["faults", "--to-break", "--quick", "--out", str(tmp_path)]) == 2
    assert "--quick" in capsys.readouterr().err
    assert main(["faults", "--to-break", "--axes", "latency_s,gravity"]) == 2
    assert "unknown axis 'gravity'" in capsys.readouterr().err
    # The learned detector's axes are the search's, not the matrix's.
    assert main(["faults", "--axes", "learned_sigma_px", "--out", str(tmp_path)]) == 2
    assert "unknown axis 'learned_sigma_px'" in capsys.readouterr().err
    assert not (tmp_path / "trials").exists()


def test_to_break_command_breaks_at_the_shared_zero_level(tmp_path, capsys):
    """0.3 s is too short to settle: every trial fails, so both axes break at their zero,
    the one base trial per seed (10 trials for 2 searches), SR 0 of 10, Wilson [0, 0.2775]."""
    argv = ["faults", "--to-break", "--methods", "pbvs", "--axes", "dropout_rate,target_step_m",
            "--attempts", "10", "--duration", "0.3", "--workers", "0", "--out", str(tmp_path)]
    assert main(argv) == 0, capsys.readouterr().out
    out = capsys.readouterr().out
    assert "10 distinct trials (10 run now)" in out and "NaN 0, cap violations 0" in out
    assert "pbvs dropout_rate: breaks at 0, the first level [SR 0/10, 95 % CI 0-28 %]" in out
    assert len(list((tmp_path / "trials").glob("*/pbvs/*.json"))) == 10
    rows = _csv(tmp_path / "breaking_points.csv")
    assert [(r["axis"], r["result"]) for r in rows] == [
        ("dropout_rate", "breaks at 0, the first level"),
        ("target_step_m", "breaks at 0, the first level")]
    for row in rows:
        assert row["broken"] == "True" and row["breaking_level"] == "0.0"
        assert (row["breaking_successes"], row["breaking_trials"], row["breaking_sr"]) == (
            "0", "10", "0.0")
        assert (row["breaking_sr_low"], row["breaking_sr_high"]) == ("0.0", "0.2775")
        assert row["passing_level"] == "" and (row["levels_tested"], row["trials"]) == ("1", "10")
    assert "| dropout_rate | 0 (first) |" in (tmp_path / "breaking_points.md").read_text()
    first = tmp_path / "breaking_points.csv"
    before = first.read_text()
    assert main(argv) == 0  # Resumed from the store: nothing runs again.
    assert "10 distinct trials (0 run now)" in capsys.readouterr().out
    assert first.read_text() == before
