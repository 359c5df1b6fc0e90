import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.camera import (
    CameraIntrinsics,
    CameraNoise,
    Frame,
    FrameScheduler,
    LearnedKeypointNoise,
    SimulatedCamera,
    back_project,
    extrinsic_bias,
    project,
)

NO_NOISE = CameraNoise(pixel_sigma_px=0.0, depth_subpixel_px=0.0)

# A non-planar target: a 6 cm square, its centre raised 2 cm, two points off the plane.
P_TK = np.array([[-0.03, -0.03, 0.0], [0.03, -0.03, 0.0], [0.03, 0.03, 0.0],
                 [-0.03, 0.03, 0.0], [0.0, 0.0, 0.02], [0.015, -0.01, 0.01]])


def look_at(p_WC, p_WTarget, roll=0.0):
    """X_WC of a Drake camera (+z forward, +y down) at p_WC looking at p_WTarget."""
    z = np.asarray(p_WTarget, float) - p_WC
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R_WC = RotationMatrix(np.column_stack([x, y, z])) @ RotationMatrix.MakeZRotation(roll)
    return RigidTransform(R_WC, p_WC)


def test_intrinsics_defaults_and_validation():
    K = CameraIntrinsics().K
    np.testing.assert_array_equal(K, [[653.68, 0, 311.75], [0, 651.86, 232.40], [0, 0, 1]])
    with pytest.raises(ValueError, match=r"CameraIntrinsics\.fx"):
        CameraIntrinsics(fx=-1.0)
    with pytest.raises(ValueError, match=r"CameraIntrinsics\.width"):
        CameraIntrinsics(width=0)
    with pytest.raises(ValueError, match=r"CameraNoise\.dropout_rate"):
        CameraNoise(dropout_rate=1.5)


def test_projection_convention_and_visibility():
    intr = CameraIntrinsics()
    p_CP = np.array([[0.1, 0.05, 0.5],    # right of and below the centre
                     [0.0, 0.0, -0.5],    # behind the camera
                     [0.0, 0.0, 0.05],    # closer than the minimum depth
                     [1.0, 0.0, 0.5]])    # outside the image on the right
    uv, visible = project(intr, p_CP, min_depth_m=0.07)
    np.testing.assert_allclose(uv[0], [intr.cx + intr.fx * 0.2, intr.cy + intr.fy * 0.1],
                               atol=1e-9)
    np.testing.assert_array_equal(visible, [True, False, False, False])
    np.testing.assert_allclose(back_project(intr, uv[:1], [0.5]), p_CP[:1], atol=1e-12)


@pytest.mark.parametrize("p_TK", [P_TK, P_TK[:4]], ids=["non_planar", "planar_square"])
def test_noise_free_pnp_round_trip_matches_drake_poses(p_TK):
    camera = SimulatedCamera(CameraIntrinsics(), NO_NOISE, seed=0)
    rng = np.random.default_rng(7)
    for k in range(5):
        X_WT = RigidTransform(RollPitchYaw(rng.uniform(-0.5, 0.5, 3)),
                              rng.uniform([0.4, -0.2, 0.0], [0.6, 0.2, 0.2]))
        p_WC = X_WT.translation() + rng.uniform([-0.1, -0.1, 0.3], [0.1, 0.1, 0.5])
        X_WC = look_at(p_WC, X_WT.translation(), roll=rng.uniform(-1, 1))
        p_WK = X_WT.multiply(p_TK.T).T
        frame = camera.capture(k / 30, X_WC, p_WK, p_TK=p_TK)
        assert frame.valid and frame.keypoint_valid.all()
        X_CT_expected = X_WC.inverse() @ X_WT
        np.testing.assert_allclose(frame.X_CT.GetAsMatrix4(),
                                   X_CT_expected.GetAsMatrix4(), atol=1e-6)
        np.testing.assert_allclose(frame.p_CK, X_WC.inverse().multiply(p_WK.T).T, atol=1e-9)
        assert frame.reprojection_rms_px < 1e-6


def statistics_camera(noise, seed=3):
    return SimulatedCamera(CameraIntrinsics(), noise, seed=seed)


def test_pixel_noise_sigma():
    camera = statistics_camera(CameraNoise(pixel_sigma_px=0.5, depth_subpixel_px=0.0))
    X_WC = RigidTransform()
    p_WK = np.column_stack([np.linspace(-0.1, 0.1, 8), np.linspace(-0.05, 0.05, 8),
                            np.full(8, 0.6)])
    uv_true, _ = camera.project(p_WK)
    errors = np.array([camera.capture(k / 30, X_WC, p_WK, queue=False).uv - uv_true
                       for k in range(1500)])
    sigma = errors.reshape(-1, 2).std(axis=0)
    np.testing.assert_allclose(sigma, [0.5, 0.5], rtol=0.03)
    np.testing.assert_allclose(errors.reshape(-1, 2).mean(axis=0), [0, 0], atol=0.01)


def test_depth_noise_grows_with_range_squared():
    noise = CameraNoise(pixel_sigma_px=0.0)
    camera = statistics_camera(noise)
    Z = np.array([0.3, 0.6, 1.2])
    p_WK = np.column_stack([np.zeros(3), np.zeros(3), Z])
    frames = [camera.capture(k / 30, RigidTransform(), p_WK, queue=False) for k in range(4000)]
    depth_error = np.array([f.depth for f in frames]) - Z
    sigma = depth_error.std(axis=0)
    expected = 0.08 * Z**2 / (653.68 * 0.050)
    np.testing.assert_allclose(expected[1], 0.08 * 0.36 / 32.684)  # 0.88 mm at 0.6 m
    np.testing.assert_allclose(sigma, expected, rtol=0.05)
    np.testing.assert_allclose(sigma[2] / sigma[0], 16.0, rtol=0.08)
    # The 3-D keypoint is the back-projection of the measured pixel and depth.
    np.testing.assert_allclose(frames[0].p_CK[:, 2], frames[0].depth)


def test_frame_rate_and_latency_delivery():
    camera = SimulatedCamera(seed=0, frame_rate_hz=30.0, latency_s=0.030)
    p_WK = P_TK + [0, 0, 0.5]
    for k in range(10):
        camera.capture(k / 30, RigidTransform(), p_WK)
    assert camera.latest_delivered(0.0) is None
    assert camera.latest_delivered(0.0299) is None
    assert camera.latest_delivered(0.030).index == 0
    assert camera.latest_delivered(1 / 30 + 0.0299).index == 0
    assert camera.latest_delivered(1 / 30 + 0.030).index == 1
    frame = camera.latest_delivered(0.25)
    # Frame 7 (0.2333 s) arrives at 0.2633 s > 0.25 s: frame 6 (0.2 s + 30 ms) is newest.
    assert frame.index == 6 and frame.t_capture == pytest.approx(0.2)
    assert frame.t_delivery == pytest.approx(0.23)
    assert camera.latest_delivered(10.0).index == 9
    with pytest.raises(ValueError, match="not after"):
        camera.capture(0.1, RigidTransform(), p_WK)
    scheduler = FrameScheduler(frame_rate_hz=10.0, latency_s=0.0)
    assert scheduler.frame_index(0.31) == 3 and scheduler.capture_time(3) == pytest.approx(0.3)


def test_dropout_rate_and_dropped_frames_hold_nothing():
    camera = statistics_camera(CameraNoise(dropout_rate=0.2))
    p_WK = P_TK + [0, 0, 0.5]
    frames = [camera.capture(k / 30, RigidTransform(), p_WK, p_TK=P_TK, queue=False)
              for k in range(3000)]
    valid = np.array([f.valid for f in frames])
    # Binomial standard deviation sqrt(0.2 * 0.8 / 3000) = 0.0073.
    assert abs((~valid).mean() - 0.2) < 0.025
    dropped = frames[int(np.flatnonzero(~valid)[0])]
    assert np.isnan(dropped.uv).all() and np.isnan(dropped.p_CK).all()
    assert not dropped.keypoint_valid.any() and dropped.X_CT is None


def test_out_of_view_keypoints_are_nan_and_pnp_needs_four():
    camera = SimulatedCamera(CameraIntrinsics(), NO_NOISE, seed=0)
    p_CK = P_TK + [0, 0, 0.5]
    p_CK[[0, 1, 2]] = [[0, 0, -0.4], [5.0, 0, 0.5], [0, 0, 0.01]]
    frame = camera.capture(0.0, RigidTransform(), p_CK, p_TK=P_TK)
    np.testing.assert_array_equal(frame.keypoint_valid, [False] * 3 + [True] * 3)
    assert np.isnan(frame.p_CK[:3]).all() and np.isfinite(frame.p_CK[3:]).all()
    assert frame.num_valid == 3 and frame.X_CT is None


def test_ransac_pose_rejects_outliers():
    noise = CameraNoise(outlier_rate=0.25, outlier_px=40.0)
    camera = SimulatedCamera(CameraIntrinsics(), noise, seed=11)
    rng = np.random.default_rng(0)
    p_TK = rng.uniform([-0.05, -0.05, 0], [0.05, 0.05, 0.03], (12, 3))
    X_WT = RigidTransform(RollPitchYaw(0.2, -0.1, 0.4), [0.5, 0.0, 0.1])
    X_WC = look_at(np.array([0.45, 0.05, 0.5]), X_WT.translation())
    p_WK = X_WT.multiply(p_TK.T).T
    uv_true, _ = camera.project(X_WC.inverse().multiply(p_WK.T).T)
    num_outliers = 0
    for k in range(20):
        frame = camera.capture(k / 30, X_WC, p_WK, p_TK=p_TK)
        is_outlier = np.linalg.norm(frame.uv - uv_true, axis=1) > 10.0
        num_outliers += is_outlier.sum()
        np.testing.assert_array_equal(frame.pnp_inliers, ~is_outlier)
        X_CT_true = X_WC.inverse() @ X_WT
        assert np.linalg.norm(frame.X_CT.translation() - X_CT_true.translation()) < 0.005
    assert 20 < num_outliers < 100  # about 0.25 * 240 = 60


def frames_equal(a: Frame, b: Frame):
    return (a.valid == b.valid
            and all(np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True)
                    for f in ("uv", "depth", "p_CK", "keypoint_valid", "pnp_inliers"))
            and np.array_equal(a.X_CT.GetAsMatrix4(), b.X_CT.GetAsMatrix4()))


def test_same_seed_replays_bit_identically_different_seed_differs():
    noise = CameraNoise(outlier_rate=0.2, dropout_rate=0.1)
    rng = np.random.default_rng(1)
    p_TK = rng.uniform([-0.05, -0.05, 0], [0.05, 0.05, 0.03], (10, 3))
    X_WC = RigidTransform([0.0, 0.0, -0.5])
    a = SimulatedCamera(CameraIntrinsics(), noise, seed=42)
    b = SimulatedCamera(CameraIntrinsics(), noise, seed=42)
    c = SimulatedCamera(CameraIntrinsics(), noise, seed=43)
    frames_a = [a.capture(k / 30, X_WC, p_TK, p_TK=p_TK) for k in range(12)]
    k = max(i for i, f in enumerate(frames_a) if f.valid)
    assert k >= 6 and sum(not f.valid for f in frames_a) < 6
    # Camera b skips frames and unrelated generators run in between: frame k is the same.
    np.random.default_rng(5).random(1000)
    np.random.random(1000)
    frame_b = b.capture(k / 30, X_WC, p_TK, p_TK=p_TK)
    assert frames_equal(frames_a[k], frame_b)
    frame_c = c.capture(k / 30, X_WC, p_TK, p_TK=p_TK)
    assert not np.array_equal(frames_a[k].uv, frame_c.uv, equal_nan=True)
    # Consecutive frames of one camera differ too.
    valid = [f for f in frames_a if f.valid]
    assert not np.array_equal(valid[0].uv, valid[1].uv)


# --- The learned_keypoints profile. -----------------------------------------------------------

BOX_TK = np.array([[sx, sy, sz] for sx in (-0.03, 0.03) for sy in (-0.03, 0.03)
                   for sz in (-0.03, 0.03)])
"""The 6 cm box's corners, seen from 0.3 m as at the grasp approach."""
BOX_X_WT = RigidTransform(RollPitchYaw(0.0, 0.0, 0.3), [0.6, 0.0, 0.03])
BOX_X_WC = look_at(np.array([0.45, 0.0, 0.33]), BOX_X_WT.translation())


def learned_camera(seed=3, **overrides):
    values = dict(miss_rate=0.0, swap_rate=0.0, confidence_a=50.0, confidence_b=1.0,
                  min_confidence=0.0)
    values.update(overrides)
    return SimulatedCamera(CameraIntrinsics(), NO_NOISE, seed=seed,
                           learned=LearnedKeypointNoise(**values))


def capture_errors(camera, num_frames, *, p_TK=None):
    """(frames, uv - uv_true (num_frames, n, 2)) of a static camera on the static box."""
    p_WK = BOX_X_WT.multiply(BOX_TK.T).T
    uv_true, visible = camera.project(BOX_X_WC.inverse().multiply(p_WK.T).T)
    assert visible.all()
    frames = [camera.capture(k / 30, BOX_X_WC, p_WK, p_TK=p_TK, queue=False)
              for k in range(num_frames)]
    return frames, np.stack([f.uv - uv_true for f in frames])


def test_learned_keypoint_error_is_ar1_with_its_std_and_correlation():
    camera = learned_camera(sigma_px=3.0, correlation=0.8)
    _, error = capture_errors(camera, 3000)
    series = error.reshape(len(error), -1)  # 16 independent AR(1) series
    # 3000 frames of rho = 0.8 are worth 333 independent ones per series, 5300 over all 16:
    # the std is known to about 1 %, the lag correlations to about 0.01.
    np.testing.assert_allclose(series.std(axis=0).mean(), 3.0, rtol=0.04)
    centred = series - series.mean(axis=0)

    def lag(k):
        return np.mean(np.sum(centred[k:] * centred[:-k], axis=0)
                       / np.sum(centred * centred, axis=0))

    np.testing.assert_allclose(lag(1), 0.8, atol=0.03)
    np.testing.assert_allclose(lag(2), 0.64, atol=0.04)
    np.testing.assert_allclose(lag(10), 0.8 ** 10, atol=0.05)
    # Uncorrelated across keypoints and axes.
    cross = np.corrcoef(series.T)[np.triu_indices(series.shape[1], 1)]
    assert np.abs(cross).max() < 0.15
    # White (rho = 0): successive errors are independent.
    _, white = capture_errors(learned_camera(sigma_px=3.0, correlation=0.0), 1000)
    w = white.reshape(len(white), -1)
    assert abs(np.mean(np.sum(w[1:] * w[:-1], axis=0) / np.sum(w * w, axis=0))) < 0.05


def test_learned_keypoint_misses_swaps_and_low_confidence_occur_at_their_rates():
    n_frames = 4000
    camera = learned_camera(sigma_px=0.0, miss_rate=0.05, swap_rate=0.03,
                            confidence_a=8.0, confidence_b=2.0, min_confidence=0.5)
    frames, error = capture_errors(camera, n_frames)
    dropped = np.array([not f.valid for f in frames])
    # P(Beta(8, 2) < 0.5) = 9 / 2^8 - 8 / 2^9 = 0.0195.
    p_low = 9 / 256 - 8 / 512
    assert abs(dropped.mean() - p_low) < 3 * np.sqrt(p_low * (1 - p_low) / n_frames)
    confidence = np.array([f.confidence for f in frames])
    np.testing.assert_allclose(confidence.mean(), 0.8, atol=0.01)
    assert np.all(confidence[dropped] < 0.5) and np.all(confidence[~dropped] >= 0.5)
    seen = ~dropped
    missed = np.array([~f.keypoint_valid for f in frames])[seen]
    assert abs(missed.mean() - 0.05) < 3 * np.sqrt(0.05 * 0.95 / missed.size)
    # Without noise a keypoint is off its true pixel only when swapped; a swap moves two.
    off = np.linalg.norm(np.nan_to_num(error), axis=-1) > 1.0
    swapped_frames = off.any(axis=1)[seen]
    assert np.all(off.sum(axis=1)[seen][swapped_frames] == 2)
    # A swap needs both keypoints reported: rate 0.03 * 0.95^2.
    p_swap = 0.03 * 0.95 ** 2
    assert abs(swapped_frames.mean() - p_swap) < 3 * np.sqrt(p_swap / seen.sum())


def test_ransac_pnp_rejects_swapped_keypoints_and_keeps_the_pose():
    # The draws have a fixed layout, so both cameras see the same detector noise and differ
    # only in the swap (every frame for one of them).
    frames, error = capture_errors(learned_camera(sigma_px=3.0, swap_rate=1.0), 60, p_TK=BOX_TK)
    clean, _ = capture_errors(learned_camera(sigma_px=3.0, swap_rate=0.0), 60, p_TK=BOX_TK)
    X_CT_true = BOX_X_WC.inverse() @ BOX_X_WT

    def position_error(frame):
        return np.linalg.norm(frame.X_CT.translation() - X_CT_true.translation())

    for frame, e in zip(frames, error):
        swapped = np.linalg.norm(e, axis=-1) > 30.0
        assert swapped.sum() == 2
        # The swapped pair is never kept as inliers.
        assert not np.any(frame.pnp_inliers[swapped])
        assert frame.pnp_inliers.sum() >= 4
    # The pose is as good as without the swap: the 3 px keypoint noise on a 130 px box
    # (a 2 % depth error, about 7 mm at 0.34 m) dominates it.
    with_swaps = np.median([position_error(f) for f in frames])
    without = np.median([position_error(f) for f in clean])
    assert with_swaps < 1.5 * without + 0.002
    assert max(position_error(f) for f in frames) < 0.03


def test_learned_profile_replays_identically_from_the_previous_frame():
    p_WK = BOX_X_WT.multiply(BOX_TK.T).T
    a, b = learned_camera(seed=9), learned_camera(seed=9)
    frames_a = [a.capture(k / 30, BOX_X_WC, p_WK, queue=False) for k in range(20)]
    # b is driven the way CameraPerception drives it: the previous frame passed explicitly.
    previous = None
    for k in range(20):
        previous = b.capture(k / 30, BOX_X_WC, p_WK, queue=False, previous=previous)
        np.testing.assert_array_equal(previous.uv, frames_a[k].uv)
    # A fresh start (no previous frame) is a different, stationary draw.
    fresh = b.capture(19 / 30, BOX_X_WC, p_WK, queue=False, previous=None)
    assert not np.array_equal(fresh.uv, frames_a[19].uv)


def test_learned_noise_validation_names_the_field():
    with pytest.raises(ValueError, match=r"LearnedKeypointNoise\.correlation"):
        LearnedKeypointNoise(correlation=1.0)
    with pytest.raises(ValueError, match=r"LearnedKeypointNoise\.swap_rate"):
        LearnedKeypointNoise(swap_rate=-0.1)


# --- The hand-eye calibration error. ----------------------------------------------------------

BIAS = dict(extrinsic_bias_position_m=0.003, extrinsic_bias_angle_rad=math.radians(1.0))
"""3 mm and 1 degree."""


def test_extrinsic_bias_has_the_configured_magnitudes_and_a_direction_per_seed():
    noise = CameraNoise(**BIAS)
    X_CCb = extrinsic_bias(noise, 5)
    assert np.linalg.norm(X_CCb.translation()) == pytest.approx(0.003, rel=1e-14)
    assert X_CCb.rotation().ToAngleAxis().angle() == pytest.approx(math.radians(1.0), rel=1e-9)
    # The same seed draws the same error; another seed another direction and axis.
    again = extrinsic_bias(CameraNoise(**BIAS), 5)
    np.testing.assert_array_equal(again.GetAsMatrix34(), X_CCb.GetAsMatrix34())
    other = extrinsic_bias(noise, 6)
    assert np.linalg.norm(other.translation() - X_CCb.translation()) > 1e-4
    assert abs(other.rotation().ToAngleAxis().axis() @ X_CCb.rotation().ToAngleAxis().axis()) < 0.999
    # Over seeds the directions spread over the sphere (mean of 400 unit vectors near 0; its
    # sd per axis is 1 / sqrt(3 * 400) = 0.029).
    units = np.array([extrinsic_bias(noise, seed).translation() / 0.003 for seed in range(400)])
    assert np.abs(units.mean(axis=0)).max() < 0.12
    # Only one magnitude set: the other part is exact.
    position_only = extrinsic_bias(CameraNoise(extrinsic_bias_position_m=0.003), 5)
    np.testing.assert_array_equal(position_only.rotation().matrix(), np.eye(3))
    np.testing.assert_array_equal(position_only.translation(), X_CCb.translation())
    # The defaults (None) and zeros: no error at all.
    assert CameraNoise().extrinsic_bias_position_m is None
    assert CameraNoise().extrinsic_bias_angle_rad is None
    assert extrinsic_bias(CameraNoise(), 5) is None
    assert extrinsic_bias(CameraNoise(extrinsic_bias_position_m=0.0,
                                      extrinsic_bias_angle_rad=0.0), 5) is None
    assert SimulatedCamera(CameraIntrinsics(), CameraNoise(), seed=5).X_CCb is None


def test_extrinsic_bias_ranges_name_the_field():
    with pytest.raises(ValueError, match=r"CameraNoise\.extrinsic_bias_position_m"):
        CameraNoise(extrinsic_bias_position_m=0.06)
    with pytest.raises(ValueError, match=r"CameraNoise\.extrinsic_bias_angle_rad"):
        CameraNoise(extrinsic_bias_angle_rad=-0.01)


def _static_view():
    """A target at rest, a gripper pose E above it and a camera mount X_EC: (X_WT, X_WE,
    X_EC, X_TG, p_WK)."""
    X_WT = RigidTransform(RollPitchYaw(0.1, -0.05, 0.4), [0.55, 0.05, 0.03])
    X_EC = RigidTransform(RollPitchYaw(0.0, 0.0, math.pi / 2), [0.0, 0.06, -0.1])
    X_WC = look_at(np.array([0.5, 0.1, 0.33]), X_WT.translation(), roll=0.3)
    X_WE = X_WC @ X_EC.inverse()
    X_TG = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0.0, 0.0, 0.10])
    return X_WT, X_WE, X_EC, X_TG, X_WT.multiply(P_TK.T).T


def test_extrinsic_bias_moves_the_perceived_goal_by_the_bias_through_the_chain():
    from dct_drake.measurement import MeasurementGate, MeasurementGateParams
    from dct_drake.systems.perception import measured_in_world

    X_WT, X_WE, X_EC, X_TG, p_WK = _static_view()
    X_WC = X_WE @ X_EC
    camera = SimulatedCamera(CameraIntrinsics(), CameraNoise(pixel_sigma_px=0.0,
                                                             depth_subpixel_px=0.0, **BIAS),
                             seed=11)
    frame = camera.capture(0.0, X_WC, p_WK, p_TK=P_TK)
    # The image is the true camera's: the same pixels as without the error.
    exact = SimulatedCamera(CameraIntrinsics(), NO_NOISE, seed=11).capture(
        0.0, X_WC, p_WK, p_TK=P_TK)
    np.testing.assert_array_equal(frame.uv, exact.uv)
    # The estimator's composition (the gate, then X_WCb X_CT) of the accepted frame.
    gate = MeasurementGate(MeasurementGateParams(require_pose=True))
    assert gate.update_frame(0.05, frame).accepted
    X_WT_seen, p_WK_seen = measured_in_world(gate.last)
    X_WGoal_seen = X_WT_seen @ X_TG
    # Independently, with Drake's RigidTransform: X_WE X_EC_believed X_CT with X_EC_believed =
    # X_EC X_CCb, the bias rebuilt from its drawn direction, axis and the configured sizes.
    X_CCb = camera.X_CCb
    axis = X_CCb.rotation().ToAngleAxis().axis()
    direction = X_CCb.translation() / np.linalg.norm(X_CCb.translation())
    X_CCb_rebuilt = RigidTransform(AngleAxis(math.radians(1.0), axis), 0.003 * direction)
    X_CT = X_WC.inverse() @ X_WT
    X_WGoal_expected = X_WE @ (X_EC @ X_CCb_rebuilt) @ X_CT @ X_TG
    np.testing.assert_allclose(X_WGoal_seen.GetAsMatrix4(), X_WGoal_expected.GetAsMatrix4(),
                               atol=1e-8)
    np.testing.assert_allclose(p_WK_seen, (X_WE @ X_EC @ X_CCb_rebuilt).multiply(
        (X_WC.inverse().multiply(p_WK.T))).T, atol=1e-8)
    # What the bias does at this distance: the goal p_CG, seen from the believed frame, moves
    # by |R_b p_CG + p_b - p_CG| (m), at most 3 mm + 1 deg x |p_CG|.
    p_CG = (X_CT @ X_TG).translation()
    shift = np.linalg.norm(X_CCb_rebuilt.rotation().multiply(p_CG) + X_CCb_rebuilt.translation()
                           - p_CG)
    X_WGoal_true = X_WT @ X_TG
    error = np.linalg.norm(X_WGoal_seen.translation() - X_WGoal_true.translation())
    assert error == pytest.approx(shift, abs=1e-8)
    assert 0.0 < error <= 0.003 + math.radians(1.0) * np.linalg.norm(p_CG) + 1e-12
    assert error > 1e-3  # Millimetres at the 0.2-0.3 m of the grasp approach, not round-off.
    # The goal's orientation is off by the bias angle exactly.
    angle = (X_WGoal_true.rotation().inverse() @ X_WGoal_seen.rotation()).ToAngleAxis().angle()
    assert angle == pytest.approx(math.radians(1.0), abs=1e-7)


def test_zero_extrinsic_bias_leaves_the_frame_bit_identical():
    X_WT, X_WE, X_EC, X_TG, p_WK = _static_view()
    X_WC = X_WE @ X_EC
    frames = [SimulatedCamera(CameraIntrinsics(), noise, seed=2).capture(
        0.1, X_WC, p_WK, p_TK=P_TK)
        for noise in (CameraNoise(), CameraNoise(extrinsic_bias_position_m=0.0,
                                                 extrinsic_bias_angle_rad=0.0))]
    assert frames[1].X_WC is X_WC  # Not even composed with an identity.
    for name in ("uv", "depth", "p_CK"):
        np.testing.assert_array_equal(getattr(frames[0], name), getattr(frames[1], name))
    np.testing.assert_array_equal(frames[0].X_CT.GetAsMatrix34(), frames[1].X_CT.GetAsMatrix34())
    # A bias changes no draw of the frame's noise: the pixels and depths are the same.
    biased = SimulatedCamera(CameraIntrinsics(), CameraNoise(**BIAS), seed=2).capture(
        0.1, X_WC, p_WK, p_TK=P_TK)
    np.testing.assert_array_equal(biased.uv, frames[0].uv)
    np.testing.assert_array_equal(biased.depth, frames[0].depth)
