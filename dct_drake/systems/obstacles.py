"""Moving obstacles as Drake systems: their geometry in SceneGraph, the robot's clearance to
every obstacle, and the obstacle coupling of our control point."""

import numpy as np

from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    ProximityProperties,
    QueryObject,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from dct_drake.systems.sensing import pose_to_vector
from dct_drake.obstacle_coupling import (
    CouplingOffset,
    CouplingParams,
    ObstaclePair,
    coupling_acceleration,
    resting_detour,
)

MOVING_OBSTACLE_RGBA = (0.25, 0.45, 0.85, 0.7)
COUPLED_BODIES = (
    "forearm_link", "spherical_wrist_1_link", "spherical_wrist_2_link", "bracelet_link",
    "gripper_palm", "gripper_left_finger", "gripper_right_finger",
)
"""The robot bodies whose clearance to moving obstacles drives the coupling: the gripper and
the links that move with it (the upper arm and the shoulder can hardly dodge by a gripper
offset)."""


class MovingObstacleSource(LeafSystem):
    """Moves the scenario's moving obstacles (boxes) in SceneGraph.

    .. pydrake_system::

        name: MovingObstacleSource
        output_ports:
        - geometry_pose
        - X_WO

    One geometry frame per moving obstacle, its box with illustration and proximity roles
    (seen in Meshcat, queried for distances). As for the target (``TargetMotionSource``),
    SceneGraph pulls the poses at every plant step, so they are sampled every
    ``geometry_period_s`` (default 10 ms) into state and served from there. ``X_WO`` is the
    same poses as 12 numbers each (``sensing.pose_to_vector``), in the order of ``motions``:
    what an obstacle-aware controller is told of the moving boxes.
    """

    def __init__(self, *, motions, scene_graph, geometry_period_s=0.01,
                 rgba=MOVING_OBSTACLE_RGBA):
        """``motions``: ``[(ObstacleConfig, TargetMotion)]``
        (``obstacles.moving_obstacle_motions``)."""
        super().__init__()
        self._source_id = scene_graph.RegisterSource("moving_obstacles")
        self._frames = []
        self._motions = {}
        for obstacle, motion in motions:
            frame_id = scene_graph.RegisterFrame(self._source_id, GeometryFrame(obstacle.name))
            geometry = GeometryInstance(RigidTransform(), Box(*obstacle.size), obstacle.name)
            geometry.set_illustration_properties(
                MakePhongIllustrationProperties(np.asarray(rgba)))
            geometry.set_proximity_properties(ProximityProperties())
            geometry_id = scene_graph.RegisterGeometry(self._source_id, frame_id, geometry)
            self._frames.append((frame_id, motion))
            self._motions[geometry_id] = motion
        self._index = self.DeclareAbstractState(Value(self._poses(0.0)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(geometry_period_s, 0.0, self._update)
        self.DeclareStateOutputPort("geometry_pose", self._index)
        self.DeclareVectorOutputPort("X_WO", 12 * len(self._frames), self._calc_pose_vectors)

    @property
    def source_id(self):
        return self._source_id

    @property
    def geometry_ids(self):
        return list(self._motions)

    @property
    def motions(self):
        """``{GeometryId: TargetMotion}`` of the moving boxes."""
        return dict(self._motions)

    def _poses(self, t):
        poses = FramePoseVector()
        for frame_id, motion in self._frames:
            poses.set_value(frame_id, motion.pose(t))
        return poses

    def _update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(self._poses(context.get_time()))

    def _calc_pose_vectors(self, context, output):
        poses = context.get_abstract_state(self._index).get_value()
        output.SetFromVector(np.concatenate(
            [pose_to_vector(poses.value(frame_id)) for frame_id, _ in self._frames]))


class ClearanceReport:
    """What ``ObstacleClearanceMonitor`` computed at one context (SI units)."""

    def __init__(self, *, moving_depth, min_distance, min_moving_distance, n_moving, pairs):
        self.moving_depth = moving_depth
        """Largest penetration depth of a robot geometry into a moving obstacle (m, >= 0)."""
        self.min_distance = min_distance
        """Smallest robot-vs-obstacle signed distance, static and moving (m; inf: none)."""
        self.min_moving_distance = min_moving_distance
        """The same for the moving obstacles only."""
        self.n_moving = n_moving
        """Unit normal (obstacle -> robot) of that closest moving pair (zeros: none)."""
        self.pairs = pairs
        """``ObstaclePair`` of the coupled bodies' geometries and the moving obstacles."""


class ObstacleClearanceMonitor(LeafSystem):
    """Signed distances between the robot and the obstacles, from SceneGraph's queries.

    .. pydrake_system::

        name: ObstacleClearanceMonitor
        input_ports:
        - query_object
        - moving_twists (with moving_sizes)
        output_ports:
        - report
        - clearance
        - closest_moving

    For each pair (robot geometry, obstacle geometry) ``ComputeSignedDistancePairClosestPoints``
    (a pair query: it ignores the collision filters, which keep the moving boxes out of the
    plant's contact, as for the target). ``report`` is a ``ClearanceReport`` (abstract);
    ``clearance`` is ``[moving penetration depth, min distance to any obstacle, min distance
    to a moving one]`` (m, for the logs and the metrics); ``closest_moving`` is ``[d, n_W]``
    of the closest moving pair (the safety layer's input; d = inf without one).

    The moving boxes' twists (for the pairs' ``v_WO``) come from their motions at the
    context's time, or, when the boxes are given by their sizes alone (a controller in
    another process, told the boxes' poses and twists), from ``moving_twists``:
    ``[v_WO (m/s), w_WO (rad/s), p_WO (m)]`` of each box's origin, 9 numbers per box in the
    order of ``moving_sizes``.
    """

    def __init__(self, *, robot_ids, static_ids, moving_motions=None, moving_sizes=None,
                 coupled_ids=()):
        """``moving_motions``: ``{GeometryId: TargetMotion}``, or ``moving_sizes``:
        ``{GeometryId: box size (3,) m}`` (then the twists are an input); ``coupled_ids``: the
        robot geometries whose pairs with moving obstacles are reported for the coupling."""
        super().__init__()
        if moving_motions is not None and moving_sizes is not None:
            raise ValueError("ObstacleClearanceMonitor: moving_motions or moving_sizes, "
                             "not both")
        self._robot = tuple(sorted(robot_ids, key=lambda g: g.get_value()))
        self._static = tuple(static_ids)
        self._moving = dict(moving_motions or {})
        self._sizes = ({g: np.asarray(m.size, dtype=float) for g, m in self._moving.items()}
                       if moving_sizes is None
                       else {g: np.asarray(size, dtype=float)
                             for g, size in moving_sizes.items()})
        self._coupled = frozenset(coupled_ids)
        self._query_port = self.DeclareAbstractInputPort("query_object", Value(QueryObject()))
        self._twists_port = None
        if moving_sizes is not None:
            self._twists_port = self.DeclareVectorInputPort("moving_twists",
                                                            9 * len(self._sizes))
        self._report_port = self.DeclareAbstractOutputPort(
            "report", lambda: Value[object](None), self._calc_report)
        self.DeclareVectorOutputPort("clearance", 3, self._calc_clearance)
        self.DeclareVectorOutputPort("closest_moving", 4, self._calc_closest)

    def _calc_report(self, context, output):
        query = self._query_port.Eval(context)
        t = context.get_time()
        min_distance = np.inf
        min_moving, n_moving, depth = np.inf, np.zeros(3), 0.0
        pairs = []
        # Each moving box's velocity once: v_O, w, p_O (``obstacles.point_velocity``).
        if self._twists_port is None:
            twists = {
                obstacle_id: (motion.velocity(t), motion.angular_velocity(t),
                              motion.position(t))
                for obstacle_id, motion in self._moving.items()
            }
        else:
            rows = np.asarray(self._twists_port.Eval(context), dtype=float).reshape(-1, 9)
            twists = {obstacle_id: (row[:3], row[3:6], row[6:])
                      for obstacle_id, row in zip(self._sizes, rows)}
        boxes = {
            obstacle_id: (query.GetPoseInWorld(obstacle_id).GetAsMatrix34(), 0.5 * size)
            for obstacle_id, size in self._sizes.items()
        }
        for robot_id in self._robot:
            for obstacle_id in self._static:
                d = query.ComputeSignedDistancePairClosestPoints(robot_id, obstacle_id).distance
                min_distance = min(min_distance, d)
            for obstacle_id in self._sizes:
                pair = query.ComputeSignedDistancePairClosestPoints(robot_id, obstacle_id)
                d = float(pair.distance)
                min_distance = min(min_distance, d)
                depth = max(depth, -d)
                n_W = np.asarray(pair.nhat_BA_W, dtype=float)
                if not np.all(np.isfinite(n_W)):
                    n_W = np.zeros(3)
                if d < min_moving:
                    min_moving, n_moving = d, n_W
                if robot_id in self._coupled:
                    p_WR = query.GetPoseInWorld(robot_id).multiply(pair.p_ACa)
                    p_WO = query.GetPoseInWorld(obstacle_id).multiply(pair.p_BCb)
                    v_O, w, p_O = twists[obstacle_id]
                    r = p_WO - p_O
                    v_WO = v_O + np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                                           w[0] * r[1] - w[1] * r[0]])
                    X_WO, half_size = boxes[obstacle_id]
                    pairs.append(ObstaclePair(distance=d, p_WR=p_WR, n_W=n_W, v_WO=v_WO,
                                              X_WO=X_WO, half_size=half_size))
        output.set_value(ClearanceReport(
            moving_depth=depth, min_distance=min_distance, min_moving_distance=min_moving,
            n_moving=n_moving, pairs=pairs))

    def _calc_clearance(self, context, output):
        r = self._report_port.Eval(context)
        output.SetFromVector([r.moving_depth, r.min_distance, r.min_moving_distance])

    def _calc_closest(self, context, output):
        r = self._report_port.Eval(context)
        output.SetFromVector(np.concatenate([[r.min_moving_distance], r.n_moving]))


class ObstacleCouplingSystem(LeafSystem):
    """Adds the obstacle coupling offset (``dct_drake.obstacle_coupling``) to our control
    point.

    .. pydrake_system::

        name: ObstacleCouplingSystem
        input_ports:
        - X_WNext
        - V_WNext
        - obstacle_report
        - X_WE
        - X_WGoal (optional)
        output_ports:
        - X_WCoupled
        - V_WCoupled
        - coupling
        - X_WE_nominal

    Every ``period_s`` the coupling term of the report's pairs (``coupling_acceleration``, on
    the point moving at ``V_WNext``'s linear part plus the offset's rate) drives the offset
    ``CouplingOffset`` (the primitive's k, c, m). The outputs are the control point moved by
    the offset (position only) and its twist plus the offset's rate; ``coupling`` is
    ``[delta (3), delta' (3), |C|, via point (3), detour]`` (m, m/s, m/s^2, m, 0/1). While a
    box at rest lies across the straight way to the coupled point, the output is instead
    the via point over it (``resting_detour``), with no feed-forward. An unconnected report:
    no coupling. With ``X_WGoal`` connected, the coupling term fades linearly to zero as the nominal
    control point comes within ``goal_fade_m`` of the goal: a potential field's push on a
    resting obstacle would otherwise hold the gripper off a goal beside it.
    ``X_WE_nominal`` is the measured gripper pose ``X_WE`` moved back by the offset: what the
    tracker compares with its (nominal) control point, so that a deliberate detour is not
    read as lag (its time scaling only slows down while the gripper lags).
    """

    def __init__(self, *, k, c, m, period_s, params=None, goal_fade_m=0.05):
        super().__init__()
        self._goal_fade = float(goal_fade_m)
        self._k, self._c, self._m = float(k), float(c), float(m)
        self._params = CouplingParams() if params is None else params
        self._period = float(period_s)
        self._pose_port = self.DeclareAbstractInputPort("X_WNext", Value(RigidTransform()))
        self._twist_port = self.DeclareVectorInputPort("V_WNext", 6)
        self._report_port = self.DeclareAbstractInputPort("obstacle_report", Value[object](None))
        self._measured_port = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._state_index = self.DeclareDiscreteState(11)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        state = self.discrete_state_ticket(self._state_index)
        # Each output reads only its own input (no feedthrough from the others: the tracker
        # sits between X_WE_nominal and X_WNext).
        self.DeclareAbstractOutputPort(
            "X_WCoupled", lambda: Value(RigidTransform()), self._calc_pose,
            prerequisites_of_calc={self.input_port_ticket(self._pose_port.get_index()), state})
        self.DeclareVectorOutputPort(
            "V_WCoupled", 6, self._calc_twist,
            prerequisites_of_calc={self.input_port_ticket(self._twist_port.get_index()), state})
        self.DeclareStateOutputPort("coupling", self._state_index)
        self.DeclareAbstractOutputPort(
            "X_WE_nominal", lambda: Value(RigidTransform()), self._calc_nominal,
            prerequisites_of_calc={self.input_port_ticket(self._measured_port.get_index()),
                                   state})


    @property
    def params(self):
        """The ``CouplingParams`` of this system."""
        return self._params
    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        report = self._report_port.Eval(context) if self._report_port.HasValue(context) else None
        pairs = [] if report is None else report.pairs
        v_point = np.asarray(self._twist_port.Eval(context))[3:] + x[3:6]
        C = coupling_acceleration(pairs, v_point, self._params)
        if self._goal_port.HasValue(context):
            gap = np.linalg.norm(self._pose_port.Eval(context).translation()
                                 - self._goal_port.Eval(context).translation())
            C = C * float(np.clip(gap / self._goal_fade, 0.0, 1.0))
        offset = CouplingOffset(k=self._k, c=self._c, m=self._m, params=self._params,
                                delta=x[:3].copy(), delta_dot=x[3:6].copy())
        delta, delta_dot = offset.step(C, self._period)
        via = self._detour(context, pairs, delta) if self._params.detour else None
        discrete_state.set_value(self._state_index, np.concatenate([
            delta, delta_dot, [np.linalg.norm(C)],
            np.full(3, np.nan) if via is None else via, [via is not None]]))

    def _detour(self, context, pairs, delta):
        """The via point over a box resting across the way to the coupled point, or None."""
        p_WG = self._measured_port.Eval(context).translation()
        p_WCommand = self._pose_port.Eval(context).translation() + delta
        seen = set()
        for pair in pairs:
            if pair.X_WO is None or np.linalg.norm(pair.v_WO) >= self._params.rest_speed_m_s:
                continue
            key = pair.X_WO.tobytes()
            if key in seen or pair.distance >= self._params.influence_m:
                continue
            seen.add(key)
            via = resting_detour(p_WG, p_WCommand, pair.X_WO, pair.half_size,
                                 self._params.detour_margin_m)
            if via is not None:
                return via
        return None

    def _calc_pose(self, context, output):
        X = self._pose_port.Eval(context)
        x = context.get_discrete_state(self._state_index).get_value()
        p = x[7:10] if x[10] > 0.5 else X.translation() + x[:3]
        output.set_value(RigidTransform(X.rotation(), p))

    def _calc_nominal(self, context, output):
        X = self._measured_port.Eval(context)
        delta = context.get_discrete_state(self._state_index).get_value()[:3]
        output.set_value(RigidTransform(X.rotation(), X.translation() - delta))

    def _calc_twist(self, context, output):
        V = np.array(self._twist_port.Eval(context), dtype=float)
        x = context.get_discrete_state(self._state_index).get_value()
        # A via point holds still: no feed-forward along the nominal path.
        V[3:] = 0.0 if x[10] > 0.5 else V[3:] + x[3:6]
        output.SetFromVector(V)


def add_obstacle_coupling(builder, scenario, next_pose, next_twist, tracker_pose_input, *,
                          detour=True, detour_margin_m=CouplingParams.detour_margin_m):
    """Adds an ``ObstacleCouplingSystem`` (the scenario's k, c, m) after our tracker's
    ``next_pose`` / ``next_twist`` outputs in a controller ``builder``, feeds the tracker's
    ``tracker_pose_input`` (X_WE) with ``X_WE_nominal`` (the measured pose from the
    controller's ``X_WE`` input, which must be exported already), exports its report input
    as ``obstacle_report`` and its state as ``obstacle_coupling``; returns the coupled pose
    and twist outputs. ``detour``, ``detour_margin_m``: those of ``CouplingParams``."""
    coupling = builder.AddNamedSystem(
        "obstacle_coupling",
        ObstacleCouplingSystem(k=scenario.dct.k, c=scenario.dct.c, m=scenario.dct.m,
                               period_s=1.0 / scenario.control_rate_hz,
                               params=CouplingParams(detour=detour,
                                                      detour_margin_m=detour_margin_m)),
    )
    builder.Connect(next_pose, coupling.GetInputPort("X_WNext"))
    builder.Connect(next_twist, coupling.GetInputPort("V_WNext"))
    builder.ConnectInput("X_WE", coupling.GetInputPort("X_WE"))
    builder.Connect(coupling.GetOutputPort("X_WE_nominal"), tracker_pose_input)
    builder.ExportInput(coupling.GetInputPort("obstacle_report"), "obstacle_report")
    builder.ExportOutput(coupling.GetOutputPort("coupling"), "obstacle_coupling")
    return coupling.GetOutputPort("X_WCoupled"), coupling.GetOutputPort("V_WCoupled")
