"""The paper's method in the closed loop on the simulated Gen3 (issue: closed loop)."""

import json

import numpy as np
import pytest

from dct_drake.diagram import build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial, write_trial_outputs

CAP = 1.0472
"""The scenarios' joint speed cap (rad/s): pi/3 as the paper, rounded as the YAML writes it."""


SHARED = pytest.mark.xdist_group("shared_trials")
"""The tests of the trials ``shared_trial`` (tests/conftest.py) runs once for the suite."""


@pytest.fixture
def mixed(shared_trial):
    return shared_trial("mixed_disturbance.yaml", "dct")


@pytest.fixture
def mixed_paper(shared_trial):
    return shared_trial("mixed_disturbance.yaml", "dct-paper")


OBSTACLE_TRIAL = "duration_s: 6.0"
"""obstacle_arc's target stops at 4 s and dct settles about 3.4 s in: 6 s of its 12 s hold
the grasp, the last second's error at rest and the arc over the wall. test_kinematic_arm's
dynamic arm runs the same trial (one run for both, tests/conftest.py)."""


@pytest.fixture
def obstacle(shared_trial):
    return shared_trial("obstacle_arc.yaml", "dct", OBSTACLE_TRIAL)


@SHARED
def test_mixed_disturbance_succeeds_without_controller_overshoot(mixed):
    m = mixed.metrics
    assert m.success
    assert m.position_error_mm < 4.0
    # Band exits while the target moves are counted (the paper's OS/OC) but are the target's;
    # none is the controller's, and none happens after the last disturbance.
    assert m.band_exits_controller == 0
    assert m.band_exits_after_disturbance == 0
    assert not m.collision
    # The grasp is reached after the target stopped moving, well inside the trial.
    assert m.duration_s < 10.0
    assert m.ape < 0.05


@SHARED
def test_mixed_disturbance_respects_the_joint_speed_cap(mixed):
    assert load_scenario(scenarios_dir() / "mixed_disturbance.yaml").robot.max_joint_speed == CAP
    m = mixed.metrics
    assert m.max_joint_speed_rad_s <= CAP + 1e-6
    # The arm really moves at the cap at some point, and its measured speed stays within
    # 5 % of it (q_d is interpolated between ticks, not stepped).
    assert m.max_joint_speed_rad_s > 0.9 * CAP
    assert m.max_measured_joint_speed_rad_s <= 1.05 * CAP
    assert np.all(np.isfinite(mixed.series["commanded_velocity"]))


@SHARED
def test_mixed_disturbance_control_points_approach_the_goal_monotonically(mixed_paper):
    """The constraint points' distance to the goal of their own tick never grows (the goal
    the controller saw: the perceived one; ``dct-paper`` applies the rule to it directly,
    ``dct`` to its filtered estimate)."""
    mixed = mixed_paper
    t = mixed.series["t"]
    control = mixed.series["control_point"][:, 1:4]
    goal = mixed.series["X_WGoal_perceived"][:, :3]
    before = np.linalg.norm(control[:-1] - goal[1:], axis=1)
    after = np.linalg.norm(control[1:] - goal[1:], axis=1)
    moved = np.any(control[1:] != control[:-1], axis=1)
    # Until the first frame is accepted the goal is the gripper's own pose (the arm holds
    # still); the rule is checked from the first measured goal on.
    measured = mixed.series["perception_status"][1:, 2] > 0
    assert measured.mean() > 0.9
    checked = moved & measured
    assert np.all(after[checked] < before[checked] + 1e-9)
    # The control point ends on the final goal, within the noise of the perceived goal
    # (about 1 mm at this range; the rule only ever takes a point closer than the last).
    assert np.linalg.norm(control[-1] - goal[-1]) < 3e-3
    assert t[-1] == pytest.approx(12.0, abs=0.02)


@SHARED
def test_obstacle_scenario_arcs_over_the_wall(obstacle):
    m = obstacle.metrics
    assert m.success
    assert not m.collision
    assert m.position_error_mm < 4.0
    # The gripper passes the wall (x in [0.53, 0.56], top at z = 0.26) above its top.
    p = obstacle.log.p_WG
    over_wall = (p[:, 0] > 0.52) & (p[:, 0] < 0.57)
    assert over_wall.any()
    assert p[over_wall, 2].min() > 0.26


def test_straight_line_to_the_grasp_would_hit_the_wall():
    """The obstacle scenario is a real test: the chord from start to grasp crosses the wall."""
    scenario = load_scenario(scenarios_dir() / "obstacle_arc.yaml")
    tracking = build_tracking_diagram(scenario)
    context = tracking.plant.CreateDefaultContext()
    start = tracking.plant.GetFrameByName("grasp_frame").CalcPoseInWorld(context).translation()
    X_WT = scenario.target.initial_pose.GetDeterministicValue()
    goal = X_WT.multiply(scenario.grasp_offset.GetDeterministicValue()).translation()
    wall = scenario.obstacles[0]
    center = wall.pose.GetDeterministicValue().translation()
    lo, hi = center - np.asarray(wall.size) / 2, center + np.asarray(wall.size) / 2
    chord = start + np.linspace(0, 1, 200)[:, None] * (goal - start)
    inside = np.all((chord > lo) & (chord < hi), axis=1)
    assert inside.any()


@SHARED
def test_trial_outputs_are_written(mixed, tmp_path):
    write_trial_outputs(mixed, tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in (
        "scenario", "method", "seed", "success", "duration_s", "position_error_mm", "ape",
        "overshoot_oscillation", "disturbance_end_s", "collision", "target_lost",
        "max_joint_speed_rad_s", "max_measured_joint_speed_rad_s", "realtime_factor",
    ):
        assert key in metrics
    assert metrics["scenario"] == "mixed_disturbance"
    assert metrics["disturbance_end_s"] == pytest.approx(5.0)
    log = np.load(tmp_path / "log.npz")
    assert log["X_WE"].shape == (len(log["t"]), 12)
    for name in ("tracking_error.png", "paths.png"):
        assert (tmp_path / name).stat().st_size > 10_000


@pytest.mark.parametrize("method", ["dmp-goal-switch", "dct-classic-forcing", "dct-no-timescale"])
def test_ablations_converge_on_a_static_target(method):
    # 5 s: each settles within 3.8 s here (dct-classic-forcing the last), the grasp held after.
    # The two built on the paper's version on the legacy commander: its one-tick step does
    # not settle on the least-squares one (experiments/twist-shrinkage-dev).
    commander = "drake" if method == "dmp-goal-switch" else "legacy"
    scenario = load_scenario(
        scenarios_dir() / "mixed_disturbance.yaml",
        overrides=f"{{duration_s: 5.0, target: {{motion: []}}, robot: {{commander: {commander}}}}}",
    )
    m = simulate_trial(scenario, method).metrics
    assert m.success
    assert m.position_error_mm < 5.0
    assert m.max_joint_speed_rad_s <= CAP + 1e-6
