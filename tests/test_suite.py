"""The Table I suite (``paper_suite.yaml``: the paper's categories only) and the obstacle
ablation suite (``obstacle_suite.yaml``): what every scenario promises before any closed-loop
run. No simulation here; the closed-loop checks of the suites are the bench's."""

from collections import Counter
import importlib.util

import numpy as np
import pytest

from dct_drake import models
from dct_drake.suite import load_suite
from dct_drake.camera import CameraIntrinsics, project
from dct_drake.demos import load_demonstration
from dct_drake.diagram import build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.scenario import disturbance_end_s, load_scenario
from dct_drake.systems.goal import box_symmetries, resolved_target_pose
from dct_drake.target_motion import TargetMotion, box_corners, randomized_motion

SUITE = scenarios_dir() / "paper_suite.yaml"
OBSTACLE_SUITE = scenarios_dir() / "obstacle_suite.yaml"
HELDOUT_SUITE = scenarios_dir() / "obstacle_heldout_suite.yaml"
"""The held-out obstacle scenes of the test split: four static, four moving."""
SCRIPTS = scenarios_dir().parent / "scripts"
SEEDS = range(6)
"""Attempts checked for the per-attempt promises (start in view, start yaw)."""
PAPER_CONDITIONS = {"translation": 5, "rotation": 4, "mixed": 5, "illumination": 3,
                    "background": 3}
"""Table I's categories (Sec. IV) and how many scenarios each has here."""


def _ids(entries):
    return [entry.file.rsplit("/", 1)[-1].removesuffix(".yaml") for entry in entries]


ENTRIES = load_suite(SUITE).scenarios
IDS = _ids(ENTRIES)
OBSTACLE_ENTRIES = load_suite(OBSTACLE_SUITE).scenarios
HELDOUT_ENTRIES = load_suite(HELDOUT_SUITE).scenarios
HELDOUT_STATIC = [e for e in HELDOUT_ENTRIES if "_moving_" not in e.file]
HELDOUT_MOVING = [e for e in HELDOUT_ENTRIES if "_moving_" in e.file]
ALL_ENTRIES = ENTRIES + OBSTACLE_ENTRIES + HELDOUT_STATIC
ALL_IDS = _ids(ALL_ENTRIES)


@pytest.fixture(scope="module")
def scenarios():
    return [load_scenario(entry.file) for entry in ENTRIES]


@pytest.fixture(scope="module")
def all_scenarios(scenarios):
    return scenarios + [load_scenario(entry.file) for entry in OBSTACLE_ENTRIES + HELDOUT_STATIC]


@pytest.fixture(scope="module")
def plant():
    """The work-cell plant (no Diagram needed for the start-pose checks)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    models.configure_parser(parser)
    models.load_workcell(plant, parser=parser)
    plant.Finalize()
    return plant


def _start(scenario):
    """(tracking diagram, plant context at initial_q, X_WG of the grasp frame, X_WC)."""
    tracking = build_tracking_diagram(scenario)
    plant = tracking.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, tracking.model_instance, scenario.robot.initial_q)
    X_WG = plant.GetFrameByName(models.GRASP_FRAME).CalcPoseInWorld(context)
    X_WC = plant.GetFrameByName(models.CAMERA_COLOR_FRAME).CalcPoseInWorld(context)
    return tracking, context, X_WG, X_WC


def _start_poses(plant, scenario):
    """(X_WG, X_WC) at the scenario's initial_q."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scenario.robot.initial_q)
    return (plant.GetFrameByName(models.GRASP_FRAME).CalcPoseInWorld(context),
            plant.GetFrameByName(models.CAMERA_COLOR_FRAME).CalcPoseInWorld(context))


def _grasp_goal(scenario):
    X_WT = scenario.target.initial_pose.GetDeterministicValue()
    return X_WT.multiply(scenario.grasp_offset.GetDeterministicValue()).translation()


def _yaw_deg(R):
    """Heading of a frame's x axis in the world xy plane (deg)."""
    x = R.col(0)
    return np.rad2deg(np.arctan2(x[1], x[0]))


def _wrapped(angle_deg):
    return (angle_deg + 180.0) % 360.0 - 180.0


def test_suite_is_table_one_twenty_scenarios_of_the_papers_categories(scenarios):
    assert len(ENTRIES) == 20
    assert len({entry.file for entry in ENTRIES}) == 20
    names = [s.name for s in scenarios]
    assert len(set(names)) == 20, Counter(names).most_common(3)
    for entry, scenario in zip(ENTRIES, scenarios):
        assert scenario.description, entry.file
        assert scenario.category == entry.category, entry.file
        if scenario.category in ("illumination", "background"):
            assert scenario.name.startswith(scenario.category + "_"), entry.file
    assert Counter(s.category for s in scenarios) == PAPER_CONDITIONS
    # Obstacles are the ablation, not Table I.
    assert not any(s.obstacles for s in scenarios)
    assert not any(s.category == "obstacle" for s in scenarios)


def test_suite_spans_the_papers_conditions(scenarios):
    assert sum(s.method == "dct-keypoint" for s in scenarios) >= 2
    illumination = [s for s in scenarios if s.category == "illumination"]
    assert all(s.perception.noise.pixel_sigma_px > 0.5 or s.perception.frame_rate_hz < 30.0
               for s in illumination)
    assert any(s.perception.noise.dropout_rate >= 0.2 for s in illumination)
    assert any(s.perception.frame_rate_hz < 30.0 and s.perception.latency_s > 0.03
               for s in illumination)
    background = [s for s in scenarios if s.category == "background"]
    assert all(s.perception.noise.outlier_rate >= 0.1 for s in background)
    # The motion categories keep the default camera: their difficulty is the motion.
    for s in scenarios:
        if s.category in ("translation", "rotation", "mixed"):
            assert s.perception.noise.pixel_sigma_px == 0.5 and s.perception.noise.outlier_rate == 0.0


def test_some_scenarios_set_the_time_scale_so_the_no_timescale_ablation_differs(scenarios):
    changed = [s for s in scenarios if s.dct.eta != 1.0]
    assert len(changed) >= 2
    assert all(0.5 <= s.dct.eta <= 2.0 for s in changed)


def test_obstacle_suite_is_the_ablation_with_randomization_restored(all_scenarios):
    obstacle = all_scenarios[len(ENTRIES):len(ENTRIES) + len(OBSTACLE_ENTRIES)]
    assert len(obstacle) == 4
    assert all(s.category == "obstacle" and s.obstacles for s in obstacle)


@pytest.mark.parametrize("index", range(len(ALL_ENTRIES)), ids=ALL_IDS)
def test_disturbances_act_in_the_first_five_seconds_and_vary_per_attempt(all_scenarios, index):
    s = all_scenarios[index]
    assert s.duration_s == 12.0
    assert s.target.motion
    # A time shift drawn per attempt can delay the last segment by up to time_shift_s.
    assert disturbance_end_s(s) + s.target.randomization.time_shift_s <= 5.0
    r = s.target.randomization
    # Every part of the randomization is on, in every scenario of both suites.
    assert 0.0 < r.speed_scale <= 0.3
    assert 0.0 < r.initial_yaw_deg <= 10.0
    assert 0.0 < r.initial_offset_m <= 0.02
    # A time shift may be off where the description pins the timing (it ends at 5 s).
    assert 0.0 <= r.time_shift_s <= 0.5
    attempts = [randomized_motion(s.target, seed) for seed in SEEDS]
    starts = np.array([m.initial_pose.translation() for m in attempts])
    assert np.ptp(starts[:, 0]) > 0 and np.ptp(starts[:, 1]) > 0


@pytest.mark.parametrize("index", range(len(ALL_ENTRIES)), ids=ALL_IDS)
def test_target_stays_on_the_table_in_reach(all_scenarios, index):
    s = all_scenarios[index]
    motion = TargetMotion.from_config(s.target)
    p_WT = motion.positions(np.linspace(0.0, s.duration_s, 601))
    # Leave room for the per-attempt start offset.
    margin = s.target.randomization.initial_offset_m
    assert np.all((p_WT[:, 0] >= 0.5 + margin) & (p_WT[:, 0] <= 0.75 - margin))
    assert np.all(np.abs(p_WT[:, 1]) <= 0.2 - margin)
    np.testing.assert_allclose(p_WT[:, 2], s.target.size[2] / 2, atol=1e-12)


@pytest.mark.parametrize("index", range(len(ALL_ENTRIES)), ids=ALL_IDS)
def test_camera_sees_the_whole_target_at_the_start_of_every_attempt(all_scenarios, plant, index):
    s = all_scenarios[index]
    X_WG, X_WC = _start_poses(plant, s)
    distance = np.linalg.norm(_grasp_goal(s) - X_WG.translation())
    assert 0.25 <= distance <= 0.45
    for seed in SEEDS:
        X_WT = randomized_motion(s.target, seed).initial_pose
        p_WK = X_WT.multiply(box_corners(s.target.size).T)
        p_CK = X_WC.inverse().multiply(p_WK).T
        uv, visible = project(CameraIntrinsics(), p_CK)
        assert visible.all(), (seed, uv)
        # Not at the image border either.
        assert np.all((uv[:, 0] > 30) & (uv[:, 0] < 610) & (uv[:, 1] > 30) & (uv[:, 1] < 450)), \
            (seed, uv)


@pytest.mark.parametrize("index", range(len(ALL_ENTRIES)), ids=ALL_IDS)
def test_start_yaw_is_within_45_deg_of_the_resolved_grasp_yaw(all_scenarios, plant, index):
    """The cube's quarter-turn symmetry resolved toward the gripper (the rule every method
    and the metrics use) leaves at most a 45 deg turn; the suite keeps a margin from that
    boundary, so that noise cannot flip the resolved goal at the start."""
    s = all_scenarios[index]
    X_WG, _ = _start_poses(plant, s)
    X_TG = s.grasp_offset.GetDeterministicValue()
    symmetries = box_symmetries(s.target.size)
    for seed in SEEDS:
        X_WT = randomized_motion(s.target, seed).initial_pose
        X_WT_resolved = resolved_target_pose(X_WT, X_TG, X_WG.rotation(), symmetries)
        goal_yaw = _yaw_deg(X_WT_resolved.multiply(X_TG).rotation())
        assert abs(_wrapped(goal_yaw - _yaw_deg(X_WG.rotation()))) <= 30.0, seed
        # The goal the scenario writes (no symmetry) would need about a quarter turn.
        written_yaw = _yaw_deg(X_WT.multiply(X_TG).rotation())
        assert abs(_wrapped(written_yaw - goal_yaw)) in (0.0, 90.0, 180.0) or np.isclose(
            abs(_wrapped(written_yaw - goal_yaw)) % 90.0, 0.0, atol=1e-6)


OBSTACLE_INDICES = list(range(len(ENTRIES), len(ALL_ENTRIES)))


@pytest.mark.parametrize("index", OBSTACLE_INDICES, ids=[ALL_IDS[i] for i in OBSTACLE_INDICES])
def test_straight_line_to_the_grasp_hits_an_obstacle(all_scenarios, index):
    """A direct approach fails: the chord from the start to the grasp crosses an obstacle,
    while the arm starts clear of every obstacle."""
    s = all_scenarios[index]
    tracking, context, X_WG, _ = _start(s)
    start, goal = X_WG.translation(), _grasp_goal(s)
    chord = start + np.linspace(0.0, 1.0, 400)[:, None] * (goal - start)
    crossed = []
    for obstacle in s.obstacles:
        center = obstacle.pose.GetDeterministicValue().translation()
        lo, hi = center - np.asarray(obstacle.size) / 2, center + np.asarray(obstacle.size) / 2
        if np.any(np.all((chord > lo) & (chord < hi), axis=1)):
            crossed.append(obstacle.name)
    assert crossed
    diagram_context = tracking.diagram.CreateDefaultContext()
    tracking.plant.SetPositions(
        tracking.plant.GetMyMutableContextFromRoot(diagram_context),
        tracking.model_instance, s.robot.initial_q)
    query = tracking.scene_graph.get_query_output_port().Eval(
        tracking.scene_graph.GetMyContextFromRoot(diagram_context))
    names = {o.name for o in s.obstacles}
    inspector = query.inspector()
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.05):
        if (inspector.GetName(pair.id_A) in names) != (inspector.GetName(pair.id_B) in names):
            assert pair.distance > 0.02, (inspector.GetName(pair.id_A),
                                          inspector.GetName(pair.id_B))


@pytest.mark.parametrize("index", OBSTACLE_INDICES, ids=[ALL_IDS[i] for i in OBSTACLE_INDICES])
def test_obstacle_demo_matches_the_start_to_grasp_displacement(all_scenarios, index):
    """With the additive forcing a goal offset from the demo's own displacement is absorbed
    early, which would flatten the arc, so the demo must end where the grasp is."""
    s = all_scenarios[index]
    _, _, X_WG, _ = _start(s)
    demo = load_demonstration(s.demonstration_path)
    displacement = demo.positions[-1] - demo.positions[0]
    np.testing.assert_allclose(displacement, _grasp_goal(s) - X_WG.translation(), atol=0.01)
    # The arc rises above the chord (a straight demo would not avoid anything).
    fraction = np.linspace(0.0, 1.0, len(demo.positions))[:, None]
    rise = (demo.positions - demo.positions[0])[:, 2] - (fraction * displacement)[:, 2]
    assert rise.max() > 0.1


def test_start_pose_script_reproduces_the_standard_start(capsys):
    spec = importlib.util.spec_from_file_location("start_pose", SCRIPTS / "start_pose.py")
    start_pose = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(start_pose)
    code = start_pose.main(["--start", "0.45", "0", "0.40", "--target", "0.60", "0", "0.03"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "box corners visible: 8 of 8" in out
    line = next(line for line in out.splitlines() if line.startswith("initial_q:"))
    q = np.array([float(v) for v in line.split("[")[1].split("]")[0].split(",")])
    standard = load_scenario(scenarios_dir() / "mixed_disturbance.yaml").robot.initial_q
    np.testing.assert_allclose(q, standard, atol=2e-3)


def _heldout_counterpart(entry):
    """The dev scene a held-out scene varies (its file's header names it)."""
    name = entry.file.rsplit("/", 1)[-1].replace("obstacle_heldout_", "obstacle_")
    return load_scenario(scenarios_dir() / name)


@pytest.mark.parametrize("entry", HELDOUT_ENTRIES, ids=_ids(HELDOUT_ENTRIES))
def test_a_heldout_scene_changes_only_the_scene(entry):
    """A held-out scene keeps its dev scene's start, demonstration, grasp, randomization and
    success rule, and changes its obstacles and its target motion (so that nothing tuned on
    the dev scene carries over by construction)."""
    s, dev = load_scenario(entry.file), _heldout_counterpart(entry)
    np.testing.assert_array_equal(s.robot.initial_q, dev.robot.initial_q)
    assert s.demonstration == dev.demonstration and s.duration_s == dev.duration_s
    assert s.target.randomization == dev.target.randomization
    assert s.success == dev.success and s.category == dev.category == "obstacle"
    assert [o.name for o in s.obstacles] == [o.name for o in dev.obstacles]
    changed = [not (np.array_equal(o.size, d.size) and np.array_equal(
        o.pose.GetDeterministicValue().GetAsMatrix34(),
        d.pose.GetDeterministicValue().GetAsMatrix34()) and repr(o.motion) == repr(d.motion))
        for o, d in zip(s.obstacles, dev.obstacles)]
    assert any(changed)
    assert repr(s.target.motion) != repr(dev.target.motion)


def _clearance_at_start(scenario, seed):
    """The smallest signed distance (m) between the arm at initial_q and any obstacle at
    t = 0 in the attempt ``seed`` (SceneGraph, pairs within 5 cm; inf when none is)."""
    tracking = build_tracking_diagram(scenario, "pbvs", seed=seed)
    context = tracking.diagram.CreateDefaultContext()
    tracking.plant.SetPositions(tracking.plant.GetMyMutableContextFromRoot(context),
                                tracking.model_instance, scenario.robot.initial_q)
    query = tracking.scene_graph.get_query_output_port().Eval(
        tracking.scene_graph.GetMyContextFromRoot(context))
    names = {o.name for o in scenario.obstacles}
    inspector = query.inspector()
    return min([pair.distance for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.05)
                if (inspector.GetName(pair.id_A) in names)
                != (inspector.GetName(pair.id_B) in names)], default=np.inf)


MOVING_ENTRIES = load_suite(scenarios_dir() / "obstacle_moving_suite.yaml").scenarios


@pytest.mark.parametrize("entry", MOVING_ENTRIES + HELDOUT_MOVING,
                         ids=_ids(MOVING_ENTRIES + HELDOUT_MOVING))
def test_a_moving_box_starts_clear_of_the_arm_and_crosses_the_approach(entry):
    """Every moving-obstacle scene, dev and held-out: the arm starts more than 2 cm clear of
    the box as written, and in every checked attempt the box, within the first 4 s, stands
    over the approach seen from above (its footprint, widened by the gripper's 4.5 cm half
    width, on the start-to-grasp chord in x and y) at a height the approach passes (its
    bottom less than 10 cm above the start): an obstacle the approach must deal with."""
    from dct_drake.obstacles import obstacle_motion

    s = load_scenario(entry.file)
    assert _clearance_at_start(s, s.seed) > 0.02
    _, _, X_WG, _ = _start(s)
    start, goal = X_WG.translation(), _grasp_goal(s)
    chord = start + np.linspace(0.0, 1.0, 200)[:, None] * (goal - start)
    (obstacle,) = s.obstacles
    half = np.asarray(obstacle.size) / 2

    def over_the_approach(p_WO):
        on_chord = np.any(np.all(np.abs(chord[:, :2] - p_WO[:2]) < half[:2] + 0.045, axis=1))
        return on_chord and p_WO[2] - half[2] < start[2] + 0.10

    for seed in SEEDS:
        motion = obstacle_motion(obstacle, s.seed + seed, 0)
        assert any(over_the_approach(motion.position(t)) for t in np.linspace(0.0, 4.0, 81)), \
            seed
