"""Velocity laws that turn the step to the next control point into a gripper twist."""

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from dct_drake.keypoint_control import (
    DegenerateKeypointsError,
    camera_to_gripper_velocity,
    camera_twist_from_keypoints,
)
from dct_drake.saturation import rate_limit_twist, saturate_twist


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
        output.SetFromVector(saturate_twist(
            pose_differential_velocity(
                self._measured.Eval(context), self._desired.Eval(context), self._dt
            )
        ))


def feedforward_feedback_velocity(X_WE, X_WNext, V_ff, *, gain, dt):
    """``(1 - gain dt) V_ff + gain dt V_paper``, with ``V_paper = pose_differential_velocity(
    X_WE, X_WNext, dt)`` the paper's step to the next control point in one tick.

    X_WNext is where the reference is one tick from now, so ``X_WNext - V_ff dt`` is where it
    is now, and this is ``V_ff + gain (X_ref,now - X_WE)``: the control point's own velocity
    plus a proportional correction with a finite ``gain`` (1/s). ``gain = 1 / dt`` is the
    paper's law (the feed-forward drops out); a smaller gain lets the feed-forward carry the
    motion and filters what remains (the step to a goal that moved by noise).
    """
    V_paper = pose_differential_velocity(X_WE, X_WNext, dt)
    blend = gain * dt
    return (1.0 - blend) * np.asarray(V_ff, dtype=float) + blend * V_paper


class TwistRateLimiter(LeafSystem):
    """A twist whose change per second is bounded (``saturation.rate_limit_twist``).

    .. pydrake_system::

        name: TwistRateLimiter
        input_ports:
        - V_in
        output_ports:
        - V_out

    ``V_out`` is ``V_in`` moved no further from the last tick's output than the limits
    allow in one ``period_s`` (direct feedthrough: no tick of delay); the state holds that
    output, updated every ``period_s``. The first tick passes ``V_in`` through.
    """

    def __init__(self, *, period_s, max_linear_acceleration, max_angular_acceleration):
        super().__init__()
        if not period_s > 0:
            raise ValueError(f"TwistRateLimiter: period_s must be positive, got {period_s}")
        self._period = float(period_s)
        self._limits = dict(max_linear_acceleration=float(max_linear_acceleration),
                            max_angular_acceleration=float(max_angular_acceleration))
        self._input = self.DeclareVectorInputPort("V_in", 6)
        # The last output; NaN before the first tick.
        self._state_index = self.DeclareDiscreteState(np.full(6, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("V_out", 6, self._calc)

    def _limited(self, context):
        return rate_limit_twist(
            self._input.Eval(context), context.get_discrete_state(self._state_index).get_value(),
            dt=self._period, **self._limits)

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._state_index, self._limited(context))

    def _calc(self, context, output):
        output.SetFromVector(self._limited(context))


class PoseFeedforwardController(LeafSystem):
    """The pose law with the control point's velocity as a feed-forward and a finite gain
    (``feedforward_feedback_velocity``).

    .. pydrake_system::

        name: PoseFeedforwardController
        input_ports:
        - X_WE
        - X_WE_desired
        - V_WE_feedforward
        output_ports:
        - V_WE_desired

    ``V_WE_feedforward`` is the control point's twist ``[w, v]`` (rad/s, m/s, world).
    """

    def __init__(self, *, dt, gain):
        super().__init__()
        if not dt > 0:
            raise ValueError(f"PoseFeedforwardController: dt must be positive, got {dt}")
        if not 0 < gain <= 1.0 / dt:
            raise ValueError(f"PoseFeedforwardController: gain must be in (0, 1/dt], got {gain}")
        self._dt = dt
        self._gain = gain
        self._measured = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._desired = self.DeclareAbstractInputPort(
            "X_WE_desired", Value(RigidTransform())
        )
        self._feedforward = self.DeclareVectorInputPort("V_WE_feedforward", 6)
        self.DeclareVectorOutputPort("V_WE_desired", 6, self._calc_velocity)

    def _calc_velocity(self, context, output):
        output.SetFromVector(saturate_twist(
            feedforward_feedback_velocity(
                self._measured.Eval(context), self._desired.Eval(context),
                self._feedforward.Eval(context), gain=self._gain, dt=self._dt,
            )
        ))


class KeypointVelocityController(LeafSystem):
    """The paper's keypoint law: the gripper twist that moves the seen keypoints where they
    should appear from the next control point.

    .. pydrake_system::

        name: KeypointVelocityController
        input_ports:
        - X_WE
        - X_WE_desired
        - keypoints_W
        output_ports:
        - V_WE_desired

    ``keypoints_W`` are the target's measured keypoints in world (3n, m; NaN rows are
    unmeasured). With the camera rigidly mounted at ``X_EC`` on the gripper frame E, they are
    expressed in the camera frame as seen from the current gripper pose ``X_WE`` (X_curr) and
    from the next control point ``X_WE_desired`` (X_next); the camera twist that moves the
    first set onto the second in ``dt`` is solved by least squares over all correspondences
    (``dct_drake.keypoint_control``) and carried over to E, in world. Fewer than 3 valid or
    degenerate keypoints command no motion.

    With a ``gain`` (1/s, default None: the paper's 1/dt) the keypoint twist is the feedback
    part of ``feedforward_feedback_velocity``: ``(1 - gain dt) V_ff + gain dt V_keypoints``,
    with the feed-forward from the optional input ``V_WE_feedforward`` (zero unconnected).
    """

    def __init__(self, *, X_EC, dt, num_keypoints, gain=None):
        super().__init__()
        if not dt > 0:
            raise ValueError(f"KeypointVelocityController: dt must be positive, got {dt}")
        if gain is not None and not 0 < gain <= 1.0 / dt:
            raise ValueError(f"KeypointVelocityController: gain must be in (0, 1/dt], "
                             f"got {gain}")
        self._gain = gain
        self._X_EC = X_EC
        self._dt = dt
        self._measured = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._desired = self.DeclareAbstractInputPort(
            "X_WE_desired", Value(RigidTransform())
        )
        self._keypoints = self.DeclareVectorInputPort("keypoints_W", 3 * num_keypoints)
        self._feedforward = None
        if gain is not None:
            self._feedforward = self.DeclareVectorInputPort("V_WE_feedforward", 6)
        self.DeclareVectorOutputPort("V_WE_desired", 6, self._calc_velocity)

    def _calc_velocity(self, context, output):
        V = self._keypoint_velocity(context)
        if self._gain is not None:
            V_ff = (self._feedforward.Eval(context) if self._feedforward.HasValue(context)
                    else np.zeros(6))
            blend = self._gain * self._dt
            V = (1.0 - blend) * V_ff + blend * V
        output.SetFromVector(saturate_twist(V))

    def _keypoint_velocity(self, context):
        p_WK = self._keypoints.Eval(context).reshape(-1, 3)
        p_WK = p_WK[np.all(np.isfinite(p_WK), axis=1)]
        X_WE = self._measured.Eval(context)
        X_WC = X_WE.multiply(self._X_EC)
        X_WC_next = self._desired.Eval(context).multiply(self._X_EC)
        p_C_curr = X_WC.inverse().multiply(p_WK.T).T
        p_C_next = X_WC_next.inverse().multiply(p_WK.T).T
        try:
            V_WC_C = camera_twist_from_keypoints(p_C_curr, p_C_next, self._dt)
        except DegenerateKeypointsError:
            return np.zeros(6)
        return camera_to_gripper_velocity(V_WC_C, X_WC, X_WE).get_coeffs()
