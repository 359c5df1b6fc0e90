"""The kinematic arm mode (``robot.plant: kinematic``) and its agreement with the dynamic one."""

import dataclasses

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from dct_drake.cli import UsageError, _make_parser
from dct_drake.diagram import build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.safety import LinearArmMaps
from dct_drake.scenario import ScenarioError, load_scenario, with_plant
from dct_drake.trial import simulate_trial
from dct_drake.work_cell import (
    MIN_ACTUATOR_LAG_S,
    PD_GAINS,
    actuator_lags,
    add_work_cell,
    kinematic_time_step,
    make_kinematic_arm,
)

MIXED = scenarios_dir() / "mixed_disturbance.yaml"


def _lag_response(q0, v_c, tau, t):
    """The continuous first-order lag from rest under a constant command, at times t."""
    decay = np.exp(-t / tau)[:, None]
    v = v_c * (1 - decay)
    q = q0 + v_c * (t[:, None] - tau * (1 - decay))
    return q, v


def _simulate_arm(arm, commands, h, duration):
    """The states (n, 14) of the discrete ``arm`` under ``commands(t)`` ([q_d, v_d]) held
    over each sample period ``h``, from its default state."""
    A, B = arm.A(), arm.B()
    x = [arm.CreateDefaultContext().get_discrete_state_vector().CopyToVector()]
    for n in range(int(round(duration / h))):
        x.append(A @ x[-1] + B @ commands(n * h))
    return np.array(x)


def test_pure_lag_is_the_exact_continuous_lag_at_its_samples():
    q0 = np.linspace(-1.0, 1.0, 7)
    v_c = np.array([0.5, -1.0, 0.2, 0.0, 1.0, -0.3, 0.7])
    h, tau = 1.0 / 300, 0.005
    builder = DiagramBuilder()
    arm = builder.AddSystem(
        make_kinematic_arm(initial_q=q0, time_step=h, lag_s=tau, position_gain=0.0)
    )
    command = builder.AddSystem(ConstantVectorSource(np.concatenate([np.zeros(7), v_c])))
    builder.Connect(command.get_output_port(), arm.get_input_port())
    log = LogVectorOutput(arm.get_output_port(), builder, publish_period=h)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.1)
    data = log.FindLog(simulator.get_context())
    t, x = data.sample_times(), data.data().T
    # Loggers publish at t_n before that time's updates: the state at t_n.
    q, v = _lag_response(q0, v_c, tau, t)
    np.testing.assert_allclose(x[:, :7], q, atol=1e-12)
    np.testing.assert_allclose(x[:, 7:], v, atol=1e-12)
    # Starts at rest; never faster than the command (a first-order lag does not overshoot).
    initial = arm.CreateDefaultContext().get_discrete_state_vector().CopyToVector()
    np.testing.assert_array_equal(initial, np.concatenate([q0, np.zeros(7)]))
    assert np.all(np.abs(x[:, 7:]) <= np.abs(v_c) + 1e-15)


def test_kinematic_arm_matches_the_continuous_model_under_changing_commands():
    """With the position term, against Drake's integrator on the continuous model (tight
    accuracy), for a command that changes at every 10 ms tick, sampled every 1/300 s."""
    q0 = np.zeros(7)
    tau = np.array([0.009, 0.023, 0.007, 0.008, 0.001, 0.001, 0.001])
    h, k = 1.0 / 300, 10.0
    rng = np.random.default_rng(0)
    ticks = rng.uniform(-1, 1, size=(40, 14))

    def commands(t):
        return ticks[min(int(t * 100 + 1e-9), len(ticks) - 1)]

    discrete = make_kinematic_arm(initial_q=q0, time_step=h, lag_s=tau, position_gain=k)
    inv_tau = np.diag(1 / tau)
    eye, zero = np.eye(7), np.zeros((7, 7))
    from pydrake.systems.primitives import LinearSystem

    continuous = LinearSystem(
        A=np.block([[zero, eye], [-k * inv_tau, -inv_tau]]),
        B=np.block([[zero, zero], [k * inv_tau, inv_tau]]),
        C=np.eye(14), D=np.zeros((14, 14)),
    )
    x_discrete = _simulate_arm(discrete, commands, h, 0.3)
    simulator_config_accuracy = 1e-10
    simulator = Simulator(continuous)
    simulator.get_mutable_integrator().set_target_accuracy(simulator_config_accuracy)
    context = simulator.get_mutable_context()
    reference = []
    for n in range(len(x_discrete)):
        t = n * h
        continuous.get_input_port().FixValue(context, commands(t))
        reference.append(context.get_continuous_state_vector().CopyToVector())
        simulator.AdvanceTo(t + h)
    np.testing.assert_allclose(x_discrete, np.array(reference), atol=1e-7)


def test_kinematic_arm_comes_to_rest_on_q_d():
    """The position term pulls q onto q_d even when q_d is not the integral of v_d (a jump);
    without it (gain 0) the arm comes to rest where the integral of v_d puts it."""
    h = 0.01
    q_d = np.full(7, 0.3)
    pulse = lambda t: np.concatenate([q_d, np.full(7, 0.8 if t < 0.25 else 0.0)])  # noqa: E731
    with_term = make_kinematic_arm(initial_q=np.zeros(7), time_step=h, lag_s=0.02)
    x = _simulate_arm(with_term, pulse, h, 3.0)
    np.testing.assert_allclose(x[-1, :7], q_d, atol=1e-6)
    np.testing.assert_allclose(x[-1, 7:], 0.0, atol=1e-6)
    pure = make_kinematic_arm(initial_q=np.zeros(7), time_step=h, lag_s=0.02, position_gain=0)
    x = _simulate_arm(pure, pulse, h, 3.0)
    np.testing.assert_allclose(x[-1, :7], 0.8 * 0.25, atol=1e-9)


def test_actuator_lags_are_the_pd_time_constants():
    scenario = load_scenario(MIXED)
    builder = DiagramBuilder()
    cell = add_work_cell(builder, scenario, plant_mode="kinematic")
    T = actuator_lags(cell.plant, scenario.robot.initial_q)
    context = cell.plant.CreateDefaultContext()
    cell.plant.SetPositions(context, scenario.robot.initial_q)
    M = cell.plant.CalcMassMatrix(context)
    off_diagonal = ~np.eye(7, dtype=bool)
    np.testing.assert_allclose(T[off_diagonal], M[off_diagonal] / PD_GAINS[1])
    floor = np.maximum(np.diag(M) / PD_GAINS[1], MIN_ACTUATOR_LAG_S)
    np.testing.assert_allclose(np.diag(T), floor)
    assert np.linalg.eigvalsh(T).min() > 0
    # The shoulder (joint 2) carries the most inertia; the wrist joints sit at the floor.
    assert np.argmax(np.diag(T)) == 1 and 0.015 < T[1, 1] < 0.03
    np.testing.assert_array_equal(np.diag(T)[4:], MIN_ACTUATOR_LAG_S)


def test_the_governor_predicts_each_arm_by_its_own_update():
    from dct_drake.methods import MethodInputs
    from dct_drake.methods.common import tracking_model

    for mode in ("kinematic", "dynamic"):
        scenario = with_plant(load_scenario(MIXED), mode)
        cell = add_work_cell(DiagramBuilder(), scenario)
        model = tracking_model(MethodInputs(scenario=scenario, plant=cell.plant,
                                            model_instance=cell.model_instance, frame_E=None))
        if mode == "dynamic":
            assert model.linear_arm is None  # the plant's implicit PD step at M(q)
            continue
        # The kinematic arm's own (A, B): its lag kd^-1 M(q0), the wrist's at the floor.
        arm = make_kinematic_arm(initial_q=scenario.robot.initial_q, time_step=1 / 300,
                                 lag_s=actuator_lags(cell.plant, scenario.robot.initial_q))
        expected = LinearArmMaps.from_arm(arm.A(), arm.B(), time_step=1 / 300,
                                          num_samples=model.num_samples, sample_steps=3)
        assert model.plant_time_step_s == pytest.approx(1 / 300)
        np.testing.assert_array_equal(model.linear_arm.state, expected.state)
        np.testing.assert_array_equal(model.linear_arm.response, expected.response)


def test_the_governor_keeps_the_kinematic_arm_within_its_cap():
    # A Table I trial (learned keypoints, attempt 7). With the tracking error taken from the
    # commander's q_k, which had drifted 4 mrad from the interpolator's q_d the arm follows,
    # the governor let joint 4 run at 1.015 of its cap at 3.84 s.
    scenario = with_plant(load_scenario(scenarios_dir() / "mixed_steps_sine.yaml",
                                        overrides="duration_s: 4.0"), "kinematic")
    result = simulate_trial(scenario, "dct-keypoint", seed=1_000_007,
                            profile="learned_keypoints")
    assert result.safety["max_measured_speed_over_cap"] <= 1.0
    assert result.safety["measured_cap_violations"] == 0


def test_coupled_lag_matches_the_continuous_model():
    scenario = load_scenario(MIXED)
    builder = DiagramBuilder()
    cell = add_work_cell(builder, scenario, plant_mode="kinematic")
    T = actuator_lags(cell.plant, scenario.robot.initial_q)
    h, k = 1.0 / 300, 10.0
    rng = np.random.default_rng(1)
    ticks = rng.uniform(-1, 1, size=(40, 14))

    def commands(t):
        return ticks[min(int(t * 100 + 1e-9), len(ticks) - 1)]

    x = _simulate_arm(make_kinematic_arm(initial_q=np.zeros(7), time_step=h, lag_s=T), commands,
                      h, 0.3)
    # Explicit Euler at a step 1000x finer, for the same held commands.
    G = np.linalg.inv(T)
    y = np.zeros(14)
    fine = h / 1000
    for n in range(len(x) - 1):
        u = commands(n * h)
        for _ in range(1000):
            q, v = y[:7], y[7:]
            y = y + fine * np.concatenate([v, G @ (u[7:] + k * (u[:7] - q) - v)])
        np.testing.assert_allclose(x[n + 1], y, atol=2e-3 * max(1.0, np.abs(y).max()))


def test_kinematic_arm_rejects_a_bad_lag():
    with pytest.raises(ValueError, match="lag_s"):
        make_kinematic_arm(initial_q=np.zeros(7), time_step=0.01, lag_s=0.0)
    with pytest.raises(ValueError, match="lag_s"):
        make_kinematic_arm(initial_q=np.zeros(7), time_step=0.01, lag_s=-np.eye(7))
    with pytest.raises(ValueError, match="position_gain"):
        make_kinematic_arm(initial_q=np.zeros(7), time_step=0.01, lag_s=0.01, position_gain=-1)


def test_sample_grid_holds_every_control_tick_and_camera_frame():
    scenario = load_scenario(MIXED)  # 100 Hz control, 30 Hz camera
    assert kinematic_time_step(scenario) == pytest.approx(1 / 300)
    truth = dataclasses.replace(
        scenario, perception=dataclasses.replace(scenario.perception, mode="ground_truth")
    )
    assert kinematic_time_step(truth) == pytest.approx(1 / 100)
    slow = dataclasses.replace(
        scenario, perception=dataclasses.replace(scenario.perception, frame_rate_hz=15.0)
    )
    assert kinematic_time_step(slow) == pytest.approx(1 / 300)
    odd = dataclasses.replace(
        scenario, perception=dataclasses.replace(scenario.perception, frame_rate_hz=13.7)
    )
    assert kinematic_time_step(odd) == pytest.approx(1e-3)  # grid too fine: 1 kHz


def test_plant_field_and_with_plant():
    scenario = load_scenario(MIXED)
    assert scenario.robot.plant == "dynamic"
    kinematic = with_plant(scenario, "kinematic")
    assert kinematic.robot.plant == "kinematic"
    assert scenario.robot.plant == "dynamic"  # a copy: the original is unchanged
    assert with_plant(scenario, None) is scenario
    with pytest.raises(ScenarioError, match="plant"):
        with_plant(scenario, "rigid")
    with pytest.raises(ScenarioError, match=r"robot\.plant.*allowed one of"):
        load_scenario(MIXED, overrides="robot: {plant: rigid}")
    assert load_scenario(MIXED, overrides="robot: {plant: kinematic}").robot.plant == "kinematic"


def test_cli_accepts_plant():
    parser = _make_parser()
    assert parser.parse_args(["run", "x.yaml", "--plant", "kinematic"]).plant == "kinematic"
    assert parser.parse_args(["bench", "--plant", "dynamic"]).plant == "dynamic"
    assert parser.parse_args(["bench"]).plant == "kinematic"  # the fast arm, unless told
    assert parser.parse_args(["run", "x.yaml"]).plant is None
    with pytest.raises(UsageError, match="--plant"):
        parser.parse_args(["run", "x.yaml", "--plant", "rigid"])


def test_kinematic_diagram_has_no_plant_step_and_the_same_ports():
    scenario = load_scenario(MIXED)
    dynamic = build_tracking_diagram(scenario, "dct")
    kinematic = build_tracking_diagram(with_plant(scenario, "kinematic"), "dct")
    for port in ("target.X_WT", "goal.X_WGoal_true", "arm.state", "arm.X_WE",
                 "arm.desired_state"):
        assert kinematic.diagram.HasOutputPort(port) and dynamic.diagram.HasOutputPort(port)
    assert set(kinematic.loggers) == set(dynamic.loggers)
    steps = {}
    for mode, tracking in (("dynamic", dynamic), ("kinematic", kinematic)):
        simulator = Simulator(tracking.diagram)
        simulator.AdvanceTo(1.0)
        steps[mode] = simulator.get_num_discrete_updates()
    # One discrete step per 1/300 s sample, which holds the control ticks and the camera
    # frames (a frame time k/30 can round an ulp off the grid and take a step of its own: at
    # most 31 in [0, 1]), against the dynamic plant's 1000 steps per second.
    assert 300 <= steps["kinematic"] <= 300 + 31 + 1
    assert steps["dynamic"] >= 1000
    # The MultibodyPlant is not a system of the kinematic diagram: nothing steps it.
    names = [system.get_name() for system in kinematic.diagram.GetSystems()]
    assert "plant" in [s.get_name() for s in dynamic.diagram.GetSystems()]
    assert "plant" not in names and "kinematic_arm" in names


def test_kinematic_work_cell_moves_the_geometry():
    """SceneGraph sees the arm where the kinematic state puts it (collision queries, Meshcat)."""
    scenario = load_scenario(MIXED)
    builder = DiagramBuilder()
    cell = add_work_cell(builder, scenario, plant_mode="kinematic")
    q0 = np.asarray(scenario.robot.initial_q)
    command = builder.AddSystem(ConstantVectorSource(np.zeros(14)))
    builder.Connect(command.get_output_port(), cell.desired_state_input)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    arm_context = cell.arm.GetMyContextFromRoot(context)
    q = q0 + np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.3, 0.5])
    arm_context.SetDiscreteState(np.concatenate([q, np.zeros(7)]))
    query = cell.scene_graph.get_query_output_port().Eval(
        cell.scene_graph.GetMyContextFromRoot(context)
    )
    plant_context = cell.plant.CreateDefaultContext()
    cell.plant.SetPositions(plant_context, q)
    body = cell.plant.GetBodyByName("gripper_palm")
    geometry = cell.plant.GetCollisionGeometriesForBody(body)[0]
    inspector = query.inspector()
    X_BG = inspector.GetPoseInFrame(geometry)
    X_WG = body.EvalPoseInWorld(plant_context).multiply(X_BG)
    assert query.GetPoseInWorld(geometry).IsNearlyEqualTo(X_WG, 1e-12)


# Small on purpose: each pair is two 6 s trials (the scenarios' last disturbance ends at 5 s,
# every settling time compared is before 4 s). compare_plant_modes.py runs the suite.
# global-plan is not among them: benchmarks/compare_plant_modes.py compares every paper method.
AGREEMENT_CASES = [
    ("mixed_disturbance", "dct"),
    # Its dynamic trial is test_closed_loop's, run once for both (tests/conftest.py).
    # On the legacy commander the kinematic arm settled 0.43 s later than the dynamic one
    # here (3.79 against 3.36 s, dct's feedback gain 10 1/s); the drake commander agrees.
    pytest.param("obstacle_arc", "dct", marks=[pytest.mark.xdist_group("shared_trials")]),
    ("obstacle_arc", "pbvs"),  # runs into the wall: a collision in both modes
    ("translation", "predictive"),
]


def test_kinematic_arm_follows_a_planned_trajectory():
    """A global plan's q_d is not the integral of its v_d; the arm still ends on it (a target
    at rest: one plan, finished well before the end, then the servo phase, which follows the
    filtered goal's remaining noise at about 2 mrad/s: the kinematic arm's lag leaves it 5e-6
    rad behind)."""
    scenario = with_plant(
        load_scenario(scenarios_dir() / "translation.yaml", overrides="duration_s: 6.0"),
        "kinematic",
    )
    scenario = dataclasses.replace(
        scenario, target=dataclasses.replace(scenario.target, motion=[]))
    tracking = build_tracking_diagram(scenario, "global-plan")
    simulator = Simulator(tracking.diagram)
    simulator.AdvanceTo(scenario.duration_s)
    context = simulator.get_context()
    x = tracking.diagram.GetOutputPort("arm.state").Eval(context)
    x_d = tracking.diagram.GetOutputPort("arm.desired_state").Eval(context)
    np.testing.assert_allclose(x[:7], x_d[:7], atol=2e-5)
    assert np.abs(x_d[7:]).max() < 5e-3  # the servo's command (rad/s)


@pytest.mark.parametrize("name,method", AGREEMENT_CASES)
def test_kinematic_and_dynamic_modes_agree(name, method, shared_trial):
    """Same success; Dur within 0.2 s and PE within 0.5 mm when both succeed (Table I reports
    them over the successful trials). A collision fails the trial in both modes, although the
    kinematic arm is not stopped by the wall (no contact forces)."""
    scenario = load_scenario(scenarios_dir() / f"{name}.yaml", overrides="duration_s: 6.0")
    if (name, method) == ("obstacle_arc", "dct"):
        assert scenario.robot.plant == "dynamic"
        dynamic = shared_trial("obstacle_arc.yaml", "dct", "duration_s: 6.0").metrics
    else:
        dynamic = simulate_trial(with_plant(scenario, "dynamic"), method).metrics
    kinematic = simulate_trial(with_plant(scenario, "kinematic"), method).metrics
    assert kinematic.success == dynamic.success
    assert kinematic.collision == dynamic.collision
    if dynamic.success:
        assert abs(kinematic.duration_s - dynamic.duration_s) <= 0.2
        assert abs(kinematic.position_error_mm - dynamic.position_error_mm) <= 0.5
    # The command is capped in both; without a collision (whose impact kicks the dynamic arm
    # up to 1.9 rad/s in obstacle_arc/pbvs) the arm's own speed overshoots it alike (the PD's
    # position term in both models).
    cap = scenario.robot.max_joint_speed
    assert kinematic.max_joint_speed_rad_s <= cap + 1e-6
    if not dynamic.collision:
        assert abs(kinematic.max_measured_joint_speed_rad_s
                   - dynamic.max_measured_joint_speed_rad_s) <= 0.05 * cap
