import numpy as np
import pytest

from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake import poses

TOL = 1e-12
# Angles where the log map's formulas change or lose precision.
SPECIAL_ANGLES = [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1.0001e-4, 1e-3, 0.5 * np.pi,
                  np.pi - 1e-3, np.pi - 1e-6, np.pi - 1e-9, np.pi]


def _random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    return [RotationMatrix(Quaternion(qi / np.linalg.norm(qi))) for qi in q]


def _special_rotations(rng, per_angle=10):
    rotations = []
    for angle in SPECIAL_ANGLES:
        for _ in range(per_angle):
            axis = rng.normal(size=3)
            rotations.append(RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis))))
    return rotations


def _drake_rotation_vector(R):
    angle_axis = R.ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


@pytest.fixture
def rotations():
    rng = np.random.default_rng(7)
    return _random_rotations(rng, 300) + _special_rotations(rng)


def test_rotation_vector_matches_drake_angle_axis(rotations):
    R = np.array([Ri.matrix() for Ri in rotations])
    r = poses.rotation_vector(R)
    r_drake = np.array([_drake_rotation_vector(Ri) for Ri in rotations])
    angle = np.linalg.norm(r_drake, axis=1)
    error = np.linalg.norm(r - r_drake, axis=1)
    # At exactly pi, r and -r are the same rotation and either sign is correct.
    at_pi = angle > np.pi - 1e-14
    error[at_pi] = np.minimum(error[at_pi], np.linalg.norm(r + r_drake, axis=1)[at_pi])
    assert error.max() < TOL
    # The single-matrix overload agrees with the batch.
    for i in [0, len(rotations) - 1]:
        np.testing.assert_allclose(poses.rotation_vector(rotations[i]), r[i], atol=TOL)
    assert np.all(np.linalg.norm(r, axis=1) <= np.pi + 1e-15)


def test_rotation_from_vector_matches_drake(rotations):
    r = np.array([_drake_rotation_vector(Ri) for Ri in rotations])
    R = poses.rotation_from_vector(r)
    R_drake = np.array([Ri.matrix() for Ri in rotations])
    assert np.abs(R - R_drake).max() < TOL
    # Also beyond pi, where the vector is not the log map's but still a valid rotation.
    rng = np.random.default_rng(3)
    big = rng.normal(size=(50, 3))
    big *= (rng.uniform(np.pi, 3 * np.pi, size=50) / np.linalg.norm(big, axis=1))[:, None]
    for ri, Ri in zip(big, poses.rotation_from_vector(big)):
        angle = np.linalg.norm(ri)
        expected = RotationMatrix(AngleAxis(angle, ri / angle)).matrix()
        assert np.abs(Ri - expected).max() < TOL
    np.testing.assert_array_equal(poses.rotation_from_vector(np.zeros(3)), np.eye(3))


def test_the_single_overloads_match_drake_at_every_special_angle(rotations):
    # One matrix or one vector takes a scalar path of its own (the goal filter's per-frame
    # calls); it must agree with Drake as the batch does, on every branch of the formulas.
    for Ri in rotations:
        r = poses.rotation_vector(Ri.matrix())
        assert r.shape == (3,)
        r_drake = _drake_rotation_vector(Ri)
        error = np.linalg.norm(r - r_drake)
        if np.linalg.norm(r_drake) > np.pi - 1e-14:
            error = min(error, np.linalg.norm(r + r_drake))
        assert error < TOL
        R = poses.rotation_from_vector(r_drake)
        assert R.shape == (3, 3)
        assert np.abs(R - Ri.matrix()).max() < TOL


def test_rpy_matches_drake_roll_pitch_yaw(rotations):
    # Away from gimbal lock each angle is well conditioned and must match Drake's.
    rpy_drake = np.array([RollPitchYaw(Ri).vector() for Ri in rotations])
    regular = np.abs(rpy_drake[:, 1]) < 0.5 * np.pi - 1e-3
    R = np.array([Ri.matrix() for Ri in rotations])
    rpy = poses.rpy_from_rotation(R)
    assert np.abs(rpy[regular] - rpy_drake[regular]).max() < TOL
    # Everywhere (gimbal lock included), the angles reproduce the rotation.
    assert np.abs(poses.rotation_from_rpy(rpy) - R).max() < TOL
    R_drake = np.array([RollPitchYaw(v).ToRotationMatrix().matrix() for v in rpy_drake])
    assert np.abs(poses.rotation_from_rpy(rpy_drake) - R_drake).max() < TOL


def test_rpy_at_gimbal_lock_reproduces_rotation():
    R = np.array([RollPitchYaw(roll, pitch, yaw).ToRotationMatrix().matrix()
                  for roll, yaw in [(0.3, -1.2), (2.0, 0.5), (-3.0, 3.0)]
                  for pitch in [0.5 * np.pi, -0.5 * np.pi, 0.5 * np.pi - 1e-9]])
    rpy = poses.rpy_from_rotation(R)
    assert np.abs(np.abs(rpy[:, 1]) - 0.5 * np.pi).max() < 1e-8
    assert np.abs(poses.rotation_from_rpy(rpy) - R).max() < 1e-12


@pytest.mark.parametrize("kind", poses.KINDS)
def test_single_pose_round_trip_and_reference(kind):
    rng = np.random.default_rng(11)
    R_ref = _random_rotations(rng, 1)[0]
    for R in _random_rotations(rng, 20):
        X_WE = RigidTransform(R, rng.normal(size=3))
        q = poses.pose_to_coordinates(X_WE, R_ref=R_ref, kind=kind)
        assert q.shape == (6,)
        np.testing.assert_array_equal(q[:3], X_WE.translation())
        X_back = poses.coordinates_to_pose(q, R_ref=R_ref, kind=kind)
        assert np.abs(X_back.GetAsMatrix4() - X_WE.GetAsMatrix4()).max() < TOL
    # At the reference orientation the orientation coordinates vanish.
    q = poses.pose_to_coordinates(RigidTransform(R_ref, [0.4, 0.0, 0.4]), R_ref=R_ref, kind=kind)
    np.testing.assert_allclose(q[3:], 0.0, atol=1e-15)


def test_orientation_is_relative_to_reference():
    R_ref = RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.5))  # Gripper pointing down.
    R = R_ref @ RotationMatrix.MakeZRotation(0.3)
    q = poses.pose_to_coordinates(RigidTransform(R, [0.0, 0.0, 0.0]), R_ref=R_ref)
    # R_ref^T R is a rotation by 0.3 rad about the reference frame's z axis.
    np.testing.assert_allclose(q[3:], [0.0, 0.0, 0.3], atol=TOL)


@pytest.mark.parametrize("kind", poses.KINDS)
def test_vectorized_matches_single(kind):
    rng = np.random.default_rng(5)
    R_ref = _random_rotations(rng, 1)[0]
    X_list = [RigidTransform(R, rng.normal(size=3)) for R in _random_rotations(rng, 50)]
    q = poses.poses_to_coordinates(X_list, R_ref=R_ref, kind=kind)
    q_single = np.array([poses.pose_to_coordinates(X, R_ref=R_ref, kind=kind) for X in X_list])
    assert np.abs(q - q_single).max() < TOL
    p, R = poses.coordinates_to_positions_rotations(q, R_ref=R_ref, kind=kind)
    for X, pi, Ri in zip(X_list, p, R):
        np.testing.assert_array_equal(pi, X.translation())
        assert np.abs(Ri - X.rotation().matrix()).max() < TOL
    X_back = poses.coordinates_to_poses(q, R_ref=R_ref, kind=kind)
    assert max(np.abs(a.GetAsMatrix4() - b.GetAsMatrix4()).max()
               for a, b in zip(X_back, X_list)) < TOL


def test_unwrap_keeps_a_rotation_through_pi_continuous():
    # A rotation about z from 150 to 210 degrees crosses the log map's boundary at 180.
    angles = np.deg2rad(np.linspace(150.0, 210.0, 61))
    R = np.array([RotationMatrix.MakeZRotation(a).matrix() for a in angles])
    p = np.zeros((len(angles), 3))
    wrapped = poses.positions_rotations_to_coordinates(p, R)
    assert np.abs(np.diff(wrapped[:, 5])).max() > 6.0  # Jumps from +pi to -pi.
    unwrapped = poses.positions_rotations_to_coordinates(p, R, unwrap=True)
    np.testing.assert_allclose(unwrapped[:, 5], angles, atol=TOL)
    euler = poses.positions_rotations_to_coordinates(p, R, kind="euler", unwrap=True)
    np.testing.assert_allclose(euler[:, 5], angles, atol=TOL)


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="kind"):
        poses.pose_to_coordinates(RigidTransform(), kind="quaternion")
    with pytest.raises(ValueError, match=r"q: expected shape \(n, 6\)"):
        poses.coordinates_to_positions_rotations(np.zeros((4, 7)))
    with pytest.raises(ValueError, match=r"q: expected shape \(6,\)"):
        poses.coordinates_to_pose(np.zeros(7))


def test_the_exponential_map_and_its_fast_path_agree():
    rng = np.random.default_rng(3)
    vectors = np.vstack([rng.normal(size=(200, 3)), 1e-9 * rng.normal(size=(20, 3)),
                         [[0.0, 0.0, np.pi - 1e-12]]])
    fast = poses.rotation_from_vector(vectors)
    for r, R_fast in zip(vectors, fast):
        R = poses.rotation_matrix_from_vector(r)
        np.testing.assert_allclose(R.matrix(), R_fast, rtol=0, atol=1e-15)
        angle_axis = R.ToAngleAxis()
        if np.linalg.norm(r) < np.pi:
            np.testing.assert_allclose(angle_axis.angle() * angle_axis.axis(), r, atol=1e-12)
    np.testing.assert_array_equal(poses.rotation_matrix_from_vector(np.zeros(3)).matrix(),
                                  np.eye(3))
