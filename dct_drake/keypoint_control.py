"""The paper's keypoint velocity law (Sec. III-C), with the camera-motion sign made explicit.

A point p rigidly attached to a frame moving with spatial velocity (w, v) (about the origin of
the frame the points are expressed in) moves as ``p_dot = v + w x p = J(p) [w; v]`` with
``J(p) = [-[p]x | I]``: the paper's ``J_fi = [I | -[p_i]x]`` with the columns in Drake's
(w, v) order. Stacking n points gives ``P_dot = L V``, solved in the least-squares sense.

The sign. The keypoints belong to the target and are seen from the camera C. A static world
point seen from a camera moving with ``V_WC_C = (w_C, v_C)`` (expressed in C, about C's origin)
moves in the camera frame as ``p_dot = -v_C - w_C x p``. The twist solved from the feature
velocity is therefore the negative of the camera twist that produces it:
``camera_twist_from_keypoints`` returns ``V_WC_C = -keypoint_twist(...)``.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity


class DegenerateKeypointsError(ValueError):
    """The keypoints do not determine a 6-D twist (too few, coincident or collinear)."""


def _as_points(p, name):
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected an (n, 3) array of points, got shape {p.shape}")
    return p


def _skew(p):
    """[p]x for each row of p (n, 3) -> (n, 3, 3)."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1),
                     np.stack([z, o, -x], -1),
                     np.stack([-y, x, o], -1)], -2)


def keypoint_jacobian(p):
    """L (3n, 6): rows ``J(p_i) = [-[p_i]x | I]`` acting on the twist ``[w; v]``."""
    p = _as_points(p, "p")
    n = len(p)
    L = np.empty((n, 3, 6))
    L[:, :, :3] = -_skew(p)
    L[:, :, 3:] = np.eye(3)
    return L.reshape(3 * n, 6)


def keypoint_spread_m(p) -> float:
    """RMS distance [m] of the points from their best-fit line (0 when collinear/coincident).

    The rank of L drops exactly when this is zero; it is a units-clean degeneracy measure
    (the condition number of L mixes metres and radians).
    """
    p = _as_points(p, "p")
    if len(p) == 0:
        return 0.0
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    return float(np.sqrt(np.sum(np.square(s[1:])) / len(p)))


def keypoint_defect(p, *, min_spread_m: float = 1e-6, max_condition: float = 1e6):
    """Why the points ``p`` (n, 3) [m] cannot determine a twist, or None when they can.

    Checks: finite values, n >= 3, spread from the best-fit line >= ``min_spread_m``, and
    condition number of L <= ``max_condition`` (a 6 cm square at 0.4 m gives about 40).
    """
    p = _as_points(p, "p")
    if not np.all(np.isfinite(p)):
        return "non-finite keypoint coordinates"
    if len(p) < 3:
        return f"{len(p)} keypoints, need >= 3"
    spread = keypoint_spread_m(p)
    if spread < min_spread_m:
        return (f"keypoints coincident or collinear: spread {spread:.3g} m from their "
                f"best-fit line < {min_spread_m:.3g} m")
    condition = np.linalg.cond(keypoint_jacobian(p))
    if not condition <= max_condition:
        return f"keypoint Jacobian condition number {condition:.3g} > {max_condition:.3g}"
    return None


def keypoint_twist(p_curr, p_next, dt: float, *, min_spread_m: float = 1e-6,
                   max_condition: float = 1e6) -> np.ndarray:
    """The paper's stacked least squares ``V = argmin |L(p_curr) V - (p_next - p_curr)/dt|``.

    Returns ``[w; v]`` (6,) [rad/s, m/s] (Drake's order): the twist of a rigid motion that
    carries the points from ``p_curr`` toward ``p_next`` in dt [s], expressed in the points'
    frame about its origin. Raises DegenerateKeypointsError when ``p_curr`` cannot determine
    it (see keypoint_defect).
    """
    p_curr = _as_points(p_curr, "p_curr")
    p_next = _as_points(p_next, "p_next")
    if p_curr.shape != p_next.shape:
        raise ValueError(f"p_next: shape {p_next.shape} differs from p_curr {p_curr.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be finite and > 0 s, got {dt!r}")
    for name, p in (("p_curr", p_curr), ("p_next", p_next)):
        if not np.all(np.isfinite(p)):
            raise DegenerateKeypointsError(f"{name}: non-finite keypoint coordinates")
    defect = keypoint_defect(p_curr, min_spread_m=min_spread_m, max_condition=max_condition)
    if defect is not None:
        raise DegenerateKeypointsError(f"p_curr: {defect}")
    p_dot = ((p_next - p_curr) / dt).reshape(-1)
    V, _, rank, _ = np.linalg.lstsq(keypoint_jacobian(p_curr), p_dot, rcond=None)
    if rank < 6:
        raise DegenerateKeypointsError(f"p_curr: keypoint Jacobian has rank {rank} < 6")
    return V


def camera_twist_from_keypoints(p_C_curr, p_C_next, dt: float, **kwargs) -> SpatialVelocity:
    """The camera velocity ``V_WC_C`` that moves static keypoints from p_C_curr to p_C_next.

    ``p_C_curr`` are the keypoints as seen now, ``p_C_next`` as they should appear at the next
    control point, both in the camera frame C [m]. The feature motion of a static point seen
    by a moving camera is ``-v_C - w_C x p``, hence the minus sign. kwargs go to
    keypoint_twist.
    """
    V = keypoint_twist(p_C_curr, p_C_next, dt, **kwargs)
    return SpatialVelocity(w=-V[:3], v=-V[3:])


def camera_to_gripper_velocity(V_WC_C: SpatialVelocity, X_WC: RigidTransform,
                               X_WG: RigidTransform) -> SpatialVelocity:
    """Spatial velocity ``V_WG_W`` of the grasp frame G, given the camera's ``V_WC_C``.

    The camera is rigidly attached to the gripper, so G shares C's angular velocity and its
    origin moves as C's origin plus ``w x p_CoGo``. Expressed in world, about G's origin.
    """
    V_WC_W = V_WC_C.Rotate(X_WC.rotation())
    p_CoGo_W = X_WG.translation() - X_WC.translation()
    return V_WC_W.Shift(p_CoGo_W)
