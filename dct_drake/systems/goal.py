"""The grasp goal: the target pose composed with the grasp offset."""

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from dct_drake.systems.sensing import pose_to_vector


class GraspGoal(LeafSystem):
    """``X_WGoal = X_WT * X_TG``: where the grasp frame must be for a given target pose.

    .. pydrake_system::

        name: GraspGoal
        input_ports:
        - X_WT
        output_ports:
        - X_WGoal
        - X_WGoal_vector

    ``X_WGoal_vector`` is the same pose as 12 numbers (``sensing.pose_to_vector``), for
    loggers.
    """

    def __init__(self, *, X_TG):
        super().__init__()
        self._X_TG = X_TG
        self._target = self.DeclareAbstractInputPort("X_WT", Value(RigidTransform()))
        self.DeclareAbstractOutputPort(
            "X_WGoal", lambda: Value(RigidTransform()), self._calc_goal
        )
        self.DeclareVectorOutputPort("X_WGoal_vector", 12, self._calc_vector)

    def _calc_goal(self, context, output):
        output.set_value(self._target.Eval(context).multiply(self._X_TG))

    def _calc_vector(self, context, output):
        X_WGoal = self._target.Eval(context).multiply(self._X_TG)
        output.SetFromVector(pose_to_vector(X_WGoal))
