import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.camera import (
    CameraIntrinsics,
    CameraNoise,
    Frame,
    FrameScheduler,
    SimulatedCamera,
    back_project,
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
