"""Perception in the closed loop: the goal from the wrist camera, and every measurement fault
kept away from the robot's commands."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.models import scenarios_dir
from dct_drake.scenario import ScenarioError, load_scenario
from dct_drake.systems.goal import box_symmetries, keypoint_permutation, resolved_target_pose
from dct_drake.target_motion import box_corners
from dct_drake.trial import simulate_trial

MIXED = scenarios_dir() / "mixed_disturbance.yaml"
CAP = 1.0472


def _mixed(overrides=None):
    return load_scenario(MIXED, overrides=overrides)


@pytest.mark.parametrize("method", [
    # dct's trial is test_closed_loop's too: simulated once for both (tests/conftest.py).
    pytest.param("dct", marks=pytest.mark.xdist_group("shared_trials")),
    "dct-keypoint"])
def test_mixed_disturbance_succeeds_through_the_noisy_camera(method, shared_trial):
    result = (shared_trial(MIXED.name, method) if method == "dct"
              else simulate_trial(_mixed(), method))
    m = result.metrics
    assert m.success
    assert m.position_error_mm < 4.0
    assert m.band_exits_controller == 0 and m.band_exits_after_disturbance == 0
    assert not m.target_lost
    assert m.max_joint_speed_rad_s <= CAP + 1e-6
    counts = result.perception_counts
    # 30 Hz for 12 s, every frame seen and accepted.
    assert counts["ACCEPTED"] >= 355
    # The goal the controller saw is the measured one, not the truth: they differ by the
    # PnP noise and the 30 ms latency, and agree within a few mm once the target rests.
    t = result.series["t"]
    seen = result.series["X_WGoal_perceived"][:, :3]
    truth = result.series["X_WGoal"][:, :3]
    gap = np.linalg.norm(seen - truth, axis=1)
    rest = t > 6.0
    assert 1e-5 < np.median(gap[rest]) < 3e-3
    assert gap[~rest].max() > 0.01  # the 3 cm step at 3 s is seen late


def test_same_seed_replays_the_same_noise_different_seed_does_not():
    a = simulate_trial(_mixed("duration_s: 1.0"), "dct", seed=7)
    b = simulate_trial(_mixed("duration_s: 1.0"), "dct-keypoint", seed=7)
    c = simulate_trial(_mixed("duration_s: 1.0"), "dct", seed=8)
    # What the camera reported at the start is bit-identical across methods for one seed
    # (before the two arms move apart), and the true target motion always is.
    early = a.series["t"] <= 0.05
    np.testing.assert_array_equal(
        a.series["X_WGoal_perceived"][early], b.series["X_WGoal_perceived"][early]
    )
    np.testing.assert_array_equal(a.series["X_WGoal"], b.series["X_WGoal"])
    assert np.any(a.series["X_WGoal_perceived"][early] != c.series["X_WGoal_perceived"][early])


FAULT_WINDOW = (1.0, 1.4)
"""Shorter than the 0.5 s lost timeout: the held estimate bridges it."""

FAULT_TRIAL = "duration_s: 7.0\n"
"""The fault trials end 2 s after the scenario's last disturbance (5 s), not at its 12 s: the
grasp reached and held, the last second's position error taken at rest, as the 12 s trial
has them (dct settles about 3.3 s in, tests/test_closed_loop.py)."""


@pytest.mark.parametrize(
    "kind, reason",
    [
        ("nan", "NON_FINITE"),
        ("too_few", "TOO_FEW_KEYPOINTS"),
        ("collinear", "DEGENERATE_KEYPOINTS"),
        ("jump", "POSE_JUMP"),
        ("stale", "STALE_NOT_NEWER"),
    ],
)
def test_bad_measurements_are_rejected_and_the_arm_recovers(kind, reason):
    t0, t1 = FAULT_WINDOW
    scenario = _mixed(
        FAULT_TRIAL + f"perception: {{faults: [{{kind: {kind}, t_start: {t0}, t_end: {t1}}}]}}"
    )
    result = simulate_trial(scenario, "dct")
    counts = result.perception_counts
    # Every frame of the 0.4 s window (12 of them) is rejected for the right reason.
    assert counts[reason] >= 11
    v = result.series["commanded_velocity"]
    assert np.all(np.isfinite(v))
    assert np.abs(v).max() <= CAP + 1e-6
    # The held goal stays the last valid one: no jump of the perceived goal in the window.
    t = result.series["t"]
    seen = result.series["X_WGoal_perceived"][:, :3]
    window = (t >= t0) & (t < t1)
    assert np.linalg.norm(np.diff(seen[window], axis=0), axis=1).max() < 1e-12
    # After the fault, tracking resumes and the grasp is reached as without it.
    m = result.metrics
    assert m.success, m
    assert m.position_error_mm < 4.0
    assert not m.target_lost


def test_target_unseen_beyond_the_timeout_brings_the_arm_to_rest_then_resumes():
    t0, t1 = 1.0, 2.5
    scenario = _mixed(
        FAULT_TRIAL + f"perception: {{faults: [{{kind: blackout, t_start: {t0}, t_end: {t1}}}]}}")
    result = simulate_trial(scenario, "dct")
    t = result.series["t"]
    v = np.abs(result.series["commanded_velocity"]).max(axis=1)
    lost = result.series["perception_status"][:, 0] > 0.5
    # Lost 0.5 s after the last frame, until frames come back.
    assert result.metrics.target_lost
    assert lost[(t > t0 + 0.6) & (t < t1)].all()
    assert not lost[t > t1 + 0.2].any()
    # The velocity ramps to zero within 0.2 s of the timeout and stays there while lost.
    resting = (t > t0 + 0.5 + 0.2 + 0.07) & (t < t1)
    assert v[resting].max() == 0.0
    assert v[(t > t0) & (t < t0 + 0.4)].max() > 0.1  # it was moving before
    assert np.all(np.isfinite(result.series["commanded_velocity"]))
    # It resumes and reaches the goal anyway (a trial with a lost target is no success).
    assert not result.metrics.success
    assert result.metrics.settled
    assert result.metrics.position_error_mm < 4.0


def test_perception_fields_are_validated(tmp_path):
    with pytest.raises(ScenarioError, match=r"perception\.noise\.dropout_rate"):
        _mixed("perception: {noise: {dropout_rate: 1.5}}")
    with pytest.raises(ScenarioError, match=r"perception\.mode"):
        _mixed("perception: {mode: telepathy}")
    with pytest.raises(ScenarioError, match=r"perception\.faults\[0\]\.kind"):
        _mixed("perception: {faults: [{kind: gremlin, t_start: 0, t_end: 1}]}")
    with pytest.raises(ScenarioError, match=r"perception\.intrinsics\.fx"):
        _mixed("perception: {intrinsics: {fx: -1.0}}")
    with pytest.raises(ScenarioError, match=r"perception\.profile"):
        _mixed("perception: {profile: psychic}")
    with pytest.raises(ScenarioError, match=r"perception\.learned_keypoints\.correlation"):
        _mixed("perception: {profile: learned_keypoints, learned_keypoints: {correlation: 1.0}}")
    with pytest.raises(ScenarioError, match=r"perception\.learned_keypoints\.miss_rate"):
        _mixed("perception: {learned_keypoints: {miss_rate: 2}}")


# --- The cube's symmetry, one rule for the true and the perceived goal. ---------------------

X_TG_DOWN = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.10])


def _gripper_at_yaw(yaw_deg):
    """A top-down gripper orientation turned by ``yaw_deg`` about world z."""
    return RotationMatrix.MakeZRotation(np.deg2rad(yaw_deg)) @ X_TG_DOWN.rotation()


def _yaw_deg(R):
    x = R.col(0)
    return np.rad2deg(np.arctan2(x[1], x[0]))


@pytest.mark.parametrize("box_yaw, gripper_yaw, expected_goal_yaw", [
    (80.0, 0.0, -10.0),    # a quarter turn back
    (0.0, 89.0, 90.0),     # the gripper 89 deg off the written goal: take the turned one
    (30.0, 10.0, 30.0),    # within 45 deg already: unchanged
    (170.0, -5.0, -10.0),  # two quarter turns
])
def test_goal_yaw_is_the_symmetric_equivalent_nearest_the_gripper(box_yaw, gripper_yaw,
                                                                   expected_goal_yaw):
    X_WT = RigidTransform(RotationMatrix.MakeZRotation(np.deg2rad(box_yaw)), [0.6, 0.0, 0.03])
    symmetries = box_symmetries([0.06, 0.06, 0.06])
    X_WT_resolved = resolved_target_pose(X_WT, X_TG_DOWN, _gripper_at_yaw(gripper_yaw),
                                         symmetries)
    goal_yaw = _yaw_deg(X_WT_resolved.multiply(X_TG_DOWN).rotation())
    assert abs((goal_yaw - expected_goal_yaw + 180) % 360 - 180) < 1e-9
    assert abs((goal_yaw - gripper_yaw + 180) % 360 - 180) <= 45.0
    # Same position, same box: only the labelling of its axes changed.
    np.testing.assert_allclose(X_WT_resolved.translation(), X_WT.translation())


def test_rectangular_box_has_two_symmetries_and_keypoints_relabel_consistently():
    assert len(box_symmetries([0.06, 0.06, 0.06])) == 4
    assert len(box_symmetries([0.08, 0.06, 0.06])) == 2
    p_TK = box_corners([0.08, 0.06, 0.06])
    S = box_symmetries([0.08, 0.06, 0.06])[1]
    perm = keypoint_permutation(p_TK, S)
    np.testing.assert_allclose(p_TK[perm], (S.matrix() @ p_TK.T).T, atol=1e-15)
    with pytest.raises(ValueError, match="keypoint_permutation"):
        keypoint_permutation(p_TK, RotationMatrix.MakeZRotation(np.pi / 2))


def _estimator_outputs(frame, *, X_WE, advance_to=0.05):
    """The outputs of a TargetEstimator (cube, top-down grasp) fed one delivered ``frame``."""
    from pydrake.systems.analysis import Simulator

    from dct_drake.measurement import MeasurementGateParams
    from dct_drake.systems.perception import TargetEstimator

    p_TK = box_corners([0.06, 0.06, 0.06])
    estimator = TargetEstimator(
        gate_params=MeasurementGateParams(require_pose=True, max_age_s=1.0),
        X_TG=X_TG_DOWN, p_TK=p_TK, period_s=0.01,
        symmetries=box_symmetries([0.06, 0.06, 0.06]))
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    estimator.GetInputPort("frame").FixValue(context, frame)
    estimator.GetInputPort("X_WE").FixValue(context, X_WE)
    simulator.AdvanceTo(advance_to)
    return {name: estimator.GetOutputPort(name).Eval(context)
            for name in ("X_WT", "keypoints_W", "velocity_scale")}


def test_before_the_first_accepted_frame_the_goal_holds_at_the_gripper_and_nothing_moves():
    X_WE = RigidTransform(_gripper_at_yaw(20.0), [0.45, 0.02, 0.40])
    out = _estimator_outputs(None, X_WE=X_WE)
    np.testing.assert_allclose(out["X_WT"].multiply(X_TG_DOWN).GetAsMatrix4(),
                               X_WE.GetAsMatrix4(), atol=1e-12)
    assert np.all(np.isnan(out["keypoints_W"]))
    assert out["velocity_scale"][0] == 0.0


def test_keypoint_methods_get_the_inlier_keypoints_relabelled_like_the_resolved_pose():
    from dct_drake.camera import CameraNoise, SimulatedCamera

    p_TK = box_corners([0.06, 0.06, 0.06])
    # The box turned 80 deg, seen from above; the gripper at yaw 0.
    X_WT = RigidTransform(RotationMatrix.MakeZRotation(np.deg2rad(80.0)), [0.6, 0.0, 0.03])
    X_WE = RigidTransform(_gripper_at_yaw(0.0), [0.6, 0.0, 0.33])
    X_WC = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.6, 0.02, 0.33])
    camera = SimulatedCamera(noise=CameraNoise(outlier_rate=0.3, outlier_px=40.0,
                                               pixel_sigma_px=0.2), seed=4)
    p_WK = X_WT.multiply(p_TK.T).T
    frame = next(f for f in (camera.capture(k / 30, X_WC, p_WK, p_TK=p_TK, queue=False)
                             for k in range(100))
                 if f.X_CT is not None and 1 <= np.count_nonzero(~f.pnp_inliers) <= 3)
    out = _estimator_outputs(frame, X_WE=X_WE)
    assert out["velocity_scale"][0] == 1.0
    # The pose is the quarter turn back (goal yaw -10 deg), its keypoints in that labelling:
    # keypoint j of the output sits where the resolved pose puts model keypoint j.
    X_WT_out = out["X_WT"]
    assert abs(_yaw_deg(X_WT_out.multiply(X_TG_DOWN).rotation()) + 10.0) < 1.0
    p_WK_out = out["keypoints_W"].reshape(-1, 3)
    expected = X_WT_out.multiply(p_TK.T).T
    inlier = np.all(np.isfinite(p_WK_out), axis=1)
    np.testing.assert_allclose(p_WK_out[inlier], expected[inlier], atol=0.004)
    # The outliers RANSAC rejected are NaN, the rest are given.
    perm = keypoint_permutation(p_TK, RotationMatrix.MakeZRotation(-np.pi / 2))
    np.testing.assert_array_equal(inlier, frame.pnp_inliers[perm])
    assert 5 <= inlier.sum() <= 7


def test_no_method_moves_before_the_first_accepted_frame():
    # No frame for the first 0.3 s: the arm holds; then it tracks as usual.
    scenario = _mixed("{duration_s: 1.2, perception: {faults: [{kind: blackout, t_start: 0.0, "
                      "t_end: 0.3}]}}")
    for method in ("dct", "pbvs-ff", "ibvs"):
        result = simulate_trial(scenario, method)
        t = result.series["t"]
        v = np.abs(result.series["commanded_velocity"]).max(axis=1)
        before = t < 0.3
        assert v[before].max() == 0.0, method
        # The perceived goal held at the gripper's own pose meanwhile.
        np.testing.assert_allclose(result.series["X_WGoal_perceived"][before],
                                   result.series["X_WE"][before], atol=1e-6)
        assert v[t > 0.5].max() > 0.2, method


def test_learned_keypoint_profile_in_the_loop_is_gated_and_tracked():
    scenario = _mixed("{duration_s: 8.0, perception: {profile: learned_keypoints}}")
    result = simulate_trial(scenario, "dct")
    counts = result.perception_counts
    frames = sum(counts.values())
    # About 2 % of frames carry no detection (low confidence); nearly all the rest pass.
    assert 0.005 < counts["DROPPED"] / frames < 0.05
    assert counts["ACCEPTED"] / frames > 0.9
    assert np.all(np.isfinite(result.series["commanded_velocity"]))
    t = result.series["t"]
    gap = np.linalg.norm(result.series["X_WGoal_perceived"][:, :3]
                         - result.series["X_WGoal"][:, :3], axis=1)
    # The learned detector's goal error at rest is several mm, well above the marker's 1 mm.
    assert 1e-3 < np.median(gap[t > 6.0]) < 2e-2
    assert result.metrics.settled or result.metrics.position_error_mm < 20.0


@pytest.mark.parametrize("scenario_file", ["mixed_disturbance", "rendered_mixed_disturbance"])
def test_extrinsic_bias_shifts_the_goal_the_loop_perceives_by_the_believed_camera(
        scenario_file):
    """The simulated and the rendered camera: with a 3 mm / 1 deg hand-eye error the goal
    perceived from the first frame (captured at t = 0, before the arm moves) is the unbiased
    one seen from the believed camera, X_WC X_CCb X_WC^-1, the image itself unchanged."""
    import math

    from pydrake.systems.framework import DiagramBuilder

    from dct_drake import models
    from dct_drake.camera import extrinsic_bias
    from dct_drake.systems.sensing import vector_to_poses
    from dct_drake.work_cell import add_work_cell

    path = scenarios_dir() / f"{scenario_file}.yaml"
    base = "duration_s: 0.1\nrobot: {plant: kinematic}\n"
    bias = (f"perception: {{noise: {{extrinsic_bias_position_m: 0.003, "
            f"extrinsic_bias_angle_rad: {math.radians(1.0)!r}}}}}")
    plain = simulate_trial(load_scenario(path, overrides=base), "dct", seed=4)
    scenario = load_scenario(path, overrides=base + bias)
    biased = simulate_trial(scenario, "dct", seed=4)
    # Frame 0 is delivered at 0.03 s; frame 1 not before 0.063 s.
    t = plain.series["t"]
    k = int(np.flatnonzero(np.isclose(t, 0.05))[0])
    assert plain.series["perception_status"][k, 2] == 1 == biased.series["perception_status"][k, 2]
    plant = add_work_cell(DiagramBuilder(), scenario).plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scenario.robot.initial_q)
    X_WC = plant.GetFrameByName(models.CAMERA_COLOR_FRAME).CalcPoseInWorld(context)
    X_CCb = extrinsic_bias(scenario.perception.noise, 4)
    p, R = (arrays[k] for arrays in vector_to_poses(plain.series["X_WGoal_perceived"]))
    p_b, R_b = (arrays[k] for arrays in vector_to_poses(biased.series["X_WGoal_perceived"]))
    X_expected = X_WC @ X_CCb @ X_WC.inverse() @ RigidTransform(RotationMatrix(R), p)
    np.testing.assert_allclose(p_b, X_expected.translation(), atol=1e-9)
    np.testing.assert_allclose(R_b, X_expected.rotation().matrix(), atol=1e-9)
    assert np.linalg.norm(p_b - p) > 1e-3  # Millimetres, not round-off.
    # The true target is the same in both trials.
    np.testing.assert_array_equal(plain.series["X_WGoal"], biased.series["X_WGoal"])
