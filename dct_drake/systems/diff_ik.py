"""Differential inverse kinematics: gripper twist to safe, interpolated joint commands."""

import math

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LinearSystem

from dct_drake import safety
from dct_drake.systems.shared_state import declare_scratch_plant_context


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


def interpolator_samples(t, *, period_s, time_step):
    """``(pending, m)`` for a control tick at time t (s): ``pending`` is 1 when one of the
    joint interpolator's samples falls exactly at t (simultaneous with the tick, it still
    integrates the previous command), and m is the number of its samples in (t, t_next],
    which integrate the new one. A continuous interpolator (``time_step`` 0) gives (0, None).

    Sample and tick times are the doubles n h and k period (as Drake schedules periodic
    events), and 0.01 s is not three samples of 1/300 s exactly: at 285 of 1,000 ticks no
    sample falls at the tick but one 1e-17 s away, so m is 2, 3 or 4 (at 1 kHz 9, 10 or 11).
    """
    if not time_step > 0:
        return 0, None
    t_next = (round(t / period_s) + 1) * period_s
    n = math.floor(t / time_step) - 1
    pending = 0
    m = 0
    while n * time_step <= t_next:
        sample = n * time_step
        pending += sample == t
        m += sample > t
        n += 1
    return pending, m


class SafetyLayerCommander(LeafSystem):
    """The commander's ports, state and the safety extras around a differential-IK solve
    (``dct_drake.safety``); a subclass supplies the solve (``_target``).

    Every ``period_s``, at the commanded configuration q_k (the joint interpolator's q_d when
    ``desired_state`` is connected, see ``interpolator_samples``; otherwise q_k advances by
    v_k per tick), ``_target`` gives the joint velocity for the twist (zeros,
    flagged, for a non-finite twist or no solution) with the J_WE it computed at q_k; then
    here: the obstacle slowdown (``OBSTACLE_PROXIMITY``), ``velocity_scale``
    (``TARGET_LOST``), the acceleration bound on the step from v_{k-1} (``ACCELERATION``),
    the tracking governor (``TRACKING_GOVERNOR``), and the hard promises (the cap, no position
    limit crossed within the tick). See ``DifferentialIkCommander`` for the ports.
    """

    def __init__(
        self,
        *,
        plant,
        frame_E,
        model_instance,
        period_s,
        max_joint_speed,
        max_joint_acceleration=8.0,
        position_margin_rad=0.1,
        workspace=None,
        tracking_model=None,
        obstacle_slowdown=None,
        interpolator_time_step=None,
    ):
        super().__init__()
        self._interpolator_step = interpolator_time_step
        self._obstacle_slowdown = (
            safety.ObstacleSlowdown() if obstacle_slowdown is None else obstacle_slowdown
        )
        self._plant = plant
        self._frame_E = frame_E
        self._frame_W = plant.world_frame()
        self._p_EoEo_E = np.zeros(3)
        self._plant_scratch = declare_scratch_plant_context(self, plant)
        nq = plant.num_positions(model_instance)
        if plant.num_positions() != nq or plant.num_velocities() != nq:
            raise ValueError(
                f"{type(self).__name__} expects a plant with only the arm's joints")
        self._nq = nq
        self._period = period_s
        self._lower = plant.GetPositionLowerLimits()
        self._upper = plant.GetPositionUpperLimits()
        if workspace is None:
            workspace = safety.Workspace(p_WShoulder=shoulder_position(plant))
        self._safety = safety.SafetyParams(
            max_joint_speed=safety.joint_speed_caps(
                max_joint_speed, plant.GetVelocityUpperLimits()
            ),
            position_lower=self._lower,
            position_upper=self._upper,
            position_margin_rad=position_margin_rad,
            max_joint_acceleration=float(max_joint_acceleration),
            workspace=workspace,
        )
        self._cap = self._safety.max_joint_speed
        self._negative_cap = -self._cap
        self._tracking = tracking_model
        self._V_port = self.DeclareVectorInputPort("V_WE_desired", 6)
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * nq)
        self._scale_port = self.DeclareVectorInputPort("velocity_scale", 1)
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._obstacle_port = self.DeclareVectorInputPort("obstacle_distance", 4)
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * nq)
        self._q_index = self.DeclareDiscreteState(nq)
        self._v_index = self.DeclareDiscreteState(nq)
        self._flags_index = self.DeclareDiscreteState(safety.NUM_REASONS)
        self._counts_index = self.DeclareDiscreteState(safety.NUM_REASONS)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("commanded_velocity", self._v_index)
        self.DeclareStateOutputPort("safety_status", self._flags_index)
        self.DeclareAbstractOutputPort(
            "safety_counts", lambda: Value[object]({}),
            lambda context, output: output.set_value(self.safety_counts(context)),
            prerequisites_of_calc={self.discrete_state_ticket(self._counts_index)})

    @property
    def safety_params(self):
        """The ``dct_drake.safety.SafetyParams`` in force (per-joint caps, margins, workspace)."""
        return self._safety

    def safety_counts(self, context):
        """Ticks per ``SafetyReason`` name so far, from this system's ``context``."""
        counts = context.get_discrete_state(self._counts_index).get_value()
        return {reason.name.lower(): int(counts[reason]) for reason in safety.SafetyReason}

    def _initialize(self, context, discrete_state):
        if self._desired_port.HasValue(context) and self._interpolator_step is None:
            raise ValueError(
                f"{type(self).__name__}: desired_state is connected but interpolator_time_step"
                " is not given (the joint interpolator's sample period, s; 0 if continuous)")
        q = self._state_port.Eval(context)[: self._nq]
        discrete_state.set_value(self._q_index, q)
        discrete_state.set_value(self._v_index, np.zeros(self._nq))
        discrete_state.set_value(self._flags_index, np.zeros(safety.NUM_REASONS))
        discrete_state.set_value(self._counts_index, np.zeros(safety.NUM_REASONS))

    def _jacobian(self, plant_context, q):
        """J_WE at q; leaves ``plant_context`` (scratch) at q."""
        self._plant.SetPositions(plant_context, q)
        return self._plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, self._frame_E, self._p_EoEo_E, self._frame_W,
            self._frame_W)

    def _update(self, context, discrete_state):
        S = safety.SafetyReason
        q_prev = context.get_discrete_state(self._q_index).get_value()
        v_prev = context.get_discrete_state(self._v_index).get_value()
        q, q_fed, window = self._commanded_configuration(context, q_prev, v_prev)
        flags = np.zeros(safety.NUM_REASONS)
        if self._goal_port.HasValue(context):
            p_WGoal = self._goal_port.Eval(context).translation()
            flags[S.GOAL_OUTSIDE_WORKSPACE] = not safety.goal_in_workspace(
                p_WGoal, self._safety.workspace
            )
        plant_context = self._plant_scratch.Eval(context)
        v_target, J = self._target(context, plant_context, q, v_prev,
                                   np.asarray(self._V_port.Eval(context)), flags)
        if self._obstacle_port.HasValue(context) and v_target.any():
            d_n = np.asarray(self._obstacle_port.Eval(context), dtype=float)
            v_WE = (J @ v_target)[3:]
            factor = safety.obstacle_speed_scale(d_n[0], d_n[1:], v_WE, self._obstacle_slowdown)
            flags[S.OBSTACLE_PROXIMITY] = factor < 1.0
            v_target = factor * v_target
        if self._scale_port.HasValue(context):
            scale = float(self._scale_port.Eval(context)[0])
            scale = min(max(scale, 0.0), 1.0) if math.isfinite(scale) else 0.0
            flags[S.TARGET_LOST] = scale < 1.0
            v_target = scale * v_target
        step, beta = self._bounded_step(v_prev, v_target, flags)
        v = v_prev + beta * step
        # The acceleration bound's fraction of the step taken: beta (1 after a solver failure,
        # which the flag leaves out), unless the governor changes the step.
        fraction = beta
        if self._tracking is not None and step.any():
            prediction = self._governor_prediction(context, plant_context, q_fed, v_prev, v)
            if prediction is not None:
                step, beta, _ = safety.governed_step(
                    prediction, v_target, lambda v: self._bounded_step(v_prev, v, flags),
                    self._tracking.cap_fraction * self._cap)
                v = v_prev + beta * step
                fraction = safety.acceleration_fraction(
                    step, self._period, self._safety.max_joint_acceleration)
                # Counted whenever the screen calls for the prediction, slowed or not.
                flags[S.TRACKING_GOVERNOR] = True
        flags[S.ACCELERATION] = not flags[S.SOLVER_FAILURE] and fraction < 1.0
        # Hard promises: the cap, and no position limit crossed within the tick.
        v = np.minimum(np.maximum(v, self._negative_cap), self._cap)
        with np.errstate(invalid="ignore"):
            v = np.minimum(np.maximum(v, (self._lower - q) / window), (self._upper - q) / window)
        if not safety.all_finite(v):
            v = np.zeros(self._nq)
        counts = context.get_discrete_state(self._counts_index).get_value()
        discrete_state.set_value(self._q_index, q)
        discrete_state.set_value(self._v_index, v)
        discrete_state.set_value(self._flags_index, flags)
        discrete_state.set_value(self._counts_index, counts + flags)

    def _commanded_configuration(self, context, q_prev, v_prev):
        """``(q_k, q_fed, window)``: the configuration the new command starts from, the one
        the arm is fed, and the time (s) the interpolator integrates the command before the
        next tick. From ``desired_state`` when connected: q_fed is the interpolator's q_d as
        read, q_k that plus its sample simultaneous with this tick (still on v_{k-1}); its
        samples and the ticks do not fall together at every tick, so an integral of our own
        drifts from q_d (up to 10 mrad over 10 s). Otherwise q_k = q_fed =
        q_{k-1} + period v_{k-1}. q_k is clamped to the position limits."""
        if self._desired_port.HasValue(context):
            q_fed = self._desired_port.Eval(context)[: self._nq]
            pending, m = interpolator_samples(
                context.get_time(), period_s=self._period, time_step=self._interpolator_step)
            q = q_fed + self._interpolator_step * v_prev if pending else q_fed
            window = self._period if m is None else m * self._interpolator_step
        else:
            q, q_fed, window = q_prev + self._period * v_prev, None, self._period
        # np.minimum/np.maximum: np.clip's numbers in fewer calls (a tick is ~30 of them).
        q = np.minimum(np.maximum(q, self._lower), self._upper)
        return q, q if q_fed is None else q_fed, window

    def _target(self, context, plant_context, q, v_prev, V_WE, flags):
        """``(v, J_WE)``: the joint velocity for the twist V_WE at the commanded configuration
        q, before the step bounds (zeros for a halt, with its flag set in ``flags``), and
        J_WE at q (for the checks that follow). ``plant_context`` is scratch."""
        raise NotImplementedError

    def _singularity_rule(self, plant_context, q, v, J, flags):
        """v scaled by MoveIt Servo's singularity rule (flagged ``SINGULARITY_*``), from J_WE
        at q and, above the slowdown threshold only (at or below it the rule's factor is 1
        whatever comes next), the one at q + period v. ``plant_context`` is scratch."""
        S = safety.SafetyReason
        condition = safety.jacobian_condition(J)
        condition_next = condition
        if not condition <= self._safety.condition_slowdown:
            condition_next = safety.jacobian_condition(
                self._jacobian(plant_context, q + self._period * v))
        scale = safety.singularity_scale(condition, condition_next, self._safety)
        flags[S.SINGULARITY_STOP] = scale == 0.0
        flags[S.SINGULARITY_SLOWDOWN] = 0.0 < scale < 1.0
        return scale * v

    def _bounded_step(self, v_prev, v_target, flags):
        """The step to v_target and its fraction within the acceleration bound (1 after a
        solver failure: the command drops to zero at once)."""
        step = v_target - v_prev
        if flags[safety.SafetyReason.SOLVER_FAILURE]:
            return step, 1.0
        beta = safety.acceleration_fraction(
            step, self._period, self._safety.max_joint_acceleration
        )
        return step, beta

    def _governor_prediction(self, context, plant_context, q_fed, v_prev, v_new):
        """The tracking governor's prediction from the configuration the arm is fed (the
        interpolator's q_d as read, without the sample simultaneous with this tick that q_k
        adds: the governor's arm model starts from that state), or None when the screen says
        the cap is out of reach (or the measured state is not finite). ``plant_context`` is
        scratch."""
        return safety.screened_prediction(
            self._tracking, plant=self._plant, plant_context=plant_context, q_desired=q_fed,
            x_measured=self._state_port.Eval(context), v_prev=v_prev, v_new=v_new,
            cap=self._cap)


class DifferentialIkCommander(SafetyLayerCommander):
    """Drake's differential IK at the control rate, behind the safety layer
    (``dct_drake.safety``): safe joint velocities for a twist (``commander: legacy``).

    .. pydrake_system::

        name: DifferentialIkCommander
        input_ports:
        - V_WE_desired
        - robot_state
        - velocity_scale (optional)
        - X_WGoal (optional)
        - obstacle_distance (optional)
        - desired_state (optional)
        output_ports:
        - commanded_velocity
        - safety_status
        - safety_counts

    Every ``period_s``, at the commanded configuration q_k (see ``desired_state`` below):

    1. a non-finite twist halts the arm (``STALE_INPUT``); otherwise the twist's linear part
       toward the table or beyond the reach is cut by the workspace barrier (``WORKSPACE``);
    2. ``DoDifferentialInverseKinematics`` solves for joint velocities within the per-joint
       cap (min of ``max_joint_speed`` and the URDF's velocity limits), ramped down toward
       position limits inside the margin (``JOINT_LIMIT``), and the position limits
       themselves, with ``nominal_q`` as the posture of the null space; no solution halts
       (``SOLVER_FAILURE``);
    3. MoveIt Servo's singularity rule scales the solution (``SINGULARITY_*``), then
       ``velocity_scale`` (in [0, 1]; the perception side ramps it to zero when the target is
       lost, ``TARGET_LOST``);
    4. the step from v_{k-1} is shortened, keeping its direction, to the acceleration bound
       (``ACCELERATION``); with a ``tracking_model``, the tracking governor then slows the
       new command along its direction (``safety.GOVERNOR_SCALES``), or at last shortens the
       step, until it predicts the measured arm's speed within the cap
       (``TRACKING_GOVERNOR``). A solver failure drops the command to zero at once.

    v_k is held until the next tick (``commanded_velocity``). ``safety_status`` holds one flag
    per ``SafetyReason`` for the last tick; the ticks per reason are counted in the state
    (``safety_counts``). ``robot_state`` (the measured arm state) seeds q_k at initialization
    and feeds the governor. ``X_WGoal``, when connected, is checked against the workspace
    (``GOAL_OUTSIDE_WORKSPACE``; the barrier holds the gripper off such a goal).
    ``obstacle_distance``, when connected, is ``[d, n_W]`` of the closest moving obstacle
    (``ObstacleClearanceMonitor.closest_moving``): a motion toward it within
    ``obstacle_slowdown.slowdown_m`` is slowed (``OBSTACLE_PROXIMITY``), before the step bounds.
    ``desired_state``, when connected, is the joint interpolator's ``[q_d, v_d]``, what the arm
    is fed (``interpolator_time_step``, s, is its sample period): q_k is that q_d, and the
    position limits bound the new command over the samples that integrate it, so q_d stays
    within them; the governor takes its tracking error from q_d. Unconnected, q_k advances
    by v_k per tick.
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
        max_joint_acceleration=8.0,
        position_margin_rad=0.1,
        workspace=None,
        tracking_model=None,
        obstacle_slowdown=None,
        interpolator_time_step=None,
    ):
        super().__init__(
            plant=plant, frame_E=frame_E, model_instance=model_instance, period_s=period_s,
            max_joint_speed=max_joint_speed, max_joint_acceleration=max_joint_acceleration,
            position_margin_rad=position_margin_rad, workspace=workspace,
            tracking_model=tracking_model, obstacle_slowdown=obstacle_slowdown,
            interpolator_time_step=interpolator_time_step)
        # The QP's acceleration window makes it pick the best velocity near the last one:
        # without it the box-bound solutions jump between ticks and the arm chatters (tried:
        # translation_fast_sideways then fails with 30 band exits). When no velocity in the
        # window realizes the twist's direction (a sharp turn) the QP has no solution and the
        # command drops to zero at once, as before the safety layer: braking at the
        # acceleration bound instead keeps the QP infeasible for seconds (tried: 435 ticks).
        # The parameters are made anew each tick (``_make_params``), with that tick's velocity
        # limits: nothing kept on the system changes.
        self._params_args = (nominal_q, centering_gain, max_joint_acceleration)

    def _make_params(self, nominal_q, centering_gain, max_joint_acceleration):
        nq = self._nq
        params = DifferentialInverseKinematicsParameters(nq, nq)
        params.set_time_step(self._period)
        params.set_joint_position_limits((self._lower, self._upper))
        if nominal_q is not None:
            params.set_nominal_joint_position(np.asarray(nominal_q, dtype=float))
        params.set_joint_centering_gain(centering_gain * np.eye(nq))
        if max_joint_acceleration is not None:
            a = float(max_joint_acceleration)
            params.set_joint_acceleration_limits((np.full(nq, -a), np.full(nq, a)))
        return params

    def _target(self, context, plant_context, q, v_prev, V_WE, flags):
        """``(v, J_WE)``: the safe joint velocity that realizes the twist V_WE at q (before the
        step bounds; zeros, a halt, for a non-finite twist or no solution) and J_WE at q."""
        S = safety.SafetyReason
        J = self._jacobian(plant_context, q)
        if not safety.all_finite(V_WE):
            flags[S.STALE_INPUT] = 1
            return np.zeros(self._nq), J
        p_WE = self._frame_E.CalcPoseInWorld(plant_context).translation()
        v_lo, v_hi, near_lo, near_hi = safety.joint_velocity_bounds(q, self._safety)
        params = self._make_params(*self._params_args)
        params.set_joint_velocity_limits((v_lo, v_hi))
        v = self._solve(params, q, v_prev, J, V_WE, flags)
        if v is None:
            return np.zeros(self._nq), J
        # The twist is a direction the QP scales to the joint bounds; the workspace barrier
        # bounds a velocity, so it is applied to the twist the solution achieves.
        V_achieved = J @ v
        V_guarded, cut = safety.workspace_guard(p_WE, V_achieved, self._safety.workspace)
        if cut:
            flags[S.WORKSPACE] = 1
            v = self._solve(params, q, v_prev, J, V_guarded, flags)
            if v is None:
                return np.zeros(self._nq), J
        # The QP meets its bounds to solver tolerance; the bounds are a hard promise.
        v = np.clip(v, v_lo, v_hi)
        flags[S.JOINT_LIMIT] = bool(((near_lo & (v < 0)) | (near_hi & (v > 0))).any())
        if v.any():
            v = self._singularity_rule(plant_context, q, v, J, flags)
        return v, J

    def _solve(self, params, q, v_prev, J, V_WE, flags):
        """The QP's joint velocities for the twist V_WE, or None (flagged) without any."""
        result = DoDifferentialInverseKinematics(q, v_prev, V_WE, J, params)
        # kStuck only says the QP had to scale the twist down hard; its velocities are valid.
        v = np.asarray(result.joint_velocities).ravel()
        if (
            result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound
            or not safety.all_finite(v)
        ):
            flags[safety.SafetyReason.SOLVER_FAILURE] = 1
            return None
        return v


def shoulder_position(plant):
    """p_WShoulder: the origin of the Gen3's joint 2 (the shoulder pitch axis) at the
    plant's default configuration (joint 1 turns about the vertical through it)."""
    context = plant.CreateDefaultContext()
    joint = plant.GetJointByName("joint_2")
    return joint.frame_on_parent().CalcPoseInWorld(context).translation().copy()
