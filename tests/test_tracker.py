"""Our tracker (``dct``) against the paper's (``dct-paper``): goal filter, time scaling,
SE(3) rule, executed-loop bound, and the reproduction of the paper's version."""

import dataclasses
import functools

import numpy as np
import pytest

from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.analysis.bound_check import executed_bound
from dct_drake.goal_filter import (
    GoalFilter,
    NoiseCorrelationEstimator,
    PoseKalmanFilter,
    latest_capture_time,
)
from dct_drake.methods.dct import fit_scenario_primitive
from dct_drake.models import scenarios_dir
from dct_drake.poses import rotation_from_vector
from dct_drake.scenario import load_scenario
from dct_drake.selector import se3_distances, select_control_point
from dct_drake.analysis.settling import scenario_settling_lower_bound
from dct_drake.time_scaling import TimeScalingLimits, choose_eta, eta_grid
from dct_drake.trial import simulate_trial

DEFAULT_SCENARIO = scenarios_dir() / "mixed_disturbance.yaml"


def _moving_pose(t, p0, v, R0, w):
    return RigidTransform(RotationMatrix(rotation_from_vector(np.asarray(w) * t) @ R0),
                          np.asarray(p0) + np.asarray(v) * t)


# --- Goal filter. -----------------------------------------------------------------------------


@pytest.mark.parametrize("make", [
    PoseKalmanFilter, GoalFilter, functools.partial(GoalFilter, correlated_noise=True)])
def test_filter_tracks_constant_velocity_goal_without_lag(make):
    p0, v = np.array([0.6, 0.0, 0.1]), np.array([0.03, -0.02, 0.01])
    R0 = RollPitchYaw(0.1, -0.2, 0.3).ToRotationMatrix().matrix()
    w = np.array([0.0, 0.05, 0.2])
    f = make()
    # 30 Hz frames with an irregular gap (a dropped frame), then predicted 40 ms ahead
    # (the latency compensation).
    times = [k / 30 for k in range(240) if k != 100]
    for t in times:
        f.update(t, _moving_pose(t, p0, v, R0, w))
    t_now = times[-1] + 0.04
    estimate = f.predict(t_now)
    X_true = _moving_pose(t_now, p0, v, R0, w)
    assert np.linalg.norm(estimate.X.translation() - X_true.translation()) < 1e-6
    angle = estimate.X.rotation().inverse().multiply(X_true.rotation()).ToAngleAxis().angle()
    assert angle < 1e-6
    np.testing.assert_allclose(estimate.V, np.concatenate([w, v]), atol=1e-5)


def test_filter_averages_noise_of_a_static_goal():
    rng = np.random.default_rng(1)
    X = RigidTransform(RollPitchYaw(np.pi, 0, 0.4), [0.6, 0.05, 0.13])
    f = GoalFilter()
    raw, filtered = [], []
    for k in range(300):
        t = k / 30
        noisy = RigidTransform(
            RollPitchYaw(np.pi + rng.normal(0, 0.01), rng.normal(0, 0.01), 0.4),
            X.translation() + rng.normal(0, 0.002, 3))
        f.update(t, noisy)
        if t > 5:
            raw.append(np.linalg.norm(noisy.translation() - X.translation()))
            filtered.append(np.linalg.norm(f.predict(t + 0.04).X.translation()
                                           - X.translation()))
    assert np.mean(filtered) < 0.4 * np.mean(raw)


@pytest.mark.parametrize("correlated_noise, maneuver_agreement, disagreement_frames",
                         [(False, False, 1), (True, False, 1), (True, True, 1),
                          (True, True, 5)])
def test_filter_follows_a_step_within_a_few_frames(correlated_noise, maneuver_agreement,
                                                   disagreement_frames):
    f = GoalFilter(correlated_noise=correlated_noise, maneuver_agreement=maneuver_agreement,
                   disagreement_frames=disagreement_frames)
    X0 = RigidTransform([0.6, 0.0, 0.1])
    X1 = RigidTransform([0.6, -0.03, 0.1])
    for k in range(60):
        f.update(k / 30, X0)
    for k in range(60, 66):
        f.update(k / 30, X1)
    assert np.linalg.norm(f.predict(66 / 30).X.translation() - X1.translation()) < 3e-3


@pytest.mark.parametrize("maneuver_agreement", [False, True])
def test_pairs_of_disagreeing_outliers_are_not_a_maneuver(maneuver_agreement):
    # A static goal with 2 mm / 10 mrad white noise; every second, two frames in a row
    # are bad PnP poses (5-8 cm and 0.2-0.4 rad off, in random directions). Taking each
    # pair for a step moves the estimate by centimetres; with the agreement check the
    # estimate stays within 2 mm over 3-10 s and at most 2 maneuvers are counted (measured
    # 2, against 20 without the check).
    rng = np.random.default_rng(3)
    X = RigidTransform(RollPitchYaw(np.pi, 0, 0.4), [0.6, 0.05, 0.13])
    f = GoalFilter(correlated_noise=True, maneuver_agreement=maneuver_agreement)
    worst = 0.0
    for k in range(300):
        t = k / 30
        if k % 30 in (10, 11) and k > 30:
            direction = rng.normal(size=3)
            dp = direction / np.linalg.norm(direction) * rng.uniform(0.05, 0.08)
            dr = rng.normal(size=3)
            dr *= rng.uniform(0.2, 0.4) / np.linalg.norm(dr)
        else:
            dp, dr = rng.normal(0, 0.002, 3), rng.normal(0, 0.01, 3)
        f.update(t, RigidTransform(RotationMatrix(rotation_from_vector(dr)
                                                  @ X.rotation().matrix()),
                                   X.translation() + dp))
        if t > 3:
            worst = max(worst, np.linalg.norm(f.predict(t).X.translation() - X.translation()))
    if maneuver_agreement:
        assert worst < 2e-3
        assert f.agile.num_maneuvers <= 2
    else:
        assert worst > 1e-2


def _heavy_tailed_errors(disagreement_frames, seed):
    """Mean orientation (rad) and position (m) errors over 3-10 s of the filtered goal of a
    static goal seen at 30 Hz with AR(1) noise (rho 0.5, 10 mrad, 2 mm), one frame in five
    with four times that noise on top (a PnP pose pulled by outlier keypoints, mostly inside
    the gate)."""
    rng = np.random.default_rng(seed)
    X = RigidTransform(RollPitchYaw(np.pi, 0, 0.4), [0.6, 0.05, 0.13])
    f = GoalFilter(correlated_noise=True, maneuver_agreement=True,
                   disagreement_frames=disagreement_frames)
    e_rot, e_pos = _ar1(rng, 300, 0.5, 0.01), _ar1(rng, 300, 0.5, 0.002)
    errors = []
    for k in range(300):
        dr, dp = e_rot[k], e_pos[k]
        if rng.random() < 0.2:
            dr, dp = dr + rng.normal(0, 0.04, 3), dp + rng.normal(0, 0.008, 3)
        f.update(k / 30, RigidTransform(RotationMatrix(rotation_from_vector(dr)
                                                       @ X.rotation().matrix()),
                                        X.translation() + dp))
        if k / 30 > 3:
            X_f = f.predict(k / 30).X
            errors.append([
                X.rotation().inverse().multiply(X_f.rotation()).ToAngleAxis().angle(),
                np.linalg.norm(X_f.translation() - X.translation())])
    return np.mean(errors, axis=0)


def test_heavy_tailed_frames_do_not_restart_the_at_rest_average():
    # Restarting the at-rest model on every frame on which the two models disagree, the
    # heavy-tailed frames keep restarting it; requiring 5 frames in a row, the mean errors
    # over 8 seeds fall to 0.65 (orientation) and 0.77 (position) of that (measured 4.6
    # against 7.1 mrad, 1.04 against 1.35 mm).
    each = np.mean([_heavy_tailed_errors(1, seed) for seed in range(8)], axis=0)
    persistent = np.mean([_heavy_tailed_errors(5, seed) for seed in range(8)], axis=0)
    ratio = persistent / each
    assert ratio[0] < 0.75 and ratio[1] < 0.85, ratio


def test_goal_filter_rejects_a_bad_disagreement_frames():
    for bad in (0, 2.5):
        with pytest.raises(ValueError, match="disagreement_frames"):
            GoalFilter(disagreement_frames=bad)


def _ar1(rng, n, rho, sigma, dim=3):
    """n samples of AR(1) noise with lag-one coefficient rho and marginal std sigma."""
    e = np.zeros((n, dim))
    e[0] = rng.normal(0, sigma, dim)
    for k in range(1, n):
        e[k] = rho * e[k - 1] + rng.normal(0, sigma * np.sqrt(1 - rho**2), dim)
    return e


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8])
@pytest.mark.parametrize("dropout", [0.0, 0.2])
def test_noise_correlation_estimate_on_a_moving_goal(rho, dropout):
    # 10 s of 30 Hz frames of a goal moving at a constant twist, with AR(1) noise of 10 mrad
    # and 2 mm: rho within 0.05 and the noise's std within 30 %, the motion not counted.
    # With 20 % of the frames dropped at random the velocity comes from older differences
    # than the calibration assumes, and rho reads up to 0.1 off (measured 0.10 for 0, 0.43
    # for 0.5, 0.70 for 0.8): within 0.15.
    for seed in range(3):
        rng = np.random.default_rng(seed)
        n = 300
        e_rot, e_pos = _ar1(rng, n, rho, 0.01), _ar1(rng, n, rho, 0.002)
        dropped = rng.random(n) < dropout
        R0 = RollPitchYaw(np.pi, 0, 0.4).ToRotationMatrix().matrix()
        estimator = NoiseCorrelationEstimator()
        for k in range(n):
            if dropped[k]:
                continue
            t = k / 30
            estimator.update(t, rotation_from_vector(e_rot[k] + np.array([0, 0.05, 0.2]) * t)
                             @ R0, np.array([0.6, 0.0, 0.1]) + np.array([0.03, -0.02, 0]) * t
                             + e_pos[k])
        assert estimator.correlation == pytest.approx(rho, abs=0.05 if dropout == 0 else 0.15)
        ratio = np.sqrt(estimator.variance) / np.repeat([0.01, 0.002], 3)
        assert np.all(np.abs(ratio - 1) < 0.3), ratio


def _static_errors(correlated_noise, rho, seed):
    """Orientation (rad) and position (m) errors of the filtered goal (predicted 40 ms ahead)
    and of the raw one over 6-11 s of a static goal seen at 30 Hz with AR(1) noise of
    12 mrad and 2 mm (the learned-keypoint camera's PnP goal at rest)."""
    rng = np.random.default_rng(seed)
    n = 330
    e_rot, e_pos = _ar1(rng, n, rho, 0.012), _ar1(rng, n, rho, 0.002)
    X = RigidTransform(RollPitchYaw(np.pi, 0, 0.4), [0.6, 0.05, 0.13])
    f = GoalFilter(correlated_noise=correlated_noise)
    errors = []
    for k in range(n):
        t = k / 30
        f.update(t, RigidTransform(RotationMatrix(rotation_from_vector(e_rot[k])
                                                  @ X.rotation().matrix()),
                                   X.translation() + e_pos[k]))
        if t > 6:
            X_f = f.predict(t + 0.04).X
            errors.append([
                X.rotation().inverse().multiply(X_f.rotation()).ToAngleAxis().angle(),
                np.linalg.norm(X_f.translation() - X.translation()),
                np.linalg.norm(e_rot[k]), np.linalg.norm(e_pos[k])])
    return np.array(errors)


def test_filter_averages_time_correlated_noise_of_a_static_goal():
    # rho = 0.8 between frames. Treated as white, the filter's estimate is worse than the
    # raw goal in every seed (measured 1.12-1.19 of it: it keeps restarting its average and
    # follows the slow noise). With the correlation estimated, over 8 seeds the mean
    # orientation and position errors are below 0.45 and 0.55 of the raw ones (measured
    # 0.34, 0.48; 0.13-0.70 and 0.24-1.01 per seed), and the largest orientation error of
    # every seed below 0.016 rad (APE 0.023; the grasp tolerance is 0.05).
    white, correlated = [], []
    for seed in range(8):
        w, c = _static_errors(False, 0.8, seed), _static_errors(True, 0.8, seed)
        white.append(w[:, :2].mean(axis=0) / w[:, 2:].mean(axis=0))
        correlated.append(c[:, :2].mean(axis=0) / c[:, 2:].mean(axis=0))
        assert c[:, 0].max() < 0.016
    assert np.all(np.array(white) > 1.0)
    assert np.all(np.mean(correlated, axis=0) < [0.45, 0.55])


def test_correlated_noise_filter_still_averages_white_noise():
    # rho = 0: the estimate of rho stays near 0 and the filter does what the white model
    # does (per seed, the mean errors within 0.02 of the raw ones of the white model's).
    for seed in range(8):
        w, c = _static_errors(False, 0.0, seed), _static_errors(True, 0.0, seed)
        ratio_w = w[:, :2].mean(axis=0) / w[:, 2:].mean(axis=0)
        ratio_c = c[:, :2].mean(axis=0) / c[:, 2:].mean(axis=0)
        assert np.all(ratio_c < ratio_w + 0.02), (seed, ratio_w, ratio_c)


def test_capture_time_from_the_camera_schedule():
    # 30 Hz, 30 ms latency, read one 10 ms tick after delivery.
    assert latest_capture_time(0.14, frame_rate_hz=30, latency_s=0.03, delay_s=0.01) == (
        pytest.approx(3 / 30))
    assert latest_capture_time(0.139, frame_rate_hz=30, latency_s=0.03, delay_s=0.01) == (
        pytest.approx(2 / 30))


# --- Time scaling. ----------------------------------------------------------------------------


def _joint_speeds(J, V_path, V_goal, eta_ref, eta):
    return np.abs(np.linalg.pinv(J) @ (np.asarray(V_path) * eta_ref / eta + V_goal))


def test_chosen_eta_keeps_the_planned_joint_speeds_within_the_cap():
    rng = np.random.default_rng(0)
    limits = TimeScalingLimits(max_joint_speed=np.pi / 3, speed_margin=0.9,
                               brake_acceleration=1e6)  # the braking test is below
    etas = eta_grid(0.1, 4.0)
    feasible_count = 0
    for _ in range(200):
        J = rng.normal(size=(6, 7))
        V_path = rng.normal(scale=0.3, size=6)
        V_goal = rng.normal(scale=0.02, size=6)
        eta = choose_eta(etas=etas, eta_ref=1.0, J=J, V_path=V_path, A_path=np.zeros(6),
                         V_goal=V_goal, remaining_length=10.0, limits=limits)
        speeds = [_joint_speeds(J, V_path, V_goal, 1.0, e).max() for e in etas]
        feasible = [e for e, s in zip(etas, speeds) if s <= 0.9 * np.pi / 3]
        if feasible:
            feasible_count += 1
            assert eta == min(feasible)  # the fastest feasible one ...
            assert _joint_speeds(J, V_path, V_goal, 1.0, eta).max() <= 0.9 * np.pi / 3
        else:
            assert eta == etas[-1]  # ... or the slowest there is
    assert feasible_count > 100


def test_braking_limit_slows_the_end_of_the_path():
    limits = TimeScalingLimits(max_joint_speed=10.0, brake_acceleration=1.0)
    etas = eta_grid(0.1, 4.0)
    kwargs = dict(etas=etas, eta_ref=1.0, J=np.eye(6, 7), V_path=[0, 0, 0, 0.2, 0, 0],
                  A_path=np.zeros(6), V_goal=np.zeros(6), limits=limits)
    far = choose_eta(remaining_length=1.0, **kwargs)
    near = choose_eta(remaining_length=0.002, **kwargs)
    assert near > far
    # speed 0.2 / eta within sqrt(2 a L)
    assert 0.2 / near <= np.sqrt(2 * 1.0 * 0.002) + 1e-12


def _static_reach():
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    scenario.target = dataclasses.replace(
        scenario.target, motion=[],
        randomization=dataclasses.replace(scenario.target.randomization, speed_scale=0.0))
    scenario.perception = dataclasses.replace(scenario.perception, mode="ground_truth")
    scenario.duration_s = 5.0
    return scenario


def test_time_scaled_dct_reaches_faster_than_eta_one_within_the_cap():
    scenario = _static_reach()
    cap = scenario.robot.max_joint_speed
    fast = simulate_trial(scenario, "dct", seed=0)
    fixed = simulate_trial(scenario, "dct-fixed-eta", seed=0)  # eta = 1
    assert fast.metrics.settled and fixed.metrics.settled
    # Measured: 1.87 s against 2.23 s (eta = 1), physical bound 1.30 s.
    assert fast.metrics.duration_s < 0.9 * fixed.metrics.duration_s
    assert fast.metrics.max_joint_speed_rad_s <= cap + 1e-9
    # The simulated PD-tracked arm overshoots a fast speed change by a few percent.
    assert fast.metrics.max_measured_joint_speed_rad_s <= 1.1 * cap
    assert fast.convergence["passed"]
    bound = scenario_settling_lower_bound(scenario, seed=0).bound_s
    assert 0 < bound < fast.metrics.duration_s < 1.5 * bound


# --- The SE(3) rule. --------------------------------------------------------------------------


def test_se3_rule_distance_decreases_along_selected_points_for_random_goal_walks():
    primitive = fit_scenario_primitive(load_scenario(DEFAULT_SCENARIO))
    rng = np.random.default_rng(3)
    weight = 0.1
    for walk in range(5):
        start = np.zeros(6)
        goal = np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.8, 0.8, 3)])
        current, j = start, 0
        previous_distance = np.inf
        decreases = 0
        for tick in range(250):
            goal = goal + np.concatenate([rng.normal(0, 2e-3, 3), rng.normal(0, 5e-3, 3)])
            X = primitive.rollout(start, goal, 1.0)
            k = select_control_point(X, goal, current, j, rotation_weight=weight)
            d_new = se3_distances(X[k:k + 1], goal, rotation_weight=weight)[0]
            d_old = se3_distances(current[None], goal, rotation_weight=weight)[0]
            if k != len(X) - 1:
                # Not the rule's fallback (nothing closer: the end): strictly closer to the
                # goal of this tick than the previous point, in the weighted SE(3) distance.
                assert d_new < d_old
                decreases += 1
            current, j = X[k], k
            previous_distance = d_new
        assert decreases > 50
        assert np.isfinite(previous_distance)


def test_se3_distance_counts_rotation_with_the_length_scale():
    goal = np.zeros(6)
    point = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(10)]])
    assert se3_distances(point, goal)[0] == 0.0
    assert se3_distances(point, goal, rotation_weight=0.1)[0] == pytest.approx(
        0.1 * np.radians(10))


# --- Executed-loop bound. ---------------------------------------------------------------------


def _bound_series(violate):
    t = np.arange(0.0, 12.0, 0.01)
    rng = np.random.default_rng(0)
    goal = np.tile([0.6, 0.0, 0.13], (len(t), 1)) + rng.normal(0, 2e-4, (len(t), 3))
    goal[t < 5.0, 1] += 0.05 * np.sin(t[t < 5.0])
    x = goal[-1] + (np.array([0.1, 0.0, 0.2]) * np.exp(-3 * t)[:, None])
    if violate:
        x[t > 9.0, 0] += 0.05  # drifts off after it had settled
    return t, x, goal


def test_executed_bound_passes_a_converged_trial_and_fails_a_violating_one():
    t, x, goal = _bound_series(violate=False)
    ok = executed_bound(t, x, goal, t0=5.0, k=100.0, c=20.0, m=1.0, eta=1.0)
    assert ok.zeta > 0 and ok.mu > ok.zeta
    assert ok.passed and ok.share_within == 1.0
    t, x, goal = _bound_series(violate=True)
    bad = executed_bound(t, x, goal, t0=5.0, k=100.0, c=20.0, m=1.0, eta=1.0)
    assert not bad.passed
    assert bad.max_error > bad.mu + bad.tolerance
    assert 0 < bad.share_within < 1


# --- dct-paper reproduces the paper's version as it was. --------------------------------------

# The paper's version on the default scenario, seed 0. First pinned on the untouched code
# (commit 343f683: 4.2589 s, 1.1560 mm, APE 0.00105, no band exit after the disturbance); re-pinned
# when the loop around every method changed (the box symmetry rule, no ground-truth prior,
# one twist saturation rule, the safety layer) with the dct-paper code path itself unchanged.
PAPER_DCT_DEFAULT = dict(duration_s=4.042669932671267, position_error_mm=1.4158374490025925,
                         ape=0.0030078561948434237, band_exits_after_disturbance=0)


@pytest.mark.xdist_group("shared_trials")
def test_dct_paper_reproduces_the_paper_version_on_the_default_scenario(shared_trial):
    # The scenario's own seed (0). The legacy commander, on which these were measured: on the
    # least-squares one the paper's one-tick step oscillates against the arm's lag, also with
    # ground-truth perception, and does not settle (experiments/twist-shrinkage-dev).
    assert load_scenario(DEFAULT_SCENARIO).seed == 0
    m = shared_trial(DEFAULT_SCENARIO.name, "dct-paper", "robot: {commander: legacy}").metrics
    assert m.success
    assert m.duration_s == pytest.approx(PAPER_DCT_DEFAULT["duration_s"], abs=0.02)
    assert m.position_error_mm == pytest.approx(PAPER_DCT_DEFAULT["position_error_mm"],
                                                abs=0.02)
    assert m.ape == pytest.approx(PAPER_DCT_DEFAULT["ape"], abs=2e-4)
    assert (m.band_exits_after_disturbance
            == PAPER_DCT_DEFAULT["band_exits_after_disturbance"])


def test_rate_limit_twist_bounds_each_part_and_keeps_its_direction():
    from dct_drake.saturation import rate_limit_twist

    V_prev = np.zeros(6)
    V = np.array([0.0, 0.0, 1.0, 0.3, 0.4, 0.0])  # 1 rad/s, 0.5 m/s
    out = rate_limit_twist(V, V_prev, dt=0.01, max_linear_acceleration=3.0,
                           max_angular_acceleration=6.0)
    np.testing.assert_allclose(out[:3], [0.0, 0.0, 0.06], atol=1e-12)
    np.testing.assert_allclose(out[3:], [0.018, 0.024, 0.0], atol=1e-12)
    # Within the limits, or with a limit of 0 (none), the twist passes unchanged.
    small = np.array([0.0, 0.0, 0.05, 0.01, 0.0, 0.0])
    np.testing.assert_array_equal(
        rate_limit_twist(small, V_prev, dt=0.01, max_linear_acceleration=3.0,
                         max_angular_acceleration=6.0), small)
    np.testing.assert_array_equal(
        rate_limit_twist(V, V_prev, dt=0.01, max_linear_acceleration=0.0,
                         max_angular_acceleration=0.0), V)
    # A restart (no previous output) passes V through.
    np.testing.assert_array_equal(
        rate_limit_twist(V, np.full(6, np.nan), dt=0.01, max_linear_acceleration=3.0,
                         max_angular_acceleration=6.0), V)


def test_twist_rate_limiter_system_ramps_a_step_without_delay():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from dct_drake.systems.control_laws import TwistRateLimiter

    builder = DiagramBuilder()
    step = builder.AddSystem(ConstantVectorSource(np.array([0, 0, 0, 0.5, 0, 0.0])))
    limiter = builder.AddSystem(TwistRateLimiter(
        period_s=0.01, max_linear_acceleration=3.0, max_angular_acceleration=6.0))
    builder.Connect(step.get_output_port(), limiter.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = limiter.GetMyContextFromRoot(simulator.get_mutable_context())
    # The first tick passes the input through (nothing to limit against)...
    assert limiter.get_output_port().Eval(context)[3] == pytest.approx(0.5)
    # ...and from a stored output of 0, it ramps at 3 m/s^2: 0.03 m/s per 10 ms tick.
    context.SetDiscreteState(np.zeros(6))
    values = []
    for k in range(1, 4):
        values.append(limiter.get_output_port().Eval(context)[3])
        simulator.AdvanceTo(0.01 * k)
    np.testing.assert_allclose(values, [0.03, 0.06, 0.09], atol=1e-12)


# --- Context purity. --------------------------------------------------------------------------


@functools.cache
def _tracker_parts():
    from pydrake.multibody.plant import MultibodyPlant

    from dct_drake import models

    plant = MultibodyPlant(0.0)
    gen3 = models.add_gen3(plant)
    plant.Finalize()
    frame_E = plant.GetFrameByName(models.GRASP_FRAME, gen3)
    X_WE = frame_E.CalcPoseInWorld(plant.CreateDefaultContext())
    return plant, frame_E, X_WE, fit_scenario_primitive(load_scenario(DEFAULT_SCENARIO))


def _tracker(**kwargs):
    from dct_drake.systems.dct import TimeScaledDctTracker

    plant, frame_E, _, primitive = _tracker_parts()
    return TimeScaledDctTracker(
        primitive=primitive, period_s=0.01, plant=plant, frame_E=frame_E,
        etas=eta_grid(0.5, 2.0), limits=TimeScalingLimits(max_joint_speed=1.0), **kwargs)


def _tracker_context(tracker, p_goal):
    """A Context of ``tracker`` at the arm's home, the goal at ``p_goal`` (the home
    orientation), initialized (start latched)."""
    from dct_drake import models

    plant, _, X_WE, _ = _tracker_parts()
    context = tracker.CreateDefaultContext()
    tracker.GetInputPort("X_WGoal").FixValue(context, RigidTransform(X_WE.rotation(), p_goal))
    tracker.GetInputPort("V_WGoal").FixValue(context, np.zeros(6))
    tracker.GetInputPort("X_WE").FixValue(context, X_WE)
    tracker.GetInputPort("robot_state").FixValue(
        context, np.concatenate([models.HOME_Q, np.zeros(plant.num_velocities())]))
    tracker.ExecuteInitializationEvents(context)
    return context


def _tracker_outputs(tracker, context):
    return np.concatenate([
        tracker.GetOutputPort("X_WNext").Eval(context).GetAsMatrix34().ravel(),
        tracker.GetOutputPort("V_WNext").Eval(context),
        tracker.GetOutputPort("control_point").Eval(context),
    ])


def _tracker_tick(tracker, context):
    context.get_mutable_discrete_state().SetFrom(
        tracker.EvalUniquePeriodicDiscreteUpdate(context))
    context.SetTime(context.get_time() + 0.01)


def test_two_contexts_of_one_tracker_evaluated_alternately_match_each_alone():
    # Two goals 10 cm apart; both Contexts start alike (same time, same committed state),
    # which a (time, state) memo kept on the system would take for the same tick.
    _, _, X_WE, _ = _tracker_parts()
    goals = [X_WE.translation() + [0.10, 0.0, -0.05], X_WE.translation() + [0.0, 0.10, -0.05]]
    ticks = 6
    alone = []
    for p_goal in goals:
        tracker = _tracker()  # a system of its own for each
        context = _tracker_context(tracker, p_goal)
        outputs = []
        for _ in range(ticks):
            outputs.append(_tracker_outputs(tracker, context))
            _tracker_tick(tracker, context)
        alone.append(np.array(outputs))
    tracker = _tracker()
    contexts = [_tracker_context(tracker, p_goal) for p_goal in goals]
    alternate = [[], []]
    for _ in range(ticks):
        for i, context in enumerate(contexts):
            alternate[i].append(_tracker_outputs(tracker, context))
        for context in contexts:
            _tracker_tick(tracker, context)
    for i in range(2):
        np.testing.assert_array_equal(np.array(alternate[i]), alone[i])
    # The ticks differ between the goals: from the first tick on, X_WNext of one is the
    # other's moved by the goals' offset, within 1 mm (translation: entries 3, 7, 11 of the
    # 3x4 matrix); at the initial pick both are the start.
    p = [a[:, [3, 7, 11]] for a in alone]
    np.testing.assert_array_equal(p[0][0], p[1][0])
    np.testing.assert_allclose(p[0][1:] - p[1][1:], np.tile([0.10, -0.10, 0.0], (ticks - 1, 1)),
                               atol=1e-3)


# --- Holding a faster eta back. ---------------------------------------------------------------


def test_eta_hold_takes_a_faster_eta_only_after_n_ticks_in_a_row_and_a_slower_at_once():
    tracker = _tracker(eta_hold_ticks=3)
    assert tracker._held(10, 8, 0) == (10, 1)
    assert tracker._held(10, 8, 1) == (10, 2)
    assert tracker._held(10, 8, 2) == (8, 0)
    assert tracker._held(10, 12, 2) == (12, 0)  # slower: at once, the count restarts
    assert tracker._held(10, 10, 2) == (10, 0)
    assert _tracker()._held(10, 8, 0) == (8, 0)  # no hold: the choice as it is
    with pytest.raises(ValueError, match="eta_hold_ticks"):
        _tracker(eta_hold_ticks=-1)


def _eta_indices(tracker, p_goal, ticks):
    context = _tracker_context(tracker, p_goal)
    indices = []
    for _ in range(ticks):
        _tracker_tick(tracker, context)
        indices.append(int(round(float(np.argmin(np.abs(
            eta_grid(0.5, 2.0) - tracker.GetOutputPort("control_point").Eval(context)[7]))))))
    return indices


def test_eta_hold_delays_each_speed_up_by_its_ticks_on_a_reach():
    _, _, X_WE, _ = _tracker_parts()
    p_goal = X_WE.translation() + [0.10, 0.05, -0.10]
    free = _eta_indices(_tracker(), p_goal, 40)
    held = _eta_indices(_tracker(eta_hold_ticks=4), p_goal, 40)
    # Without the hold eta speeds up (the index falls) over the reach; with it, every fall of
    # the index comes at least 4 ticks after the previous change, and never sooner than the
    # free choice's first fall.
    assert min(free) < free[0]
    changes = [i for i in range(1, len(held)) if held[i] != held[i - 1]]
    falls = [i for i in changes if held[i] < held[i - 1]]
    assert falls, held
    for i in falls:
        previous = [j for j in changes if j < i]
        assert not previous or i - previous[-1] >= 4, (held, i)
    first_free_fall = next(i for i in range(1, len(free)) if free[i] < free[i - 1])
    assert falls[0] >= first_free_fall



def _eta_indices_following(tracker, goals, sigmas=None):
    """The eta index after each tick, the goal at ``goals[k]`` at tick k, the gripper on the
    control point (ideal tracking), the goal's position sigma (m) ``sigmas[k]``."""
    _, _, X_WE, _ = _tracker_parts()
    context = _tracker_context(tracker, goals[0])
    indices = []
    for k, p_goal in enumerate(goals):
        tracker.GetInputPort("X_WGoal").FixValue(context, RigidTransform(X_WE.rotation(), p_goal))
        if sigmas is not None:
            tracker.GetInputPort("sigma_WGoal").FixValue(context, np.r_[np.zeros(3), [sigmas[k]] * 3])
        tracker.GetInputPort("X_WE").FixValue(
            context, RigidTransform(tracker.GetOutputPort("X_WNext").Eval(context)))
        _tracker_tick(tracker, context)
        indices.append(int(np.argmin(np.abs(
            eta_grid(0.5, 2.0) - tracker.GetOutputPort("control_point").Eval(context)[7]))))
    return indices


def test_an_unsure_goal_estimate_holds_eta_back_and_a_sure_one_changes_nothing():
    # A goal 4 cm away, then one 21 cm away: eta slows for the far goal's rollout, then
    # speeds up again (the index falls) on the way.
    _, _, X_WE, _ = _tracker_parts()
    goals = ([X_WE.translation() + [0.03, 0.0, -0.03]] * 30
             + [X_WE.translation() + [0.15, 0.10, -0.15]] * 30)
    free = _eta_indices_following(_tracker(), goals)
    fall = next(k for k in range(31, 60) if free[k] < free[k - 1])
    sure = _eta_indices_following(_tracker(confident_sigma_m=0.003), goals, [0.001] * 60)
    assert sure == free
    # Unsure (5 mm) from 5 ticks before that fall to the end: eta is never made faster there.
    sigmas = [0.001] * (fall - 5) + [0.005] * (65 - fall)
    unsure = _eta_indices_following(_tracker(confident_sigma_m=0.003), goals, sigmas)
    assert unsure[:fall - 5] == free[:fall - 5]
    assert all(unsure[k] >= unsure[k - 1] for k in range(fall - 5, 60)), unsure
    assert unsure[fall] > free[fall]
    # The first choice is free even before the first frame (sigma NaN).
    first = _eta_indices_following(_tracker(confident_sigma_m=0.003), goals[:3],
                                   [float("nan")] * 3)
    assert first[:2] == free[:2]
    # Only within a radius of the goal: at 1 mm the gripper is never that close here, so the
    # choice is the free one; at 1 m it is always, as without a radius.
    assert _eta_indices_following(_tracker(confident_sigma_m=0.003, confident_radius_m=0.001),
                                  goals, sigmas) == free
    assert _eta_indices_following(_tracker(confident_sigma_m=0.003, confident_radius_m=1.0),
                                  goals, sigmas) == unsure
    assert not _tracker().HasInputPort("sigma_WGoal")  # off: no port to connect
    with pytest.raises(ValueError, match="confident_sigma_m"):
        _tracker(confident_sigma_m=-0.001)
    with pytest.raises(ValueError, match="confident_radius_m"):
        _tracker(confident_sigma_m=0.003, confident_radius_m=-1.0)


def test_a_goal_filter_copy_is_independent_and_continues_as_the_original_would():
    # Copy on write (``GoalFilterSystem``): updating a copy leaves the original untouched,
    # and a copy taken mid-run then fed the same frames ends bit for bit where the original
    # does, the correlation estimator's moments included (they are updated in place).
    rng = np.random.default_rng(5)
    frames = []
    for k in range(120):
        t = k / 30.0
        rpy = RollPitchYaw(0.01 * rng.normal(size=3) + [0.0, 0.0, 0.05 * min(t, 2.0)])
        p = np.array([0.5, 0.1 * min(t, 2.0), 0.3]) + rng.normal(0.0, 0.002, 3)
        frames.append((t, RigidTransform(rpy, p)))
    original = GoalFilter(correlated_noise=True, maneuver_agreement=True, disagreement_frames=5)
    for t, X in frames[:80]:
        original.update(t, X)
    assert original.correlation.ready
    before = original.predict(frames[79][0])
    D1 = original.correlation._D1.copy()
    copy = original.copy()
    for t, X in frames[80:]:
        copy.update(t, X)
    after = original.predict(frames[79][0])
    np.testing.assert_array_equal(after.X.GetAsMatrix34(), before.X.GetAsMatrix34())
    np.testing.assert_array_equal(original.correlation._D1, D1)
    assert original.correlation.num_frames < copy.correlation.num_frames
    for t, X in frames[80:]:
        original.update(t, X)
    end_o, end_c = original.predict(4.0), copy.predict(4.0)
    np.testing.assert_array_equal(end_o.X.GetAsMatrix34(), end_c.X.GetAsMatrix34())
    np.testing.assert_array_equal(end_o.V, end_c.V)
    np.testing.assert_array_equal(end_o.sigma, end_c.sigma)
    assert original.num_restarts == copy.num_restarts


def test_the_station_gives_dct_the_goal_estimates_sigma_when_it_asks():
    from dct_drake.diagram import build_tracking_diagram

    scenario = load_scenario(DEFAULT_SCENARIO,
                             overrides="{dct_tracker: {eta_confident_sigma_m: 0.002}}")
    tracking = build_tracking_diagram(scenario, "dct")
    diagram = tracking.diagram
    context = diagram.CreateDefaultContext()
    diagram.ExecuteInitializationEvents(context)
    tracker = tracking.controller.GetSubsystemByName("dct_tracker")
    # Connected (an unconnected port raises on Eval); NaN before the first frame.
    sigma = tracker.GetInputPort("sigma_WGoal").Eval(tracker.GetMyContextFromRoot(context))
    assert sigma.shape == (6,) and np.all(np.isnan(sigma))
    # The raw goal has no uncertainty to give: refused, naming the field.
    with pytest.raises(ValueError, match="eta_confident_sigma_m"):
        build_tracking_diagram(dataclasses.replace(scenario, estimator="raw"), "dct")


@pytest.mark.parametrize("method, law_name", [("dct", "pose_velocity_controller"),
                                              ("dct-keypoint", "keypoint_velocity_controller")])
def test_without_the_control_points_velocity_the_law_is_the_feedback_alone(method, law_name):
    """``dct_tracker.control_point_velocity: false``: the law gets a zero feed-forward while
    the tracker's own ``V_WNext`` is not zero (mid-approach), and its twist is ``feedback_gain``
    times the pose error to the control point (saturated); true, the law reads ``V_WNext``."""
    from pydrake.systems.analysis import Simulator

    from dct_drake.diagram import build_tracking_diagram
    from dct_drake.saturation import saturate_twist
    from dct_drake.systems.control_laws import pose_differential_velocity

    def law_at(overrides, t=1.0):
        scenario = load_scenario(DEFAULT_SCENARIO, overrides=overrides)
        tracking = build_tracking_diagram(scenario, method)
        simulator = Simulator(tracking.diagram)
        simulator.AdvanceTo(t)
        root = simulator.get_context()
        tracker = tracking.controller.GetSubsystemByName("dct_tracker")
        law = tracking.controller.GetSubsystemByName(law_name)
        law_context = law.GetMyContextFromRoot(root)
        V_next = tracker.GetOutputPort("V_WNext").Eval(tracker.GetMyContextFromRoot(root))
        return scenario, law, law_context, V_next

    scenario, law, context, V_next = law_at("{dct_tracker: {control_point_velocity: false}}")
    assert np.linalg.norm(V_next[3:]) > 0.01
    np.testing.assert_array_equal(law.GetInputPort("V_WE_feedforward").Eval(context), 0.0)
    if method == "dct":
        dt = 1.0 / scenario.control_rate_hz
        X_WNext = law.GetInputPort("X_WE_desired").Eval(context)
        X_WE = law.GetInputPort("X_WE").Eval(context)
        expected = saturate_twist(scenario.dct_tracker.feedback_gain * dt
                                  * pose_differential_velocity(X_WE, X_WNext, dt))
        np.testing.assert_allclose(law.get_output_port().Eval(context), expected, atol=1e-12)
    _, law, context, V_next = law_at("{dct_tracker: {control_point_velocity: true}}")
    np.testing.assert_array_equal(law.GetInputPort("V_WE_feedforward").Eval(context), V_next)
    # False is the default.
    assert load_scenario(DEFAULT_SCENARIO).dct_tracker.control_point_velocity is False
