"""Obstacle-aware predictive baseline (``predictive-obstacle``): the TSCTO category with
collision constraints.

The ``predictive`` horizon QP (``HorizonQp``: the goal predicted at constant velocity, the grasp
frame's twists planned over 0.5 s under velocity and acceleration bounds; see
``dct_drake.methods.predictive``), plus velocity-damper constraints from signed distances
(Faverjon & Tournassoud 1987):

1. each control tick, on the controller's own model of the work cell and the scenario's
   obstacles (``global_plan._build_planning_model``), SceneGraph's
   ``ComputeSignedDistancePairwiseClosestPoints`` within the influence distance
   ``INFLUENCE_M`` (10 cm) at the commanded configuration q (the joint interpolator's q_d, the
   configuration differential IK integrates from); only robot-vs-environment pairs are kept,
   the ``MAX_PAIRS`` closest;
2. each pair, distance d, unit normal n_W from the obstacle's witness point to the robot's,
   robot witness point P on body B, becomes ``n_W^T J_WP qdot >= -(d - SAFETY_M) / TAU_S +
   n_W^T v_O`` (the distance may shrink at most at the rate that reaches ``SAFETY_M`` =
   1.5 cm in ``TAU_S`` = 0.2 s, exponentially; inside ``SAFETY_M`` the robot must move away;
   ``v_O`` is the velocity of the obstacle's witness point: a moving box's, estimated from the
   poses the controller is told each tick, ``advance_motion_estimate``);
3. the QP's variables are grasp-frame twists, so the joint-space row is mapped to the twist by
   the pseudo-inverse of E's spatial Jacobian, ``qdot ~ J_WE^+ V`` (the differential-IK
   commander's least-squares solution, without its posture term: an approximation), and the
   row is imposed on every twist of the horizon (the linearisation held constant over it);
4. each row has a slack (>= 0, cost ``SLACK_WEIGHT`` s^2/m^2 on its square) so that the QP
   stays feasible when the acceleration bounds cannot honour a row at once.

The goal and the QP parameters are those of ``predictive``. This is a local method: a wall
between the gripper and the goal is a local minimum it can slide along but not plan over.
"""

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from dct_drake import models
from dct_drake.methods.predictive import make_horizon_qp, make_predictive_diagram
from dct_drake.obstacles import is_moving
from dct_drake.systems.baselines import HorizonQp, PredictiveController, pose_error_twist
from dct_drake.systems.sensing import vector_to_pose

INFLUENCE_M = 0.10
SAFETY_M = 0.015
TAU_S = 0.2
MAX_PAIRS = 12
SLACK_WEIGHT = 1e4

MOTION_ESTIMATE_SIZE = 31
"""Numbers per moving box in a motion estimate (``advance_motion_estimate``): the pose it
is placed at (12), the time (s) and the pose (12) of its last new pose, its twist [w; v]
(6); NaN where there is none yet."""
_PLACED, _TIME, _LAST, _TWIST = slice(0, 12), 12, slice(13, 25), slice(25, 31)


def initial_motion_estimate(num_moving):
    """The motion estimate (num_moving, ``MOTION_ESTIMATE_SIZE``) before any pose: all NaN
    (the boxes at their poses as written, at rest)."""
    return np.full((int(num_moving), MOTION_ESTIMATE_SIZE), np.nan)


def advance_motion_estimate(estimate, X_WO, t=None):
    """The motion estimate after the moving boxes' poses ``X_WO`` (12 numbers each, p then
    R row-major, in the scenario's order) of time ``t`` (s), as a new array.

    A box is placed at its pose when that is finite. At a time later than its last new pose
    (by over 1 ns) the pose becomes the new last one, and from two such, its twist by finite
    difference (what a tracker of the boxes would estimate). Without ``t``, only placed.
    """
    estimate = np.array(estimate, dtype=float)
    rows = np.asarray(X_WO, dtype=float).reshape(len(estimate), 12)
    for box, row in zip(estimate, rows):
        if not np.all(np.isfinite(row)):
            continue
        t_last = box[_TIME]
        if t is not None and (np.isnan(t_last) or t > t_last + 1e-9):
            if not np.isnan(t_last):
                box[_TWIST] = pose_error_twist(vector_to_pose(box[_LAST]),
                                               vector_to_pose(row)) / (t - t_last)
            box[_TIME], box[_LAST] = t, row
        box[_PLACED] = row
    return estimate


def velocity_damper_row(n_W, J_WP, distance, *, safety=SAFETY_M, tau=TAU_S, v_WO=None):
    """One velocity-damper constraint ``a^T qdot >= b`` (a (nv,), b in m/s).

    ``n_W`` (3,): unit normal from the obstacle to the robot's witness point P (world);
    ``J_WP`` (3, nv): P's translational velocity Jacobian in world; ``distance`` (m): the
    signed distance; ``v_WO`` (3,): the velocity of the obstacle's witness point (m/s; None:
    at rest). The distance changes at ``n_W . (J_WP qdot - v_WO)``, so ``a = J_WP^T n_W`` and
    ``b = -(distance - safety) / tau + n_W . v_WO``.
    """
    n_W = np.asarray(n_W, dtype=float).reshape(3)
    J_WP = np.asarray(J_WP, dtype=float).reshape(3, -1)
    if not np.isfinite(distance):
        raise ValueError(f"velocity_damper_row: distance must be finite, got {distance!r}")
    b = -(float(distance) - safety) / tau
    if v_WO is not None:
        b += float(n_W @ np.asarray(v_WO, dtype=float).reshape(3))
    return J_WP.T @ n_W, b


class ConstrainedHorizonQp(HorizonQp):
    """``HorizonQp`` with up to ``max_rows`` twist constraints ``A V_k + s >= b`` on every step
    of the horizon, slack ``s >= 0`` penalised by ``slack_weight |s|^2``.

    ``set_rows(A, b)`` (A (m, 6), b (m,), m <= max_rows) replaces the rows before a
    ``solve``; unused rows are inactive.
    """

    def __init__(self, *, max_rows=MAX_PAIRS, slack_weight=SLACK_WEIGHT, **kwargs):
        super().__init__(**kwargs)
        self.max_rows = int(max_rows)
        N, m = self.num_steps, self.max_rows
        self._slack = self._prog.NewContinuousVariables(m, "s")
        self._prog.AddBoundingBoxConstraint(0.0, np.inf, self._slack)
        self._prog.AddQuadraticCost(2.0 * slack_weight * np.eye(m), np.zeros(m), self._slack,
                                    is_convex=True)
        self._rows = []
        for k in range(N):
            variables = np.concatenate([self._x[6 * k: 6 * k + 6], self._slack])
            self._rows.append(self._prog.AddLinearConstraint(
                np.zeros((m, 6 + m)), np.full(m, -np.inf), np.full(m, np.inf), variables))
        self.slack = np.zeros(m)

    def set_rows(self, A, b):
        A = np.asarray(A, dtype=float).reshape(-1, 6)
        b = np.asarray(b, dtype=float).reshape(-1)
        m = len(b)
        if m > self.max_rows or len(A) != m:
            raise ValueError(f"ConstrainedHorizonQp: {m} rows for {self.max_rows} slots")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError("ConstrainedHorizonQp: rows must be finite")
        M = np.zeros((self.max_rows, 6 + self.max_rows))
        M[:m, :6] = A
        M[:, 6:] = np.eye(self.max_rows)
        lower = np.full(self.max_rows, -np.inf)
        lower[:m] = b
        for binding in self._rows:
            binding.evaluator().UpdateCoefficients(M, lower, np.full(self.max_rows, np.inf))


class ClearanceModel:
    """Robot-vs-environment signed distances and their twist-space damper rows, on its own
    model of the work cell and the scenario's obstacles. A moving obstacle sits on a free
    body that ``place_moving`` puts where a motion estimate says it is (the same information
    ``dct``'s coupling gets); until then at its pose as written.

    The model's Context is scratch, set before each use. ``ObstaclePredictiveController``
    keeps the motion estimate in its own Context; ``set_moving_poses`` keeps one here, for
    use outside a system."""

    def __init__(self, scenario, *, influence=INFLUENCE_M, safety=SAFETY_M, tau=TAU_S,
                 max_pairs=MAX_PAIRS):
        # Imported here: global_plan builds the same planning model.
        from dct_drake.methods.global_plan import _build_planning_model

        self._model = _build_planning_model(scenario, moving_as_bodies=True)
        self._plant = self._model.plant()
        self._scene_graph = self._model.scene_graph()
        self._context = self._model.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = self._scene_graph.GetMyContextFromRoot(self._context)
        self._gen3 = self._plant.GetModelInstanceByName(models.GEN3_MODEL_NAME)
        self._frame_E = self._plant.GetFrameByName(models.GRASP_FRAME, self._gen3)
        moving = [o for o in scenario.obstacles if is_moving(o)]
        self._moving = [self._plant.GetBodyByName(o.name) for o in moving]
        self._written = [obstacle.pose.GetDeterministicValue() for obstacle in moving]
        self._twists = {}  # body index -> [w; v]: the placed estimate's (scratch)
        self._estimate = initial_motion_estimate(len(moving))  # set_moving_poses's
        self.place_moving(self._estimate)
        # The arm's columns of a Jacobian over every velocity (the free bodies' come too).
        self._arm_velocities = self._plant.GetVelocitiesFromArray(
            self._gen3, np.arange(self._plant.num_velocities(), dtype=float)).astype(int)
        self.influence, self.safety, self.tau = float(influence), float(safety), float(tau)
        self.max_pairs = int(max_pairs)

    @property
    def num_moving(self):
        """How many moving obstacles the model has."""
        return len(self._moving)

    def place_moving(self, estimate):
        """Puts the moving obstacles where the motion ``estimate`` (see
        ``advance_motion_estimate``) places them, moving at its twists (at rest where it
        has none), for the next ``pairs``."""
        self._twists = {}
        for body, box, X_written in zip(self._moving, estimate, self._written):
            placed = box[_PLACED]
            X = X_written if np.isnan(placed).any() else vector_to_pose(placed)
            self._plant.SetFreeBodyPose(self._plant_context, body, X)
            if not np.isnan(box[_TWIST]).any():
                self._twists[body.index()] = box[_TWIST].copy()

    def set_moving_poses(self, X_WO, t=None):
        """Advances this model's own motion estimate by the poses ``X_WO`` (12 numbers each,
        ``MovingObstacleSource``'s ``X_WO``) of time ``t`` (s) (``advance_motion_estimate``)
        and places the obstacles by it."""
        self._estimate = advance_motion_estimate(self._estimate, X_WO, t)
        self.place_moving(self._estimate)

    def _point_velocity(self, body, p_GQ, inspector, geometry_id):
        """Velocity (m/s, world) of the point ``p_GQ`` (in the frame of ``geometry_id``) of
        a moving box's ``body`` (zero: at rest, or no twist estimated yet)."""
        twist = self._twists.get(body.index())
        if twist is None:
            return np.zeros(3)
        X_WB = body.EvalPoseInWorld(self._plant_context)
        p_WQ = X_WB.multiply(inspector.GetPoseInFrame(geometry_id).multiply(p_GQ))
        return twist[3:] + np.cross(twist[:3], p_WQ - X_WB.translation())

    def pairs(self, q):
        """Robot-vs-environment pairs within the influence distance at q, closest first:
        a list of ``(distance, n_W, body, p_BP, v_WO)`` (m; unit normal obstacle -> robot,
        world; the robot body; its witness point in the body frame, m; the velocity of the
        obstacle's witness point, m/s, zero for an obstacle at rest)."""
        self._plant.SetPositions(self._plant_context, self._gen3, np.asarray(q, dtype=float))
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        inspector = query.inspector()
        found = []
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(self.influence):
            body_A = self._plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A))
            body_B = self._plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B))
            robot_A = body_A.model_instance() == self._gen3
            robot_B = body_B.model_instance() == self._gen3
            if robot_A == robot_B:
                continue  # self or environment-environment pair
            # nhat_BA_W points from B's witness point to A's.
            if robot_A:
                body, gid, p_GP, n_W = body_A, pair.id_A, pair.p_ACa, pair.nhat_BA_W
                other, other_gid, p_GQ = body_B, pair.id_B, pair.p_BCb
            else:
                body, gid, p_GP, n_W = body_B, pair.id_B, pair.p_BCb, -pair.nhat_BA_W
                other, other_gid, p_GQ = body_A, pair.id_A, pair.p_ACa
            p_BP = inspector.GetPoseInFrame(gid).multiply(p_GP)
            v_WO = self._point_velocity(other, p_GQ, inspector, other_gid)
            found.append((float(pair.distance), np.array(n_W), body, p_BP, v_WO))
        found.sort(key=lambda item: item[0])
        return found[: self.max_pairs]

    def min_distance(self, q):
        """The smallest robot-vs-environment signed distance at q (m), inf beyond influence."""
        found = self.pairs(q)
        return found[0][0] if found else np.inf

    def twist_rows(self, q):
        """Damper rows ``A V >= b`` on the grasp frame's twist V = [w; v] at q (see the
        module docstring), and the pairs' distances."""
        found = self.pairs(q)
        if not found:
            return np.zeros((0, 6)), np.zeros(0), np.zeros(0)
        world = self._plant.world_frame()
        arm = self._arm_velocities
        J_WE = self._plant.CalcJacobianSpatialVelocity(
            self._plant_context, JacobianWrtVariable.kV, self._frame_E, np.zeros(3), world,
            world)[:, arm]
        J_pinv = np.linalg.pinv(J_WE)
        A, b = [], []
        for distance, n_W, body, p_BP, v_WO in found:
            J_WP = self._plant.CalcJacobianTranslationalVelocity(
                self._plant_context, JacobianWrtVariable.kV, body.body_frame(), p_BP, world,
                world)[:, arm]
            a, bound = velocity_damper_row(n_W, J_WP, distance, safety=self.safety,
                                           tau=self.tau, v_WO=v_WO)
            A.append(a @ J_pinv)
            b.append(bound)
        return np.array(A), np.array(b), np.array([f[0] for f in found])


class ObstaclePredictiveController(PredictiveController):
    """``PredictiveController`` with the clearance rows of ``ClearanceModel``.

    .. pydrake_system::

        name: ObstaclePredictiveController
        input_ports:
        - X_WGoal
        - X_WE
        - V_WGoal
        - q_commanded
        - moving_obstacle_poses (when the scenario has moving obstacles)
        output_ports:
        - V_WE_desired

    ``q_commanded`` (the joint interpolator's ``[q_d, v_d]``; only q_d is read) is where the
    signed distances are evaluated, before each solve; ``moving_obstacle_poses`` (12 numbers
    per moving box, ``MovingObstacleSource``'s ``X_WO``) places the moving boxes in the
    clearance model first, by the motion estimate (``advance_motion_estimate``) that the
    discrete state holds and each tick advances. Otherwise as ``PredictiveController``.
    """

    def __init__(self, *, qp, clearance, period_s, nq):
        super().__init__(qp=qp, period_s=period_s)
        self._clearance = clearance
        self._nq = int(nq)
        self._q = self.DeclareVectorInputPort("q_commanded", 2 * self._nq)
        self._moving = None
        if clearance.num_moving:
            self._moving = self.DeclareVectorInputPort(
                "moving_obstacle_poses", 12 * clearance.num_moving)
            self._motion_index = self.DeclareDiscreteState(
                initial_motion_estimate(clearance.num_moving).ravel())

    def _motion(self, context):
        """The moving boxes' motion estimate of this tick (the committed one advanced by
        the poses now)."""
        estimate = context.get_discrete_state(self._motion_index).get_value().reshape(
            -1, MOTION_ESTIMATE_SIZE)
        if not self._moving.HasValue(context):
            return estimate
        return advance_motion_estimate(estimate, self._moving.Eval(context), context.get_time())

    def _prepare_qp(self, context):
        if self._moving is not None:
            self._clearance.place_moving(self._motion(context))
        A, b, _ = self._clearance.twist_rows(self._q.Eval(context)[: self._nq])
        self._qp.set_rows(A, b)

    def _update(self, context, discrete_state):
        super()._update(context, discrete_state)
        if self._moving is not None:
            discrete_state.set_value(self._motion_index, self._motion(context).ravel())


def make_constrained_horizon_qp(period_s, *, gains=None):
    """The ``predictive`` QP's parameters (the weights of ``gains``, a
    ``scenario.BaselineGains``), with the clearance rows."""
    return make_horizon_qp(period_s, ConstrainedHorizonQp, gains=gains)


def make_predictive_obstacle_controller(inputs):
    """``predictive`` with signed-distance velocity-damper constraints."""
    period = 1.0 / inputs.scenario.control_rate_hz
    law = ObstaclePredictiveController(
        qp=make_constrained_horizon_qp(period, gains=inputs.scenario.baselines),
        clearance=ClearanceModel(inputs.scenario),
        period_s=period,
        nq=inputs.plant.num_positions(inputs.model_instance),
    )
    return make_predictive_diagram(inputs, law, name="predictive_obstacle")
