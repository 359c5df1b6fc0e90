"""The dynamic constrained trajectory as Drake systems: generator and control-point selector."""

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from dct_drake.poses import coordinates_to_pose, pose_to_coordinates
from dct_drake.selector import select_control_point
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
        self._last_selection = (None, None, None)
        self._trajectory_port = self.DeclareAbstractInputPort(
            "trajectory", Value[object]()
        )
        self._state_index = self.DeclareDiscreteState(np.concatenate([[-1.0], np.zeros(6)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._commit)
        self.DeclareAbstractOutputPort(
            "X_WNext", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareStateOutputPort("control_point", self._state_index)

    def _select(self, context):
        trajectory = self._trajectory_port.Eval(context)
        state = context.get_discrete_state(self._state_index).get_value()
        # The tick's update and both outputs ask for the same pick; compute it once.
        key = (id(trajectory), state.tobytes())
        cached_trajectory, cached_key, k = self._last_selection
        if cached_trajectory is trajectory and cached_key == key:
            return trajectory, k
        if state[0] < 0:
            k = 0
        else:
            k = select_control_point(
                trajectory.coordinates, trajectory.goal, state[1:], int(state[0]), tol=self._tol
            )
        self._last_selection = (trajectory, key, k)
        return trajectory, k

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
