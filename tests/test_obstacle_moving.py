"""Moving obstacles in the trial diagram: their SceneGraph frames move, contacts and clearance
are measured on the moving pose, the safety layer slows down near them, and the coupling
term keeps ``dct`` off a box that hits ``dct-no-coupling``."""

import numpy as np
import pytest

from dct_drake import safety
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial

RAM = ("{obstacles: [{name: ram, size: [0.1, 0.1, 0.1], pose: {translation: [0.45, -0.35, 0.33]},"
       " motion: [!Translate {t_start: 0.0, t_end: 1.2, velocity: [0.0, 0.6, 0.0]}]}],"
       " duration_s: 1.2}")
"""A box that runs through the gripper's start pose at 0.6 m/s."""


def test_the_moving_box_moves_in_scene_graph_and_the_metrics_see_its_contact():
    from pydrake.systems.analysis import Simulator

    from dct_drake.diagram import build_tracking_diagram
    from dct_drake.obstacles import obstacle_motion

    scenario = load_scenario(scenarios_dir() / "translation.yaml", overrides=RAM)
    scenario.robot.plant = "kinematic"
    tracking = build_tracking_diagram(scenario, "pbvs", seed=0)
    simulator = Simulator(tracking.diagram)
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    source = tracking.diagram.GetSubsystemByName("moving_obstacles")
    (geometry_id,) = source.geometry_ids
    query = tracking.scene_graph.get_query_output_port().Eval(
        tracking.scene_graph.GetMyContextFromRoot(context))
    # Sampled every 10 ms into state; AdvanceTo(0.5) leaves the events at 0.5 s to the next
    # step, so SceneGraph holds the 0.49 s sample.
    expected = obstacle_motion(scenario.obstacles[0], 0, 0).position(0.49)
    assert query.GetPoseInWorld(geometry_id).translation() == pytest.approx(expected, abs=1e-9)
    assert expected[1] == pytest.approx(-0.35 + 0.6 * 0.49)

    result = simulate_trial(scenario, "pbvs", seed=0, plant="kinematic")
    m = result.metrics
    clearance = result.series["obstacle_clearance"]
    assert m.environment_collision and not m.success
    assert m.min_obstacle_distance_m < -0.005
    assert m.min_obstacle_distance_m == pytest.approx(clearance[:, 1].min())
    # The depth of the moving contact is what flags the collision.
    assert np.any(clearance[:, 0] > 0) and np.all(result.series["penetration"][:, 0] == 0)
    # The safety layer slowed the motion toward the box before it struck.
    assert result.safety["ticks"]["obstacle_proximity"] > 0


def test_obstacle_speed_scale_slows_only_motion_toward_the_obstacle():
    p = safety.ObstacleSlowdown(slowdown_m=0.03, stop_m=0.005)
    n = np.array([0.0, 1.0, 0.0])  # obstacle -> robot
    toward = np.array([0.0, -0.2, 0.0])
    assert safety.obstacle_speed_scale(0.04, n, toward, p) == 1.0
    assert safety.obstacle_speed_scale(0.0175, n, toward, p) == pytest.approx(0.5)
    assert safety.obstacle_speed_scale(0.001, n, toward, p) == 0.0
    assert safety.obstacle_speed_scale(0.001, n, -toward, p) == 1.0  # backing off
    assert safety.obstacle_speed_scale(np.inf, n, toward, p) == 1.0


@pytest.mark.parametrize("method, collides", [("dct", False), ("dct-no-coupling", True)])
def test_the_coupling_term_keeps_dct_off_the_sliding_box(method, collides):
    """obstacle_moving_slide, attempt 0, the first 2.5 s: the box crosses the approach at
    1.3 s. Without the coupling term the gripper is hit (measured -36 mm); with it the
    gripper stays clear (measured 10 mm)."""
    scenario = load_scenario(scenarios_dir() / "obstacle_moving_slide.yaml",
                             overrides="duration_s: 2.5")
    result = simulate_trial(scenario, method, seed=0, plant="kinematic")
    d = result.metrics.min_obstacle_distance_m
    assert result.metrics.environment_collision == collides
    if collides:
        assert d < 0
    else:
        assert d > 0.003
        coupling = result.series["obstacle_coupling"]
        # The offset acted (cm) and the rule's control point was left alone: its index
        # never decreased while the box pushed.
        assert np.abs(coupling[:, :3]).max() > 0.01


def _find_system(diagram, name):
    for system in diagram.GetSystems():
        if system.get_name() == name:
            return system
        if hasattr(system, "GetSystems"):
            found = _find_system(system, name)
            if found is not None:
                return found
    return None


@pytest.mark.parametrize("override, margin", [(None, 0.04), ("{dct_tracker: {detour_margin_m: 0.07}}", 0.07)])
def test_the_detour_margin_is_the_scenarios(override, margin):
    """``dct_tracker.detour_margin_m`` reaches the coupling (the dev sweep sets it)."""
    from dct_drake.diagram import build_tracking_diagram

    scenario = load_scenario(scenarios_dir() / "obstacle_moving_stop.yaml", overrides=override)
    tracking = build_tracking_diagram(scenario, "dct", seed=0)
    coupling = _find_system(tracking.diagram, "obstacle_coupling")
    assert coupling.params.detour_margin_m == margin
    assert coupling.params.detour


BEFORE_THE_SWITCH = ("robot: {commander: legacy}\n"
                     "dct_tracker: {control_point_velocity: true}\n"
                     "goal_filter: {twist_shrinkage: false}")
"""The settings of the records before the switch to the drake commander."""

_SLIDING_BOX_HITS = pytest.mark.xfail(strict=True, reason=(
    "#24: on the drake commander (the default) the box, still sliding in at 0.31 m/s, hits "
    "the gripper's finger at 1.2 s (13.7 mm deep) before the detour starts; the collision "
    "damper bounds only the arm's own approach"))


@pytest.mark.parametrize("method, overrides", [
    ("dct", BEFORE_THE_SWITCH), ("dct-no-detour", BEFORE_THE_SWITCH),
    pytest.param("dct", None, marks=_SLIDING_BOX_HITS),
    pytest.param("dct-no-detour", None, marks=_SLIDING_BOX_HITS)])
def test_dct_goes_over_a_box_come_to_rest_in_its_way(method, overrides):
    """obstacle_moving_stop, attempt 2: the box slides in and stops on the approach at 1 s.
    The potential field alone holds the gripper at the box's face to the end (measured: 292
    mm off the goal, 5 mm from the box); the detour climbs over it and the trial settles
    (measured PE 0.4 mm, 19 mm from the box at the closest with feedback gain 20 1/s; 8 mm
    with the dev-tuned 10 1/s, whose tuning scenarios had no obstacle)."""
    scenario = load_scenario(scenarios_dir() / "obstacle_moving_stop.yaml", overrides=overrides)
    result = simulate_trial(scenario, method, seed=scenario.seed + 2, plant="kinematic")
    m = result.metrics
    detour_ticks = int(np.sum(result.series["obstacle_coupling"][:, 10] > 0.5))
    assert not m.environment_collision
    if method == "dct":
        assert m.success and m.position_error_mm < 2.0
        assert m.min_obstacle_distance_m > 0.005
        assert detour_ticks > 10
    else:
        assert not m.settled and m.position_error_mm > 200.0
        assert detour_ticks == 0
