"""``dct-drake faults``: the scenario transforms and the command on a tiny matrix."""

import csv

import numpy as np
import pytest

from dct_drake import faults
from dct_drake.cli import main
from dct_drake.models import scenarios_dir
from dct_drake.scenario import Translate, load_scenario


@pytest.fixture(scope="module")
def base():
    return load_scenario(scenarios_dir() / "mixed_disturbance.yaml")


@pytest.mark.parametrize("axis, section", [("dropout_rate", "noise"), ("latency_s", None),
                                           ("outlier_rate", "noise"),
                                           ("pixel_sigma_px", "noise")])
def test_perception_faults_set_the_field_and_keep_the_base(base, axis, section):
    def owner(scenario):
        return getattr(scenario.perception, section) if section else scenario.perception

    before = getattr(owner(base), axis)
    variant = faults.apply_fault(base, axis, 0.2)
    assert getattr(owner(variant), axis) == 0.2
    assert getattr(owner(base), axis) == before
    assert variant.target.motion == base.target.motion


def test_target_speed_fault_moves_at_twice_the_cartesian_limit(base):
    variant = faults.apply_fault(base, "target_speed_x_limit", 2.0)
    added = variant.target.motion[len(base.target.motion):]
    assert len(added) == 1 and isinstance(added[0], Translate)
    speed = np.linalg.norm(added[0].velocity)
    assert speed == pytest.approx(1.0)  # 2 x 0.5 m/s
    assert speed * (added[0].t_end - added[0].t_start) == pytest.approx(0.1)
    assert len(base.target.motion) == len(variant.target.motion) - 1


def test_leave_view_fault_goes_out_and_comes_back(base):
    variant = faults.apply_fault(base, "leave_view_m", 0.3)
    out, back = variant.target.motion[len(base.target.motion):]
    displacement = lambda s: np.asarray(s.velocity) * (s.t_end - s.t_start)  # noqa: E731
    np.testing.assert_allclose(displacement(out), [0.0, 0.3, 0.0])
    np.testing.assert_allclose(displacement(out) + displacement(back), 0.0, atol=1e-12)
    assert back.t_start > out.t_end


def _grasp_pose(scenario, q):
    from pydrake.systems.framework import DiagramBuilder

    from dct_drake.diagram import add_work_cell

    plant = add_work_cell(DiagramBuilder(), scenario).plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant, context, plant.GetFrameByName("grasp_frame").CalcPoseInWorld(context)


def test_near_limit_start_keeps_the_grasp_pose_and_nears_a_limit(base):
    variant = faults.apply_fault(base, "near_limit_rad", 0.04)
    q = np.asarray(variant.robot.initial_q)
    plant, _, X_after = _grasp_pose(base, q)
    _, _, X_before = _grasp_pose(base, base.robot.initial_q)
    assert np.linalg.norm(X_after.translation() - X_before.translation()) < 1e-3
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    finite = np.isfinite(lower)
    distance = np.minimum(q - lower, upper - q)[finite].min()
    assert 0.0 <= distance <= 0.04 + 1e-9
    assert not np.allclose(q, base.robot.initial_q)


def test_near_singular_start_is_ill_conditioned(base):
    from pydrake.multibody.tree import JacobianWrtVariable

    from dct_drake.safety import jacobian_condition

    variant = faults.apply_fault(base, "near_singular_start", "obstacle_low_wall")
    assert variant.obstacles == []
    assert variant.perception == base.perception
    plant, context, _ = _grasp_pose(variant, variant.robot.initial_q)
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, plant.GetFrameByName("grasp_frame"), np.zeros(3),
        plant.world_frame(), plant.world_frame(),
    )
    assert jacobian_condition(J) > 30.0


def test_a_trial_that_raises_is_an_error_row(tmp_path):
    task = faults.FaultTask(
        scenario_path=str(scenarios_dir() / "mixed_disturbance.yaml"), axis="no_such_axis",
        level=1.0, method="pbvs", seed=0, duration_s=0.5,
    )
    summary = faults.run_faults([task], workers=0, out_dir=tmp_path)
    assert summary.errors == 1
    assert "unknown fault axis" in summary.rows[0]["error"]
    assert "Traceback" in summary.rows[0]["traceback"]


def test_faults_command_on_a_tiny_matrix(tmp_path, capsys):
    code = main([
        "faults", "--methods", "pbvs", "--quick", "--duration", "1.5", "--workers", "0",
        "--out", str(tmp_path),
    ])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "NaN 0, cap violations 0" in out and "errors 0" in out
    with open(tmp_path / "faults.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(levels) for levels in faults.QUICK_AXES.values())
    assert {row["axis"] for row in rows} == set(faults.QUICK_AXES)
    for row in rows:
        assert row["error"] == ""
        assert int(row["nan_logged"]) == 0 and int(row["nan_measured"]) == 0
        assert int(row["measured_cap_violations"]) == 0
        assert float(row["max_measured_speed_over_cap"]) <= 1.01
    assert (tmp_path / "success_vs_fault.png").stat().st_size > 5_000


def test_faults_command_rejects_an_unknown_method(capsys):
    assert main(["faults", "--methods", "nope"]) == 2
    assert "unknown method" in capsys.readouterr().err


@pytest.fixture
def counted_trials(monkeypatch):
    """The (method, dropout rate, outlier rate, seed) of every trial simulated."""
    from dct_drake import trial

    real_simulate = trial.simulate_trial
    calls = []

    def simulate(scenario, method, *, seed=None):
        calls.append((method, scenario.perception.noise.dropout_rate,
                      scenario.perception.noise.outlier_rate, seed))
        return real_simulate(scenario, method, seed=seed)

    monkeypatch.setattr(trial, "simulate_trial", simulate)
    monkeypatch.setattr(faults, "write_figure", lambda path, rows: None)
    return calls


def _without_times(row):
    return {k: v for k, v in row.items() if k not in ("wall_time_s", "cpu_time_s")}


def test_a_shared_zero_level_runs_once_and_fills_every_axis(tmp_path, counted_trials):
    """No dropouts and no outliers are both the base scenario: 3 cells, 2 trials."""
    path = scenarios_dir() / "mixed_disturbance.yaml"
    axes = {"dropout_rate": (0.0, 0.5), "outlier_rate": (0.0,)}
    tasks = faults.make_tasks(path, ["pbvs"], axes, duration_s=0.5, plant="kinematic")
    trials = faults.trial_tasks(tasks)
    kinematic = ("plant", "kinematic")
    assert [t.variant for t in trials] == [
        (kinematic,), (("fault", "dropout_rate", 0.5), kinematic), (kinematic,)]
    summary = faults.run_faults(tasks, workers=0, out_dir=tmp_path)
    assert sorted(counted_trials) == [("pbvs", 0.0, 0.0, 0), ("pbvs", 0.5, 0.0, 0)]
    assert (summary.trials, summary.distinct, summary.ran, summary.errors) == (3, 2, 2, 0)
    assert len(list((tmp_path / "trials").glob("*/*/*.json"))) == 2
    base_dropout, _, base_outlier = summary.rows
    assert (base_dropout["axis"], base_outlier["axis"]) == ("dropout_rate", "outlier_rate")
    assert ({**_without_times(base_dropout), "axis": "", "level": ""}
            == {**_without_times(base_outlier), "axis": "", "level": ""})
    with open(tmp_path / "faults.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["axis"], r["level"]) for r in rows] == [
        ("dropout_rate", "0.0"), ("dropout_rate", "0.5"), ("outlier_rate", "0.0")]
    assert "traceback" not in rows[0]


def test_a_rerun_runs_exactly_the_trial_whose_record_is_gone(tmp_path, counted_trials):
    """Each trial is stored as it finishes: a sweep killed half way loses nothing, and the
    same command runs only what is missing."""
    path = scenarios_dir() / "mixed_disturbance.yaml"
    tasks = faults.make_tasks(path, ["pbvs"], {"dropout_rate": (0.1, 0.5)}, attempts=2,
                              duration_s=0.5, plant="kinematic")
    first = faults.run_faults(tasks, workers=0, out_dir=tmp_path)
    assert (first.distinct, first.ran, len(counted_trials)) == (4, 4, 4)
    again = faults.run_faults(tasks, workers=0, out_dir=tmp_path)
    assert (again.ran, len(counted_trials)) == (0, 4)
    (record,) = (tmp_path / "trials").glob("*dropout_rate=0.5*/pbvs/1.json")
    record.unlink()
    resumed = faults.run_faults(tasks, workers=0, out_dir=tmp_path)
    assert resumed.ran == 1 and counted_trials[4:] == [("pbvs", 0.5, 0.0, 1)]
    assert [_without_times(r) for r in resumed.rows] == [_without_times(r) for r in first.rows]


def test_a_cell_through_the_engine_is_the_trial_run_alone(tmp_path):
    """The stored record's row has the outcome and safety totals of ``simulate_trial`` on
    the faulted scenario, value for value."""
    from dct_drake.scenario import with_plant
    from dct_drake.trial import simulate_trial

    path = scenarios_dir() / "mixed_disturbance.yaml"
    (task,) = faults.make_tasks(path, ["pbvs"], {"dropout_rate": (0.25,)}, seed=3,
                                duration_s=0.5, plant="kinematic")
    (row,) = faults.run_faults([task], workers=0, out_dir=tmp_path).rows
    scenario = load_scenario(path, overrides="duration_s: 0.5")
    result = simulate_trial(with_plant(faults.apply_fault(scenario, "dropout_rate", 0.25),
                                       "kinematic"), "pbvs", seed=3)
    m, safety = result.metrics, result.safety
    alone = {
        "method": "pbvs", "axis": "dropout_rate", "level": 0.25, "scenario": scenario.name,
        "plant": "kinematic", "estimator": result.estimator, "seed": 3, "error": "",
        "traceback": "", "success": m.success, "settled": m.settled, "position_error_mm": m.position_error_mm,
        "collision": m.collision, "target_lost": m.target_lost,
        **{key: safety[key] for key in faults.SAFETY_KEYS},
        "nan_logged": int(sum(np.sum(~np.isfinite(v)) for v in result.series.values())),
        **{f"ticks_{reason}": n for reason, n in (safety["ticks"] or {}).items()},
    }
    assert _without_times(row) == alone
    assert list(_without_times(row)) == list(alone)  # the columns' order too
    assert _without_times(faults.run_fault_task(task)) == alone


@pytest.mark.parametrize("flag, plant", [((), "kinematic"), (("--plant", "dynamic"), "dynamic")])
def test_the_matrix_runs_on_the_kinematic_arm_unless_plant_says_otherwise(tmp_path, capsys,
                                                                          flag, plant):
    # 0.3 s trials: which arm every row ran on is under test, not how the trials went.
    code = main([
        "faults", "--methods", "pbvs", "--quick", "--duration", "0.3", "--workers", "0",
        *flag, "--out", str(tmp_path),
    ])
    assert code == 0, capsys.readouterr().out
    with open(tmp_path / "faults.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and {row["plant"] for row in rows} == {plant}
    assert all(row["error"] == "" for row in rows)


def test_a_fault_task_without_a_plant_runs_the_scenarios_own_arm():
    task = faults.make_tasks(scenarios_dir() / "mixed_disturbance.yaml", ["pbvs"],
                             {"dropout_rate": (0.5,)}, duration_s=0.5)[0]
    assert task.plant is None
    assert faults.run_fault_task(task)["plant"] == "dynamic"


def test_plant_flag_refuses_an_unknown_mode(capsys):
    assert main(["faults", "--plant", "quantum"]) == 2
    err = capsys.readouterr().err
    assert "--plant" in err and "quantum" in err and err.count("\n") == 1
