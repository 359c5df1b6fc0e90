"""The goal-estimation stage every method reads (``systems.goal_estimation``): what each
method is given with the filtered and with the raw goal."""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from dct_drake.diagram import build_tracking_diagram
from dct_drake.methods import METHODS, PAPER_METHODS, MethodError, MethodSpec
from dct_drake.scenario import ScenarioError, load_scenario, with_plant, with_profile
from dct_drake.sweep.variants import apply_variant
from dct_drake.systems.goal_estimation import (
    GoalFilterSystem,
    ModelKeypoints,
    add_goal_estimation,
)
from dct_drake.trial import simulate_trial
from dct_drake.target_motion import box_corners

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

TWIST_READERS = {"dct", "dct-keypoint", "pbvs-ff", "predictive", "global-plan"}
"""The paper's methods whose controller reads the goal's twist."""


def _scenario(estimator=None, profile="learned_keypoints"):
    scenario = load_scenario(SCENARIOS / "translation_fast_sideways.yaml",
                             overrides="duration_s: 2.0")
    scenario = with_profile(with_plant(scenario, "kinematic"), profile)
    return scenario if estimator is None else dc.replace(scenario, estimator=estimator)


def test_model_keypoints_are_the_corners_at_the_goal_and_wait_for_a_measurement():
    size = np.array([0.05, 0.07, 0.04])
    p_TK = box_corners(size)
    X_TG = RigidTransform(RollPitchYaw(np.pi, 0, 0.3), [0.0, 0.01, 0.1])
    X_WGoal = RigidTransform(RollPitchYaw(0.1, -0.2, 0.7), [0.5, -0.1, 0.3])
    system = ModelKeypoints(X_TG=X_TG, p_TK=p_TK)
    context = system.CreateDefaultContext()
    system.GetInputPort("X_WGoal").FixValue(context, X_WGoal)
    measured = np.full(3 * len(p_TK), np.nan)
    system.GetInputPort("keypoints_W_measured").FixValue(context, measured)
    assert np.all(np.isnan(system.get_output_port().Eval(context)))
    measured[:3] = 0.0  # one keypoint measured: the model corners are given, all of them
    system.GetInputPort("keypoints_W_measured").FixValue(context, measured)
    p_WK = system.get_output_port().Eval(context).reshape(-1, 3)
    X_WT = X_WGoal.multiply(X_TG.inverse())
    for j, p in enumerate(p_TK):
        np.testing.assert_allclose(p_WK[j], X_WT.rotation().matrix() @ p + X_WT.translation(),
                                   atol=1e-12)
    # The grasp frame of the target those corners describe is the goal itself.
    np.testing.assert_allclose(p_WK.mean(axis=0), X_WT.translation(), atol=1e-12)


def _filter_a_target_that_stops(*, every_tick):
    """(estimate, twist) of a GoalFilterSystem at 100 Hz after 1 s of a goal moving at
    0.1 m/s along x and 1 s standing at x = 0.1 m, fed the present value at every tick."""
    system = GoalFilterSystem(period_s=0.01, every_tick=every_tick)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    port = system.GetInputPort("X_WGoal")
    for k in range(201):
        t = 0.01 * k
        port.FixValue(context, RigidTransform([0.1 * min(t, 1.0), 0.0, 0.3]))
        simulator.AdvanceTo(t + 0.005)
    pose = system.GetOutputPort("X_WGoal_filtered").Eval(context)
    return pose.translation(), system.GetOutputPort("V_WGoal").Eval(context)


def test_with_ground_truth_every_tick_is_a_measurement_so_a_stopped_target_is_seen_standing():
    """Ground truth is the present value, so an unchanged value is a measurement too; read
    as a held frame (unchanged: no new measurement) the filter would coast on at the twist
    it had when the goal stopped."""
    p, V = _filter_a_target_that_stops(every_tick=True)
    np.testing.assert_allclose(p, [0.1, 0.0, 0.3], atol=1e-3)
    assert np.linalg.norm(V[3:]) < 0.005
    p_held, V_held = _filter_a_target_that_stops(every_tick=False)
    assert p_held[0] > 0.15 and V_held[3] > 0.05


def test_the_stage_measures_ground_truth_at_every_tick_and_the_arm_holds_a_stopped_target():
    """Ground-truth perception through the shared filter: the target of `translation` stops
    at 5 s; pbvs, reading the filtered goal, holds it (a filter that took an unchanged
    value for no measurement coasted away at the target's last speed: 30 mm/s)."""
    scenario = dc.replace(
        load_scenario(SCENARIOS / "translation.yaml", overrides="duration_s: 7.0"),
        perception=dc.replace(load_scenario(SCENARIOS / "translation.yaml").perception,
                              mode="ground_truth"))
    result = simulate_trial(with_plant(scenario, "kinematic"), "pbvs")
    assert result.estimator == "filtered"
    assert result.metrics.success
    assert result.metrics.position_error_mm < 1.0


def test_an_unknown_estimator_is_refused_by_the_stage_the_spec_and_the_scenario():
    with pytest.raises(ValueError, match="estimator 'kalman'"):
        add_goal_estimation(None, estimator="kalman", goal_filter_config=None,
                            perception=None, control_rate_hz=100.0, X_WGoal=None,
                            X_WGoal_vector=None, keypoints_W=None, X_TG=None, p_TK=None)
    with pytest.raises(MethodError, match="estimator 'kalman'"):
        MethodSpec(name="x", factory=lambda inputs: None, estimator="kalman")
    with pytest.raises(ScenarioError, match="estimator"):
        load_scenario(SCENARIOS / "translation.yaml", overrides="estimator: kalman")


def test_each_spec_has_its_estimator_and_the_trial_can_set_one_for_all():
    paper_version = {"dct-paper", "dct-keypoint-paper", "dct-classic-forcing",
                     "dct-no-timescale", "dmp-goal-switch", "dct-no-filter"}
    scenario = _scenario()
    for name, spec in METHODS.items():
        expected = "raw" if name in paper_version else "filtered"
        assert spec.estimator == expected, name
        assert spec.estimator_for(scenario) == expected, name
        for forced in ("raw", "filtered"):
            assert spec.estimator_for(apply_variant(scenario, [("set", "estimator", forced)])) == forced


def _after(method, scenario, t=1.5):
    tracking = build_tracking_diagram(scenario, method, seed=1)
    simulator = Simulator(tracking.diagram)
    simulator.AdvanceTo(t)
    root = simulator.get_context()
    controller = tracking.controller
    inputs = {}
    for name in ("X_WGoal", "V_WGoal", "keypoints_W"):
        if controller.HasInputPort(name):
            port = controller.GetInputPort(name)
            inputs[name] = port.Eval(controller.GetMyContextFromRoot(root))
    outputs = {name: tracking.diagram.GetOutputPort(name).Eval(root)
               for name in ("goal.X_WGoal", "goal.X_WGoal_measured", "goal.keypoints_W",
                            "goal.keypoints_W_measured", "goal.V_WGoal")
               if tracking.diagram.HasOutputPort(name)}
    return tracking, inputs, outputs


def _pose_gap(a, b):
    return float(np.abs(a.GetAsMatrix34() - b.GetAsMatrix34()).max())


@pytest.mark.parametrize("method", PAPER_METHODS + ("dct-paper",))
def test_every_method_reads_the_shared_filtered_goal(method):
    """Each method's X_WGoal is the filter's estimate (not the held measurement), its twist
    the filter's, its keypoints the model corners at the estimate."""
    tracking, inputs, outputs = _after(method, _scenario("filtered"))
    assert tracking.station.estimator == "filtered"
    assert _pose_gap(inputs["X_WGoal"], outputs["goal.X_WGoal"]) == 0.0
    # The target moves sideways: the prediction to the present differs from the held frame.
    assert _pose_gap(outputs["goal.X_WGoal"], outputs["goal.X_WGoal_measured"]) > 1e-4
    assert np.linalg.norm(outputs["goal.V_WGoal"][3:]) > 0.01
    if method in TWIST_READERS:
        np.testing.assert_array_equal(inputs["V_WGoal"], outputs["goal.V_WGoal"])
        assert tracking.controller.HasSubsystemNamed("goal_velocity_estimator") is False
    else:
        assert "V_WGoal" not in inputs
    if "keypoints_W" in inputs:
        np.testing.assert_array_equal(inputs["keypoints_W"], outputs["goal.keypoints_W"])
        assert np.all(np.isfinite(inputs["keypoints_W"]))


@pytest.mark.parametrize("method", PAPER_METHODS + ("dct-paper",))
def test_with_the_raw_goal_every_method_reads_the_held_measurement(method):
    tracking, inputs, outputs = _after(method, _scenario("raw"))
    assert tracking.station.estimator == "raw"
    assert "goal.V_WGoal" not in outputs
    assert _pose_gap(inputs["X_WGoal"], outputs["goal.X_WGoal_measured"]) == 0.0
    if "keypoints_W" in inputs:
        np.testing.assert_array_equal(inputs["keypoints_W"],
                                      outputs["goal.keypoints_W_measured"])
    # Raw, a twist reader estimates the twist itself (dct reads none: zero).
    if method in TWIST_READERS - {"dct", "dct-keypoint"}:
        assert tracking.controller.HasSubsystemNamed("goal_velocity_estimator")


def test_the_shrunk_twist_scales_each_component_by_its_signal_to_noise():
    """``GoalEstimate.shrunk_twist``: v^2 / (v^2 + sigma^2) per component; a component at
    its own sigma is halved, one at 10 sigma kept within 1 %, an exact zero stays zero."""
    from dct_drake.goal_filter import GoalEstimate

    estimate = GoalEstimate(t=0.0, X=RigidTransform(), V=np.array([0.1, 0.0, -0.02, 0.0, 0.3, 0.01]),
                            sigma=np.zeros(6), V_sigma=np.array([0.01, 0.0, 0.02, 0.01, 0.03, 0.01]))
    V = estimate.shrunk_twist()
    np.testing.assert_allclose(V, [0.1 / 1.01, 0.0, -0.01, 0.0, 0.3 / 1.01, 0.005], rtol=1e-12)


def _filtered_twists(speed_m_per_s, *, seed=0, noise_m=1e-3, frames=300):
    """The x-components of the filter's twist and shrunk twist over the last 240 of
    ``frames`` 30 Hz frames of a goal moving along x at ``speed_m_per_s`` with white noise."""
    from dct_drake.goal_filter import PoseKalmanFilter

    rng = np.random.default_rng(seed)
    kalman = PoseKalmanFilter()
    raw, shrunk = [], []
    for k in range(frames):
        t = k / 30
        kalman.update(t, RigidTransform([speed_m_per_s * t, 0.0, 0.0] + rng.normal(0, noise_m, 3)))
        estimate = kalman.predict(t + 0.01)
        if k >= frames - 240:
            raw.append(estimate.V[3])
            shrunk.append(estimate.shrunk_twist()[3])
    return np.array(raw), np.array(shrunk)


def test_the_shrunk_twist_of_a_noisy_goal_at_rest_carries_less_noise_and_keeps_a_motion():
    """On a goal at rest measured with 1 mm of noise the filter's twist wanders by about
    7 mm/s rms; shrunk, by less than half that. A goal moving at 0.1 m/s (7 of the
    filter's sigmas) keeps at least 95 % of its speed on average."""
    raw, shrunk = _filtered_twists(0.0)
    rms_raw, rms_shrunk = np.sqrt(np.mean(raw**2)), np.sqrt(np.mean(shrunk**2))
    assert 4e-3 < rms_raw < 1.2e-2
    assert rms_shrunk < 0.5 * rms_raw
    _, shrunk = _filtered_twists(0.1)
    assert 0.095 < np.mean(shrunk) <= 0.1 + 2e-3


@pytest.mark.parametrize("shrink", [False, True])
def test_the_stage_gives_the_shrunk_twist_only_when_the_scenario_asks(shrink):
    """``goal_filter.twist_shrinkage: true`` (the default) puts the shrunk twist on
    ``V_WGoal``, which a twist reader gets; false, the estimate's own twist."""
    scenario = _scenario("filtered")
    scenario = dc.replace(scenario, goal_filter=dc.replace(scenario.goal_filter,
                                                           twist_shrinkage=shrink))
    tracking = build_tracking_diagram(scenario, "pbvs-ff", seed=1)
    simulator = Simulator(tracking.diagram)
    simulator.AdvanceTo(1.5)
    root = simulator.get_context()
    system = tracking.diagram.GetSubsystemByName("goal_filter")
    estimate = system.filter(system.GetMyContextFromRoot(root)).predict(root.get_time())
    V = tracking.diagram.GetOutputPort("goal.V_WGoal").Eval(root)
    np.testing.assert_array_equal(
        tracking.controller.GetInputPort("V_WGoal").Eval(
            tracking.controller.GetMyContextFromRoot(root)), V)
    expected = estimate.shrunk_twist() if shrink else estimate.V
    np.testing.assert_allclose(V, expected, rtol=1e-12, atol=1e-15)
    # The target moves sideways at a speed the filter resolves: shrunk, it is kept.
    assert np.linalg.norm(V[3:]) > 0.5 * np.linalg.norm(estimate.V[3:]) > 0.01
    assert np.any(np.abs(estimate.shrunk_twist() - estimate.V) > 1e-6)
