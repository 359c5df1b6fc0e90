"""The obstacle coupling term's numpy core and the moving obstacles' motion (no Diagram)."""

import dataclasses as dc

import numpy as np
import pytest

from dct_drake.obstacle_coupling import (
    CouplingOffset,
    CouplingParams,
    ObstaclePair,
    coupling_acceleration,
    potential_acceleration,
    resting_detour,
    steering_acceleration,
)
from dct_drake.obstacles import moving_obstacle_motions, obstacle_motion, point_velocity
from dct_drake.scenario import MotionRandomization, ObstacleConfig, Rotate, Translate

P = CouplingParams()


def test_steering_turns_the_velocity_away_from_the_obstacle_most_near_zero_angle():
    """Hoffmann et al.'s term is perpendicular to v, points away from the obstacle's side, and
    peaks at phi = 1 / beta (its maximum over the angle)."""
    v = np.array([0.2, 0.0, 0.0])
    # Obstacle ahead and slightly to +y: the point is steered toward -y.
    phi = 0.3
    o = np.array([np.cos(phi), np.sin(phi), 0.0])
    a = steering_acceleration(v, o, 0.0, P)
    assert abs(a @ v) < 1e-12
    assert a[1] < 0 and abs(a[2]) < 1e-12
    expected = P.gamma * phi * np.exp(-P.beta * phi) * np.linalg.norm(v)
    assert np.linalg.norm(a) == pytest.approx(expected)
    angles = np.linspace(0.01, np.pi - 0.01, 400)
    norms = [np.linalg.norm(steering_acceleration(v, [np.cos(t), np.sin(t), 0], 0.0, P))
             for t in angles]
    assert angles[int(np.argmax(norms))] == pytest.approx(1.0 / P.beta, abs=0.01)
    # The distance weight: 4 cm away, exp(-1) of the contact value.
    far = steering_acceleration(v, o, P.steering_length_m, P)
    assert np.linalg.norm(far) == pytest.approx(np.exp(-1) * expected)
    # No motion relative to the obstacle, or moving straight away: no steering.
    assert np.all(steering_acceleration(np.zeros(3), o, 0.0, P) == 0)
    assert np.all(steering_acceleration(-np.array([1.0, 0, 0]), [1.0, 0, 0], 0.0, P) == 0)


def test_potential_field_pushes_along_the_normal_and_vanishes_at_the_influence():
    n = np.array([0.0, 0.0, 1.0])
    a_near = potential_acceleration(0.01, n, P)
    a_far = potential_acceleration(0.05, n, P)
    # eta (1/d - 1/d0) / d^2: 2e-3 * 90 / 1e-4 = 1800; 2e-3 * 10 / 2.5e-3 = 8.
    assert a_near == pytest.approx([0, 0, 1800.0])
    assert a_far == pytest.approx([0, 0, 8.0])
    assert np.all(potential_acceleration(P.influence_m, n, P) == 0)
    # Floored in contact: finite, as at min_distance_m.
    assert np.all(potential_acceleration(-0.02, n, P) == potential_acceleration(0.005, n, P))


def test_coupling_sums_pairs_caps_the_norm_and_uses_the_relative_velocity():
    n = np.array([0.0, 1.0, 0.0])
    pair = ObstaclePair(distance=0.05, p_WR=np.zeros(3), n_W=n, v_WO=np.zeros(3))
    far = dc.replace(pair, distance=0.2)
    a = coupling_acceleration([pair, far], np.zeros(3), P)
    assert a == pytest.approx(potential_acceleration(0.05, n, P))
    close = dc.replace(pair, distance=0.006)
    assert np.linalg.norm(coupling_acceleration([close], np.zeros(3), P)) == pytest.approx(
        P.max_acceleration)
    # A box (at -y) moving at the still point: the relative velocity steers it aside.
    moving = dc.replace(pair, v_WO=np.array([0.05, 0.3, 0.0]))
    a_moving = coupling_acceleration([moving], np.zeros(3), P)
    assert np.linalg.norm(a_moving - a) > 0.1
    assert coupling_acceleration([], np.ones(3), P) == pytest.approx(np.zeros(3))


def test_offset_follows_the_spring_damper_and_returns_to_zero():
    """A constant push C gives the static offset C / k; without it the offset decays (the
    primitive's k = 100, c = 20, m = 1 are critically damped)."""
    offset = CouplingOffset(k=100.0, c=20.0, m=1.0)
    C = np.array([0.0, 0.0, 3.0])
    for _ in range(300):
        delta, _ = offset.step(C, 0.01)
    assert delta == pytest.approx([0, 0, 0.03], abs=1e-4)
    for _ in range(300):
        delta, delta_dot = offset.step(np.zeros(3), 0.01)
    assert np.linalg.norm(delta) < 1e-4 and np.linalg.norm(delta_dot) < 1e-3
    # The cap on the offset, and a stiff light primitive stays stable (substeps).
    capped = CouplingOffset(k=100.0, c=20.0, m=1.0)
    for _ in range(300):
        delta, _ = capped.step(np.array([100.0, 0, 0]), 0.01)
    assert np.linalg.norm(delta) == pytest.approx(P.max_offset_m)
    stiff = CouplingOffset(k=1e4, c=200.0, m=0.01)
    for _ in range(100):
        delta, _ = stiff.step(np.array([0, 10.0, 0]), 0.01)
    assert delta == pytest.approx([0, 1e-3, 0], abs=1e-5)
    # A non-finite push is ignored.
    assert np.all(np.isfinite(stiff.step(np.array([np.nan, 0, 0]), 0.01)[0]))


def test_obstacle_motion_reuses_the_target_motion_and_its_own_random_stream():
    o = ObstacleConfig(name="box", size=np.full(3, 0.08),
                       motion=[Translate(t_start=0.0, t_end=2.0, velocity=np.array([0, 0.2, 0])),
                               Rotate(t_start=0.0, t_end=1.0,
                                      angular_velocity_deg=np.array([0, 0, 90.0]))])
    o.pose.translation = [0.5, -0.2, 0.3]
    m = obstacle_motion(o, seed=3, index=0)
    assert m.position(1.0) == pytest.approx([0.5, 0.0, 0.3])
    assert m.position(5.0) == pytest.approx([0.5, 0.2, 0.3])
    # The point 10 cm along +x of the centre turns at 90 deg/s about z: v = v_O + w x r.
    v = point_velocity(m, 0.5, m.position(0.5) + [0.1, 0, 0])
    assert v == pytest.approx([0, 0.2 + np.pi / 2 * 0.1, 0])
    # Randomized: the same seed replays, another seed differs, and index 1 has its own draws.
    o_r = dc.replace(o, randomization=MotionRandomization(speed_scale=0.2, time_shift_s=0.3,
                                                          initial_offset_m=0.02))
    a, b = obstacle_motion(o_r, 7, 0), obstacle_motion(o_r, 7, 0)
    assert a.position(1.3) == pytest.approx(b.position(1.3))
    assert not np.allclose(a.position(1.3), obstacle_motion(o_r, 8, 0).position(1.3))
    assert not np.allclose(a.position(1.3), obstacle_motion(o_r, 7, 1).position(1.3))
    static = dc.replace(o, motion=[])
    assert [x for x, _ in moving_obstacle_motions([static, o, static], 0)] == [o]


def test_a_box_moving_at_the_point_pushes_it_out_of_its_path_not_ahead_of_it():
    """A vertical rod (3 x 3 x 16 cm) sweeping +y at 0.4 m/s toward a point 1 cm behind its
    centre plane (x): the normal (+y) would chase the point along the rod's path; the push
    leaves it the short way, -x (6 cm with the 5 cm margin; up would take 11.5 cm)."""
    from dct_drake.obstacle_coupling import escape_direction, push_direction

    X_WO = np.hstack([np.eye(3), [[0.5], [-0.05], [0.3]]])
    half = np.array([0.015, 0.015, 0.08])
    p_WR = np.array([0.49, 0.0, 0.315])
    u = np.array([0.0, 1.0, 0.0])
    assert escape_direction(p_WR, X_WO, half, u, 0.05) == pytest.approx([-1, 0, 0])
    pair = ObstaclePair(distance=0.035, p_WR=p_WR, n_W=np.array([0.0, 1.0, 0.0]),
                        v_WO=0.4 * u, X_WO=X_WO, half_size=half)
    assert push_direction(pair, P) == pytest.approx([-1, 0, 0])
    # Moving away from the point: the plain normal; at rest: the plain normal.
    away = dc.replace(pair, v_WO=-0.4 * u)
    assert push_direction(away, P) == pytest.approx([0, 1, 0])
    still = dc.replace(pair, v_WO=np.zeros(3))
    assert push_direction(still, P) == pytest.approx([0, 1, 0])
    # The closing gap is met at its predicted distance: 3.5 cm - 0.4 m/s * 0.2 s < 0.5 cm.
    a = coupling_acceleration([pair], np.zeros(3), dc.replace(P, gamma=0.0))
    assert a == pytest.approx(P.max_acceleration * np.array([-1, 0, 0]))


def _box(yaw=0.0, centre=(0.48, 0.0, 0.31)):
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.column_stack([R, centre]), np.full(3, 0.04)


@pytest.mark.parametrize("yaw", [0.0, 0.3])
def test_resting_detour_climbs_then_crosses_a_box_in_the_way(yaw):
    # obstacle_moving_stop's box (8 cm at (0.48, 0, 0.31)) between the gripper at its front
    # face and a commanded point beyond it and below.
    X_WO, half = _box(yaw)
    margin = 0.04
    top = 0.31 + 0.04 + 1.2 * margin
    command = np.array([0.62, 0.0, 0.20])
    # Below the top: straight up from where the gripper is.
    p_WG = np.array([0.42, -0.01, 0.31])
    via = resting_detour(p_WG, command, X_WO, half, margin)
    np.testing.assert_allclose(via, [0.42, -0.01, top], atol=1e-12)
    # Up there: over the box, at that height, to its far side nearest the command.
    via = resting_detour(np.array([0.42, -0.01, top]), command, X_WO, half, margin)
    assert via[2] == pytest.approx(top)
    R, c = X_WO[:, :3], X_WO[:, 3]
    far = R.T @ (via - c)
    assert far[0] == pytest.approx(0.04 + 1.2 * margin)  # beyond the far face
    # From the via point the straight way to the command clears the box by the margin.
    assert resting_detour(via, command, X_WO, half, margin) is None


def test_resting_detour_leaves_a_clear_way_and_a_gripper_under_the_box_alone():
    X_WO, half = _box()
    # Passing beside the box by more than the margin: no detour.
    assert resting_detour([0.40, 0.10, 0.31], [0.60, 0.10, 0.20], X_WO, half, 0.04) is None
    # Under the box (its bottom at 0.27): climbing would cross it.
    assert resting_detour([0.48, 0.0, 0.18], [0.60, 0.0, 0.30], X_WO, half, 0.04) is None
