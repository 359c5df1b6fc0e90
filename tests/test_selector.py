import numpy as np
import pytest

from dct_drake.selector import ConstraintPointSelector, select_control_point

N = 200
START = np.array([0.45, 0.0, 0.43])


def _line(goal, n=N, start=START):
    """n points from start to goal (both included), with 3 extra columns (orientation)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    p = start + s * (np.asarray(goal) - start)
    return np.hstack([p, s * np.array([0.1, -0.2, 0.3])])


def _curve(goal, n=N, start=START):
    """A minimum-jerk-timed arc from start to goal that bulges 0.05 m sideways; its distance
    to the goal decreases along it."""
    tau = np.linspace(0.0, 1.0, n)
    s = (tau**3 * (10 - 15 * tau + 6 * tau**2))[:, None]
    p = start + s * (np.asarray(goal) - start)
    p[:, 1] += 0.05 * np.sin(np.pi * s[:, 0])
    return p


def _distance(point, goal):
    return np.linalg.norm(np.asarray(point)[:3] - np.asarray(goal)[:3])


def test_static_goal_advances_one_sample_per_tick_and_reaches_the_end():
    goal = np.array([0.6, 0.05, 0.18])
    for make in (_line, _curve):
        trajectory = make(goal)
        selector = ConstraintPointSelector()
        selector.reset(trajectory)
        indices = [selector.index]
        for _ in range(N + 20):
            selector.step(trajectory, goal)
            indices.append(selector.index)
        steps = np.diff(indices)
        assert np.all(steps[: N - 1] == 1)
        assert np.all(steps[N - 1:] == 0)
        assert selector.index == N - 1
        np.testing.assert_array_equal(selector.current, trajectory[-1])


def test_static_goal_is_reached_despite_rounding():
    # Points 1e-12 m apart near the goal: the literal strict rule can stall there; the
    # tolerance makes such a sub-tolerance step not count, and the next real step is taken.
    goal = np.zeros(3)
    d = np.concatenate([np.linspace(0.3, 0.01, 50), [0.01 - 1e-12], np.linspace(0.009, 0, 10)])
    trajectory = np.column_stack([d, np.zeros_like(d), np.zeros_like(d)])
    selector = ConstraintPointSelector()
    selector.reset(trajectory)
    for _ in range(len(d) + 5):
        selector.step(trajectory, goal)
    assert selector.index == len(d) - 1
    # The near-duplicate point (index 50) was skipped: from 49 the next pick is 51.
    assert select_control_point(trajectory, goal, trajectory[49], 49) == 51


def test_rerolled_static_goal_advances_despite_rounding_noise():
    # Each tick re-rolls "the same" trajectory with 1e-13 m of rounding noise. With the
    # tolerance the index still advances by one a tick; with the literal strict rule
    # (tol = 0) the candidate k = j often looks closer by noise alone and the point stalls.
    goal = np.array([0.6, 0.05, 0.18])
    base = _curve(goal)
    final_index = {}
    for tol in (1e-9, 0.0):
        rng = np.random.default_rng(0)
        selector = ConstraintPointSelector(tol=tol)
        selector.reset(base)
        for _ in range(N - 1):
            selector.step(base + rng.normal(scale=1e-13, size=base.shape), goal)
        final_index[tol] = selector.index
    assert final_index[1e-9] == N - 1
    assert final_index[0.0] < N - 20


@pytest.mark.parametrize("seed", range(20))
def test_random_goal_walk_gives_monotone_distance_then_converges(seed):
    rng = np.random.default_rng(seed)
    goal = np.array([0.6, 0.05, 0.18])
    make = _line if seed % 2 else _curve
    selector = ConstraintPointSelector()
    selector.reset(make(goal))
    for _ in range(100):
        goal = goal + rng.normal(scale=0.004, size=3)
        trajectory = make(goal)
        previous = selector.current
        point = selector.step(trajectory, goal)
        if selector.index < N - 1:
            # Strictly closer to this tick's goal than the previous control point.
            assert _distance(point, goal) < _distance(previous, goal) - 1e-9
    # The goal stops: the control points converge onto it.
    trajectory = make(goal)
    for _ in range(N):
        selector.step(trajectory, goal)
    assert selector.index == N - 1
    assert _distance(selector.current, goal) < 1e-12


def test_goal_jump_toward_start_moves_index_back():
    far_goal = np.array([0.75, 0.05, 0.10])
    selector = ConstraintPointSelector()
    selector.reset(_line(far_goal))
    for _ in range(190):
        selector.step(_line(far_goal), far_goal)
    assert selector.index == 190
    previous = selector.current  # 0.955 of the way to the far goal.
    near_goal = START + 0.5 * (far_goal - START)  # The goal jumps half-way back.
    trajectory = _line(near_goal)
    point = selector.step(trajectory, near_goal)
    # The old point is 0.4548 L from the near goal (L = |far_goal - START|); on the new line
    # (length L / 2) point k is (1 - k / 199) L / 2 away, closer from k = 19 on, and the
    # candidate 190 is closer: the search walks back to the first closer point.
    assert selector.index == 19
    assert _distance(point, near_goal) < _distance(previous, near_goal)
    assert _distance(trajectory[18], near_goal) >= _distance(previous, near_goal)
    # A smaller jump back, with the old point still short of the new goal, does not move the
    # index back: the new line's point 190 is farther than the old point.
    selector.reset(_line(far_goal), index=100)
    selector.step(_line(0.5 * (START + far_goal) + 0.3 * (far_goal - START)), far_goal)
    assert selector.index > 100


def test_current_closer_than_every_point_takes_the_last_point():
    goal = np.array([0.6, 0.05, 0.18])
    trajectory = _line(goal + [0.02, 0.0, 0.0])  # Ends 2 cm past the goal.
    current = goal + [0.001, 0.0, 0.0]
    assert select_control_point(trajectory, goal, current, 10) == N - 1
    # Also when the current point sits exactly on the goal.
    assert select_control_point(trajectory, goal, goal, 10) == N - 1


def test_start_index_beyond_the_end_is_clamped():
    goal = np.array([0.6, 0.05, 0.18])
    trajectory = _line(goal, n=50)
    # 1 um past point 20 toward the goal: point 20 is farther, point 21 closer.
    current = trajectory[20, :3] + 1e-6 * (goal - START) / np.linalg.norm(goal - START)
    # Every point is closer than far away START: the run of closer points is walked back.
    assert select_control_point(trajectory, goal, START + [0, 0, 0.1], 500) == 0
    # Candidate clamped to 49, which is closer: walk back to the first closer point, 21.
    assert select_control_point(trajectory, goal, current, 500) == 21


def test_non_monotone_trajectory_local_search_decides():
    # Distance to the goal along the trajectory: down, up (a detour), down again.
    d = np.array([1.0, 0.9, 0.8, 0.7, 0.75, 0.85, 0.95, 0.65, 0.5, 0.3, 0.1, 0.0])
    trajectory = np.column_stack([d, np.zeros_like(d), np.zeros_like(d)])
    goal = np.zeros(3)
    # From index 3 (d = 0.7), points 4..6 move away: jump forward to the first closer, 7.
    assert select_control_point(trajectory, goal, trajectory[3], 3) == 7
    # From index 5 with a current point at d = 0.78: candidate 5 is not closer, search forward
    # (not back to 3, which is closer too): first closer point ahead is 7.
    assert select_control_point(trajectory, goal, [0.78, 0, 0], 5) == 7
    # From index 4 with a current point at d = 0.9: candidate 4 (0.75) is closer, and so is 3;
    # the run of closer points starts at 2 (0.8), since 1 (0.9) is not closer.
    assert select_control_point(trajectory, goal, [0.9, 0, 0], 4) == 2
    # The walk from the start with the goal static never moves away from the goal.
    selector = ConstraintPointSelector()
    selector.reset(trajectory)
    visited = [0]
    while selector.index < len(d) - 1:
        selector.step(trajectory, goal)
        visited.append(selector.index)
    assert visited == [0, 1, 2, 3, 7, 8, 9, 10, 11]


def test_tolerance_parameter_and_bad_input():
    goal = np.zeros(3)
    d = np.array([0.3, 0.2, 0.1995, 0.1, 0.0])
    trajectory = np.column_stack([d, np.zeros_like(d), np.zeros_like(d)])
    assert select_control_point(trajectory, goal, trajectory[1], 1) == 2
    # With tol = 1 mm, the 0.5 mm step does not count as closer.
    assert select_control_point(trajectory, goal, trajectory[1], 1, tol=1e-3) == 3
    with pytest.raises(ValueError, match="tol"):
        ConstraintPointSelector(tol=-1.0)
    with pytest.raises(ValueError, match="trajectory"):
        select_control_point(np.zeros((5, 2)), goal, goal, 0)
    with pytest.raises(RuntimeError, match="reset"):
        ConstraintPointSelector().step(trajectory, goal)
