"""Differential inverse kinematics: gripper twist to capped, interpolated joint commands."""

import numpy as np

from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem


class DifferentialIkCommander(LeafSystem):
    """Drake's differential IK at the control rate, integrated into a desired joint state.

    .. pydrake_system::

        name: DifferentialIkCommander
        input_ports:
        - V_WE_desired
        - robot_state
        - velocity_scale (optional)
        output_ports:
        - desired_state
        - commanded_velocity

    Every ``period_s`` it solves ``DoDifferentialInverseKinematics`` at the commanded
    configuration q_k for joint velocities v_k within ``max_joint_speed`` (rad/s, every joint)
    and the joint position limits, with the start posture as nominal. ``desired_state`` is
    ``[q_k + v_k (t - t_k), v_k]``: q_d is interpolated between ticks rather than stepped, so
    the PD-controlled arm can follow it at the capped speed. A failed or non-finite solution
    commands zero velocity. When connected, ``velocity_scale`` (in [0, 1]) scales v_k: the
    perception side ramps it to zero when the target is lost. ``robot_state`` (the measured arm state) seeds q_k at
    initialization.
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
        self._instance = model_instance
        self._period = period_s
        self._plant_context = plant.CreateDefaultContext()
        nq = plant.num_positions(model_instance)
        if plant.num_positions() != nq or plant.num_velocities() != nq:
            raise ValueError("DifferentialIkCommander expects a plant with only the arm's joints")
        self._nq = nq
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
        # [q_k, v_k, t_k]
        self._state_index = self.DeclareDiscreteState(2 * nq + 1)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("desired_state", 2 * nq, self._calc_desired_state)
        self.DeclareVectorOutputPort("commanded_velocity", nq, self._calc_velocity)

    def _initialize(self, context, discrete_state):
        q = self._state_port.Eval(context)[: self._nq]
        discrete_state.set_value(
            self._state_index, np.concatenate([q, np.zeros(self._nq), [context.get_time()]])
        )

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
        state = context.get_discrete_state(self._state_index).get_value()
        nq = self._nq
        q_k, v_k, t_k = state[:nq], state[nq : 2 * nq], state[-1]
        t = context.get_time()
        q = np.clip(q_k + v_k * (t - t_k), self._lower, self._upper)
        v = self._solve(q, v_k, self._V_port.Eval(context))
        if self._scale_port.HasValue(context):
            scale = float(self._scale_port.Eval(context)[0])
            v *= np.clip(scale, 0.0, 1.0) if np.isfinite(scale) else 0.0
        discrete_state.set_value(self._state_index, np.concatenate([q, v, [t]]))

    def _calc_desired_state(self, context, output):
        # Evaluated at every plant step: keep it to a few vector operations.
        state = context.get_discrete_state(self._state_index).get_value()
        nq = self._nq
        q_d = state[:nq] + state[nq : 2 * nq] * (context.get_time() - state[-1])
        np.minimum(np.maximum(q_d, self._lower, out=q_d), self._upper, out=q_d)
        output.SetFromVector(np.concatenate([q_d, state[nq : 2 * nq]]))

    def _calc_velocity(self, context, output):
        state = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(state[self._nq : 2 * self._nq])
