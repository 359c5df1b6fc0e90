"""The one Cartesian saturation rule every method's gripper twist goes through.

``saturate_twist`` scales the *whole* twist by one common factor when either part exceeds its
limit (as ViSP's ``vpServo`` velocity saturation does), so the commanded direction in the 6-D
twist space is kept; scaling the angular and linear parts separately would turn it.
"""

import numpy as np

from dct_drake.models import CARTESIAN_ANGULAR_SPEED_LIMIT, CARTESIAN_LINEAR_SPEED_LIMIT


def twist_scale(V, *, max_linear=CARTESIAN_LINEAR_SPEED_LIMIT,
                max_angular=CARTESIAN_ANGULAR_SPEED_LIMIT):
    """The factor in (0, 1] that brings ``V = [w; v]`` within |w| <= max_angular (rad/s) and
    |v| <= max_linear (m/s): min(1, max_angular / |w|, max_linear / |v|)."""
    V = np.asarray(V, dtype=float).reshape(6)
    scale = 1.0
    for norm, limit in ((np.linalg.norm(V[:3]), max_angular), (np.linalg.norm(V[3:]), max_linear)):
        if norm > limit:
            scale = min(scale, limit / norm)
    return scale


def saturate_twist(V, *, max_linear=CARTESIAN_LINEAR_SPEED_LIMIT,
                   max_angular=CARTESIAN_ANGULAR_SPEED_LIMIT):
    """``V = [w; v]`` scaled by ``twist_scale``: both parts within their limits, the
    direction of the whole twist unchanged. A non-finite twist is passed on as it is: the
    differential-IK commander halts on it and counts it (``SafetyReason.STALE_INPUT``)."""
    V = np.array(V, dtype=float).reshape(6)
    if not np.all(np.isfinite(V)):
        return V
    return V * twist_scale(V, max_linear=max_linear, max_angular=max_angular)


def rate_limit_twist(V, V_prev, *, dt, max_linear_acceleration, max_angular_acceleration):
    """``V = [w; v]`` moved no further from ``V_prev`` than the accelerations allow in ``dt``
    (s): each part's change is scaled to at most ``max_angular_acceleration`` dt (rad/s) and
    ``max_linear_acceleration`` dt (m/s), its direction kept. A limit of 0 means none; a
    non-finite ``V`` is passed on, and a non-finite ``V_prev`` gives ``V`` (a restart)."""
    V = np.array(V, dtype=float).reshape(6)
    V_prev = np.asarray(V_prev, dtype=float).reshape(6)
    if not (np.all(np.isfinite(V)) and np.all(np.isfinite(V_prev))):
        return V
    change = V - V_prev
    for part, limit in ((slice(0, 3), max_angular_acceleration),
                        (slice(3, 6), max_linear_acceleration)):
        norm = np.linalg.norm(change[part])
        if limit > 0 and norm > limit * dt:
            change[part] *= limit * dt / norm
    return V_prev + change
