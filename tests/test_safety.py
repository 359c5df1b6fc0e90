"""The safety layer: its numpy core, and the commander in the closed loop."""

import dataclasses
import json
import math

import numpy as np
import pytest

from dct_drake import safety
from dct_drake.models import VELOCITY_LIMITS, scenarios_dir
from dct_drake.safety import SafetyReason

CAP = math.pi / 3


def _params(**overrides):
    values = dict(
        max_joint_speed=safety.joint_speed_caps(CAP, VELOCITY_LIMITS),
        position_lower=np.array([-np.inf, -2.24, -np.inf, -2.57, -np.inf, -2.09, -np.inf]),
        position_upper=np.array([np.inf, 2.24, np.inf, 2.57, np.inf, 2.09, np.inf]),
        workspace=safety.Workspace(p_WShoulder=np.array([0.0, 0.0, 0.28])),
    )
    values.update(overrides)
    return safety.SafetyParams(**values)


# --- The numpy core. -----------------------------------------------------------------------


def test_per_joint_cap_is_the_lower_of_scenario_and_urdf():
    caps = safety.joint_speed_caps(1.3, VELOCITY_LIMITS)
    np.testing.assert_allclose(caps, [1.3] * 4 + [1.2218] * 3)
    np.testing.assert_allclose(safety.joint_speed_caps(CAP, VELOCITY_LIMITS), [CAP] * 7)
    # A joint without a URDF limit (0 or inf) keeps the scenario's cap.
    np.testing.assert_allclose(safety.joint_speed_caps(2.0, [0.0, np.inf, 1.0]), [2.0, 2.0, 1.0])


def test_velocity_toward_a_limit_ramps_down_inside_the_margin():
    p = _params(position_margin_rad=0.1)
    q = np.zeros(7)
    q[1] = 2.24 - 0.05  # half the margin below joint 2's upper limit
    q[3] = -2.57 + 0.02  # a fifth of the margin above joint 4's lower limit
    q[5] = 2.09  # at joint 6's upper limit
    lo, hi, near_lo, near_hi = safety.joint_velocity_bounds(q, p)
    assert hi[1] == pytest.approx(0.5 * CAP)
    assert lo[1] == pytest.approx(-CAP)  # away from the limit: full speed
    assert lo[3] == pytest.approx(-0.2 * CAP)
    assert hi[3] == pytest.approx(CAP)
    assert hi[5] == 0.0 and lo[5] == pytest.approx(-CAP)
    # Continuous joints (1, 3, 5, 7) never ramp.
    for j in (0, 2, 4, 6):
        assert (lo[j], hi[j]) == (pytest.approx(-CAP), pytest.approx(CAP))
    assert list(np.flatnonzero(near_hi)) == [1, 5]
    assert list(np.flatnonzero(near_lo)) == [3]


def test_singularity_scale_follows_servo_thresholds_only_toward_the_singularity():
    p = _params()
    assert safety.singularity_scale(10.0, 11.0, p) == 1.0  # below 17
    assert safety.singularity_scale(17.0, 18.0, p) == pytest.approx(1.0)
    assert safety.singularity_scale(23.5, 24.0, p) == pytest.approx(0.5)  # halfway 17..30
    assert safety.singularity_scale(30.0, 31.0, p) == 0.0
    assert safety.singularity_scale(80.0, 81.0, p) == 0.0
    # Moving away from the singularity is never slowed, so the arm can back out.
    assert safety.singularity_scale(80.0, 79.0, p) == 1.0
    assert safety.singularity_scale(np.inf, 40.0, p) == 0.0


def test_scalar_helpers_give_numpys_numbers_to_the_bit():
    """``_clip`` and ``_norm`` stand in for np.clip and np.linalg.norm in the commander's
    tick: the same numbers, the sign of a zero included (the committed trials rely on it)."""
    values = [-np.inf, -2.0, -1e-300, -0.0, 0.0, 1e-300, 0.3, 1.0 - 1e-16, 1.0, 1.5, np.inf]
    for lo, hi in [(0.0, 1.0), (0.2, 1.0), (-1.0, 0.0)]:
        for x in values:
            expected = float(np.clip(x, lo, hi))
            got = safety._clip(x, lo, hi)
            assert (got, math.copysign(1.0, got)) == (expected, math.copysign(1.0, expected))
            assert type(got) is float
    rng = np.random.default_rng(0)
    for _ in range(1000):
        x = rng.standard_normal(3) * 10.0 ** rng.integers(-6, 6)
        assert safety._norm(x) == np.linalg.norm(x)
    for bad in (np.nan, np.inf, -np.inf):
        x = np.zeros(7)
        x[3] = bad
        assert not safety.all_finite(np.zeros(6), x) and safety.all_finite(np.zeros(6), x[:3])


def test_jacobian_condition():
    J = np.diag([1.0, 2.0, 4.0])
    assert safety.jacobian_condition(J) == pytest.approx(4.0)
    assert safety.jacobian_condition(np.diag([1.0, 0.0])) == np.inf
    assert safety.jacobian_condition(np.full((2, 2), np.nan)) == np.inf


def test_workspace_barrier_limits_the_speed_toward_the_table():
    ws = safety.Workspace(p_WShoulder=np.zeros(3), table_margin_m=0.05, barrier_rate=4.0)
    V = np.array([0.1, 0.0, 0.0, 0.2, 0.0, -0.5])
    # 10 cm above the limit plane (z = 0.15): down at most 4 * 0.10 = 0.4 m/s.
    out, cut = safety.workspace_guard(np.array([0.5, 0.0, 0.15]), V, ws)
    assert cut
    np.testing.assert_allclose(out, [0.1, 0.0, 0.0, 0.2, 0.0, -0.4])
    # On the plane: no motion down at all; sideways and up are untouched.
    out, cut = safety.workspace_guard(np.array([0.5, 0.0, 0.05]), V, ws)
    np.testing.assert_allclose(out[3:], [0.2, 0.0, 0.0], atol=1e-12)
    out, cut = safety.workspace_guard(np.array([0.5, 0.0, 0.05]), -V, ws)
    assert not cut
    # Below it: pushed back up (4 * 0.03 = 0.12 m/s).
    out, _ = safety.workspace_guard(np.array([0.5, 0.0, 0.02]), np.zeros(6), ws)
    assert out[5] == pytest.approx(0.12)


def test_workspace_barrier_limits_the_speed_beyond_the_reach():
    ws = safety.Workspace(p_WShoulder=np.zeros(3), max_reach_m=0.9, table_z_m=-10.0,
                          barrier_rate=4.0)
    p = np.array([0.85, 0.0, 0.0])
    out, cut = safety.workspace_guard(p, np.array([0, 0, 0, 1.0, 0.3, 0]), ws)
    assert cut
    np.testing.assert_allclose(out[3:], [4.0 * 0.05, 0.3, 0.0])
    out, cut = safety.workspace_guard(p, np.array([0, 0, 0, -1.0, 0.3, 0]), ws)
    assert not cut


def test_goal_in_workspace():
    ws = safety.Workspace(p_WShoulder=np.array([0.0, 0.0, 0.28]))
    assert safety.goal_in_workspace([0.6, 0.0, 0.13], ws)
    assert not safety.goal_in_workspace([0.6, 0.0, 0.02], ws)  # below table + 5 cm
    assert not safety.goal_in_workspace([0.6, 0.0, -0.1], ws)
    assert not safety.goal_in_workspace([1.0, 0.0, 0.28], ws)  # beyond 0.9 m
    assert not safety.goal_in_workspace([np.nan, 0.0, 0.2], ws)


def test_acceleration_fraction_keeps_the_direction():
    step = np.array([0.2, -0.04, 0.0])
    beta = safety.acceleration_fraction(step, 0.01, 8.0)
    assert beta == pytest.approx(0.4)  # 0.08 rad/s per tick over the largest 0.2
    assert safety.acceleration_fraction(0.5 * step / 0.2 * 0.08, 0.01, 8.0) == 1.0
    assert safety.acceleration_fraction(np.zeros(3), 0.01, 8.0) == 1.0


def _one_joint_model():
    return safety.TrackingModel(kp=400.0, kd=40.0, plant_time_step_s=1e-3, horizon_s=0.5,
                                sample_steps=1)


def _simulate_pd(M, commands, h=1e-3, ticks=10, kp=400.0, kd=40.0):
    """The implicit PD step of one joint driven by per-tick velocity commands; returns the
    velocity at every plant step."""
    q = v = q_d = 0.0
    out = []
    for v_d in commands:
        for _ in range(ticks):
            q_d += h * v_d
            # M (v+ - v)/h = kp (q_d - q - h v+) + kd (v_d - v+)
            v = (M / h * v + kp * (q_d - q) + kd * v_d) / (M / h + kd + kp * h)
            q += h * v
            out.append(v)
    return np.array(out)


def test_pd_tracking_overshoots_a_ramp_to_the_cap_and_the_prediction_matches():
    """Why the cap needs the governor: a heavy joint (0.9 kg m^2, the Gen3's joint 2) ramped
    at 8 rad/s^2 to the cap overshoots it; the prediction reproduces the overshoot."""
    M = np.array([[0.9]])
    ramp = np.minimum(CAP, 0.08 * np.arange(1, 40))
    v = _simulate_pd(0.9, ramp)
    assert v.max() > 1.05 * CAP
    # At the tick that reaches the cap, predict from the true state: the transition matches.
    model = _one_joint_model()
    Phi = safety.tracking_transition(M, model)
    k = int(np.argmax(ramp >= CAP))
    sim_before = _simulate_pd(0.9, ramp[:k])
    q_d = 0.01 * ramp[:k].sum()
    # Recover q from the simulation by integrating v.
    q = 1e-3 * sim_before.sum()
    beta = safety.governor_fraction(
        Phi=Phi, num_samples=500, e0=np.array([q_d - q]), v_measured=sim_before[-1:],
        v_prev=ramp[k - 1 : k], step=ramp[k : k + 1] - ramp[k - 1 : k], cap=np.array([CAP]),
    )
    assert beta < 1.0


def test_governed_ramp_stays_within_the_cap():
    """The governor in a loop over the same joint: the measured speed stays within the cap,
    and the cap is still approached (within 2 %)."""
    M, h, kp, kd = 0.9, 1e-3, 400.0, 40.0
    model = _one_joint_model()
    Phi = safety.tracking_transition(np.array([[M]]), model)
    q = v = q_d = 0.0
    v_cmd, measured = 0.0, []
    for _ in range(150):
        target = CAP
        step = np.array([target - v_cmd])
        beta = safety.acceleration_fraction(step, 0.01, 8.0)
        beta *= safety.governor_fraction(
            Phi=Phi, num_samples=300, e0=np.array([q_d - q]), v_measured=np.array([v]),
            v_prev=np.array([v_cmd]), step=beta * step, cap=np.array([0.997 * CAP]),
        )
        v_cmd = v_cmd + beta * step[0]
        for _ in range(10):
            q_d += h * v_cmd
            v = (M / h * v + kp * (q_d - q) + kd * v_cmd) / (M / h + kd + kp * h)
            q += h * v
            measured.append(v)
    measured = np.array(measured)
    assert measured.max() <= CAP
    assert measured[-100:].min() > 0.98 * CAP


def test_governor_screen_never_skips_a_step_the_governor_would_shorten():
    rng = np.random.default_rng(0)
    model = safety.TrackingModel(kp=400.0, kd=40.0, plant_time_step_s=1e-3)
    num_samples = int(np.ceil(model.horizon_s / (model.sample_steps * model.plant_time_step_s)))
    cap = np.full(7, CAP)
    skipped = 0
    for _ in range(300):
        A = rng.normal(size=(7, 7))
        M = 0.05 * A @ A.T + np.diag(rng.uniform(0.001, 1.0, 7))
        Phi = safety.tracking_transition(M, model)
        v_prev = rng.uniform(-1, 1, 7) * CAP * rng.uniform(0, 1)
        step = rng.uniform(-0.08, 0.08, 7)
        v_measured = v_prev + rng.normal(scale=0.03, size=7)
        e0 = rng.normal(scale=3e-3, size=7)
        if safety.governor_needed(e0=e0, v_measured=v_measured, v_new=v_prev + step, cap=cap,
                                  model=model):
            continue
        skipped += 1
        beta = safety.governor_fraction(Phi=Phi, num_samples=num_samples, e0=e0,
                                        v_measured=v_measured, v_prev=v_prev, step=step,
                                        cap=model.cap_fraction * cap)
        assert beta == 1.0
    assert skipped > 20


def test_governed_step_slows_the_command_along_its_direction_until_the_prediction_fits():
    # A prediction of v_prev + step at every sample: the cap of 1 allows a step of 0.5.
    v_prev = np.array([0.5, 0.0])
    prediction = safety.GovernorPrediction(free=np.array([[0.5, 0.0]]),
                                           response=np.eye(2)[None])

    def bounded_step(v_new):
        return v_new - v_prev, 1.0

    step, beta, governed = safety.governed_step(prediction, np.array([1.5, 0.2]),
                                                bounded_step, np.ones(2))
    # 0.9, 0.8 of the target predict 1.35 and 1.2; 0.6 predicts 0.9.
    np.testing.assert_allclose(v_prev + beta * step, [0.9, 0.12])
    assert governed
    step, beta, governed = safety.governed_step(prediction, np.array([0.8, 0.2]),
                                                bounded_step, np.ones(2))
    np.testing.assert_allclose(v_prev + beta * step, [0.8, 0.2])
    assert not governed


def test_linear_arm_maps_predict_the_kinematic_arm_and_interpolator_exactly():
    from dct_drake.work_cell import make_kinematic_arm

    rng = np.random.default_rng(3)
    h, n, sample_steps, num_samples = 1 / 300, 7, 3, 30
    A_ = rng.normal(size=(n, n))
    lag = 0.002 * A_ @ A_.T + np.diag(rng.uniform(0.001, 0.03, n))
    arm = make_kinematic_arm(initial_q=np.zeros(n), time_step=h, lag_s=lag)
    A, B = arm.A(), arm.B()
    maps = safety.LinearArmMaps.from_arm(A, B, time_step=h, num_samples=num_samples,
                                         sample_steps=sample_steps)
    q0, v0 = rng.normal(size=n), rng.normal(scale=0.5, size=n)
    e0, v_prev, v_new = rng.normal(scale=3e-3, size=n), rng.normal(size=n), rng.normal(size=n)
    # The arm reads the tick's new command one sample late; q_d integrates what it reads.
    x, q_d, expected = np.concatenate([q0, v0]), q0 + e0, []
    for step in range(num_samples * sample_steps):
        v_c = v_prev if step == 0 else v_new
        x = A @ x + B @ np.concatenate([q_d, v_c])
        q_d = q_d + h * v_c
        if (step + 1) % sample_steps == 0:
            expected.append(x[n:])
    prediction = maps.prediction(e0=e0, v_measured=v0, v_prev=v_prev)
    predicted = prediction.free + prediction.response @ (v_new - v_prev)
    np.testing.assert_allclose(predicted, np.array(expected), rtol=0, atol=1e-12)


def test_safety_summary_counts_violations_and_nans():
    caps = np.array([1.0, 2.0])
    measured = np.array([[0.5, 1.0], [1.005, 2.0], [1.02, 0.0], [np.nan, 0.0]])
    commanded = np.array([[1.0, 2.0], [0.0, 2.1]])
    s = safety.safety_summary(counts={"stale_input": 3}, v_measured=measured,
                              v_commanded=commanded, caps=caps, plant_rate_hz=1000.0)
    assert s["measured_cap_violations"] == 1  # 1.02 > 1.01; 1.005 is within 1 %
    assert s["max_measured_speed_over_cap"] == pytest.approx(1.02)
    assert s["commanded_cap_violations"] == 1
    assert s["nan_measured"] == 1 and s["nan_commanded"] == 0
    assert s["ticks"] == {"stale_input": 3}
    json.dumps(s)


# --- The commander in the closed loop. ------------------------------------------------------


def _trial(name, method, **changes):
    from dct_drake.scenario import load_scenario
    from dct_drake.trial import simulate_trial

    scenario = load_scenario(scenarios_dir() / f"{name}.yaml")
    for key, value in changes.items():
        scenario = value(scenario) if callable(value) else dataclasses.replace(
            scenario, **{key: value})
    return simulate_trial(scenario, method)


def test_measured_speed_stays_within_the_cap_at_plant_rate_on_a_demanding_scenario():
    """translation_fast_sideways drives joint 2 to the cap; before the governor the PD-tracked
    arm overshot it by 1.3 % (measured at 1 kHz). ``dct-paper`` drives at the full cap (``dct``
    plans its time scaling within 0.9 of it)."""
    result = _trial("translation_fast_sideways", "dct-paper")
    s = result.safety
    assert s["measured_rate_hz"] == pytest.approx(1000.0)
    assert s["max_measured_speed_over_cap"] <= 1.01
    assert s["max_measured_speed_over_cap"] > 0.95  # the arm does run at the cap
    assert s["measured_cap_violations"] == 0 and s["commanded_cap_violations"] == 0
    assert s["nan_measured"] == 0 and s["nan_commanded"] == 0
    assert s["ticks"]["tracking_governor"] > 0
    # Not whether it settles: on the drake commander the paper's one-tick step oscillates
    # against the arm's lag (experiments/twist-shrinkage-dev); the cap holds either way.
    assert result.commander == "drake"


def test_below_table_goal_is_held_off_and_flagged(tmp_path):
    """A target 15 cm below the table top (goal z = -0.05 m): the gripper stays above the
    table margin, the goal is flagged every tick, and the measured joint speeds stay within
    the URDF limits (before: joint 5 reached 1.93 rad/s against its 1.22)."""
    from pydrake.common.schema import Transform

    from dct_drake.trial import write_trial_outputs

    def below(scenario):
        target = dataclasses.replace(
            scenario.target, initial_pose=Transform(translation=[0.6, 0.0, -0.15]), motion=[]
        )
        perception = dataclasses.replace(scenario.perception, mode="ground_truth")
        return dataclasses.replace(scenario, target=target, perception=perception,
                                   duration_s=6.0)

    result = _trial("translation", "pbvs", target=below)
    s = result.safety
    ticks = s["ticks"]
    assert ticks["goal_outside_workspace"] >= 590  # every tick of the 6 s
    assert ticks["workspace"] > 0
    assert result.log.p_WG[:, 2].min() > 0.045  # table (0) + 5 cm margin, less a few mm
    assert not result.metrics.collision
    assert s["max_measured_speed_over_cap"] <= 1.01
    assert np.all(np.abs(result.log.v_measured) <= VELOCITY_LIMITS)
    write_trial_outputs(result, tmp_path, plots=False)
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["safety"]["ticks"]["goal_outside_workspace"] == ticks["goal_outside_workspace"]


def test_near_singular_start_is_slowed_and_flagged():
    """obstacle_low_wall starts at Jacobian condition number 73: IBVS's motion toward the
    singularity is slowed and stopped (flagged), and the commanded speed stays finite and
    capped."""
    result = _trial("obstacle_low_wall", "ibvs", duration_s=4.0)
    ticks = result.safety["ticks"]
    assert ticks["singularity_slowdown"] + ticks["singularity_stop"] > 0
    assert result.safety["nan_commanded"] == 0
    assert result.safety["max_measured_speed_over_cap"] <= 1.01


def test_commander_halts_on_a_non_finite_twist_with_a_ramp():
    """A NaN twist: the command ramps to zero at the acceleration bound (0.08 rad/s per tick),
    every tick is flagged stale, and nothing non-finite is commanded."""
    from pydrake.systems.framework import DiagramBuilder

    from dct_drake.diagram import add_work_cell
    from dct_drake.scenario import load_scenario
    from dct_drake.systems.diff_ik import DifferentialIkCommander

    scenario = load_scenario(scenarios_dir() / "mixed_disturbance.yaml")
    cell = add_work_cell(DiagramBuilder(), scenario)
    plant, gen3 = cell.plant, cell.model_instance
    commander = DifferentialIkCommander(
        plant=plant, frame_E=plant.GetFrameByName("grasp_frame"), model_instance=gen3,
        period_s=0.01, max_joint_speed=CAP, max_joint_acceleration=8.0,
    )
    from pydrake.systems.analysis import Simulator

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
        simulator.AdvanceTo(0.005 + 0.01 * k)  # just past the tick at 0.01 k
        v = commander.GetOutputPort("commanded_velocity").Eval(context)
        assert np.all(np.isfinite(v))
        speeds.append(np.abs(v).max())
        assert commander.GetOutputPort("safety_status").Eval(context)[SafetyReason.STALE_INPUT]
    steps = -np.diff([0.5] + speeds)
    assert np.all(steps <= 0.08 + 1e-12) and np.all(steps >= 0.0)
    assert speeds[0] == pytest.approx(0.42)  # one tick at 8 rad/s^2 from 0.5
    assert speeds[-1] == 0.0
    counts = commander.safety_counts(context)
    assert counts["stale_input"] == 12
