"""Differential inverse kinematics: gripper twist to capped, interpolated joint commands."""

import numpy as np

from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LinearSystem


def make_joint_interpolator(*, initial_q, time_step):
    """``[q_d, v_d]`` from the commanded joint velocities, integrated at the plant's step.

    A discrete ``LinearSystem`` (C++, so the plant's 1 kHz sampling calls no Python):
    ``q_d[n+1] = q_d[n] + h v``, output ``[q_d; v]``, starting at ``initial_q``. Between two
    control ticks q_d therefore ramps with the commanded velocity instead of stepping.
    """
    nq = len(initial_q)
    eye, zero = np.eye(nq), np.zeros((nq, nq))
    interpolator = LinearSystem(
        A=eye,
        B=time_step * eye,
        C=np.vstack([eye, zero]),
        D=np.vstack([zero, eye]),
        time_period=time_step,
    )
    interpolator.configure_default_state(np.asarray(initial_q, dtype=float))
    return interpolator


class DifferentialIkCommander(LeafSystem):
    """Drake's differential IK at the control rate: capped joint velocities for a twist.

    .. pydrake_system::

        name: DifferentialIkCommander
        input_ports:
        - V_WE_desired
        - robot_state
        - velocity_scale (optional)
        output_ports:
        - commanded_velocity

    Every ``period_s`` it solves ``DoDifferentialInverseKinematics`` at the commanded
    configuration q_k for joint velocities v_k within ``max_joint_speed`` (rad/s, every joint),
    ``max_joint_acceleration`` (rad/s^2, optional) and the joint position limits, with
    ``nominal_q`` as the posture of the null space, and holds v_k until the next tick
    (``commanded_velocity``); q_k advances by v_k per tick, as the joint interpolator does. A
    failed or non-finite solution commands zero velocity. When connected, ``velocity_scale``
    (in [0, 1]) scales v_k: the perception side ramps it to zero when the target is lost.
    ``robot_state`` (the measured arm state) seeds q_k at initialization.
    """

    def __init__(
        self,
        *,
        plant,
        frame_E,
        model_instance,
        period_s,
        max_joint_speed,
        nominal_q=None,
        centering_gain=0.1,
        max_joint_acceleration=None,
    ):
        super().__init__()
        self._plant = plant
        self._frame_E = frame_E
        self._plant_context = plant.CreateDefaultContext()
        nq = plant.num_positions(model_instance)
        if plant.num_positions() != nq or plant.num_velocities() != nq:
            raise ValueError("DifferentialIkCommander expects a plant with only the arm's joints")
        self._nq = nq
        self._period = period_s
        self._cap = float(max_joint_speed)
        self._lower = plant.GetPositionLowerLimits()
        self._upper = plant.GetPositionUpperLimits()
        params = DifferentialInverseKinematicsParameters(nq, nq)
        params.set_time_step(period_s)
        params.set_joint_velocity_limits((np.full(nq, -self._cap), np.full(nq, self._cap)))
        params.set_joint_position_limits((self._lower, self._upper))
        if nominal_q is not None:
            params.set_nominal_joint_position(np.asarray(nominal_q, dtype=float))
        params.set_joint_centering_gain(centering_gain * np.eye(nq))
        if max_joint_acceleration is not None:
            a = float(max_joint_acceleration)
            params.set_joint_acceleration_limits((np.full(nq, -a), np.full(nq, a)))
        self._params = params
        self._V_port = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * nq)
        self._scale_port = self.DeclareVectorInputPort("velocity_scale", 1)
        self._q_index = self.DeclareDiscreteState(nq)
        self._v_index = self.DeclareDiscreteState(nq)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("commanded_velocity", self._v_index)

    def _initialize(self, context, discrete_state):
        q = self._state_port.Eval(context)[: self._nq]
        discrete_state.set_value(self._q_index, q)
        discrete_state.set_value(self._v_index, np.zeros(self._nq))

    def _solve(self, q, v, V_WE):
        """Joint velocities for the twist V_WE at configuration q; zeros when there is none."""
        if not np.all(np.isfinite(V_WE)):
            return np.zeros(self._nq)
        self._plant.SetPositions(self._plant_context, q)
        J = self._plant.CalcJacobianSpatialVelocity(
            self._plant_context,
            JacobianWrtVariable.kV,
            self._frame_E,
            np.zeros(3),
            self._plant.world_frame(),
            self._plant.world_frame(),
        )
        result = DoDifferentialInverseKinematics(q, v, V_WE, J, self._params)
        # kStuck only says the QP had to scale the twist down hard; its velocities are valid.
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            return np.zeros(self._nq)
        v_next = np.asarray(result.joint_velocities).ravel()
        if not np.all(np.isfinite(v_next)):
            return np.zeros(self._nq)
        # The QP meets its bounds to solver tolerance; the cap is a hard promise.
        return np.clip(v_next, -self._cap, self._cap)

    def _update(self, context, discrete_state):
        q_prev = context.get_discrete_state(self._q_index).get_value()
        v_prev = context.get_discrete_state(self._v_index).get_value()
        q = np.clip(q_prev + self._period * v_prev, self._lower, self._upper)
        v = self._solve(q, v_prev, self._V_port.Eval(context))
        if self._scale_port.HasValue(context):
            scale = float(self._scale_port.Eval(context)[0])
            v *= np.clip(scale, 0.0, 1.0) if np.isfinite(scale) else 0.0
        discrete_state.set_value(self._q_index, q)
        discrete_state.set_value(self._v_index, v)
