"""Generalized trajectories: one rollout of the primitive from the start pose to a goal pose.

Pose coordinates are those of ``dct_drake.poses`` (position, then orientation relative to the
start rotation), so the start is always ``[p_WStart, 0, 0, 0]`` in rotation-vector mode.
"""

from dataclasses import dataclass

import numpy as np

from dct_drake.poses import coordinates_to_pose, pose_to_coordinates


@dataclass(frozen=True)
class GeneralizedTrajectory:
    """The i-th generalized trajectory GT_i of the paper."""

    coordinates: np.ndarray
    """(m, 6) pose coordinates, one sample every demonstration time step."""
    goal: np.ndarray
    """(6,) coordinates of the goal pose P_g."""
    R_WStart: np.ndarray
    """(3, 3) start rotation that the orientation coordinates are relative to."""
    kind: str = "rotation_vector"
    """Orientation coordinates, see ``dct_drake.poses``."""

    def pose(self, coordinates):
        """The RigidTransform X_WP of one (6,) coordinate vector of this trajectory."""
        return coordinates_to_pose(coordinates, R_ref=self.R_WStart, kind=self.kind)


def roll_generalized_trajectory(primitive, X_WStart, X_WGoal, *, eta=None, kind="rotation_vector"):
    """Rolls ``primitive`` out from ``X_WStart`` toward ``X_WGoal`` (both RigidTransform)."""
    R_WStart = X_WStart.rotation().matrix()
    start = pose_to_coordinates(X_WStart, R_ref=R_WStart, kind=kind)
    goal = pose_to_coordinates(X_WGoal, R_ref=R_WStart, kind=kind)
    coordinates = primitive.rollout(start, goal, eta=eta)
    return GeneralizedTrajectory(
        coordinates=coordinates, goal=goal, R_WStart=R_WStart, kind=kind
    )
