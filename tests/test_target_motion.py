"""The scripted target's pose from superposed motion segments."""

import itertools

import numpy as np
import pytest

from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.scenario import Rotate, Sine, Step, TargetConfig, Translate
from dct_drake.target_motion import TargetMotion, box_corners

X_WT0 = RigidTransform([0.60, 0.05, 0.03])


def _angle_deg(R: RotationMatrix) -> float:
    return np.rad2deg(R.ToAngleAxis().angle())


def _mixed():
    """The mixed_disturbance example: translation, rotation, sine and step superposed."""
    return TargetMotion(X_WT0, [
        Translate(t_start=0.0, t_end=2.5, velocity=np.array([0.0, 0.04, 0.0])),
        Rotate(t_start=1.0, t_end=4.0, angular_velocity_deg=np.array([0.0, 0.0, 12.0])),
        Sine(t_start=0.0, t_end=5.0, amplitude=np.array([0.02, 0.0, 0.0]), frequency_hz=0.5),
        Step(t=3.0, translation=np.array([0.0, -0.03, 0.0])),
    ])


def test_box_corners():
    p_TK = box_corners([0.06, 0.04, 0.02])
    assert p_TK.shape == (8, 3)
    expected = {(sx * 0.03, sy * 0.02, sz * 0.01)
                for sx, sy, sz in itertools.product((-1, 1), repeat=3)}
    assert {tuple(p) for p in np.round(p_TK, 12)} == {tuple(np.round(e, 12)) for e in expected}


def test_static_target():
    motion = TargetMotion(X_WT0)
    assert motion.last_disturbance_time == 0.0
    for t in (0.0, 7.0):
        assert motion.pose(t).IsExactlyEqualTo(X_WT0)


def test_translate_integrates_velocity_over_its_window():
    motion = TargetMotion(X_WT0, [
        Translate(t_start=1.0, t_end=3.5, velocity=np.array([0.0, 0.04, 0.0]))])
    offsets = motion.positions([0.0, 1.0, 2.25, 3.5, 10.0]) - X_WT0.translation()
    np.testing.assert_allclose(offsets[:, 1], [0.0, 0.0, 0.05, 0.10, 0.10], atol=1e-15)
    np.testing.assert_allclose(offsets[:, [0, 2]], 0.0, atol=1e-15)
    np.testing.assert_allclose(motion.velocity(2.0), [0.0, 0.04, 0.0])
    np.testing.assert_allclose(motion.velocity(3.5), 0.0)  # windows are half-open
    assert motion.last_disturbance_time == 3.5


def test_step_jumps_at_its_time():
    motion = TargetMotion(X_WT0, [Step(t=3.0, translation=np.array([0.0, -0.03, 0.0]))])
    before, at, after = motion.positions([3.0 - 1e-9, 3.0, 3.0 + 1e-9])
    np.testing.assert_allclose(before, X_WT0.translation(), atol=1e-15)
    np.testing.assert_allclose(at - before, [0.0, -0.03, 0.0], atol=1e-15)
    np.testing.assert_allclose(after, at, atol=1e-15)
    np.testing.assert_allclose(motion.velocity(3.0), 0.0)
    assert motion.last_disturbance_time == 3.0


def test_step_rotation():
    motion = TargetMotion(X_WT0, [Step(t=1.0, rotation_deg=np.array([0.0, 0.0, 10.0]))])
    assert _angle_deg(motion.rotation(0.999)) == pytest.approx(0.0, abs=1e-12)
    R = motion.rotation(1.0)
    assert _angle_deg(R) == pytest.approx(10.0)
    np.testing.assert_allclose(R.ToAngleAxis().axis(), [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(motion.position(2.0), X_WT0.translation())


def test_sine_is_held_after_its_window():
    A = np.array([0.0, 0.0, 0.02])
    # Stops a quarter period in, at the crest, so the held value is A.
    motion = TargetMotion(X_WT0, [Sine(t_start=1.0, t_end=1.5, amplitude=A, frequency_hz=0.5)])
    offsets = motion.positions([0.5, 1.0, 1.25, 1.5, 9.0]) - X_WT0.translation()
    np.testing.assert_allclose(
        offsets[:, 2], 0.02 * np.array([0.0, 0.0, np.sin(np.pi / 4), 1.0, 1.0]), atol=1e-15)
    np.testing.assert_allclose(motion.velocity(1.0), 2 * np.pi * 0.5 * A)
    np.testing.assert_allclose(motion.velocity(1.5), 0.0)
    assert motion.last_disturbance_time == 1.5


def test_rotate_about_the_target_origin():
    X_WT0_rotated = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), [0.6, 0.0, 0.03])
    motion = TargetMotion(X_WT0_rotated, [
        Rotate(t_start=1.0, t_end=4.0, angular_velocity_deg=np.array([0.0, 0.0, 12.0]))])
    assert _angle_deg(motion.rotation(2.5).multiply(X_WT0_rotated.rotation().inverse())) \
        == pytest.approx(18.0)
    R_delta = motion.rotation(6.0).multiply(X_WT0_rotated.rotation().inverse())
    assert _angle_deg(R_delta) == pytest.approx(36.0)  # 3 s at 12 deg/s
    np.testing.assert_allclose(R_delta.ToAngleAxis().axis(), [0.0, 0.0, 1.0], atol=1e-12)
    # Rotations never move the origin.
    np.testing.assert_allclose(motion.position(6.0), [0.6, 0.0, 0.03])
    np.testing.assert_allclose(motion.angular_velocity(2.0), [0.0, 0.0, np.deg2rad(12.0)])
    np.testing.assert_allclose(motion.angular_velocity(4.0), 0.0)


def test_rotates_compose_in_list_order_in_world_axes():
    about_x = Rotate(t_start=0.0, t_end=1.0, angular_velocity_deg=np.array([90.0, 0.0, 0.0]))
    about_z = Rotate(t_start=0.0, t_end=1.0, angular_velocity_deg=np.array([0.0, 0.0, 90.0]))
    R_WT0 = RotationMatrix(RollPitchYaw(0.1, 0.2, 0.3))
    X = RigidTransform(R_WT0, [0.6, 0.0, 0.03])
    R_x = RotationMatrix.MakeXRotation(np.pi / 2)
    R_z = RotationMatrix.MakeZRotation(np.pi / 2)
    xz = TargetMotion(X, [about_x, about_z]).rotation(2.0)
    zx = TargetMotion(X, [about_z, about_x]).rotation(2.0)
    np.testing.assert_allclose(xz.matrix(), (R_z @ R_x @ R_WT0).matrix(), atol=1e-12)
    np.testing.assert_allclose(zx.matrix(), (R_x @ R_z @ R_WT0).matrix(), atol=1e-12)
    assert np.max(np.abs(xz.matrix() - zx.matrix())) > 0.5


def test_superposition_of_the_mixed_example():
    motion = _mixed()
    p = motion.positions([2.0, 3.5, 15.0])
    # t = 2: 8 cm of drift in y; the sine is at a full period (zero).
    np.testing.assert_allclose(p[0], [0.60, 0.13, 0.03], atol=1e-12)
    # t = 3.5: drift done (10 cm), step applied (-3 cm), sine at its trough (-2 cm in x).
    np.testing.assert_allclose(p[1], [0.58, 0.12, 0.03], atol=1e-12)
    # Held after the last segment; the sine ends at a zero crossing.
    np.testing.assert_allclose(p[2], [0.60, 0.12, 0.03], atol=1e-12)
    assert _angle_deg(motion.rotation(2.5)) == pytest.approx(18.0)
    assert _angle_deg(motion.rotation(15.0)) == pytest.approx(36.0)
    assert motion.last_disturbance_time == 5.0
    # The vectorized and the pointwise forms agree.
    times = np.linspace(0.0, 6.0, 61)
    np.testing.assert_allclose(motion.positions(times),
                               np.array([motion.pose(t).translation() for t in times]))


def test_velocity_reversal_is_not_differentiable():
    v = np.array([0.05, 0.0, 0.0])
    motion = TargetMotion(X_WT0, [Translate(t_start=0.0, t_end=1.0, velocity=v),
                                  Translate(t_start=1.0, t_end=2.0, velocity=-v)])
    h = 1e-6
    p_before, p_turn, p_after, p_end = motion.positions([1.0 - h, 1.0, 1.0 + h, 2.0])
    np.testing.assert_allclose(p_turn - X_WT0.translation(), v, atol=1e-15)
    np.testing.assert_allclose(p_end, X_WT0.translation(), atol=1e-15)
    np.testing.assert_allclose((p_turn - p_before) / h, v, atol=1e-8)
    np.testing.assert_allclose((p_after - p_turn) / h, -v, atol=1e-8)
    np.testing.assert_allclose(motion.velocity(1.0 - h), v)
    np.testing.assert_allclose(motion.velocity(1.0), -v)


def test_velocities_match_finite_differences():
    # Overlapping rotations about different axes, so w is not the plain sum of the rates.
    motion = TargetMotion(X_WT0, [
        Rotate(t_start=0.0, t_end=3.0, angular_velocity_deg=np.array([30.0, 0.0, 0.0])),
        Rotate(t_start=0.5, t_end=3.0, angular_velocity_deg=np.array([0.0, 0.0, 45.0])),
        Sine(t_start=0.0, t_end=3.0, amplitude=np.array([0.01, 0.02, 0.0]), frequency_hz=0.7),
        Translate(t_start=0.0, t_end=3.0, velocity=np.array([0.0, 0.0, 0.01])),
    ])
    h = 1e-6
    for t in (0.7, 1.9):
        p0, p1 = motion.positions([t - h, t + h])
        np.testing.assert_allclose(motion.velocity(t), (p1 - p0) / (2 * h), atol=1e-8)
        R_delta = motion.rotation(t + h) @ motion.rotation(t - h).inverse()
        aa = R_delta.ToAngleAxis()
        w_fd = aa.axis() * aa.angle() / (2 * h)
        w = motion.angular_velocity(t)
        np.testing.assert_allclose(w, w_fd, atol=1e-6)
        assert np.linalg.norm(w - np.deg2rad([30.0, 0.0, 45.0])) > 0.05
        V = motion.spatial_velocity(t)
        np.testing.assert_allclose(V.rotational(), w)
        np.testing.assert_allclose(V.translational(), motion.velocity(t))


def test_keypoints_are_rigidly_attached():
    motion = TargetMotion(X_WT0, [*_mixed().segments,
                                  Step(t=4.5, rotation_deg=np.array([5.0, 0.0, 10.0]))])
    p_TK = box_corners([0.06, 0.06, 0.06])

    def pairwise(points):
        return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)

    for t in (0.0, 1.3, 3.0, 4.5, 12.0):
        p_WK = motion.keypoints_W(t)
        assert p_WK.shape == (8, 3)
        np.testing.assert_allclose(pairwise(p_WK), pairwise(p_TK), atol=1e-12)
        np.testing.assert_allclose(p_WK.mean(axis=0), motion.position(t), atol=1e-12)
        np.testing.assert_allclose(p_WK, motion.pose(t).multiply(p_TK.T).T, atol=1e-15)
    # Not trivially constant: the corners did move.
    assert np.max(np.abs(motion.keypoints_W(12.0) - motion.keypoints_W(0.0))) > 0.05


def test_custom_keypoints():
    motion = TargetMotion(X_WT0, [Translate(t_start=0.0, t_end=1.0,
                                            velocity=np.array([0.1, 0.0, 0.0]))],
                          p_TK=[[0.0, 0.0, 0.03]])
    np.testing.assert_allclose(motion.keypoints_W(2.0), [[0.70, 0.05, 0.06]], atol=1e-15)


def test_from_config():
    target = TargetConfig(
        initial_pose=Transform(translation=[0.6, 0.0, 0.03]),
        size=np.array([0.04, 0.06, 0.08]),
        motion=[Translate(t_start=0.0, t_end=2.0, velocity=np.array([0.0, 0.01, 0.0]))])
    motion = TargetMotion.from_config(target)
    np.testing.assert_allclose(motion.position(5.0), [0.6, 0.02, 0.03])
    np.testing.assert_allclose(np.abs(motion.p_TK).max(axis=0), [0.02, 0.03, 0.04])


def test_unsupported_segment():
    with pytest.raises(TypeError, match="unsupported motion segment"):
        TargetMotion(X_WT0, [{"t": 1.0}])


def test_randomized_motion_replays_per_seed_and_stays_within_its_bounds():
    import dataclasses

    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import MotionRandomization, load_scenario
    from dct_drake.target_motion import randomized_motion

    target = dataclasses.replace(
        load_scenario(scenarios_dir() / "mixed_disturbance.yaml").target,
        randomization=MotionRandomization(),
    )
    times = np.linspace(0.0, 8.0, 81)
    plain = TargetMotion.from_config(target)
    # No randomization: exactly the script.
    np.testing.assert_array_equal(randomized_motion(target, 3).positions(times),
                                  plain.positions(times))
    varied = dataclasses.replace(
        target,
        randomization=MotionRandomization(
            speed_scale=0.2, time_shift_s=0.3, initial_offset_m=0.01, initial_yaw_deg=10.0
        ),
    )
    a, b, c = (randomized_motion(varied, seed) for seed in (3, 3, 4))
    np.testing.assert_array_equal(a.positions(times), b.positions(times))
    assert np.abs(a.positions(times) - c.positions(times)).max() > 1e-4
    for seed in range(20):
        m = randomized_motion(varied, seed)
        p0 = m.initial_pose.translation()
        start = target.initial_pose.GetDeterministicValue().translation()
        assert np.all(np.abs(p0 - start)[:2] <= 0.01 + 1e-12) and p0[2] == start[2]
        # Timing shifts by at most 0.3 s; the disturbance still ends.
        assert abs(m.last_disturbance_time - plain.last_disturbance_time) <= 0.3 + 1e-12
        # The net drift scales by at most 20 %.
        drift = m.position(20.0) - p0
        drift_plain = plain.position(20.0) - plain.initial_pose.translation()
        assert np.linalg.norm(drift) <= 1.2 * np.linalg.norm(drift_plain) + 1e-12
