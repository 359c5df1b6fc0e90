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
