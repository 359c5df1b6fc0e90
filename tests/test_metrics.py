"""Metrics on synthetic signals whose answers are known in closed form."""

import json
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix

from dct_drake.metrics import (
    EXIT_CAUSE_WINDOW_S,
    GRASP_HOLD_S,
    METRICS_VERSION,
    SUCCESS_TOLERANCES,
    TrialLog,
    TrialMetrics,
    ape,
    approach_overshoot,
    band_exit_causes,
    band_exit_indices,
    compute_metrics,
    count_band_exits,
    count_upward_crossings,
    position_error_norm,
    position_errors,
    settling_time,
    split_error_change,
    target_contacts,
    tracking_error,
    tracking_window,
    window_mean,
)


def _rotation(theta, axis):
    axis = np.asarray(axis, dtype=float)
    return RotationMatrix(AngleAxis(theta, axis / np.linalg.norm(axis))).matrix()


def _make_log(t, p_WG, *, p_WGoal=None, R_WG=None, R_WGoal=None, **extras):
    n = len(t)
    identities = np.broadcast_to(np.eye(3), (n, 3, 3))
    if p_WGoal is None:
        p_WGoal = np.zeros((n, 3))
    return TrialLog(
        t=t,
        p_WG=p_WG,
        R_WG=identities if R_WG is None else R_WG,
        p_WGoal=p_WGoal,
        R_WGoal=identities if R_WGoal is None else R_WGoal,
        **extras,
    )


def _along_x(x):
    """Positions (n, 3) on the x axis."""
    p = np.zeros((len(x), 3))
    p[:, 0] = x
    return p


@pytest.mark.parametrize("theta", [0.0, 1e-4, 0.05, 0.7, 2.0, math.pi])
@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 0, 1], [1, -2, 0.5]])
def test_ape_matches_closed_form(theta, axis):
    R_e = _rotation(0.9, [0.3, 1.0, -0.2])  # Expected pose away from identity.
    R = R_e @ _rotation(theta, axis)
    assert ape(R_e, R) == pytest.approx(
        2 * math.sqrt(2) * abs(math.sin(theta / 2)), rel=1e-9, abs=1e-12
    )


def test_ape_is_vectorized_and_direction_independent():
    thetas = np.linspace(-3.0, 3.0, 7)
    R_e = np.stack([_rotation(0.3 * k, [0, 1, 1]) for k in range(7)])
    R = np.stack([R_e[k] @ _rotation(th, [1, 2, 3]) for k, th in enumerate(thetas)])
    expected = 2 * math.sqrt(2) * np.abs(np.sin(thetas / 2))
    np.testing.assert_allclose(ape(R_e, R), expected, rtol=1e-9, atol=1e-12)
    # Swapping expected and actual inverts E, which has the same angle.
    np.testing.assert_allclose(ape(R, R_e), expected, rtol=1e-9, atol=1e-12)


def test_position_errors_are_expected_minus_actual_per_axis():
    p_WG = np.array([[0.1, 0.2, 0.3], [1.0, 1.0, 1.0]])
    p_WGoal = np.array([[0.1, 0.25, 0.28], [1.003, 0.996, 1.0]])
    np.testing.assert_allclose(
        position_errors(p_WG, p_WGoal), [[0.0, 0.05, -0.02], [0.003, -0.004, 0.0]], atol=1e-15
    )
    np.testing.assert_allclose(
        position_error_norm(p_WG, p_WGoal), [math.hypot(0.05, 0.02), 0.005], rtol=1e-12
    )


def test_settling_time_of_exponential_approach_is_analytic_crossing():
    tau, e0, tol = 0.5, 0.2, 0.01
    t = np.arange(0.0, 5.0, 1e-3)
    error = e0 * np.exp(-t / tau)
    expected = tau * math.log(e0 / tol)  # 1.4979 s
    assert settling_time(t, error, tol) == pytest.approx(expected, abs=1e-5)
    # Starts inside: settled at the first sample; ends outside: never.
    assert settling_time(t + 2.0, 0.5 * tol * np.ones_like(t), tol) == 2.0
    assert settling_time(t, np.r_[error[:-1], 2 * tol], tol) == math.inf
    # Re-entering: the last crossing counts, not the first.
    bumped = error.copy()
    bumped[3000] = 0.05
    assert 3.0 < settling_time(t, bumped, tol) <= 3.001


def test_duration_is_later_of_position_and_orientation_crossings():
    t = np.arange(0.0, 6.0, 1e-3)
    tau_p, tau_R = 0.4, 0.8
    p_WG = _along_x(0.3 * np.exp(-t / tau_p))
    theta = 0.5 * np.exp(-t / tau_R)
    R_WG = np.stack([_rotation(th, [0, 1, 0]) for th in theta])
    log = _make_log(t, p_WG, R_WG=R_WG)
    metrics = compute_metrics(log, position_tolerance_m=0.01, orientation_tolerance=0.05)
    # APE = 2 sqrt(2) sin(theta / 2) reaches 0.05 at theta_c = 2 asin(0.05 / (2 sqrt(2))).
    theta_c = 2 * math.asin(0.05 / (2 * math.sqrt(2)))
    t_R = tau_R * math.log(0.5 / theta_c)
    t_p = tau_p * math.log(0.3 / 0.01)
    assert t_R > t_p
    assert metrics.duration_s == pytest.approx(t_R, abs=1e-4)
    assert metrics.settled and metrics.success
    # A tighter position tolerance makes the position crossing the later one.
    metrics = compute_metrics(log, position_tolerance_m=1e-4, orientation_tolerance=0.05)
    assert metrics.duration_s == pytest.approx(tau_p * math.log(0.3 / 1e-4), abs=1e-4)
    # Duration counts from the first sample.
    shifted = _make_log(t + 10.0, p_WG, R_WG=R_WG)
    assert compute_metrics(shifted).duration_s == pytest.approx(t_R, abs=1e-4)


def _band_signal():
    """Position error (m) on a 1 ms grid: 20 mm, then in/out of the 10 mm band with exits at
    2.0 s, 4.0 s and 6.0 s (the last inside samples are at 1.999, 3.999 and 5.999 s)."""
    t = np.arange(0.0, 8.0, 1e-3)
    levels = [(1.0, 0.020), (2.0, 0.005), (3.0, 0.015), (4.0, 0.005), (5.0, 0.015),
              (6.0, 0.005), (7.0, 0.012), (math.inf, 0.005)]
    error = np.empty_like(t)
    start = -math.inf
    for end, level in levels:
        error[(t >= start - 1e-9) & (t < end - 1e-9)] = level
        start = end
    return t, error


@pytest.mark.parametrize(
    "disturbance_end_s, expected",
    [
        (0.0, 3),  # Every exit after having been inside.
        (3.5, 2),  # The stay 3-4 s straddles the end: its exit at 4 s counts.
        (3.999, 2),  # Last inside sample exactly at the end still counts.
        (4.0, 1),  # Left the band while the disturbance still acted.
        (4.5, 1),
        (6.5, 0),
    ],
)
def test_band_exits_counted_after_disturbance_end(disturbance_end_s, expected):
    t, error = _band_signal()
    assert count_band_exits(t, error, 0.010, after_s=disturbance_end_s) == expected
    log = _make_log(t, _along_x(error))
    metrics = compute_metrics(log, disturbance_end_s=disturbance_end_s)
    assert metrics.band_exits_after_disturbance == expected
    # The paper's count covers the whole trial, whatever the disturbance window; the goal is
    # static, so the gripper left the band each time.
    assert metrics.overshoot_oscillation == 3
    assert (metrics.band_exits_controller, metrics.band_exits_target) == (3, 0)
    # The gripper starts at the goal's +x side: no approach pass beyond the goal.
    assert metrics.goal_passes == 0


def test_band_is_inclusive_and_never_inside_never_exits():
    t = np.arange(5) * 1.0
    assert count_band_exits(t, [0.02, 0.010, 0.0100001, 0.01, 0.03], 0.010) == 2
    assert count_band_exits(t, [0.02, 0.03, 0.02, 0.04, 0.05], 0.010) == 0


def test_upward_crossings_count_each_excursion_once():
    x = np.array([0.0, 2.0, 3.0, 2.0, 0.5, 1.0, 1.5, 0.0, 5.0])
    assert count_upward_crossings(x, 1.0) == 3  # [2, 3, 2], [1.5], [5]
    assert count_upward_crossings(np.full(4, 2.0), 1.0) == 0  # Starts above: no event.


def test_overshoot_passes_along_approach_direction():
    # Start at the origin, static goal 0.5 m along +y; excursions past the goal of 20 mm
    # (counts), 5 mm (inside the margin), 30 mm (counts), and a 50 mm sideways swing
    # (perpendicular to the approach: no pass, but a band exit).
    t = np.arange(0.0, 10.0, 1e-2)
    goal = np.array([0.0, 0.5, 0.0])
    past = np.interp(t, [0, 2, 3, 4, 5, 6, 7, 8, 10],
                     [-0.5, 0.02, -0.005, 0.005, 0.03, 0.0, 0.0, 0.0, 0.0])
    sideways = np.interp(t, [0, 6, 7, 8, 10], [0, 0, 0.05, 0, 0])
    p_WG = goal + np.outer(past, [0, 1, 0]) + np.outer(sideways, [0, 0, 1])
    p_WGoal = np.broadcast_to(goal, p_WG.shape)
    np.testing.assert_allclose(approach_overshoot(p_WG, p_WGoal), past, atol=1e-12)
    log = _make_log(t, p_WG, p_WGoal=p_WGoal)
    metrics = compute_metrics(log, disturbance_end_s=0.0)
    assert metrics.goal_passes == 2
    # The 20 mm pass, the 30 mm pass and the swing each leave the band; passes are not added.
    assert metrics.overshoot_oscillation == 3
    assert metrics.band_exits_controller == 3
    assert metrics.band_exits_after_disturbance == 3
    # Passes and whole-trial exits count whatever the disturbance window.
    metrics = compute_metrics(log, disturbance_end_s=100.0)
    assert (metrics.goal_passes, metrics.overshoot_oscillation) == (2, 3)
    assert metrics.band_exits_after_disturbance == 0


def test_overshoot_direction_uses_final_goal_of_moving_target():
    # The goal moves from x = 0.2 to x = 0.4 over 3 s; the gripper (starting at the origin)
    # runs 15 mm past the moving goal once, at 1.5 s, while still 85 mm short of the final goal.
    # Passing is measured against the goal of the same sample, along u = +x.
    t = np.linspace(0.0, 4.0, 401)
    goal_x = np.interp(t, [0, 3, 4], [0.2, 0.4, 0.4])
    offset = np.interp(t, [0, 1, 1.5, 2, 4], [-0.2, -0.05, 0.015, 0.0, 0.0])
    log = _make_log(t, _along_x(goal_x + offset), p_WGoal=_along_x(goal_x))
    assert compute_metrics(log).goal_passes == 1
    # A gripper that starts at the final goal has no approach direction.
    start_at_goal = _make_log(t[:3], _along_x([0.4, 0.5, 0.4]), p_WGoal=_along_x([0.4] * 3))
    np.testing.assert_array_equal(approach_overshoot(start_at_goal.p_WG,
                                                     start_at_goal.p_WGoal), 0.0)


def test_last_second_mean_error_in_mm():
    # |e| = 0.004 + 0.001 t (m) on a uniform grid to 8 s: the mean over [7, 8] is at t = 7.5.
    t = np.linspace(0.0, 8.0, 8001)
    e = 0.004 + 0.001 * t
    p_WG = np.stack([0.6 * e, -0.8 * e, 0.0 * e], axis=1)
    metrics = compute_metrics(_make_log(t, p_WG))
    assert metrics.position_error_mm == pytest.approx(11.5, rel=1e-9)
    np.testing.assert_allclose(metrics.position_error_xyz_mm, [6.9, 9.2, 0.0], rtol=1e-9)
    assert window_mean(t, e, window_s=2.0) == pytest.approx(0.011, rel=1e-9)
    # A log shorter than the window averages every sample.
    assert window_mean([0.0, 0.5], [1.0, 3.0]) == 2.0


def _settling_log(**extras):
    t = np.arange(0.0, 3.0, 1e-2)
    return _make_log(t, _along_x(0.1 * np.exp(-t / 0.3)), **extras)


def test_success_requires_settled_no_collision_no_target_loss():
    n = 300
    assert compute_metrics(_settling_log()).success
    flags = np.zeros(n, dtype=bool)
    assert compute_metrics(_settling_log(collision=flags, target_lost=False)).success
    flags[120] = True
    collided = compute_metrics(_settling_log(collision=flags))
    assert collided.settled and collided.collision and not collided.success
    lost = compute_metrics(_settling_log(target_lost=True))
    assert lost.settled and lost.target_lost and not lost.success
    # Settling at 0.69 s leaves 2.3 s of hold: enough for 2 s, not for 2.5 s.
    assert compute_metrics(_settling_log(), min_hold_s=2.0).success
    held_too_short = compute_metrics(_settling_log(), min_hold_s=2.5)
    assert not held_too_short.settled and not held_too_short.success
    assert held_too_short.duration_s == math.inf


def test_unsettled_trial_fails_and_serializes_duration_as_null():
    t = np.arange(0.0, 2.0, 1e-2)
    metrics = compute_metrics(_make_log(t, _along_x(0.05 + 0 * t)))
    assert not metrics.settled and not metrics.success
    assert metrics.duration_s == math.inf
    data = metrics.to_dict()
    assert data["duration_s"] is None
    assert TrialMetrics.from_dict(data) == metrics


def test_extras_and_json_round_trip():
    t = np.arange(0.0, 3.0, 1e-2)
    rng = np.random.default_rng(0)
    v_commanded = rng.uniform(-0.5, 0.5, (len(t), 7))
    v_commanded[17, 3] = -1.04
    v_measured = 0.9 * v_commanded
    log = _make_log(t, _along_x(0.1 * np.exp(-t / 0.3)), v_commanded=v_commanded,
                    v_measured=v_measured, wall_time_s=0.5)
    metrics = compute_metrics(log, scenario="static", method="dct", seed=np.int64(3),
                              disturbance_end_s=0.0)
    assert metrics.max_joint_speed_rad_s == pytest.approx(1.04)
    assert metrics.max_measured_joint_speed_rad_s == pytest.approx(0.936)
    assert metrics.realtime_factor == pytest.approx(2.99 / 0.5)
    data = metrics.to_dict()
    text = json.dumps(data, allow_nan=False)
    assert type(data["seed"]) is int and type(data["success"]) is bool
    assert TrialMetrics.from_dict(json.loads(text)) == metrics
    missing = compute_metrics(_make_log(t, _along_x(0 * t)))
    assert missing.max_joint_speed_rad_s is None and missing.realtime_factor is None


def test_bad_input_names_the_field():
    t = np.arange(4) * 0.1
    with pytest.raises(ValueError, match=r"TrialLog\.p_WG: expected shape \(4, 3\), got \(4, 2\)"):
        _make_log(t, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"TrialLog\.R_WGoal: expected shape"):
        _make_log(t, np.zeros((4, 3)), R_WGoal=np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match=r"TrialLog\.R_WG: not rotation matrices"):
        _make_log(t, np.zeros((4, 3)), R_WG=2 * np.broadcast_to(np.eye(3), (4, 3, 3)))
    with pytest.raises(ValueError, match=r"TrialLog\.t: times decrease"):
        _make_log(t[::-1], np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"TrialMetrics: unknown fields \['typo'\]"):
        TrialMetrics.from_dict({"typo": 1})
    with pytest.raises(TypeError, match="TrialLog"):
        compute_metrics({"t": t})


def test_goal_stepping_back_toward_the_gripper_is_not_an_overshoot():
    from dct_drake.metrics import count_gripper_passes

    n = 50
    # Approach along +x toward a goal at x = 0.5; the gripper holds at 0.495.
    p_WG = np.zeros((n, 3))
    p_WG[:, 0] = np.minimum(np.linspace(0.0, 1.5, n), 0.495)  # there by sample 17
    p_WGoal = np.tile([0.5, 0.0, 0.0], (n, 1))
    assert count_gripper_passes(p_WG, p_WGoal, 0.010) == 0
    # The target steps 3 cm back toward the start: the gripper is suddenly 25 mm "past".
    stepped = p_WGoal.copy()
    stepped[30:, 0] = 0.47
    assert count_gripper_passes(p_WG, stepped, 0.010) == 0
    # The gripper itself running 20 mm past the goal is one pass.
    overshooting = p_WG.copy()
    overshooting[40:45, 0] = 0.52
    assert count_gripper_passes(overshooting, p_WGoal, 0.010) == 1


# --- Whole-trial band exits and their causes. -----------------------------------------------


def test_whole_trial_exits_include_those_during_the_disturbance():
    # On a 10 ms grid the gripper rests at the origin; the goal steps to 30 mm at 1 s (during
    # the disturbance, which ends at 2 s) and back at 1.5 s, then again to 25 mm from 3 s to
    # 3.5 s (after it). The paper counts both; the post-disturbance count only the second.
    t = np.arange(0.0, 5.0, 0.01)
    goal_x = np.where((t >= 1.0 - 1e-9) & (t < 1.5 - 1e-9), 0.030, 0.0)
    goal_x = np.where((t >= 3.0 - 1e-9) & (t < 3.5 - 1e-9), 0.025, goal_x)
    log = _make_log(t, np.zeros((len(t), 3)), p_WGoal=_along_x(goal_x))
    np.testing.assert_array_equal(band_exit_indices(np.abs(goal_x), 0.010), [100, 300])
    metrics = compute_metrics(log, disturbance_end_s=2.0)
    assert metrics.overshoot_oscillation == 2
    assert metrics.band_exits_after_disturbance == 1
    # The gripper never moved: both exits are the target's.
    assert (metrics.band_exits_target, metrics.band_exits_controller) == (2, 0)
    # The goal stepped back onto a resting gripper: not a pass of the gripper.
    assert metrics.goal_passes == 0


def test_approach_from_outside_is_not_an_exit():
    t = np.arange(0.0, 3.0, 0.01)
    p_WG = _along_x(0.3 * np.exp(-t / 0.2))  # Enters the band at 0.2 ln 30 = 0.68 s.
    metrics = compute_metrics(_make_log(t, p_WG))
    assert metrics.overshoot_oscillation == 0
    # Starting inside and leaving is an exit (there is no approach to skip).
    leaving = _make_log(t, _along_x(np.minimum(0.02 * t, 0.05)))
    assert compute_metrics(leaving).overshoot_oscillation == 1


def test_error_change_split_is_exact_and_closed_form_on_a_line():
    rng = np.random.default_rng(7)
    p_WG = rng.normal(scale=0.02, size=(200, 3))
    p_WGoal = rng.normal(scale=0.02, size=(200, 3))
    T, C = split_error_change(p_WG, p_WGoal)
    np.testing.assert_allclose(T + C, np.diff(position_error_norm(p_WG, p_WGoal)), atol=1e-15)
    # Swapping the roles of goal and gripper swaps the shares (|e| is symmetric).
    T_swapped, C_swapped = split_error_change(p_WGoal, p_WG)
    np.testing.assert_allclose(T_swapped, C, atol=1e-15)
    np.testing.assert_allclose(C_swapped, T, atol=1e-15)
    # Goal ahead of the gripper on the x axis throughout: the goal's share is its own step,
    # the gripper's share minus its step (moving toward the goal lowers the error).
    goal_x = np.array([0.010, 0.013, 0.011, 0.020])
    gripper_x = np.array([0.000, 0.001, -0.002, 0.004])
    T, C = split_error_change(_along_x(gripper_x), _along_x(goal_x))
    np.testing.assert_allclose(T, np.diff(goal_x), atol=1e-15)
    np.testing.assert_allclose(C, -np.diff(gripper_x), atol=1e-15)


def _ramp_exit(goal_rate, gripper_rate):
    """Goal and gripper on the x axis, 5 mm apart at t = 0, moving apart from 0.5 s on at
    ``goal_rate`` (+x) and ``gripper_rate`` (-x) m/s; 1 ms grid to 2 s."""
    t = np.arange(0.0, 2.0, 1e-3)
    moving = np.maximum(t - 0.5, 0.0)
    goal_x = 0.005 + goal_rate * moving
    gripper_x = -gripper_rate * moving
    return t, _along_x(gripper_x), _along_x(goal_x)


@pytest.mark.parametrize(
    "goal_rate, gripper_rate, target_caused",
    [
        (0.05, 0.0, True),  # The target runs away from a resting gripper.
        (0.05, -0.02, True),  # ... from a gripper chasing it too slowly.
        (0.05, 0.01, True),  # Both move apart, the goal faster.
        (0.01, 0.05, False),  # Both move apart, the gripper faster.
        (0.0, 0.03, False),  # The gripper drifts off a static goal.
    ],
)
def test_exit_is_blamed_on_the_faster_mover(goal_rate, gripper_rate, target_caused):
    t, p_WG, p_WGoal = _ramp_exit(goal_rate, gripper_rate)
    k, caused = band_exit_causes(t, p_WG, p_WGoal, 0.010)
    # The gap grows at goal_rate + gripper_rate from 5 mm: it passes 10 mm at this time.
    t_exit = 0.5 + 0.005 / (goal_rate + gripper_rate)
    assert k.size == 1 and t[k[0]] == pytest.approx(t_exit, abs=1.01e-3)
    assert caused.tolist() == [target_caused]
    metrics = compute_metrics(_make_log(t, p_WG, p_WGoal=p_WGoal))
    assert metrics.overshoot_oscillation == 1
    assert metrics.band_exits_target == int(target_caused)
    assert metrics.band_exits_controller == int(not target_caused)


def test_exact_tie_blames_the_controller():
    # Dyadic positions make the shares exact: goal and gripper each move 2^-9 m apart from a
    # 2^-7 m gap in the one step that leaves the band.
    step = 2.0**-9
    goal_x = np.array([2.0**-7, 2.0**-7, 2.0**-7 + step])
    gripper_x = np.array([0.0, 0.0, -step])
    T, C = split_error_change(_along_x(gripper_x), _along_x(goal_x))
    assert T[-1] == C[-1] == step
    k, caused = band_exit_causes([0.0, 0.01, 0.02], _along_x(gripper_x), _along_x(goal_x), 0.010)
    assert k.tolist() == [2] and caused.tolist() == [False]


def test_exit_cause_looks_only_at_the_window_before_the_exit():
    # The gripper drifts off a static goal from 0 to 8 mm over 0 - 1 s and stops; at 1.5 s the
    # goal moves away at 50 mm/s and the band is left at 1.54 s. Within the default 0.1 s the
    # gripper is still: the target's doing. A 1 s window also sees the gripper's drift (8 mm
    # against the goal's 2 mm) and blames the controller.
    t = np.arange(0.0, 2.0, 1e-3)
    p_WG = _along_x(-np.interp(t, [0.0, 1.0, 2.0], [0.0, 0.008, 0.008]))
    p_WGoal = _along_x(0.05 * np.maximum(t - 1.5, 0.0))
    log = _make_log(t, p_WG, p_WGoal=p_WGoal)
    assert EXIT_CAUSE_WINDOW_S == 0.1
    assert compute_metrics(log).band_exits_target == 1
    assert compute_metrics(log, exit_cause_window_s=1.0).band_exits_controller == 1


def test_exit_cause_window_stops_at_the_entry_into_the_band():
    # The goal comes 45 mm toward a resting gripper (from 50 to 5 mm, entering the band at
    # 0.89 s); at 2 s it leaves at 20 mm/s while the gripper chases it at 5 mm/s, and the band
    # is left at 2.333 s. Over the stay the goal's share is -5 + 6.7 mm against the gripper's
    # -1.7 mm: the target's doing. A window reaching back to the start would credit the goal
    # with -38 mm and blame the controller.
    t = np.arange(0.0, 3.0, 1e-3)
    goal_x = np.interp(t, [0.0, 1.0, 2.0, 3.0], [0.050, 0.005, 0.005, 0.025])
    gripper_x = 0.005 * np.maximum(t - 2.0, 0.0)
    p_WG, p_WGoal = _along_x(gripper_x), _along_x(goal_x)
    k, caused = band_exit_causes(t, p_WG, p_WGoal, 0.010, window_s=100.0)
    assert k.size == 1 and t[k[0]] == pytest.approx(2.334, abs=1e-9)
    assert caused.tolist() == [True]
    T, C = split_error_change(p_WG, p_WGoal)
    assert T[: k[0]].sum() == pytest.approx(-0.045 + 0.02 / 3, abs=2e-5)
    assert T[: k[0]].sum() < C[: k[0]].sum()


# --- Grasp hold. -----------------------------------------------------------------------------


def _hold_log(held_s, *, t_end=3.0):
    """A 1 ms log to ``t_end`` whose error falls linearly through the 10 mm band edge at
    ``t_end - held_s`` (0.1 m/s, from 20 mm to 0), so the interpolated crossing is exact."""
    t = np.linspace(0.0, t_end, int(round(t_end * 1e3)) + 1)
    error = np.clip(0.010 + 0.1 * ((t_end - held_s) - t), 0.0, 0.020)
    return _make_log(t, _along_x(error))


@pytest.mark.parametrize("held_s, success", [(0.49, False), (0.51, True), (2.0, True)])
def test_success_requires_the_grasp_hold(held_s, success):
    log = _hold_log(held_s)
    metrics = compute_metrics(log)
    assert GRASP_HOLD_S == 0.5 and metrics.grasp_hold_s == 0.5
    # Settled either way, with the settling time as defined (from the first sample).
    assert metrics.settled
    assert metrics.duration_s == pytest.approx(3.0 - held_s, abs=1e-9)
    assert metrics.held_s == pytest.approx(held_s, abs=1e-9)
    assert metrics.grasp_held is success and metrics.success is success
    # The hold is a parameter: 0.4 s lets the 0.49 s hold through, 3 s none.
    assert compute_metrics(log, grasp_hold_s=0.4).success
    assert not compute_metrics(log, grasp_hold_s=3.0).success


def test_grasp_hold_counts_from_the_later_of_position_and_orientation():
    # Position inside from 1 s, the APE (a 0.1 rad tilt, APE a = 0.141) only after 2.7 s: the
    # crossing interpolates (a - 0.05) / a of the step after the last tilted sample at 2.7 s.
    t = np.linspace(0.0, 3.0, 3001)
    p_WG = _along_x(np.where(t < 1.0, 0.02, 0.0))
    tilt = np.where(t < 2.7 + 1e-9, 0.1, 0.0)
    R_WG = np.stack([_rotation(th, [1, 0, 0]) for th in tilt])
    metrics = compute_metrics(_make_log(t, p_WG, R_WG=R_WG))
    a = 2 * math.sqrt(2) * math.sin(0.05)
    assert metrics.held_s == pytest.approx(0.3 - (a - 0.05) / a * 1e-3, abs=1e-9)
    assert metrics.settled and not metrics.grasp_held and not metrics.success


def test_unsettled_trial_holds_nothing():
    t = np.arange(0.0, 2.0, 1e-2)
    metrics = compute_metrics(_make_log(t, _along_x(0.05 + 0 * t)), grasp_hold_s=0.0)
    assert metrics.held_s == 0.0 and not metrics.grasp_held and not metrics.success


def test_bad_hold_and_window_parameters_are_named():
    log = _settling_log()
    with pytest.raises(ValueError, match="grasp_hold_s must be finite and >= 0, got -0.1"):
        compute_metrics(log, grasp_hold_s=-0.1)
    with pytest.raises(ValueError, match="exit_cause_window_s"):
        compute_metrics(log, exit_cause_window_s=math.nan)


def test_grasp_hold_is_a_scenario_field():
    from dct_drake.scenario import ScenarioError, load_scenario
    from dct_drake.models import scenarios_dir

    path = scenarios_dir() / "mixed_disturbance.yaml"
    assert load_scenario(path).success.grasp_hold_s == GRASP_HOLD_S
    longer = load_scenario(path, overrides="{success: {grasp_hold_s: 1.5}}")
    assert longer.success.grasp_hold_s == 1.5
    with pytest.raises(ScenarioError, match=r"success\.grasp_hold_s"):
        load_scenario(path, overrides="{success: {grasp_hold_s: -1.0}}")


# --- Contact with the target. -----------------------------------------------------------------


def _contact_log(error_m, *, gripper_contact=None, arm_contact=None, R_WG=None):
    """A 3 s log on a 10 ms grid with the position error ``error_m`` (m, per sample or one
    value from 0.5 s on, 50 mm before), the gripper's and the arm's clearance 50 mm except
    touching (-1 mm, 0 mm) on the given sample slices."""
    t = np.arange(0.0, 3.0, 1e-2)
    error = np.broadcast_to(error_m, t.shape) if np.ndim(error_m) else np.where(
        t < 0.5, 0.05, error_m)
    gripper = np.full(len(t), 0.05)
    arm = np.full(len(t), 0.05)
    if gripper_contact is not None:
        gripper[gripper_contact] = -0.001
    if arm_contact is not None:
        arm[arm_contact] = 0.0
    return _make_log(t, _along_x(error), R_WG=R_WG, gripper_target_distance=gripper,
                     arm_target_distance=arm)


def test_gripper_contact_at_the_grasp_pose_is_a_grasp():
    metrics = compute_metrics(_contact_log(0.002, gripper_contact=slice(100, 300)))
    assert not metrics.target_contact and not metrics.collision and metrics.success
    assert metrics.min_target_clearance_mm == pytest.approx(-1.0)
    # The tolerance is inclusive: exactly 10 mm from the goal is still the grasp pose.
    assert compute_metrics(_contact_log(0.010, gripper_contact=slice(100, 300))).success


def test_gripper_contact_away_from_the_grasp_pose_collides():
    # Touching at 0.2 - 0.3 s, while 50 mm from the goal; settled and held later.
    metrics = compute_metrics(_contact_log(0.002, gripper_contact=slice(20, 30)))
    assert metrics.target_contact and metrics.collision and not metrics.success
    assert not metrics.environment_collision
    assert metrics.settled and metrics.grasp_held
    # Touching during a 10.5 mm excursion (samples 100 - 109) of an otherwise settled trial.
    error = np.where(np.arange(300) < 50, 0.05, 0.002)
    error[100:110] = 0.0105
    assert not compute_metrics(_contact_log(error, gripper_contact=slice(100, 110))).success
    assert compute_metrics(_contact_log(error, gripper_contact=slice(110, 120))).success
    # The grasp pose includes the orientation: a 0.1 rad tilt (APE 0.141) at 2 mm is not it
    # under the 0.05 APE tolerance, and is under 0.2.
    tilted = _contact_log(0.002, gripper_contact=slice(100, 300),
                          R_WG=np.broadcast_to(_rotation(0.1, [0, 1, 0]), (300, 3, 3)))
    assert compute_metrics(tilted, orientation_tolerance=0.05).target_contact
    loose = compute_metrics(tilted, orientation_tolerance=0.2)
    assert not loose.target_contact and loose.success


def test_arm_contact_collides_even_at_the_grasp_pose():
    metrics = compute_metrics(_contact_log(0.002, arm_contact=slice(200, 201)))
    assert metrics.target_contact and metrics.collision and not metrics.success
    assert metrics.min_target_clearance_mm == 0.0


def test_target_contacts_per_sample_and_unlogged_distances():
    at_grasp = np.array([True, True, False, False])
    gripper = np.array([-0.001, 0.01, 0.0, 0.01])
    arm = np.array([0.02, -0.002, 0.02, 0.02])
    np.testing.assert_array_equal(target_contacts(gripper, arm, at_grasp),
                                  [False, True, True, False])
    np.testing.assert_array_equal(target_contacts(None, None, at_grasp), [False] * 4)
    metrics = compute_metrics(_settling_log())
    assert metrics.min_target_clearance_mm is None and not metrics.target_contact
    # No target in the scene: +inf clearance, no contact, and JSON-safe.
    t = np.arange(0.0, 3.0, 1e-2)
    free = compute_metrics(_make_log(t, _along_x(0 * t), gripper_target_distance=np.inf + 0 * t,
                                     arm_target_distance=np.inf + 0 * t))
    assert free.min_target_clearance_mm is None and free.success


def test_environment_collision_is_kept_apart_from_target_contact():
    flags = np.zeros(300, dtype=bool)
    flags[5] = True
    metrics = compute_metrics(_settling_log(collision=flags))
    assert metrics.environment_collision and metrics.collision and not metrics.target_contact


def test_bad_clearance_series_is_named():
    t = np.arange(4) * 0.1
    with pytest.raises(ValueError,
                       match=r"TrialLog\.arm_target_distance: expected shape \(4\), got \(3,\)"):
        _make_log(t, np.zeros((4, 3)), arm_target_distance=np.zeros(3))
    with pytest.raises(ValueError, match=r"TrialLog\.gripper_target_distance: contains NaN"):
        _make_log(t, np.zeros((4, 3)), gripper_target_distance=[0.1, math.nan, 0.1, 0.1])


def test_version_1_records_are_refused_with_a_reason():
    data = compute_metrics(_settling_log()).to_dict()
    assert data["metrics_version"] == METRICS_VERSION == 2
    data["band_exits"] = 0
    with pytest.raises(ValueError, match="version-1 definitions"):
        TrialMetrics.from_dict(data)


# --- Success at other tolerances. -------------------------------------------------------------


def _rest_log(error_m, *, theta=0.0, gripper_contact=None):
    """A 3 s log on a 10 ms grid (t = k / 100): the gripper 50 mm from the goal until 0.5 s,
    then ``error_m`` (m, one value or per sample) from it along x, tilted by ``theta`` (rad)
    about y throughout; the gripper touches the target (-1 mm) on ``gripper_contact``."""
    t = np.arange(300) / 100.0
    error = np.where(t < 0.5, 0.05, error_m)
    R_WG = np.broadcast_to(_rotation(theta, [0, 1, 0]), (300, 3, 3))
    gripper = np.full(300, 0.05)
    if gripper_contact is not None:
        gripper[gripper_contact] = -0.001
    return _make_log(t, _along_x(error), R_WG=R_WG, gripper_target_distance=gripper,
                     arm_target_distance=np.full(300, 0.05))


def _success_row(metrics):
    return {name: getattr(metrics, name) for name in ("success", *SUCCESS_TOLERANCES)}


def test_success_tolerances_are_the_documented_four():
    assert SUCCESS_TOLERANCES == {"success_p5mm": (0.005, None), "success_p15mm": (0.015, None),
                                  "success_ape003": (None, 0.03), "success_ape008": (None, 0.08)}


def test_position_error_of_7mm_succeeds_at_10_and_15mm_not_at_5mm():
    metrics = compute_metrics(_rest_log(0.007))
    assert metrics.position_error_mm == pytest.approx(7.0)
    assert _success_row(metrics) == {"success": True, "success_p5mm": False,
                                     "success_p15mm": True, "success_ape003": True,
                                     "success_ape008": True}
    # 12 mm: only the 15 mm tolerance.
    assert _success_row(compute_metrics(_rest_log(0.012))) == {
        "success": False, "success_p5mm": False, "success_p15mm": True,
        "success_ape003": False, "success_ape008": False}


def test_ape_of_004_succeeds_at_005_and_008_not_at_003():
    theta = 2 * math.asin(0.04 / (2 * math.sqrt(2)))  # APE 0.04.
    metrics = compute_metrics(_rest_log(0.002, theta=theta))
    assert metrics.ape == pytest.approx(0.04, rel=1e-12)
    assert _success_row(metrics) == {"success": True, "success_p5mm": True,
                                     "success_p15mm": True, "success_ape003": False,
                                     "success_ape008": True}


def test_other_tolerances_vary_one_tolerance_and_keep_the_scenarios_other():
    # A scenario tolerance of 20 mm / APE 0.02 with 12 mm and APE 0.04: the position rows keep
    # APE 0.02 (fail), the APE rows keep 20 mm (0.03 fails, 0.08 holds).
    theta = 2 * math.asin(0.04 / (2 * math.sqrt(2)))
    metrics = compute_metrics(_rest_log(0.012, theta=theta), position_tolerance_m=0.020,
                              orientation_tolerance=0.02)
    assert _success_row(metrics) == {"success": False, "success_p5mm": False,
                                     "success_p15mm": False, "success_ape003": False,
                                     "success_ape008": True}


def test_other_tolerances_apply_to_the_hold_and_the_grasp_pose_of_contact():
    # 7 mm from 0.5 s to 1 s while the gripper touches the box, then 3 mm: at 10 and 15 mm the
    # touch is at the grasp pose (a grasp), at 5 mm it pushes the target away from it.
    error = np.where(np.arange(300) < 100, 0.007, 0.003)
    metrics = compute_metrics(_rest_log(error, gripper_contact=slice(50, 100)))
    assert metrics.success and not metrics.target_contact
    assert (metrics.success_p5mm, metrics.success_p15mm) == (False, True)
    without_touch = compute_metrics(_rest_log(error))
    assert without_touch.success_p5mm  # Settled at 5 mm from 1 s, held 2 s.
    # The hold counts at each tolerance: a 5 mm stay of 0.4 s is too short to close the grasp.
    short = np.where(np.arange(300) < 260, 0.007, 0.003)
    assert _success_row(compute_metrics(_rest_log(short)))["success_p5mm"] is False
    # Collision and target loss fail every tolerance.
    for extra in ({"collision": True}, {"target_lost": True}):
        log = _rest_log(0.003)
        log = _make_log(log.t, log.p_WG, **extra)
        assert not any(_success_row(compute_metrics(log)).values())


# --- Tracking error while the target moves. ----------------------------------------------------


def _tracking_log(error_m):
    t = np.arange(300) / 100.0
    return _make_log(t, _along_x(error_m))


def test_tracking_error_is_the_mean_from_band_entry_to_the_disturbance_end():
    # Outside (50 mm) until 1 s, then 4 mm for 0.5 s, 12 mm (a band exit) for 0.1 s, 8 mm to
    # 2 s (the disturbance end, included), 1 mm after it.
    error = np.empty(300)
    error[:100], error[100:150], error[150:160], error[160:201], error[201:] = (
        0.050, 0.004, 0.012, 0.008, 0.001)
    metrics = compute_metrics(_tracking_log(error), disturbance_end_s=2.0)
    # 50 samples of 4 mm, 10 of 12 mm, 41 of 8 mm.
    assert metrics.tracking_error_mm == pytest.approx((50 * 4 + 10 * 12 + 41 * 8) / 101,
                                                      rel=1e-12)
    assert metrics.tracking_error_max_mm == pytest.approx(12.0, rel=1e-12)
    # The last second's PE (t >= 1.99 s) sees mostly the 1 mm after the target stopped.
    assert metrics.position_error_mm == pytest.approx((2 * 8 + 99 * 1) / 101, rel=1e-12)
    window = tracking_window(np.arange(300) / 100.0, error, 0.010, 2.0)
    assert np.flatnonzero(window).tolist() == list(range(100, 201))


def test_tracking_error_of_a_log_starting_in_the_band_and_a_constant_error():
    metrics = compute_metrics(_tracking_log(np.full(300, 0.006)), disturbance_end_s=1.5)
    assert metrics.tracking_error_mm == pytest.approx(6.0, rel=1e-12)
    assert metrics.tracking_error_max_mm == pytest.approx(6.0, rel=1e-12)
    # Entering at the disturbance end exactly: one sample.
    error = np.where(np.arange(300) < 150, 0.05, 0.002)
    assert tracking_error(np.arange(300) / 100.0, error, 0.010, 1.5) == pytest.approx(
        (0.002, 0.002))


def test_tracking_error_is_nan_when_the_window_is_empty():
    late = np.where(np.arange(300) < 250, 0.05, 0.002)  # Enters the band at 2.5 s.
    static = compute_metrics(_tracking_log(late))  # disturbance_end_s = 0: a static target.
    ended_before = compute_metrics(_tracking_log(late), disturbance_end_s=2.0)
    never = compute_metrics(_tracking_log(np.full(300, 0.05)), disturbance_end_s=3.0)
    for metrics in (static, ended_before, never):
        assert math.isnan(metrics.tracking_error_mm)
        assert math.isnan(metrics.tracking_error_max_mm)
        data = metrics.to_dict()
        assert data["tracking_error_mm"] is None and data["tracking_error_max_mm"] is None
        back = TrialMetrics.from_dict(json.loads(json.dumps(data, allow_nan=False)))
        assert math.isnan(back.tracking_error_mm) and back == metrics


def test_records_without_the_new_fields_still_read():
    metrics = compute_metrics(_tracking_log(np.full(300, 0.006)), disturbance_end_s=1.0)
    data = metrics.to_dict()
    assert data["success_p5mm"] is False and data["tracking_error_mm"] == pytest.approx(6.0)
    for name in (*SUCCESS_TOLERANCES, "tracking_error_mm", "tracking_error_max_mm"):
        del data[name]
    old = TrialMetrics.from_dict(data)
    assert old.success == metrics.success and old.success_p5mm is None
    assert math.isnan(old.tracking_error_mm) and math.isnan(old.tracking_error_max_mm)
