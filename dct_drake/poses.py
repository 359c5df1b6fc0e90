"""Pose coordinates: a 6-vector [x, y, z, o1, o2, o3] for the primitive's six dimensions.

The first three coordinates are the position p_WE (m). The last three describe the
orientation R_WE relative to a reference rotation R_ref (usually the start pose), i.e. the
rotation R_ref^T R_WE, in one of two charts (``kind``):

- ``"rotation_vector"`` (default): angle * axis of R_ref^T R_WE (rad), the log map. It has no
  gimbal lock, and with R_ref = start it is near zero over a whole approach, far from the
  angle-pi boundary where the chart folds over.
- ``"euler"``: Drake's RollPitchYaw [roll, pitch, yaw] of R_ref^T R_WE (rad), i.e.
  R = Rz(yaw) Ry(pitch) Rx(roll). This is the paper's choice (Sec. III-A); it is singular at
  pitch = +-pi/2 and wraps at +-pi. With R_ref = None it gives the paper's absolute angles.

Single conversions go through Drake (RotationMatrix, AngleAxis, RollPitchYaw). The trajectory
versions are written in numpy: the controller converts a whole 500-point rollout every 10 ms
tick, and a Python loop of Drake calls is too slow for that: 17 ms for 500 points (more than
the 10 ms tick) against 0.08 ms (0.16 ms with a reference rotation) for the vectorized
Rodrigues formula, measured on the 2-core dev machine.
"""

import numpy as np

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

KINDS = ("rotation_vector", "euler")

# Below this angle (rad) the trigonometric ratios of the Rodrigues formula and its inverse are
# evaluated by their Taylor series; the truncation error there is below 1e-25.
_SMALL_ANGLE = 1e-4


def _check_kind(kind):
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")


def _as_matrix(R):
    """Returns R (RotationMatrix, (3, 3) or (n, 3, 3)) as a float ndarray."""
    if isinstance(R, RotationMatrix):
        return R.matrix()
    return np.asarray(R, dtype=float)


def rotation_from_vector(r):
    """Returns the rotation matrix exp([r]x) of the rotation vector r = angle * axis (rad).

    r has shape (3,) or (n, 3); the result has shape (3, 3) or (n, 3, 3) (ndarray; wrap a
    single one in ``RotationMatrix`` if needed). Vectorized Rodrigues formula
    R = I + (sin t / t) K + ((1 - cos t) / t^2) K^2 with K = [r]x and t = |r|.
    """
    r = np.asarray(r, dtype=float)
    if r.shape[-1:] != (3,) or r.ndim > 2:
        raise ValueError(f"r: expected shape (3,) or (n, 3), got {r.shape}")
    if r.ndim == 1:
        return _rotation_from_one_vector(r)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    t2 = x * x + y * y + z * z
    theta = np.sqrt(t2)
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)  # Placeholder angle where the series is used.
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(t) / t)
    # 1 - cos t = 2 sin^2(t / 2) avoids cancellation at small t.
    b = np.where(
        small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, 2.0 * np.sin(0.5 * t) ** 2 / (t * t)
    )
    # R = cos(t) I + a [r]x + b r r^T (as [r]x^2 = r r^T - t^2 I), element by element on 1-D
    # arrays: numpy's broadcasting of tiny 3x3 blocks costs several times more.
    cos_t = 1.0 - b * t2
    ax, ay, az = a * x, a * y, a * z
    bx, by = b * x, b * y
    R = np.empty(r.shape[:-1] + (3, 3))
    R[..., 0, 0] = cos_t + bx * x
    R[..., 0, 1] = bx * y - az
    R[..., 0, 2] = bx * z + ay
    R[..., 1, 0] = bx * y + az
    R[..., 1, 1] = cos_t + by * y
    R[..., 1, 2] = by * z - ax
    R[..., 2, 0] = bx * z - ay
    R[..., 2, 1] = by * z + ax
    R[..., 2, 2] = cos_t + b * z * z
    return R


def _rotation_from_one_vector(r):
    """``rotation_from_vector`` of one (3,) vector on scalars: the same operations in the same
    order, numpy's own sin and sqrt included, so the same bits (tests/test_poses.py), at a
    tenth of the cost of numpy's per-call overhead on 0-d arrays."""
    x, y, z = float(r[0]), float(r[1]), float(r[2])
    t2 = x * x + y * y + z * z
    theta = float(np.sqrt(t2))
    if theta < _SMALL_ANGLE:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        a = float(np.sin(theta)) / theta
        b = 2.0 * float(np.sin(0.5 * theta) ** 2) / (theta * theta)
    cos_t = 1.0 - b * t2
    ax, ay, az = a * x, a * y, a * z
    bx, by = b * x, b * y
    return np.array([
        [cos_t + bx * x, bx * y - az, bx * z + ay],
        [bx * y + az, cos_t + by * y, by * z - ax],
        [bx * z - ay, by * z + ax, cos_t + b * z * z],
    ])


def rotation_matrix_from_vector(r) -> RotationMatrix:
    """exp([r]x) of one rotation vector r = angle * axis (rad), as a ``RotationMatrix``: the
    reference, Drake's angle-axis rotation. ``rotation_from_vector`` is its vectorized fast
    path (equal to 1e-15, tests/test_poses.py), for whole trajectories of rotations."""
    r = np.asarray(r, dtype=float).reshape(3)
    angle = float(np.linalg.norm(r))
    if angle < 1e-15:  # Below double precision's resolution of a rotation: the identity.
        return RotationMatrix()
    return RotationMatrix(AngleAxis(angle, r / angle))


def rotation_vector(R):
    """Returns the rotation vector angle * axis (rad, angle in [0, pi]) of R.

    R is a RotationMatrix, a (3, 3) or an (n, 3, 3) array; the result has shape (3,) or
    (n, 3). Vectorized log map: the angle is atan2(|v|, (tr R - 1) / 2) with v the axial
    vector of (R - R^T) / 2 (accurate at every angle); the axis is v / |v| for angles up to
    pi/2, and beyond that it is read from the symmetric part (R + R^T) / 2 - cos(t) I =
    (1 - cos t) a a^T, where v / |v| loses precision as sin t -> 0. At exactly pi the sign of
    the axis is arbitrary (both signs describe the same rotation).
    """
    R = _as_matrix(R)
    if R.shape[-2:] != (3, 3) or R.ndim > 3:
        raise ValueError(f"R: expected shape (3, 3) or (n, 3, 3), got {R.shape}")
    if R.ndim == 2:
        return _rotation_vector_of_one(R)
    v = 0.5 * np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=-1
    )
    sin_t = np.linalg.norm(v, axis=-1)
    cos_t = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(sin_t, cos_t)

    # Angles up to pi/2: r = v * t / sin t.
    small = theta < _SMALL_ANGLE
    t2 = theta * theta
    safe_sin = np.where(small | (sin_t == 0.0), 1.0, sin_t)
    scale = np.where(small, 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0, theta / safe_sin)
    r = scale[:, None] * v

    # Angles beyond pi/2: the axis is the column of (1 - cos t) a a^T with the largest
    # diagonal entry, normalized, with the sign of v.
    large = theta > 0.5 * np.pi
    if np.any(large):
        Rl = R[large]
        B = 0.5 * (Rl + np.swapaxes(Rl, -1, -2)) - cos_t[large][:, None, None] * np.eye(3)
        i = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = B[np.arange(len(i)), :, i]
        axis = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.where(np.einsum("ij,ij->i", axis, v[large]) < 0.0, -1.0, 1.0)
        r[large] = (sign * theta[large])[:, None] * axis
    return r


def _rotation_vector_of_one(R):
    """``rotation_vector`` of one (3, 3) matrix on scalars: the same operations in the same
    order, numpy's own arctan2 and sqrt included, so the same bits (tests/test_poses.py),
    without numpy's per-call overhead on length-1 arrays (a filter update takes several)."""
    v0 = 0.5 * (float(R[2, 1]) - float(R[1, 2]))
    v1 = 0.5 * (float(R[0, 2]) - float(R[2, 0]))
    v2 = 0.5 * (float(R[1, 0]) - float(R[0, 1]))
    sin_t = float(np.sqrt(v0 * v0 + v1 * v1 + v2 * v2))
    cos_t = 0.5 * (float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2]) - 1.0)
    theta = float(np.arctan2(sin_t, cos_t))
    if theta > 0.5 * np.pi:
        B = 0.5 * (R + R.T) - cos_t * np.eye(3)
        i = int(np.argmax(np.diagonal(B)))
        c0, c1, c2 = float(B[0, i]), float(B[1, i]), float(B[2, i])
        n = float(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2))
        a0, a1, a2 = c0 / n, c1 / n, c2 / n
        st = (-theta if a0 * v0 + a1 * v1 + a2 * v2 < 0.0 else theta)
        return np.array([st * a0, st * a1, st * a2])
    if theta < _SMALL_ANGLE:
        t2 = theta * theta
        scale = 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0
    else:
        scale = theta / (1.0 if sin_t == 0.0 else sin_t)
    return np.array([scale * v0, scale * v1, scale * v2])


def rpy_from_rotation(R):
    """Returns Drake's RollPitchYaw angles [roll, pitch, yaw] (rad) of R, vectorized.

    R = Rz(yaw) Ry(pitch) Rx(roll); pitch in [-pi/2, pi/2], roll and yaw in [-pi, pi].
    Shapes as for ``rotation_vector``. Near pitch = +-pi/2 roll and yaw are individually
    ill-conditioned (only their sum or difference is defined); the rotation they describe is
    still accurate.
    """
    R = _as_matrix(R)
    if R.shape[-2:] != (3, 3) or R.ndim > 3:
        raise ValueError(f"R: expected shape (3, 3) or (n, 3, 3), got {R.shape}")
    cos_pitch = np.sqrt(
        0.5 * (R[..., 0, 0] ** 2 + R[..., 1, 0] ** 2 + R[..., 2, 1] ** 2 + R[..., 2, 2] ** 2)
    )
    pitch = np.arctan2(-R[..., 2, 0], cos_pitch)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_from_rpy(rpy):
    """Returns Rz(yaw) Ry(pitch) Rx(roll) for rpy = [roll, pitch, yaw] of shape (3,) or (n, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    if rpy.shape[-1:] != (3,) or rpy.ndim > 2:
        raise ValueError(f"rpy: expected shape (3,) or (n, 3), got {rpy.shape}")
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def pose_to_coordinates(X_WE, *, R_ref=None, kind="rotation_vector"):
    """Returns the (6,) coordinates [p_WE, o] of the pose X_WE (a RigidTransform).

    o is the ``kind`` chart of R_ref^T R_WE (rad); R_ref (RotationMatrix or (3, 3); None means
    identity) is usually the start orientation.
    """
    _check_kind(kind)
    if R_ref is None:
        R_rel = X_WE.rotation()
    else:
        if not isinstance(R_ref, RotationMatrix):
            R_ref = RotationMatrix(_as_matrix(R_ref))
        R_rel = R_ref.InvertAndCompose(X_WE.rotation())
    if kind == "rotation_vector":
        angle_axis = R_rel.ToAngleAxis()
        o = angle_axis.angle() * angle_axis.axis()
    else:
        o = RollPitchYaw(R_rel).vector()
    return np.concatenate([X_WE.translation(), o])


def coordinates_to_pose(q, *, R_ref=None, kind="rotation_vector"):
    """Returns the RigidTransform X_WE of the (6,) coordinates q (inverse of
    ``pose_to_coordinates``)."""
    _check_kind(kind)
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q: expected shape (6,), got {q.shape}")
    o = q[3:]
    if kind == "rotation_vector":
        angle = np.linalg.norm(o)
        R_rel = RotationMatrix() if angle == 0.0 else RotationMatrix(AngleAxis(angle, o / angle))
    else:
        R_rel = RotationMatrix(RollPitchYaw(o))
    if R_ref is None:
        return RigidTransform(R_rel, q[:3])
    if not isinstance(R_ref, RotationMatrix):
        R_ref = RotationMatrix(_as_matrix(R_ref))
    return RigidTransform(R_ref.multiply(R_rel), q[:3])


def positions_rotations_to_coordinates(
    p_WE, R_WE, *, R_ref=None, kind="rotation_vector", unwrap=False
):
    """Returns the (n, 6) coordinates of n poses given as positions (n, 3) and rotation
    matrices (n, 3, 3). Vectorized; see the module docstring for the charts.

    With ``unwrap``, each orientation is replaced by the equivalent coordinates nearest the
    previous sample's (Euler angles shifted by multiples of 2 pi; rotation vectors moved to
    (angle - 2 pi) * axis when that is nearer), so a measured trajectory that crosses the
    chart's boundary stays continuous.
    """
    _check_kind(kind)
    p_WE = np.asarray(p_WE, dtype=float)
    R_WE = _as_matrix(R_WE)
    if p_WE.ndim != 2 or p_WE.shape[1] != 3 or R_WE.shape != (len(p_WE), 3, 3):
        raise ValueError(
            f"p_WE, R_WE: expected shapes (n, 3) and (n, 3, 3), got {p_WE.shape} and {R_WE.shape}"
        )
    R_rel = R_WE if R_ref is None else _as_matrix(R_ref).T @ R_WE
    if kind == "rotation_vector":
        o = rotation_vector(R_rel)
        if unwrap:
            o = _unwrap_rotation_vectors(o)
    else:
        o = rpy_from_rotation(R_rel)
        if unwrap:
            o = np.unwrap(o, axis=0)
    return np.hstack([p_WE, o])


def _unwrap_rotation_vectors(r):
    # Among r and its equivalents r + 2 pi m axis (m = -1, 1), take the one nearest the
    # previous sample. Sequential by nature; the loop runs only on measured or loaded data.
    r = r.copy()
    for i in range(1, len(r)):
        theta = np.linalg.norm(r[i])
        if theta == 0.0:
            continue
        axis = r[i] / theta
        candidates = [r[i], (theta - 2.0 * np.pi) * axis, (theta + 2.0 * np.pi) * axis]
        r[i] = min(candidates, key=lambda c: np.linalg.norm(c - r[i - 1]))
    return r


def coordinates_to_positions_rotations(q, *, R_ref=None, kind="rotation_vector"):
    """Returns (p_WE (n, 3), R_WE (n, 3, 3)) of the (n, 6) coordinates q. Vectorized: this is
    the per-tick conversion of a whole rollout."""
    _check_kind(kind)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6:
        raise ValueError(f"q: expected shape (n, 6), got {q.shape}")
    if kind == "rotation_vector":
        R_rel = rotation_from_vector(q[:, 3:])
    else:
        R_rel = rotation_from_rpy(q[:, 3:])
    R_WE = R_rel if R_ref is None else _as_matrix(R_ref) @ R_rel
    return q[:, :3].copy(), R_WE


def poses_to_coordinates(X_WE_list, *, R_ref=None, kind="rotation_vector", unwrap=False):
    """Returns the (n, 6) coordinates of a sequence of RigidTransform."""
    p = np.array([X.translation() for X in X_WE_list]).reshape(-1, 3)
    R = np.array([X.rotation().matrix() for X in X_WE_list]).reshape(-1, 3, 3)
    return positions_rotations_to_coordinates(p, R, R_ref=R_ref, kind=kind, unwrap=unwrap)


def coordinates_to_poses(q, *, R_ref=None, kind="rotation_vector"):
    """Returns the list of RigidTransform of the (n, 6) coordinates q. The math is vectorized;
    building the n Drake objects is not, so prefer ``coordinates_to_positions_rotations``
    inside the control loop."""
    p, R = coordinates_to_positions_rotations(q, R_ref=R_ref, kind=kind)
    return [RigidTransform(RotationMatrix.MakeUnchecked(Ri), pi) for pi, Ri in zip(p, R)]
