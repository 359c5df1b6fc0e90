"""The two commanders (``robot.commander``): the legacy one stops on a sharp turn and the one
on Drake's ``DifferentialInverseKinematicsSystem`` does not; the new one's collision
constraint, limits and stale-input halt; the legacy one reproduces its committed trial."""

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pydrake.common.schema import Transform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from dct_drake import safety
from dct_drake.models import GRASP_FRAME, scenarios_dir
from dct_drake.safety import SafetyReason
from dct_drake.scenario import ObstacleConfig, load_scenario, with_commander
from dct_drake.systems.diff_ik import (
    DifferentialIkCommander,
    interpolator_samples,
    make_joint_interpolator,
)
from dct_drake.systems.drake_diff_ik import SAFETY_DISTANCE_M, DrakeDiffIkCommander
from dct_drake.time_scaling import grasp_jacobian
from dct_drake.work_cell import add_work_cell, make_commander_model

CAP = math.pi / 3
DATA = Path(__file__).parent / "data"


def _scenario(obstacles=()):
    scenario = load_scenario(scenarios_dir() / "mixed_disturbance.yaml")
    return dataclasses.replace(scenario, obstacles=list(obstacles))


def _commander(kind, scenario):
    """A standalone commander of ``kind`` ("legacy" or "drake") on ``scenario``'s arm (no
    tracking governor: the test drives the commander, not an arm)."""
    cell = add_work_cell(DiagramBuilder(), scenario)
    plant = cell.plant
    arguments = dict(
        plant=plant, frame_E=plant.GetFrameByName(GRASP_FRAME), model_instance=cell.model_instance,
        period_s=0.01, max_joint_speed=CAP, nominal_q=scenario.robot.initial_q,
        max_joint_acceleration=8.0)
    if kind == "drake":
        model, joints = make_commander_model(scenario)
        return DrakeDiffIkCommander(
            collision_model=model, moving_obstacle_joints=joints, **arguments), plant
    return DifferentialIkCommander(**arguments), plant


def _drive(commander, scenario, twists):
    """Ticks the commander once per twist of ``twists`` (held for that tick); returns the
    commanded velocities, the flags and the commanded configurations after each tick."""
    simulator = Simulator(commander)
    context = simulator.get_mutable_context()
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    commander.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
    V_port = commander.GetInputPort("V_WE_desired")
    V_port.FixValue(context, np.asarray(twists[0], dtype=float))
    simulator.Initialize()
    v, flags, q = [], [], []
    for k, V_WE in enumerate(twists):
        V_port.FixValue(context, np.asarray(V_WE, dtype=float))
        simulator.AdvanceTo(0.005 + 0.01 * k)  # just past the tick at 0.01 k
        v.append(commander.GetOutputPort("commanded_velocity").Eval(context).copy())
        flags.append(commander.GetOutputPort("safety_status").Eval(context).copy())
        q.append(context.get_discrete_state(0).get_value().copy())
    return np.array(v), np.array(flags), np.array(q), commander.safety_counts(context)


def _reversal(speed=0.2, ticks=40):
    """A twist along world +x at ``speed`` (m/s), then at once along -x."""
    V = np.array([0.0, 0.0, 0.0, speed, 0.0, 0.0])
    return [V] * ticks + [-V] * ticks


def test_a_reversal_stops_the_legacy_commander_and_not_the_drake_one():
    scenario = _scenario()
    twists = _reversal()
    legacy, _ = _commander("legacy", scenario)
    v_old, flags_old, _, counts_old = _drive(legacy, scenario, twists)
    drake, plant = _commander("drake", scenario)
    v_new, flags_new, q_new, counts_new = _drive(drake, scenario, twists)
    turn = slice(40, 80)
    # Legacy: no velocity in the acceleration window realizes the new direction: the QP has
    # no solution and the command drops to zero.
    assert counts_old["solver_failure"] > 0
    assert np.sum(~np.any(v_old[turn], axis=1)) > 0
    # Drake's least squares: the turn is followed, never a zero command.
    assert counts_new["solver_failure"] == 0 and not np.any(flags_new[:, SafetyReason.SOLVER_FAILURE])
    assert np.all(np.any(v_new != 0.0, axis=1))
    # Each step within the acceleration bound, and after the turn the gripper moves along -x.
    assert np.all(np.abs(np.diff(v_new, axis=0)) <= 8.0 * 0.01 + 1e-12)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_new[-1])
    frame = plant.GetFrameByName(GRASP_FRAME)
    from pydrake.multibody.tree import JacobianWrtVariable

    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3),
                                          plant.world_frame(), plant.world_frame())
    v_WE = (J @ v_new[-1])[3:]
    assert v_WE[0] == pytest.approx(-0.2, abs=0.01)
    assert np.linalg.norm(v_WE[1:]) < 0.01


def _box_ahead(offset_m=0.08, size=0.1):
    """A box whose near face is ``offset_m`` ahead (+x) of the start's grasp frame."""
    scenario = _scenario()
    cell = add_work_cell(DiagramBuilder(), scenario)
    plant = cell.plant
    context = plant.CreateDefaultContext()
    p_WE = plant.GetFrameByName(GRASP_FRAME).CalcPoseInWorld(context).translation()
    centre = p_WE + [offset_m + size / 2, 0.0, 0.0]
    return ObstacleConfig(name="box", size=np.full(3, size), pose=Transform(translation=centre))


def _box_clearance(scenario, q_path):
    """The smallest signed distance (m) between the arm and the box over ``q_path``."""
    from pydrake.planning import SceneGraphCollisionChecker

    model, _ = make_commander_model(scenario)
    plant = model.plant()
    checker = SceneGraphCollisionChecker(
        model=model, robot_model_instances=[plant.GetModelInstanceByName("gen3")],
        edge_step_size=0.05, env_collision_padding=0.0)
    box = plant.world_body().index()  # a static obstacle is welded to the world body
    smallest = np.inf
    for q in q_path:
        clearance = checker.CalcRobotClearance(q, 1.0)
        mine = np.asarray(clearance.other_indices()) == box
        smallest = min(smallest, np.min(clearance.distances()[mine], initial=np.inf))
    return smallest


def test_a_twist_into_a_box_is_held_off_by_the_collision_constraint():
    """0.2 m/s toward a box 8 cm ahead for 1.5 s: the legacy commander drives the gripper
    into it; the drake commander's damper holds the clearance at its safety distance."""
    scenario = _scenario([_box_ahead()])
    twists = [np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0])] * 150
    legacy, _ = _commander("legacy", scenario)
    _, _, q_old, _ = _drive(legacy, scenario, twists)
    assert _box_clearance(scenario, q_old) < 0.0
    drake, _ = _commander("drake", scenario)
    v_new, _, q_new, counts = _drive(drake, scenario, twists)
    clearance = _box_clearance(scenario, q_new)
    assert clearance > 0.8 * SAFETY_DISTANCE_M
    assert clearance < 2.0 * SAFETY_DISTANCE_M  # it did approach the box
    assert counts["solver_failure"] == 0
    assert np.abs(v_new[-1]).max() < 0.05  # come to rest at the box


def test_a_moving_box_is_held_off_where_the_station_says_it_is():
    """A moving box written 1 m away, told (``moving_obstacle_poses``) to be 8 cm ahead, at
    a yaw: the collision constraint holds the gripper off it there."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from dct_drake.motion_segments import Translate
    from dct_drake.systems.sensing import pose_to_vector

    ahead = _box_ahead()
    X_WO = RigidTransform(RollPitchYaw(0.0, 0.0, 0.3),
                          ahead.pose.GetDeterministicValue().translation() + [0.01, 0.0, 0.0])
    far = Transform(translation=[-0.6, 0.6, 0.8])
    moving = dataclasses.replace(ahead, pose=far, motion=[Translate(t_start=0.0, t_end=1.0)])
    scenario = _scenario([moving])
    commander, _ = _commander("drake", scenario)
    commander.GetInputPort("moving_obstacle_poses").FixValue(
        commander.CreateDefaultContext(), pose_to_vector(X_WO))  # the port exists, 12 numbers

    simulator = Simulator(commander)
    context = simulator.get_mutable_context()
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    commander.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
    commander.GetInputPort("V_WE_desired").FixValue(context, np.array([0, 0, 0, 0.2, 0, 0.0]))
    commander.GetInputPort("moving_obstacle_poses").FixValue(context, pose_to_vector(X_WO))
    simulator.Initialize()
    path = []
    for k in range(150):
        simulator.AdvanceTo(0.005 + 0.01 * k)
        path.append(context.get_discrete_state(0).get_value().copy())
    told = dataclasses.replace(ahead, pose=Transform(X_WO))
    clearance = _box_clearance(_scenario([told]), path)
    assert 0.8 * SAFETY_DISTANCE_M < clearance < 2.0 * SAFETY_DISTANCE_M


def test_a_non_finite_twist_halts_the_drake_commander_with_a_ramp():
    scenario = _scenario()
    commander, _ = _commander("drake", scenario)
    simulator = Simulator(commander)
    context = simulator.get_mutable_context()
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    commander.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
    commander.GetInputPort("V_WE_desired").FixValue(context, np.full(6, np.nan))
    simulator.Initialize()
    v0 = np.array([0.5, -0.3, 0.2, 0.0, 0.0, 0.1, 0.0])
    context.get_mutable_discrete_state(1).SetFromVector(v0)  # moving at 0.5 rad/s
    speeds = []
    for k in range(12):
        simulator.AdvanceTo(0.005 + 0.01 * k)
        v = commander.GetOutputPort("commanded_velocity").Eval(context)
        assert np.all(np.isfinite(v))
        speeds.append(np.abs(v).max())
        assert commander.GetOutputPort("safety_status").Eval(context)[SafetyReason.STALE_INPUT]
    steps = -np.diff([0.5] + speeds)
    assert np.all(steps <= 0.08 + 1e-12) and np.all(steps >= 0.0)
    assert speeds[-1] == 0.0
    assert commander.safety_counts(context)["stale_input"] == 12


def test_two_contexts_of_one_drake_commander_do_not_share_the_solver():
    """Each Context has its own Drake system Context (scratch): alternating two of them gives
    each what it gives alone."""
    scenario = _scenario()
    commander, _ = _commander("drake", scenario)
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    twists = [np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0]), np.array([0.0, 0.0, 0.5, 0.0, 0.1, 0.0])]

    def start(V_WE):
        context = commander.CreateDefaultContext()
        commander.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
        commander.GetInputPort("V_WE_desired").FixValue(context, V_WE)
        commander.ExecuteInitializationEvents(context)
        return context

    def tick(context):
        state = commander.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(state)
        return state.get_vector(1).CopyToVector()

    alone = []
    for V_WE in twists:
        context = start(V_WE)
        alone.append([tick(context) for _ in range(5)])
    contexts = [start(V_WE) for V_WE in twists]
    alternate = [[], []]
    for _ in range(5):
        for i, context in enumerate(contexts):
            alternate[i].append(tick(context))
    np.testing.assert_array_equal(np.array(alternate), np.array(alone))
    clone = contexts[0].Clone()
    np.testing.assert_array_equal(tick(clone), tick(contexts[0]))


def test_singularity_rule_needs_the_next_condition_only_above_the_slowdown_threshold():
    """The drake commander skips the second Jacobian at or below the slowdown threshold: the
    rule's factor is 1 there whatever the next condition number."""
    params = safety.SafetyParams(
        max_joint_speed=np.full(7, CAP), position_lower=np.full(7, -np.inf),
        position_upper=np.full(7, np.inf))
    rng = np.random.default_rng(0)
    for condition in np.concatenate([rng.uniform(1.0, 17.0, 200), [17.0]]):
        for condition_next in (1.0, condition, 29.0, 1e9, np.inf):
            assert safety.singularity_scale(condition, condition_next, params) == 1.0


def test_the_drake_commanders_joint_bounds_are_the_safety_layers():
    """The fast path (fewer numpy calls) gives ``safety.joint_velocity_bounds``'s numbers."""
    scenario = _scenario()
    commander, plant = _commander("drake", scenario)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    rng = np.random.default_rng(1)
    finite = np.isfinite(lower)
    for _ in range(200):
        q = rng.uniform(-7.0, 7.0, 7)
        q[finite] = rng.uniform(lower[finite] - 0.02, upper[finite] + 0.02)
        if rng.uniform() < 0.5:  # near a limit, inside the margin
            j = rng.choice(np.flatnonzero(finite))
            q[j] = upper[j] - rng.uniform(0.0, 0.12)
        (v_hi, v_lo), (near_hi, near_lo) = commander._joint_velocity_bounds(q)
        reference = safety.joint_velocity_bounds(q, commander.safety_params)
        for a, b in zip((v_lo, v_hi, near_lo, near_hi), reference):
            assert a.tobytes() == b.tobytes()  # to the bit, the sign of a zero included


def _series_digest(series):
    return {key: hashlib.sha256(np.ascontiguousarray(value, dtype=float).tobytes()).hexdigest()
            for key, value in sorted(series.items())}


def test_interpolator_samples_count_the_samples_drake_schedules():
    """At 100 Hz ticks over a 300 Hz interpolator, the samples the Simulator runs at each tick
    and in the window after it are the ones ``interpolator_samples`` counts: the window holds
    2, 3 or 4 samples, and 285 of the 1,000 ticks have no sample at the same time."""
    from pydrake.systems.framework import LeafSystem

    class Recorder(LeafSystem):
        def __init__(self, period):
            super().__init__()
            self.times = []
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._record)

        def _record(self, context, state):
            self.times.append(context.get_time())

    builder = DiagramBuilder()
    ticks = builder.AddSystem(Recorder(0.01))
    samples = builder.AddSystem(Recorder(1.0 / 300.0))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(10.0)
    sample_times = np.array(samples.times)
    counted = []
    for t, t_next in zip(ticks.times[:-1], ticks.times[1:]):
        expected = (int(np.sum(sample_times == t)),
                    int(np.sum((sample_times > t) & (sample_times <= t_next))))
        assert interpolator_samples(t, period_s=0.01, time_step=1.0 / 300.0) == expected
        counted.append(expected)
    counted = np.array(counted)
    assert set(counted[:, 1]) == {2, 3, 4}
    assert np.sum(counted[:, 0] == 0) == 285
    assert interpolator_samples(0.37, period_s=0.01, time_step=0.0) == (0, None)


def _commander_loop(scenario, *, connect_desired=True, **commander_arguments):
    """A legacy commander feeding its joint interpolator (300 Hz), the interpolator's state fed
    back as ``desired_state`` when ``connect_desired``; returns (diagram, commander,
    interpolator) with the twist and the arm state exported (``V_WE``, ``robot_state``)."""
    cell = add_work_cell(DiagramBuilder(), scenario)
    plant = cell.plant
    builder = DiagramBuilder()
    commander = builder.AddSystem(DifferentialIkCommander(
        plant=plant, frame_E=plant.GetFrameByName(GRASP_FRAME), model_instance=cell.model_instance,
        period_s=0.01, max_joint_speed=CAP, **commander_arguments))
    interpolator = builder.AddSystem(make_joint_interpolator(
        initial_q=scenario.robot.initial_q, time_step=1.0 / 300.0))
    builder.Connect(commander.GetOutputPort("commanded_velocity"), interpolator.get_input_port())
    if connect_desired:
        builder.Connect(interpolator.get_output_port(), commander.GetInputPort("desired_state"))
    builder.ExportInput(commander.GetInputPort("V_WE_desired"), "V_WE")
    builder.ExportInput(commander.GetInputPort("robot_state"), "robot_state")
    return builder.Build(), commander, interpolator


def _zigzag_then_rest(connect_desired):
    """A 0.2 m/s twist along x reversed every 0.2 s for 4 s, then 1 s of rest (no centering:
    the rest is still), through ``_commander_loop``; the commander's q_k and the
    interpolator's q_d at the end (both at rest)."""
    scenario = _scenario()
    diagram, commander, interpolator = _commander_loop(
        scenario, connect_desired=connect_desired, centering_gain=0.0,
        interpolator_time_step=1.0 / 300.0)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    diagram.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
    V = np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0])
    for k in range(20):
        diagram.GetInputPort("V_WE").FixValue(context, V if k % 2 == 0 else -V)
        simulator.AdvanceTo(0.2 * (k + 1))
    diagram.GetInputPort("V_WE").FixValue(context, np.zeros(6))
    simulator.AdvanceTo(5.0)
    q_k = commander.GetMyContextFromRoot(context).get_discrete_state(0).get_value()
    q_d = interpolator.GetMyContextFromRoot(context).get_discrete_state().get_value()
    assert not commander.GetOutputPort("commanded_velocity").Eval(
        commander.GetMyContextFromRoot(context)).any()
    return q_k, q_d


def test_the_commanders_configuration_is_the_interpolators_setpoint():
    """With ``desired_state`` connected q_k is the interpolator's q_d, exactly, after a zig-zag
    (the joint-limit stop and the QP's limits act on what the arm is fed); a commander that
    integrates its own q_k drifts from q_d, here by more than 1 mrad."""
    q_k, q_d = _zigzag_then_rest(connect_desired=True)
    assert np.max(np.abs(q_k - q_d)) < 1e-12
    q_k, q_d = _zigzag_then_rest(connect_desired=False)
    assert np.max(np.abs(q_k - q_d)) > 1e-3


def test_a_connected_setpoint_needs_the_interpolators_step():
    diagram, _, _ = _commander_loop(_scenario())
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("V_WE").FixValue(context, np.zeros(6))
    diagram.GetInputPort("robot_state").FixValue(context, np.zeros(14))
    with pytest.raises(ValueError, match="interpolator_time_step"):
        simulator.Initialize()


def test_legacy_commander_reproduces_its_committed_trial_bit_for_bit():
    """``tests/data/legacy_commander_trial.json`` was written by the commander before the
    drake one existed (commit 54a1dcf), and again when the tracking governor moved its
    tracking error to the interpolator's q_d and the kinematic arm's own update (the trial
    then ends 115 mm from the goal instead of 174; its solver stops are kept), and when its q_k
    became the interpolator's q_d (115.3 mm, the same 14 stops): the default
    (``legacy``, the default then) gives the same metrics and the same logged series, to the
    bit."""
    from dct_drake.trial import simulate_trial

    fixture = json.loads((DATA / "legacy_commander_trial.json").read_text())
    trial = fixture["trial"]
    # The fixture's settings: dct's feedback gain before the dev tuning lowered it to 10, its
    # control point's velocity fed forward and the goal's twist unshrunk, as before the switch.
    scenario = load_scenario(
        scenarios_dir() / f"{trial['scenario']}.yaml",
        overrides=f"duration_s: {trial['duration_s']}\n"
                  "dct_tracker: {feedback_gain: 20.0, control_point_velocity: true}\n"
                  "goal_filter: {twist_shrinkage: false}")
    result = simulate_trial(with_commander(scenario, "legacy"), trial["method"],
                            plant=trial["plant"], seed=trial["seed"])
    assert result.commander == "legacy"
    metrics = result.metrics.to_dict()
    for key in ("wall_time_s", "realtime_factor"):
        metrics.pop(key, None)
    # Later metrics and logged series (added since) are left out; every one it has is equal.
    metrics = json.loads(json.dumps(metrics))
    assert {key: metrics[key] for key in fixture["metrics"]} == fixture["metrics"]
    assert result.safety["ticks"] == fixture["safety_ticks"]
    assert result.safety["ticks"]["solver_failure"] > 0  # the stops this issue is about
    digest = _series_digest(result.series)
    assert {key: digest[key] for key in fixture["series_sha256"]} == fixture["series_sha256"]


def test_cap_and_limits_hold_on_the_measured_arm_with_the_drake_commander(tmp_path):
    """translation_fast_sideways with ``dct-paper`` (the full cap), the dynamic arm, started
    2 cm from a position limit along the self-motion: the commanded and the measured (1 kHz)
    joint speeds stay within the cap, the positions within the limits, no stop; metrics.json
    names the commander."""
    from dct_drake.models import gen3_joint_limits
    from dct_drake.sweep.variants import apply_fault
    from dct_drake.trial import simulate_trial, write_trial_outputs

    scenario = load_scenario(scenarios_dir() / "translation_fast_sideways.yaml",
                             overrides="duration_s: 3.0")
    scenario = with_commander(apply_fault(scenario, "near_limit_rad", 0.02), "drake")
    result = simulate_trial(scenario, "dct-paper", plant="dynamic")
    s = result.safety
    assert s["measured_rate_hz"] == pytest.approx(1000.0)
    assert s["max_measured_speed_over_cap"] <= 1.01
    assert s["max_measured_speed_over_cap"] > 0.9  # the arm does run near the cap
    assert s["measured_cap_violations"] == 0 and s["commanded_cap_violations"] == 0
    assert s["nan_measured"] == 0 and s["nan_commanded"] == 0
    assert s["ticks"]["solver_failure"] == 0
    lower, upper, _ = gen3_joint_limits()
    # The commanded configuration stops at the limit (clipped within the tick); the PD-tracked
    # arm reaches it to within nanoradians (measured: 4e-9 rad past it).
    q = result.series["robot_state"][:, :7]
    assert np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6)
    assert s["ticks"]["joint_limit"] > 0
    start = np.asarray(scenario.robot.initial_q)
    assert np.min(np.minimum(start - lower, upper - start)) <= 0.021
    write_trial_outputs(result, tmp_path, plots=False)
    assert json.loads((tmp_path / "metrics.json").read_text())["commander"] == "drake"


def test_the_scenario_field_names_one_of_the_commanders():
    from dct_drake.scenario import ScenarioError
    from dct_drake.sweep.variants import apply_variant

    path = scenarios_dir() / "translation.yaml"
    assert load_scenario(path, overrides="robot: {commander: drake}").robot.commander == "drake"
    with pytest.raises(ScenarioError, match=r"robot\.commander.*allowed one of legacy, drake"):
        load_scenario(path, overrides="robot: {commander: qp}")
    scenario = apply_variant(load_scenario(path), [["commander", "drake"]])
    assert scenario.robot.commander == "drake"


def test_a_wrist_turn_beyond_the_cap_keeps_its_direction_on_the_drake_commander():
    """A 1.74 rad/s turn about world y, more than the joint cap allows at the start pose: the
    drake commander turns as fast as the cap allows and nothing else. Least squares alone
    realized 1.62 rad/s of it and moved the gripper at 0.31 m/s nobody asked for."""
    scenario = _scenario()
    commander, plant = _commander("drake", scenario)
    V = np.array([0.0, 1.74, 0.0, 0.0, 0.0, 0.0])
    v, _, q, _ = _drive(commander, scenario, [V] * 30)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q[-1])
    J = grasp_jacobian(plant, context, plant.GetFrameByName(GRASP_FRAME))
    V_achieved = J @ v[-1]
    assert np.linalg.norm(V_achieved[3:]) < 0.005
    assert V_achieved[:3] @ V[:3] / (np.linalg.norm(V_achieved[:3]) * 1.74) > 0.999
    assert 0.5 < V_achieved[1] < 1.74
    assert np.abs(v[-1]).max() == pytest.approx(CAP, rel=0.01)


def test_the_joint_cap_scale_brings_the_minimum_norm_velocity_to_the_cap():
    rng = np.random.default_rng(3)
    cap = np.full(7, CAP)
    for _ in range(20):
        J = rng.normal(size=(6, 7))
        V = rng.normal(size=6) * rng.choice([0.01, 10.0])
        scale = safety.joint_cap_scale(J, V, cap)
        v = np.linalg.pinv(J) @ (scale * V)
        assert np.abs(v).max() <= CAP * (1 + 1e-4)  # the damping: the exact pinv is a hair faster
        if scale < 1.0:
            assert np.abs(v).max() == pytest.approx(CAP, rel=1e-4)
        else:
            assert np.abs(np.linalg.pinv(J) @ V).max() <= CAP * (1 + 1e-4)
