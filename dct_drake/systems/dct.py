"""The dynamic constrained trajectory as Drake systems: generator and control-point selector."""


import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer

from dct_drake.poses import (
    coordinates_to_pose,
    pose_to_coordinates,
    rotation_from_vector,
)
from dct_drake.selector import select_control_point
from dct_drake.systems.shared_state import declare_scratch_plant_context
from dct_drake.time_scaling import choose_eta, coordinate_rate_to_twist, grasp_jacobian
from dct_drake.trajectory import roll_generalized_trajectory


class DctGenerator(LeafSystem):
    """Re-rolls the generalized trajectory from the latched start pose to the current goal.

    .. pydrake_system::

        name: DctGenerator
        input_ports:
        - X_WGoal
        - X_WE
        output_ports:
        - trajectory

    ``X_WE`` (the measured gripper pose) is read once, at initialization, to latch the start
    pose of tracking; ``X_WGoal`` is the grasp goal (target pose composed with the grasp
    offset). ``trajectory`` is a ``GeneralizedTrajectory``; it is evaluated (and so re-rolled)
    whenever a downstream control tick asks for it.
    """

    def __init__(self, *, primitive, eta=None, kind="rotation_vector"):
        super().__init__()
        self._primitive = primitive
        self._eta = eta
        self._kind = kind
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._pose_port = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._start_index = self.DeclareAbstractState(Value(RigidTransform()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._latch_start)
        model = roll_generalized_trajectory(
            primitive, RigidTransform(), RigidTransform(), eta=eta, kind=kind
        )
        primitive.prepare(eta)
        # The trajectory depends on the goal and the latched start only; the measured pose
        # input changes at every plant step and must not trigger a re-roll.
        self.DeclareAbstractOutputPort(
            "trajectory",
            lambda: Value[object](model),
            self._calc_trajectory,
            prerequisites_of_calc={
                self.input_port_ticket(self._goal_port.get_index()),
                self.abstract_state_ticket(self._start_index),
            },
        )

    def _latch_start(self, context, state):
        X_WE = self._pose_port.Eval(context)
        state.get_mutable_abstract_state(self._start_index).set_value(X_WE)

    def start_pose(self, context):
        """The latched start pose X_WStart."""
        return context.get_abstract_state(self._start_index).get_value()

    def _calc_trajectory(self, context, output):
        output.set_value(
            roll_generalized_trajectory(
                self._primitive,
                self.start_pose(context),
                self._goal_port.Eval(context),
                eta=self._eta,
                kind=self._kind,
            )
        )


class ConstraintPointSelectorSystem(LeafSystem):
    """Picks the next control point on each new generalized trajectory (the paper's rule).

    .. pydrake_system::

        name: ConstraintPointSelectorSystem
        input_ports:
        - trajectory
        output_ports:
        - X_WNext
        - control_point

    The discrete state holds the index j and the coordinates of the current control point.
    Every ``period_s`` it commits the point that ``select_control_point`` picks on the current
    trajectory; the outputs show the point that the tick at the present time picks, so that
    systems updated at the same tick see the new point, not the previous one. Before the first
    tick (j = -1) the pick is the trajectory's first point, the latched start.
    ``control_point`` is the committed state ``[j, coordinates (6)]``, for loggers.
    """

    def __init__(self, *, period_s, tol=1e-9):
        super().__init__()
        self._tol = tol
        self._trajectory_port = self.DeclareAbstractInputPort(
            "trajectory", Value[object]()
        )
        self._state_index = self.DeclareDiscreteState(np.concatenate([[-1.0], np.zeros(6)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._commit)
        self.DeclareAbstractOutputPort(
            "X_WNext", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareStateOutputPort("control_point", self._state_index)
        # The tick's update and the pose output ask for the same pick: computed once.
        self._selection_entry = self.DeclareCacheEntry(
            description="selection",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_selection),
            prerequisites_of_calc={
                self.input_port_ticket(self._trajectory_port.get_index()),
                self.discrete_state_ticket(self._state_index),
            },
        )

    def _select(self, context):
        """(trajectory, index k of the pick on it), cached."""
        return self._selection_entry.Eval(context)

    def _calc_selection(self, context, value):
        trajectory = self._trajectory_port.Eval(context)
        state = context.get_discrete_state(self._state_index).get_value()
        if state[0] < 0:
            k = 0
        else:
            k = select_control_point(
                trajectory.coordinates, trajectory.goal, state[1:], int(state[0]), tol=self._tol
            )
        value.set_value((trajectory, k))

    def _commit(self, context, discrete_state):
        trajectory, k = self._select(context)
        discrete_state.set_value(
            self._state_index, np.concatenate([[k], trajectory.coordinates[k]])
        )

    def _calc_pose(self, context, output):
        trajectory, k = self._select(context)
        output.set_value(trajectory.pose(trajectory.coordinates[k]))





class GoalSwitchingDmp(LeafSystem):
    """Ablation: the movement primitive integrated online, its goal switched every tick.

    .. pydrake_system::

        name: GoalSwitchingDmp
        input_ports:
        - X_WGoal
        - X_WE
        output_ports:
        - X_WNext
        - control_point

    No generalized trajectory and no constraint point: each tick the primitive's own state
    (x, x') takes one sample step (``DctPrimitive.step``) toward the goal of that tick, and
    the new x is the next pose. The start pose is latched from ``X_WE`` at initialization, as
    for ``DctGenerator``. ``control_point`` is ``[j, x (6)]``.
    """

    def __init__(self, *, primitive, period_s, eta=None, kind="rotation_vector"):
        super().__init__()
        self._primitive = primitive
        self._eta = eta
        self._kind = kind
        nd = primitive.num_dims
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._pose_port = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._start_index = self.DeclareAbstractState(Value(RigidTransform()))
        # [j, x, x'] with j = -1 before the first tick.
        self._state_index = self.DeclareDiscreteState(
            np.concatenate([[-1.0], np.zeros(2 * nd)])
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._latch_start)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._commit)
        self.DeclareAbstractOutputPort(
            "X_WNext", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareVectorOutputPort("control_point", 1 + nd, self._calc_control_point)

    def _latch_start(self, context, state):
        state.get_mutable_abstract_state(self._start_index).set_value(
            self._pose_port.Eval(context)
        )

    def _next(self, context):
        """(j, x, x') after this tick's step, from the committed state."""
        X_WStart = context.get_abstract_state(self._start_index).get_value()
        R_ref = X_WStart.rotation().matrix()
        start = pose_to_coordinates(X_WStart, R_ref=R_ref, kind=self._kind)
        state = context.get_discrete_state(self._state_index).get_value()
        nd = self._primitive.num_dims
        j, x, v = int(state[0]), state[1 : 1 + nd], state[1 + nd :]
        if j < 0:
            return 0, start, np.zeros(nd)
        goal = pose_to_coordinates(self._goal_port.Eval(context), R_ref=R_ref, kind=self._kind)
        x, v = self._primitive.step(x, v, j, goal, start, eta=self._eta)
        return j + 1, x, v

    def _commit(self, context, discrete_state):
        j, x, v = self._next(context)
        discrete_state.set_value(self._state_index, np.concatenate([[j], x, v]))

    def _calc_pose(self, context, output):
        _, x, _ = self._next(context)
        X_WStart = context.get_abstract_state(self._start_index).get_value()
        output.set_value(
            coordinates_to_pose(x, R_ref=X_WStart.rotation().matrix(), kind=self._kind)
        )

    def _calc_control_point(self, context, output):
        state = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(state[: 1 + self._primitive.num_dims])


class TimeScaledDctTracker(LeafSystem):
    """Our generator and selector in one: the DCT re-rolled each tick at a time scale chosen
    for the joint speed cap, the control point picked by the (weighted SE(3)) rule, and the
    control point's own velocity as a feed-forward.

    .. pydrake_system::

        name: TimeScaledDctTracker
        input_ports:
        - X_WGoal
        - V_WGoal
        - X_WE
        - robot_state
        - sigma_WGoal (only with confident_sigma_m > 0)
        output_ports:
        - X_WNext
        - V_WNext
        - control_point

    ``X_WGoal``/``V_WGoal``: the (filtered) goal and its twist. ``X_WE`` is read once, at
    initialization, to latch the start pose (as ``DctGenerator``), and at each tick for the
    lag; ``robot_state`` gives the Jacobian for the time scaling. Each ``period_s`` tick:

    1. eta: the trajectory at the previous tick's eta gives the path's twist and
       acceleration at the rule's point and the remaining length, and
       ``time_scaling.choose_eta`` the fastest eta of ``etas`` within ``limits``, changed by at
       most ``max_eta_steps`` grid steps per tick (``etas`` of one value: a fixed eta); while
       the measured gripper lags the control point by more than ``max_lag_m`` (weighted SE(3)
       distance) eta only grows, one step per tick; with ``eta_hold_ticks`` n > 0 a faster
       eta is taken only once the choice has asked for a faster one n ticks in a row (a
       slower one at once): a choice that flips with the goal estimate's noise does not flip
       the command's speed; with ``confident_sigma_m`` s > 0 a faster eta is not taken while
       the goal estimate's position standard deviation (the largest of ``sigma_WGoal``'s
       last three, m; NaN before the first frame) is above s, and the gripper is within
       ``confident_radius_m`` of the goal estimate (0: at any distance);
    2. the trajectory at that eta and the rule's point k on it (``select_control_point``,
       ``rotation_weight`` m/rad);
    3. ``V_WNext``: the point's velocity, the path's (one rollout sample per tick) plus what
       the goal's motion adds (``DctPrimitive.goal_sensitivity`` times the goal's rate), as a
       twist [w; v] (rad/s, m/s).

    ``control_point`` is ``[j, coordinates (6), eta]``.
    """

    def __init__(self, *, primitive, period_s, plant, frame_E, etas, limits,
                 rotation_weight=0.0, max_eta_steps=2, max_lag_m=0.03, eta_hold_ticks=0,
                 confident_sigma_m=0.0, confident_radius_m=0.0, kind="rotation_vector",
                 tol=1e-9):
        super().__init__()
        self._primitive = primitive
        self._period = float(period_s)
        self._plant = plant
        self._frame_E = frame_E
        self._etas = np.sort(np.asarray(etas, dtype=float))
        self._limits = limits
        self._weight = float(rotation_weight)
        self._max_steps = int(max_eta_steps)
        self._max_lag = float(max_lag_m)
        if int(eta_hold_ticks) != eta_hold_ticks or eta_hold_ticks < 0:
            raise ValueError(f"eta_hold_ticks {eta_hold_ticks!r}: must be an integer >= 0")
        self._hold = int(eta_hold_ticks)
        if not confident_sigma_m >= 0:
            raise ValueError(f"confident_sigma_m {confident_sigma_m!r}: must be >= 0")
        self._confident_sigma = float(confident_sigma_m)
        if not confident_radius_m >= 0:
            raise ValueError(f"confident_radius_m {confident_radius_m!r}: must be >= 0")
        self._confident_radius = float(confident_radius_m)
        self._kind = kind
        self._tol = tol
        # Rollout time per tick: one sample of the demonstration's step per control period.
        self._rate = primitive.dt / self._period
        for eta in self._etas:
            primitive.prepare(eta)
        self._sensitivity = {eta: primitive.goal_sensitivity(eta)[:, 0] for eta in self._etas}
        nq = plant.num_positions()
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._goal_velocity_port = self.DeclareVectorInputPort("V_WGoal", 6)
        self._pose_port = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * nq)
        self._sigma_port = (self.DeclareVectorInputPort("sigma_WGoal", 6)
                            if self._confident_sigma > 0 else None)
        self._start_index = self.DeclareAbstractState(Value(RigidTransform()))
        # [j, coordinates (6), index of eta in the grid]; j = -1 before the first tick.
        self._state_index = self.DeclareDiscreteState(
            np.concatenate([[-1.0], np.zeros(6), [len(self._etas) - 1]])
        )
        # Ticks in a row the choice asked for a faster eta than the one taken.
        self._faster_index = self.DeclareDiscreteState(1)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._latch_start)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._commit)
        self.DeclareAbstractOutputPort(
            "X_WNext", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareVectorOutputPort("V_WNext", 6, self._calc_velocity)
        self.DeclareVectorOutputPort("control_point", 8, self._calc_control_point)
        # The tick, computed once for the update and both outputs. Like the (time, committed
        # state) memo it replaces, it is recomputed when the time or the committed state
        # changes: the inputs are not prerequisites.
        self._tick_entry = self.DeclareCacheEntry(
            description="tick",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_tick),
            prerequisites_of_calc={
                self.time_ticket(),
                self.discrete_state_ticket(self._state_index),
                self.discrete_state_ticket(self._faster_index),
            },
        )
        self._plant_scratch = declare_scratch_plant_context(self, plant)

    def _latch_start(self, context, state):
        state.get_mutable_abstract_state(self._start_index).set_value(
            self._pose_port.Eval(context)
        )

    def _pose_of(self, R_WStart):
        """coordinates -> X_W (a shared RigidTransform: do not modify), memoized: a tick
        asks for the control point's pose several times."""
        memo = {}

        def pose_of(q):
            q = np.asarray(q, dtype=float)
            key = q.tobytes()
            X = memo.get(key)
            if X is None:
                X = memo[key] = coordinates_to_pose(q, R_ref=R_WStart, kind=self._kind)
            return X

        return pose_of

    def _select(self, X, goal, state):
        if state[0] < 0:
            return 0
        return select_control_point(
            X, goal, state[1:7], int(state[0]), tol=self._tol,
            rotation_weight=self._weight, kind=self._kind,
        )

    def _tick(self, context):
        """(k, coordinates (6), eta index, X_WNext, V_WNext) of this tick (cached)."""
        return self._tick_entry.Eval(context)

    def _calc_tick(self, context, value):
        state = context.get_discrete_state(self._state_index).get_value()
        X_WStart = context.get_abstract_state(self._start_index).get_value()
        R_WStart = X_WStart.rotation()
        pose_of = self._pose_of(R_WStart)
        start = pose_to_coordinates(X_WStart, R_ref=R_WStart, kind=self._kind)
        X_WGoal = self._goal_port.Eval(context)
        goal = pose_to_coordinates(X_WGoal, R_ref=R_WStart, kind=self._kind)
        V_goal = self._goal_velocity_port.Eval(context)
        # The goal's coordinate rate, by a difference of the goal moved at its twist.
        h = 1e-3
        X_goal_h = RigidTransform(
            RotationMatrix(rotation_from_vector(V_goal[:3] * h)).multiply(X_WGoal.rotation()),
            X_WGoal.translation() + V_goal[3:] * h,
        )
        goal_rate = (pose_to_coordinates(X_goal_h, R_ref=R_WStart, kind=self._kind) - goal) / h

        i_eta = int(state[7])
        faster = int(context.get_discrete_state(self._faster_index).get_value()[0])
        progress = 1.0
        # Rollouts and rule points of this tick, by eta: eta often stays where it was.
        paths = {}
        if len(self._etas) > 1 and state[0] >= 0:
            i_chosen, progress = self._choose_eta_index(
                context, start, goal, goal_rate, state, i_eta, pose_of, paths)
            if state[0] > 0 and i_chosen < i_eta and not self._goal_confident(context, X_WGoal):
                i_chosen = i_eta
            # The first choice is free.
            i_eta, faster = (self._held(i_eta, i_chosen, faster) if state[0] > 0
                             else (i_chosen, 0))
        eta = self._etas[i_eta]
        X, V, k = self._path(start, goal, eta, state, paths)
        if state[0] >= 0:
            # The path's velocity only as far as the point really moves along it: the rule
            # holds it back while the goal moves away, and then the feed-forward must not
            # carry the gripper ahead of it.
            progress = self._progress(X, k, state[1:7], lower=0.0)
        q_rate = progress * V[k] * self._rate + self._sensitivity[eta][k] * goal_rate
        V_next = coordinate_rate_to_twist(pose_of, X[k], q_rate)
        value.set_value((k, X[k].copy(), i_eta, pose_of(X[k]), V_next, faster))

    def _goal_confident(self, context, X_WGoal):
        """False while the goal estimate's position sigma is above ``confident_sigma_m`` (or
        not yet known) and the gripper is within ``confident_radius_m`` of ``X_WGoal``; True
        when the rule is off."""
        if self._sigma_port is None:
            return True
        if self._confident_radius > 0:
            p_WE = self._pose_port.Eval(context).translation()
            if np.linalg.norm(p_WE - X_WGoal.translation()) > self._confident_radius:
                return True
        sigma_p = self._sigma_port.Eval(context)[3:]
        return bool(np.all(sigma_p <= self._confident_sigma))

    def _held(self, i_eta, i_chosen, faster):
        """(eta index taken, faster count) for this tick's choice ``i_chosen`` against the
        previous index ``i_eta`` (``eta_hold_ticks``)."""
        if i_chosen >= i_eta or self._hold == 0:
            return i_chosen, 0
        faster += 1
        if faster < self._hold:
            return i_eta, faster
        return i_chosen, 0

    def _progress(self, X, k, previous, *, lower):
        """The share of the path's speed the point made this tick: its move from
        ``previous`` to X[k] against one sample step of the path there, clipped to
        [lower, 1]."""
        if len(X) < 2:
            return 1.0
        i = min(k, len(X) - 2)

        def distance(a, b):
            return np.linalg.norm(a[:3] - b[:3]) + self._weight * np.linalg.norm(a[3:] - b[3:])

        step = distance(X[i + 1], X[i])
        if step <= 1e-12:
            return 1.0
        return float(np.clip(distance(X[k], previous) / step, lower, 1.0))

    def _path(self, start, goal, eta, state, paths):
        """(X, V, k): the trajectory at ``eta`` and the rule's point on it, memoized in
        ``paths`` for this tick."""
        if eta not in paths:
            X, V = self._primitive.rollout(start, goal, eta, return_velocity=True)
            paths[eta] = (X, V, self._select(X, goal, state))
        return paths[eta]

    def _choose_eta_index(self, context, start, goal, goal_rate, state, i_eta, pose_of, paths):
        eta_ref = self._etas[i_eta]
        X, V, k = self._path(start, goal, eta_ref, state, paths)
        k1 = min(k + 1, len(X) - 1)
        V_path = coordinate_rate_to_twist(pose_of, X[k], V[k] * self._rate)
        A_path = (coordinate_rate_to_twist(pose_of, X[k1], V[k1] * self._rate) - V_path) / (
            self._period
        )
        V_goal = coordinate_rate_to_twist(
            pose_of, X[k], self._sensitivity[eta_ref][k] * goal_rate
        )
        progress = self._progress(X, k, state[1:7], lower=0.1)
        steps = np.diff(X[k:, :3], axis=0)
        remaining = float(np.sum(np.linalg.norm(steps, axis=1)))
        if self._weight > 0:
            remaining += self._weight * float(np.sum(np.linalg.norm(np.diff(X[k:, 3:], axis=0),
                                                                    axis=1)))
        q = self._state_port.Eval(context)[: self._plant.num_positions()]
        plant_context = self._plant_scratch.Eval(context)
        self._plant.SetPositions(plant_context, q)
        J = grasp_jacobian(self._plant, plant_context, self._frame_E)
        # The gripper lagging the control point (the arm cannot follow, e.g. a long wrist
        # turn): no faster eta until it caught up, so that the feedback does not cut the
        # corner of a demonstrated detour.
        X_WE = self._pose_port.Eval(context)
        R_WE = X_WE.rotation().matrix()
        X_cp = pose_of(state[1:7])
        lag = np.linalg.norm(X_WE.translation() - X_cp.translation())
        if self._weight > 0:
            lag += self._weight * RotationMatrix(R_WE.T @ X_cp.rotation().matrix()).ToAngleAxis(
            ).angle()
        if state[0] <= 0:  # The first choice is free.
            lo, hi = 0, len(self._etas) - 1
        elif lag > self._max_lag:
            return min(i_eta + 1, len(self._etas) - 1), progress
        else:
            lo = max(0, i_eta - self._max_steps)
            hi = min(len(self._etas) - 1, i_eta + self._max_steps)
        eta = choose_eta(
            etas=self._etas[lo:hi + 1], eta_ref=eta_ref, J=J, V_path=V_path, A_path=A_path,
            V_goal=V_goal, remaining_length=remaining, limits=self._limits, progress=progress,
        )
        return int(np.argmin(np.abs(self._etas - eta))), progress

    def _commit(self, context, discrete_state):
        k, x, i_eta, _, _, faster = self._tick(context)
        discrete_state.set_value(self._state_index, np.concatenate([[k], x, [i_eta]]))
        discrete_state.set_value(self._faster_index, [faster])

    def _calc_pose(self, context, output):
        output.set_value(self._tick(context)[3])

    def _calc_velocity(self, context, output):
        output.SetFromVector(self._tick(context)[4])

    def _calc_control_point(self, context, output):
        state = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(np.concatenate([state[:7], [self._etas[int(state[7])]]]))
