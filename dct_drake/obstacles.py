"""Moving obstacles: each scenario obstacle's pose over a trial, randomized per attempt.

An obstacle with ``motion`` segments (``ObstacleConfig.motion``) moves exactly as a target
would (``dct_drake.target_motion.TargetMotion`` evaluates both: translations add, rotations
act about the box centre in world axes). Its ``randomization`` is drawn from the trial seed
like the target's, from a random stream of its own (spawn key ``(OBSTACLE_SPAWN_KEY, i)``
for the i-th obstacle), so every method meets the same obstacle in the same attempt and the
target's draws do not change when obstacles are added.
"""

import numpy as np

from dct_drake.target_motion import randomized_script

OBSTACLE_SPAWN_KEY = 0x0B57AC
"""First entry of an obstacle's two-entry spawn key (the target's is 0x7A76E7)."""


def is_moving(obstacle):
    """Whether a scenario obstacle has motion segments."""
    return bool(obstacle.motion)


def obstacle_motion(obstacle, seed, index):
    """The ``TargetMotion`` of the ``index``-th scenario obstacle in the attempt ``seed``.

    With zero randomization it is the motion as written; a static obstacle's is constant.
    """
    rng = np.random.default_rng(
        np.random.SeedSequence(entropy=int(seed), spawn_key=(OBSTACLE_SPAWN_KEY, int(index)))
    )
    return randomized_script(obstacle.pose.GetDeterministicValue(), obstacle.motion,
                             size=obstacle.size, randomization=obstacle.randomization, rng=rng)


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
