import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from dct_drake.keypoint_control import (
    DegenerateKeypointsError,
    camera_to_gripper_velocity,
    camera_twist_from_keypoints,
    keypoint_defect,
    keypoint_jacobian,
    keypoint_twist,
)

# Target keypoints seen by the camera, about 0.4 m ahead (camera frame, +z forward).
P_C = np.array([[-0.03, -0.03, 0.40], [0.03, -0.03, 0.41], [0.03, 0.03, 0.39],
                [-0.03, 0.03, 0.40], [0.0, 0.01, 0.42]])
W_C = np.array([0.3, -0.5, 0.2])  # rad/s
V_C = np.array([0.05, 0.02, -0.1])  # m/s


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def exp_twist(w, v, t):
    """X_AB of frame B after moving for t [s] with constant body twist (w, v) (exact)."""
    phi = np.asarray(w) * t
    theta = np.linalg.norm(phi)
    S = skew(phi)
    if theta < 1e-12:
        return RigidTransform(np.asarray(v) * t)
    V = (np.eye(3) + (1 - np.cos(theta)) / theta**2 * S
         + (theta - np.sin(theta)) / theta**3 * S @ S)
    R = RotationMatrix(AngleAxis(theta, phi / theta))
    return RigidTransform(R, V @ (np.asarray(v) * t))


def test_jacobian_is_the_papers_J_in_drake_column_order():
    x, y, z = 0.1, -0.2, 0.7
    J_paper = np.array([[1, 0, 0, 0, z, -y], [0, 1, 0, -z, 0, x], [0, 0, 1, y, -x, 0]])
    L = keypoint_jacobian([[x, y, z]])
    np.testing.assert_array_equal(L[:, :3], J_paper[:, 3:])  # w columns
    np.testing.assert_array_equal(L[:, 3:], J_paper[:, :3])  # v columns
    w = np.array([0.4, 0.5, -0.6])
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(L @ np.r_[w, v], v + np.cross(w, [x, y, z]))


def test_known_camera_twist_recovered_from_feature_velocity():
    dt = 0.01
    # A static point seen from a camera moving with (w_C, v_C) moves as -v_C - w_C x p.
    p_dot = -V_C - np.cross(W_C, P_C)
    V = camera_twist_from_keypoints(P_C, P_C + p_dot * dt, dt)
    assert isinstance(V, SpatialVelocity)
    np.testing.assert_allclose(V.rotational(), W_C, atol=1e-9)
    np.testing.assert_allclose(V.translational(), V_C, atol=1e-9)
    # The raw least-squares twist is the feature motion, the negative of the camera twist.
    np.testing.assert_allclose(keypoint_twist(P_C, P_C + p_dot * dt, dt), -np.r_[W_C, V_C],
                               atol=1e-9)


def test_forward_camera_motion_sign():
    # Camera advancing along +z at 0.1 m/s: the target comes 1 mm closer in 10 ms.
    V = camera_twist_from_keypoints(P_C, P_C - [0, 0, 0.001], 0.01)
    np.testing.assert_allclose(V.get_coeffs(), [0, 0, 0, 0, 0, 0.1], atol=1e-12)


def test_finite_camera_motion_recovers_twist_approximately():
    dt = 0.005
    X_C0C1 = exp_twist(W_C, V_C, dt)  # camera pose after dt, in its old frame
    p_C1 = X_C0C1.inverse().multiply(P_C.T).T
    V = camera_twist_from_keypoints(P_C, p_C1, dt)
    # First-order law on a finite motion: error O(dt |V|), here under 1 %.
    np.testing.assert_allclose(V.rotational(), W_C, rtol=0, atol=0.01 * np.linalg.norm(W_C))
    np.testing.assert_allclose(V.translational(), V_C, rtol=0,
                               atol=0.01 * np.linalg.norm(V_C))
    assert not np.allclose(V.get_coeffs(), np.r_[W_C, V_C], atol=1e-9)


NEARLY_COLLINEAR = np.array([[0, 0, 0.4], [0.01, 1e-5, 0.4], [0.02, 0.0, 0.4]])


@pytest.mark.parametrize("p, kwargs, match", [
    (P_C[:2], {}, "need >= 3"),
    (np.repeat(P_C[:1], 4, axis=0), {}, "coincident or collinear"),
    (np.array([[0, 0, 0.4], [0.01, 0.0, 0.4], [0.02, 0.0, 0.4], [0.05, 0.0, 0.4]]), {},
     "coincident or collinear"),
    (np.array([[0, 0, 0.4], [0.01, 1e-9, 0.4], [0.02, 0.0, 0.4]]), {},
     "coincident or collinear"),
    # Off the line by 10 um: spread 4.7 um passes, the condition number 2.5e5 does not.
    (NEARLY_COLLINEAR, {"max_condition": 1e5}, "condition number"),
])
def test_degenerate_keypoints_rejected(p, kwargs, match):
    assert match in keypoint_defect(p, **kwargs)
    with pytest.raises(DegenerateKeypointsError, match=match):
        camera_twist_from_keypoints(p, p, 0.01, **kwargs)
    assert keypoint_defect(NEARLY_COLLINEAR) is None


def test_bad_inputs_rejected():
    assert keypoint_defect(P_C) is None
    bad = P_C.copy()
    bad[2, 1] = np.nan
    with pytest.raises(DegenerateKeypointsError, match="non-finite"):
        keypoint_twist(P_C, bad, 0.01)
    with pytest.raises(ValueError, match="dt"):
        keypoint_twist(P_C, P_C, 0.0)
    with pytest.raises(ValueError, match="p_next: shape"):
        keypoint_twist(P_C, P_C[:4], 0.01)


def test_camera_to_gripper_velocity_matches_finite_differences():
    X_WC0 = RigidTransform(RollPitchYaw(2.5, 0.3, -0.7), [0.4, 0.1, 0.5])
    X_CG = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.0, -0.056, 0.12])
    V_WC_C = SpatialVelocity(w=W_C, v=V_C)

    def X_WG(t):
        return X_WC0 @ exp_twist(W_C, V_C, t) @ X_CG

    V_WG = camera_to_gripper_velocity(V_WC_C, X_WC0, X_WG(0.0))
    h = 1e-5
    v_fd = (X_WG(h).translation() - X_WG(-h).translation()) / (2 * h)
    aa = (X_WG(h).rotation() @ X_WG(-h).rotation().inverse()).ToAngleAxis()
    w_fd = aa.axis() * aa.angle() / (2 * h)
    np.testing.assert_allclose(V_WG.translational(), v_fd, atol=1e-8)
    np.testing.assert_allclose(V_WG.rotational(), w_fd, atol=1e-8)
    # The lever arm matters: G's origin does not move like C's.
    assert np.linalg.norm(V_WG.translational() - X_WC0.rotation() @ V_C) > 0.02
