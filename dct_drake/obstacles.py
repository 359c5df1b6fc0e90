"""Moving obstacles: each scenario obstacle's pose over a trial, randomized per attempt.

An obstacle with ``motion`` segments (``ObstacleConfig.motion``) moves exactly as a target
would (``dct_drake.target_motion.TargetMotion`` evaluates both: translations add, rotations
act about the box centre in world axes). Its ``randomization`` is drawn from the trial seed
like the target's, from a random stream of its own (spawn key ``(OBSTACLE_SPAWN_KEY, i)``
for the i-th obstacle), so every method meets the same obstacle in the same attempt and the
target's draws do not change when obstacles are added.
"""

import numpy as np

from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.target_motion import TargetMotion, _scaled_segment

OBSTACLE_SPAWN_KEY = 0x0B57AC
"""First entry of an obstacle's two-entry spawn key (the target's is 0x7A76E7)."""


def is_moving(obstacle):
    """Whether a scenario obstacle has motion segments."""
    return bool(obstacle.motion)


def obstacle_motion(obstacle, seed, index):
    """The ``TargetMotion`` of the ``index``-th scenario obstacle in the attempt ``seed``.

    With zero randomization it is the motion as written; a static obstacle's is constant.
    """
    r = obstacle.randomization
    rng = np.random.default_rng(
        np.random.SeedSequence(entropy=int(seed), spawn_key=(OBSTACLE_SPAWN_KEY, int(index)))
    )
    # The same draw layout as the target's randomization.
    scale = 1.0 + r.speed_scale * rng.uniform(-1.0, 1.0)
    shift = r.time_shift_s * rng.uniform(-1.0, 1.0)
    offset = r.initial_offset_m * rng.uniform(-1.0, 1.0, 2)
    yaw = np.deg2rad(r.initial_yaw_deg) * rng.uniform(-1.0, 1.0)
    X_WO0 = obstacle.pose.GetDeterministicValue()
    X_WO0 = RigidTransform(
        RotationMatrix.MakeZRotation(yaw) @ X_WO0.rotation(),
        X_WO0.translation() + np.array([offset[0], offset[1], 0.0]),
    )
    segments = [_scaled_segment(s, scale, shift) for s in obstacle.motion]
    return TargetMotion(X_WO0, segments, size=obstacle.size)


def moving_obstacle_motions(obstacles, seed):
    """``[(obstacle, TargetMotion)]`` for the moving ones among ``obstacles``, in order."""
    return [
        (obstacle, obstacle_motion(obstacle, seed, i))
        for i, obstacle in enumerate(obstacles)
        if is_moving(obstacle)
    ]


def point_velocity(motion, t, p_W):
    """Velocity (m/s, world) at time t of the point of the moving box that is at ``p_W``:
    ``v_O + w x (p - p_O)``, right-sided as ``TargetMotion``'s."""
    p_WO = motion.position(t)
    return motion.velocity(t) + np.cross(motion.angular_velocity(t), np.asarray(p_W) - p_WO)
