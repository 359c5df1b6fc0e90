"""The commander on Drake's ``DifferentialInverseKinematicsSystem`` (``commander: drake``).

Drake's system solves, per tick, a least-squares QP for the joint velocities v:

    min  w |V_WE - J_WE v|^2 + |P (v - K (q_nominal - q))|^2        (P: the null space of J_WE)
    s.t. v_lo(q) <= v <= v_hi(q)                   JointVelocityLimitConstraint
         |J_WE v| <= (1.74 rad/s, 0.5 m/s) per axis CartesianVelocityLimitConstraint
         p_lo <= p_WE + J_WE[3:] v dt <= p_hi      CartesianPositionLimitConstraint
         phi_j + dphi_j/dq v dt >= phi_s           CollisionConstraint, each pair within reach

Least squares, not the exact direction of ``DoDifferentialInverseKinematics``: a twist that
the bounds do not allow is approached as closely as they allow, so a sharp turn gives a
slower turn instead of no solution and a stop. Before the solve the twist is slowed, its
direction kept, until its minimum-norm joint velocity is within the per-joint cap
(``safety.joint_cap_scale``): least squares weighs rad/s and m/s alike, and given a wrist
turn faster than the cap allows it realizes less of the turn and pays with a linear velocity
nobody asked for (measured on obstacle_tall_wall at 0.1 s: 1.73 rad/s asked, 1.56 realized,
and 0.37 m/s downward; the gripper dropped 8 cm and the wall hid the target).

Its ``dt`` enters only the two position constraints (the command is a velocity, not a pose),
so it is set to ``1 / Workspace.barrier_rate`` (1/6 s), not to the control period: the
position constraint is then exactly the workspace barrier ``d' >= -rate d`` for the table
plane and the box about the reach sphere, and the collision constraint a velocity damper
(Faverjon and Tournassoud) at the same rate: a clearance may shrink at most at ``rate`` times
its excess over ``phi_s``. With the control period there, both would let the gripper reach a
bound at full speed within one tick, which the acceleration bound after the solve cannot
follow; and outside a bound the QP would be infeasible (a stop) instead of steering back.

The reach is a sphere, which a box cannot hold, so our barrier (``safety.workspace_guard``)
still bounds the desired twist before the solve; the box is the sphere's bounding box.
"""

import ctypes
import logging
import os

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsSystem
from pydrake.multibody.math import SpatialVelocity
from pydrake.planning import DofMask, JointLimits, SceneGraphCollisionChecker
from pydrake.systems.framework import BusValue, ValueProducer

from dct_drake import safety
from dct_drake.models import CARTESIAN_ANGULAR_SPEED_LIMIT, CARTESIAN_LINEAR_SPEED_LIMIT
from dct_drake.systems.diff_ik import SafetyLayerCommander

SAFETY_DISTANCE_M = 0.01
"""The collision constraint's clearance (m): every robot geometry stays this far from the
table, the obstacles and the arm's other links."""
INFLUENCE_DISTANCE_M = 0.1
"""Pairs farther apart than this (m) are left out of the QP; at the barrier rate (6/s) the
damper allows 0.54 m/s toward an obstacle there, above the 0.5 m/s Cartesian limit, so a pair
entering this range never asks for a sudden brake."""
CARTESIAN_WEIGHT = 100.0
"""Weight of the twist's least-squares cost against the joint-centering cost (Drake's
advice: about 100 times)."""

_DIK = DifferentialInverseKinematicsSystem
_LIBC = ctypes.CDLL(None)


class _QuietStdout:
    """Sends the C-level stdout (file descriptor 1) to /dev/null meanwhile: OSQP prints
    "Polishing not needed" at every solve, and Drake's system does not take solver options.
    Flushes the C buffers on both sides, so nothing printed before or inside goes elsewhere.
    """

    _devnull = None

    def __enter__(self):
        if _QuietStdout._devnull is None:
            _QuietStdout._devnull = os.open(os.devnull, os.O_WRONLY)
        _LIBC.fflush(None)
        self._saved = os.dup(1)
        os.dup2(_QuietStdout._devnull, 1)

    def __exit__(self, *exc):
        _LIBC.fflush(None)
        os.dup2(self._saved, 1)
        os.close(self._saved)
        return False


class _RepeatedFailureFilter(logging.Filter):
    """Lets Drake's warning "QP failed to solve, returning zero velocity" through once per
    process: it repeats every tick of an infeasible stretch with every constraint's numbers,
    and the commander counts those ticks (``SOLVER_FAILURE``)."""

    MESSAGE = "QP failed to solve"

    def __init__(self):
        super().__init__()
        self.seen = False

    def filter(self, record):
        if not record.getMessage().startswith(self.MESSAGE):
            return True
        if self.seen:
            return False
        self.seen = True
        return True


def _install_failure_filter():
    logger = logging.getLogger("drake")
    if not any(isinstance(f, _RepeatedFailureFilter) for f in logger.filters):
        logger.addFilter(_RepeatedFailureFilter())


class _SolverScratch:
    """One Context of Drake's system with its inputs fixed once, to be set before each solve
    (scratch: per Context of the commander, allocated anew when that Context is cloned, as
    Drake's own CollisionCheckerContext scratch is)."""

    def __init__(self, dik, q_nominal, frame_name):
        self.dik = dik
        self.context = dik.CreateDefaultContext()
        dik.get_input_port_nominal_posture().FixValue(self.context, q_nominal)
        self.position = dik.get_input_port_position().FixValue(self.context, q_nominal)
        bus = BusValue()
        bus.Set(frame_name, Value(SpatialVelocity(np.zeros(6))))
        self.velocities = dik.get_input_port_desired_cartesian_velocities().FixValue(
            self.context, bus)
        self.q_nominal = np.array(q_nominal, dtype=float)
        self.frame_name = frame_name
        self.V_value = Value(SpatialVelocity(np.zeros(6)))

    def __copy__(self):
        return _SolverScratch(self.dik, self.q_nominal, self.frame_name)

    def __deepcopy__(self, memo):
        return self.__copy__()

    def solve(self, q_full, V_WE):
        """Drake's commanded velocity at the full model configuration ``q_full`` for the
        twist ``V_WE`` ([w; v], world)."""
        self.position.GetMutableData().get_mutable_value().SetFromVector(q_full)
        self.V_value.set_value(SpatialVelocity(V_WE))
        self.velocities.GetMutableData().get_mutable_value().Set(self.frame_name, self.V_value)
        with _QuietStdout():
            return self.dik.get_output_port().Eval(self.context)


class DrakeDiffIkCommander(SafetyLayerCommander):
    """Drake's ``DifferentialInverseKinematicsSystem`` at the control rate, with our safety
    extras around it (``dct_drake.safety``): safe joint velocities for a twist.

    .. pydrake_system::

        name: DrakeDiffIkCommander
        input_ports:
        - V_WE_desired
        - robot_state
        - velocity_scale (optional)
        - X_WGoal (optional)
        - obstacle_distance (optional)
        - desired_state (optional)
        - moving_obstacle_poses (with moving obstacles; optional)
        output_ports:
        - commanded_velocity
        - safety_status
        - safety_counts

    The ports and their meaning are ``DifferentialIkCommander``'s; ``moving_obstacle_poses``
    (12 numbers per moving box, ``MovingObstacleSource``'s ``X_WO``) places the moving boxes of
    ``collision_model`` for the collision constraint (unconnected or not finite: where the
    scenario writes them). Every ``period_s``, at the commanded configuration q_k:

    1. a non-finite twist halts the arm (``STALE_INPUT``); otherwise the workspace barrier
       bounds the twist's linear part toward the table and beyond the reach (``WORKSPACE``),
       and the twist is slowed to what the cap allows its direction (``joint_cap_scale``);
    2. Drake's QP (see the module docstring): least squares toward the twist, centering toward
       ``nominal_q`` in the null space, the joint velocity box (the per-joint cap, ramped to
       zero at the position limits over ``position_margin_rad``: ``JOINT_LIMIT``), the
       Cartesian speed limits, the workspace box and the collision damper over
       ``collision_model`` (table, static and moving obstacles, the arm's own links); when it
       has no solution (Drake then returns zeros) the command drops to zero
       (``SOLVER_FAILURE``);
    3. MoveIt Servo's singularity rule (``SINGULARITY_*``), ``velocity_scale``
       (``TARGET_LOST``), the obstacle slowdown (``OBSTACLE_PROXIMITY``), the acceleration
       bound on the executed step (``ACCELERATION``) and the tracking governor
       (``TRACKING_GOVERNOR``), as in ``SafetyLayerCommander``.

    One J_WE at q_k (Python, on ``plant``) serves the checks of a tick; the second one of the
    singularity rule, at q_k + dt v, only when the condition number at q_k is above the
    slowdown threshold (below it the rule's factor is 1 whatever the next one).
    """

    def __init__(
        self,
        *,
        plant,
        frame_E,
        model_instance,
        period_s,
        max_joint_speed,
        collision_model,
        moving_obstacle_joints=(),
        nominal_q=None,
        centering_gain=0.1,
        max_joint_acceleration=8.0,
        position_margin_rad=0.1,
        workspace=None,
        tracking_model=None,
        obstacle_slowdown=None,
        interpolator_time_step=None,
        safety_distance_m=SAFETY_DISTANCE_M,
        influence_distance_m=INFLUENCE_DISTANCE_M,
    ):
        """``plant``: the arm alone (kinematics of the checks and the governor);
        ``collision_model``: a ``RobotDiagram`` of the arm (the same model instance and frame
        names) and its environment, with ``moving_obstacle_joints`` (``RpyFloatingJoint``s of
        that plant, in the order of ``moving_obstacle_poses``); see
        ``work_cell.make_commander_model``."""
        super().__init__(
            plant=plant, frame_E=frame_E, model_instance=model_instance, period_s=period_s,
            max_joint_speed=max_joint_speed, max_joint_acceleration=max_joint_acceleration,
            position_margin_rad=position_margin_rad, workspace=workspace,
            tracking_model=tracking_model, obstacle_slowdown=obstacle_slowdown,
            interpolator_time_step=interpolator_time_step)
        model_plant = collision_model.plant()
        robot = model_plant.GetModelInstanceByName(plant.GetModelInstanceName(model_instance))
        arm_joints = [plant.get_joint(index) for index in plant.GetJointIndices(model_instance)
                      if plant.get_joint(index).num_positions() > 0]
        self._arm_indices = np.array([
            model_plant.GetJointByName(joint.name(), robot).position_start()
            for joint in sorted(arm_joints, key=lambda j: j.position_start())])
        self._moving = [(joint.position_start(), joint.num_positions())
                        for joint in moving_obstacle_joints]
        q_model = model_plant.GetPositions(model_plant.CreateDefaultContext())
        if nominal_q is not None:
            q_model[self._arm_indices] = np.asarray(nominal_q, dtype=float)
        self._q_model = q_model
        # The joint velocity box's two sides as rows (toward the upper limits, toward the
        # lower): distance to the limit sign * q + offset, and the cap with its sign.
        self._limit_sign = np.array([[-1.0] * self._nq, [1.0] * self._nq])
        self._limit_offset = np.array([self._upper, -self._lower])
        self._limit_cap = np.array([self._cap, self._negative_cap])
        active = np.zeros(model_plant.num_positions(), dtype=bool)
        active[self._arm_indices] = True
        ws = self._safety.workspace
        tau = 1.0 / ws.barrier_rate
        reach = np.full(3, ws.max_reach_m)
        p_lower = ws.p_WShoulder - reach
        p_lower[2] = ws.z_min_m
        limits = np.array([CARTESIAN_ANGULAR_SPEED_LIMIT] * 3 + [CARTESIAN_LINEAR_SPEED_LIMIT] * 3)
        a = float(max_joint_acceleration)
        joint_limits = JointLimits(
            self._lower, self._upper, -self._cap, self._cap, np.full(self._nq, -a),
            np.full(self._nq, a))
        recipe = _DIK.Recipe()
        recipe.AddIngredient(_DIK.LeastSquaresCost(
            _DIK.LeastSquaresCost.Config(cartesian_qp_weight=CARTESIAN_WEIGHT)))
        recipe.AddIngredient(_DIK.JointCenteringCost(
            _DIK.JointCenteringCost.Config(posture_gain=centering_gain)))
        recipe.AddIngredient(_DIK.JointVelocityLimitConstraint(
            _DIK.JointVelocityLimitConstraint.Config(
                min_margin=0.0, influence_margin=position_margin_rad), joint_limits))
        recipe.AddIngredient(_DIK.CartesianVelocityLimitConstraint(
            _DIK.CartesianVelocityLimitConstraint.Config(V_next_TG_limit=limits)))
        recipe.AddIngredient(_DIK.CartesianPositionLimitConstraint(
            _DIK.CartesianPositionLimitConstraint.Config(
                p_TG_next_lower=p_lower, p_TG_next_upper=ws.p_WShoulder + reach)))
        recipe.AddIngredient(_DIK.CollisionConstraint(_DIK.CollisionConstraint.Config(
            safety_distance=safety_distance_m, influence_distance=influence_distance_m)))
        checker = SceneGraphCollisionChecker(
            model=collision_model, robot_model_instances=[robot], edge_step_size=0.05,
            env_collision_padding=0.0)
        _install_failure_filter()
        self._dik = _DIK(
            recipe=recipe, task_frame="world", collision_checker=checker,
            active_dof=DofMask(active.tolist()), time_step=tau, K_VX=1.0,
            Vd_TG_limit=SpatialVelocity(limits))
        frame_name = frame_E.scoped_name().to_string()
        self._solver_scratch = self.DeclareCacheEntry(
            description="differential IK system context",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](_SolverScratch(self._dik, q_model, frame_name)),
                calc=ValueProducer.NoopCalc),
            prerequisites_of_calc={self.nothing_ticket()},
        )
        self._poses_port = None
        if self._moving:
            self._poses_port = self.DeclareVectorInputPort(
                "moving_obstacle_poses", 12 * len(self._moving))

    @property
    def differential_ik(self):
        """Drake's ``DifferentialInverseKinematicsSystem`` inside (not in the Diagram)."""
        return self._dik

    def _model_positions(self, context, q):
        """The collision model's configuration: the arm at q, the moving boxes where told."""
        q_full = self._q_model.copy()
        q_full[self._arm_indices] = q
        if self._poses_port is not None and self._poses_port.HasValue(context):
            rows = np.asarray(self._poses_port.Eval(context)).reshape(-1, 12)
            for (start, _), row in zip(self._moving, rows):
                if np.all(np.isfinite(row)):
                    rpy = RollPitchYaw(RotationMatrix(row[3:].reshape(3, 3))).vector()
                    q_full[start:start + 6] = np.concatenate([rpy, row[:3]])
        return q_full

    def _joint_velocity_bounds(self, q):
        """``(bounds, ramped)``: ``safety.joint_velocity_bounds`` at a finite q as two rows,
        ``[v_hi, v_lo]`` and ``[in_margin_hi, in_margin_lo]``, in fewer numpy calls (the same
        numbers: -q + upper is upper - q to the bit, and (inf - q) / margin clips to 1 for a
        continuous joint)."""
        distance = self._limit_sign * q + self._limit_offset
        ramp = np.minimum(np.maximum(distance / self._safety.position_margin_rad, 0.0), 1.0)
        return self._limit_cap * ramp, ramp < 1.0

    def _target(self, context, plant_context, q, v_prev, V_WE, flags):
        S = safety.SafetyReason
        J = self._jacobian(plant_context, q)
        if not safety.all_finite(V_WE, q):
            flags[S.STALE_INPUT] = 1
            return np.zeros(self._nq), J
        p_WE = self._frame_E.CalcPoseInWorld(plant_context).translation()
        V_guarded, cut = safety.workspace_guard(p_WE, V_WE, self._safety.workspace)
        flags[S.WORKSPACE] = cut
        V_guarded = V_guarded * safety.joint_cap_scale(J, V_guarded, self._cap)
        scratch = self._solver_scratch.Eval(context)
        v = np.array(scratch.solve(self._model_positions(context, q), V_guarded))
        if not v.any() and V_guarded.any() or not safety.all_finite(v):
            # Drake returns exact zeros when OSQP finds no solution.
            flags[S.SOLVER_FAILURE] = 1
            return np.zeros(self._nq), J
        # OSQP meets its bounds to its tolerance; the bounds are a hard promise.
        bounds, ramped = self._joint_velocity_bounds(q)
        v = np.minimum(np.maximum(v, bounds[1]), bounds[0])
        # A joint inside a margin moving toward that limit (sign * v < 0: v > 0 in the upper
        # row, v < 0 in the lower).
        flags[S.JOINT_LIMIT] = bool((ramped & (self._limit_sign * v < 0)).any())
        if v.any():
            v = self._singularity_rule(plant_context, q, v, J, flags)
        return v, J
