"""Velocity laws that turn the step to the next control point into a gripper twist."""

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


def pose_differential_velocity(X_WE, X_WNext, dt):
    """Spatial velocity V_WE = [w_WE, v_WE] (rad/s, m/s) that moves E onto X_WNext in dt.

    The paper's ``[Delta]^vee / dt`` read as notes/paper_notes.md says: the translational part
    is ``(p_next - p_curr) / dt`` and the rotational part the rotation vector of
    ``R_next R_curr^T`` over dt, both expressed in world, about E's origin.
    """
    R_delta = X_WNext.rotation().multiply(X_WE.rotation().inverse())
    angle_axis = R_delta.ToAngleAxis()
    w = angle_axis.axis() * angle_axis.angle() / dt
    v = (X_WNext.translation() - X_WE.translation()) / dt
    return np.concatenate([w, v])


class PoseVelocityController(LeafSystem):
    """The paper's pose-differential law, evaluated on the measured gripper pose.

    .. pydrake_system::

        name: PoseVelocityController
        input_ports:
        - X_WE
        - X_WE_desired
        output_ports:
        - V_WE_desired

    ``X_WE`` is the measured grasp-frame pose, ``X_WE_desired`` the next control point;
    ``V_WE_desired`` is ``[w, v]`` in world (rad/s, m/s), Drake's SpatialVelocity order.
    """

    def __init__(self, *, dt):
        """``dt`` (s) is the time in which the law asks to reach the next control point."""
        super().__init__()
        if not dt > 0:
            raise ValueError(f"PoseVelocityController: dt must be positive, got {dt}")
        self._dt = dt
        self._measured = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._desired = self.DeclareAbstractInputPort(
            "X_WE_desired", Value(RigidTransform())
        )
        self.DeclareVectorOutputPort("V_WE_desired", 6, self._calc_velocity)

    def _calc_velocity(self, context, output):
        output.SetFromVector(
            pose_differential_velocity(
                self._measured.Eval(context), self._desired.Eval(context), self._dt
            )
        )
