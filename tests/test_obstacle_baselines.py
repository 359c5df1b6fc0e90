"""Obstacle-aware baselines: the velocity-damper rows alone, the constrained QP, and one
closed-loop trial each on the wall scene against the obstacle-blind predictive baseline."""

import numpy as np
import pytest

from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.diagram import build_tracking_diagram
from dct_drake.methods import METHOD_CATEGORIES, METHODS
from dct_drake.methods.global_plan import (
    REPLAN_ANGLE_RAD,
    REPLAN_DISTANCE_M,
    GlobalPlanner,
    _boxes_moved,
    _build_planning_model,
)
from dct_drake.methods.global_plan_opt import resample_path
from dct_drake.methods.predictive_obstacle import (
    ClearanceModel,
    make_constrained_horizon_qp,
    velocity_damper_row,
)
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.systems.sensing import pose_to_vector
from dct_drake.trial import simulate_trial


def _scenario(name):
    return load_scenario(scenarios_dir() / f"{name}.yaml")


def test_velocity_damper_row_for_a_point_above_a_plane():
    # A point P at height d above the plane z = 0, moved by a 2-joint Jacobian: joint 0 moves it
    # along z at 0.5 m/s per rad/s, joint 1 along x. The distance's rate is 0.5 qdot_0, and the
    # row allows approaching at most at (d - safety) / tau.
    J_WP = np.array([[0.0, 1.0], [0.0, 0.0], [0.5, 0.0]])
    a, b = velocity_damper_row([0.0, 0.0, 1.0], J_WP, 0.05, safety=0.01, tau=0.2)
    np.testing.assert_allclose(a, [0.5, 0.0])
    assert b == pytest.approx(-0.2)
    # Closed form: moving down at qdot_0 = -0.4 rad/s (0.2 m/s) is exactly at the bound, and an
    # exponential approach d' = -(d - s)/tau never crosses the safety distance.
    assert a @ [-0.4, 3.0] == pytest.approx(b)
    d, dt = 0.05, 1e-3
    for _ in range(5000):
        d += dt * -(d - 0.01) / 0.2
    assert 0.01 < d < 0.0101
    # Inside the safety distance the row demands moving away.
    assert velocity_damper_row([0, 0, 1], J_WP, 0.005, safety=0.01, tau=0.2)[1] > 0
    with pytest.raises(ValueError, match="distance"):
        velocity_damper_row([0, 0, 1], J_WP, np.nan)


def test_constrained_qp_stops_at_a_wall_row_and_keeps_the_free_directions():
    qp = make_constrained_horizon_qp(0.01)
    e_0 = np.array([0.0, 0.0, 0.0, 0.2, 0.1, 0.0])  # goal 20 cm in +x, 10 cm in +y
    V_prev = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    free = qp.solve(e_0, np.zeros(6), V_prev)
    # A wall normal -x at the safety distance: v_x <= 0 on every step.
    qp.set_rows(np.array([[0, 0, 0, -1.0, 0, 0]]), np.array([0.0]))
    blocked = qp.solve(e_0, np.zeros(6), V_prev)
    assert np.all(free[1:, 3] > 0.05)
    # The row's slack (weight 1e4) lets through a fraction of a mm/s.
    assert np.all(blocked[:, 3] <= 5e-4)
    assert np.all(blocked[1:, 4] > 0.005)  # still moves along the wall toward the goal
    qp.set_rows(np.zeros((0, 6)), np.zeros(0))
    np.testing.assert_allclose(qp.solve(e_0, np.zeros(6), V_prev), free, atol=1e-6)


def test_clearance_model_finds_the_wall_and_its_rows_point_away_from_it():
    scenario = _scenario("obstacle_arc")
    model = ClearanceModel(scenario, influence=1.0)
    q0 = np.array(scenario.robot.initial_q)
    pairs = model.pairs(q0)
    assert pairs, "the wall is within 1 m of the start"
    distance, n_W, body, _, v_WO = pairs[0]
    np.testing.assert_array_equal(v_WO, np.zeros(3))  # a wall at rest
    assert distance > 0.0
    assert np.linalg.norm(n_W) == pytest.approx(1.0)
    A, b, d = model.twist_rows(q0)
    assert A.shape == (len(b), 6) and np.all(np.isfinite(A))
    np.testing.assert_allclose(d, sorted(d))


def test_resample_path_is_equally_spaced_along_the_polyline():
    path = resample_path([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 5)
    np.testing.assert_allclose(path, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]])


def test_obstacle_baselines_are_registered_with_a_category():
    for name, category in (("predictive-obstacle", "predictive"),
                           ("global-plan-opt", "global planning")):
        assert name in METHODS
        assert METHOD_CATEGORIES[name] == category


WALL_TRIAL_S = {"predictive": 4.0, "predictive-obstacle": 5.0, "global-plan-opt": 12.0}
"""How long each wall trial runs: the blind predictive has run through the wall by 4 s (it
settles on the grasp about 2.9 s in); predictive-obstacle is at rest from 1.7 s, with the
target out of view from 1.5 s on, and the target's motion ends by 3.2 s, so nothing moves
after 5 s (the test asserts the target is lost); global-plan-opt servos to the end of the
scenario's 12 s."""


@pytest.fixture(scope="module")
def wall_trials():
    """obstacle_low_wall, seed 0, on the kinematic arm (the baselines' obstacle handling is
    under test, not the arm model)."""
    path = scenarios_dir() / "obstacle_low_wall.yaml"
    return {m: simulate_trial(load_scenario(path, overrides=f"duration_s: {duration}"), m,
                              seed=0, plant="kinematic").metrics
            for m, duration in WALL_TRIAL_S.items()}


def test_obstacle_blind_predictive_hits_the_wall_unless_the_commander_keeps_clear(wall_trials):
    """The blind law drives through the wall on the legacy commander, which has no collision
    constraint; the drake commander's collision damper holds it off."""
    assert not wall_trials["predictive"].environment_collision
    path = scenarios_dir() / "obstacle_low_wall.yaml"
    legacy = simulate_trial(
        load_scenario(path, overrides=f"{{duration_s: {WALL_TRIAL_S['predictive']}, "
                                      "robot: {commander: legacy}}"),
        "predictive", seed=0, plant="kinematic").metrics
    assert legacy.environment_collision


def test_predictive_obstacle_stays_clear_of_the_wall(wall_trials):
    # Collision-free; it does not reach the grasp (a local method stops at the wall and the
    # target leaves the camera's view).
    m = wall_trials["predictive-obstacle"]
    assert not m.environment_collision and not m.collision
    assert m.target_lost  # and the arm at rest: the 5 s trial saw all it would do (WALL_TRIAL_S)


def test_global_plan_opt_stays_clear_of_the_wall(wall_trials):
    # Collision-free. Not a success here: the planned swing takes the target out of the wrist
    # camera's view (``target_lost``), as the results page's obstacle table reports.
    m = wall_trials["global-plan-opt"]
    assert not m.collision


def test_clearance_model_places_moving_boxes_where_it_is_told():
    """The obstacle-aware predictive baseline is told where the moving boxes are (as dct's
    coupling is): its clearance follows the pose it is given, not the pose as written."""
    scenario = _scenario("obstacle_moving_stop")
    model = ClearanceModel(scenario)
    assert model.num_moving == 1
    q = np.asarray(scenario.robot.initial_q)
    # The box far away: nothing within the influence distance.
    far = np.concatenate([[2.0, 2.0, 2.0], np.eye(3).ravel()])
    model.set_moving_poses(far)
    assert model.min_distance(q) == np.inf
    # The box 3 cm in front of the grasp frame's start: a pair at a few cm.
    plant = _build_planning_model(scenario).plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    p_WE = plant.GetFrameByName("grasp_frame").CalcPoseInWorld(context).translation()
    near = RigidTransform(p_WE + [0.0, 0.0, -0.07])  # the 8 cm box's top 3 cm below E
    model.set_moving_poses(pose_to_vector(near))
    assert model.min_distance(q) < 0.05


def test_predictive_obstacle_is_fed_the_moving_box_poses():
    tracking = build_tracking_diagram(
        _scenario("obstacle_moving_slide"), "predictive-obstacle")
    controller = tracking.controller
    assert controller.HasInputPort("moving_obstacle_poses")
    port = controller.GetInputPort("moving_obstacle_poses")
    assert port.size() == 12
    # Connected in the tracking diagram: a context evaluates it without a fixed value.
    context = tracking.diagram.CreateDefaultContext()
    X = port.Eval(controller.GetMyContextFromRoot(context))
    assert np.all(np.isfinite(X)) and X.shape == (12,)


def test_velocity_damper_row_allows_for_the_obstacle_velocity():
    # The plane z = 0 rising at 0.1 m/s toward a point 5 cm above it: the point must rise at
    # least 0.1 m/s faster than a still plane would demand.
    J_WP = np.array([[0.0, 1.0], [0.0, 0.0], [0.5, 0.0]])
    _, still = velocity_damper_row([0, 0, 1], J_WP, 0.05, safety=0.01, tau=0.2)
    a, rising = velocity_damper_row([0, 0, 1], J_WP, 0.05, safety=0.01, tau=0.2,
                                    v_WO=[0.3, 0.0, 0.1])
    assert rising == pytest.approx(still + 0.1)
    np.testing.assert_allclose(a, [0.5, 0.0])


def test_clearance_model_estimates_the_moving_box_velocity_from_its_poses():
    scenario = _scenario("obstacle_moving_stop")
    model = ClearanceModel(scenario)
    q = np.asarray(scenario.robot.initial_q)
    plant = _build_planning_model(scenario).plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    p_WE = plant.GetFrameByName("grasp_frame").CalcPoseInWorld(context).translation()
    # The box under the grasp frame, sliding at 0.2 m/s in +y: 1 mm per 5 ms.
    model.set_moving_poses(pose_to_vector(RigidTransform(p_WE + [0.0, -0.001, -0.07])), 1.0)
    model.set_moving_poses(pose_to_vector(RigidTransform(p_WE + [0.0, 0.0, -0.07])), 1.005)
    pairs = model.pairs(q)
    assert pairs
    np.testing.assert_allclose(pairs[0][4], [0.0, 0.2, 0.0], atol=1e-9)
    # A repeated time (two evaluations in one tick) keeps the estimate.
    model.set_moving_poses(pose_to_vector(RigidTransform(p_WE + [0.0, 0.0, -0.07])), 1.005)
    np.testing.assert_allclose(model.pairs(q)[0][4], [0.0, 0.2, 0.0], atol=1e-9)


def test_global_planner_plans_against_the_moving_box_where_it_is_told():
    """The planners are told where the moving boxes are (as dct and predictive-obstacle are):
    the collision check follows the pose given, and the model is rebuilt only when it moves."""
    scenario = _scenario("obstacle_moving_stop")
    planner = GlobalPlanner(scenario)
    assert planner.num_moving == 1
    q = np.asarray(scenario.robot.initial_q)
    plant = _build_planning_model(scenario).plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    X_WE = plant.GetFrameByName("grasp_frame").CalcPoseInWorld(context)
    p_WE = X_WE.translation()
    # The box on the grasp frame's start: the start configuration is in collision.
    planner.set_moving_poses(pose_to_vector(RigidTransform(p_WE)))
    planner._update_world()
    assert not planner.config_free(q)
    assert planner.rebuilds == 1
    planner._update_world()  # the same poses again: no rebuild
    assert planner.rebuilds == 1
    # Far away: free; a plan to the grasp pose exists and is made against the new world.
    planner.set_moving_poses(np.concatenate([[2.0, 2.0, 2.0], np.eye(3).ravel()]))
    assert planner.plan(q, RigidTransform(X_WE.rotation(), p_WE + [0.0, 0.0, -0.05])) is not None
    assert planner.rebuilds == 2
    assert planner.config_free(q)
    # A non-finite report is ignored: the last good poses stay.
    planner.set_moving_poses(np.full(12, np.nan))
    planner._update_world()
    assert planner.rebuilds == 2 and planner.config_free(q)


def test_a_box_that_moved_forces_a_replan():
    planned = np.concatenate([[0.5, 0.0, 0.3], np.eye(3).ravel()])[None, :]
    assert not _boxes_moved(planned, planned.copy())
    assert not _boxes_moved(planned, None) and not _boxes_moved(None, planned)
    moved = planned.copy()
    moved[0, 1] += 0.9 * REPLAN_DISTANCE_M
    assert not _boxes_moved(planned, moved)
    moved[0, 1] += 0.2 * REPLAN_DISTANCE_M
    assert _boxes_moved(planned, moved)
    turned = planned.copy()
    turned[0, 3:] = RotationMatrix.MakeZRotation(1.1 * REPLAN_ANGLE_RAD).matrix().ravel()
    assert _boxes_moved(planned, turned)


@pytest.mark.parametrize("method", ["global-plan", "global-plan-opt"])
def test_planners_are_fed_the_moving_box_poses(method):
    tracking = build_tracking_diagram(_scenario("obstacle_moving_slide"), method)
    controller = tracking.controller
    assert controller.HasInputPort("moving_obstacle_poses")
    assert controller.GetInputPort("moving_obstacle_poses").size() == 12
    context = tracking.diagram.CreateDefaultContext()
    X = controller.GetInputPort("moving_obstacle_poses").Eval(
        controller.GetMyContextFromRoot(context))
    assert np.all(np.isfinite(X))
    # Without moving obstacles there is no such port.
    static = build_tracking_diagram(_scenario("translation"), method)
    assert not static.controller.HasInputPort("moving_obstacle_poses")
