import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.camera import CameraIntrinsics
from dct_drake.methods.global_plan import (
    IK_ANGLE_TOLERANCE_RAD,
    IK_POSITION_TOLERANCE_M,
    GlobalPlanner,
    min_jerk_durations,
    min_jerk_state,
)
from dct_drake.methods.predictive import make_horizon_qp
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.systems.baselines import (
    AlphaBetaPoseFilter,
    GoalVelocityEstimator,
    HorizonQp,
    ibvs_camera_twist,
    pixel_features,
    point_interaction_matrix,
    pose_error_twist,
    saturate_twist,
)
from dct_drake.trial import simulate_trial

BASELINES = ("pbvs", "pbvs-ff", "ibvs", "predictive", "global-plan")


def _scenario(name, overrides=None):
    return load_scenario(scenarios_dir() / f"{name}.yaml", overrides=overrides)


def _camera_moved(w, v, dt):
    """X_C0C1 of a camera moving for dt with constant body twist (w, v) (first order is
    enough for central differences of the features)."""
    return RigidTransform(RotationMatrix(AngleAxis(np.linalg.norm(w) * dt, w / np.linalg.norm(w))),
                          np.asarray(v) * dt)


def test_pose_error_twist_is_the_world_residual():
    X_WE = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.5, 0.0, 0.4])
    R_delta = RotationMatrix(AngleAxis(0.4, [0.0, 0.6, 0.8]))
    X_WGoal = RigidTransform(R_delta.multiply(X_WE.rotation()), [0.6, -0.1, 0.2])
    e = pose_error_twist(X_WE, X_WGoal)
    np.testing.assert_allclose(e[:3], 0.4 * np.array([0.0, 0.6, 0.8]), atol=1e-12)
    np.testing.assert_allclose(e[3:], [0.1, -0.1, -0.2], atol=1e-12)


def test_saturate_twist_scales_the_whole_twist_by_one_factor_keeping_its_direction():
    # |w| = 5 > 1 and |v| = 0.01 < 0.5: the angular part sets the common factor 0.2, and
    # the linear part shrinks with it (ViSP's rule), so the 6-D direction is unchanged.
    V = saturate_twist([3.0, 0.0, 4.0, 0.0, 0.01, 0.0], max_linear=0.5, max_angular=1.0)
    np.testing.assert_allclose(V, [0.6, 0.0, 0.8, 0.0, 0.002, 0.0])
    # Both parts over: the tighter one decides.
    V = saturate_twist([0.0, 2.0, 0.0, 0.0, 0.0, 2.0], max_linear=0.5, max_angular=1.0)
    np.testing.assert_allclose(V, [0.0, 0.5, 0.0, 0.0, 0.0, 0.5])
    # Within limits: unchanged; non-finite: no motion.
    np.testing.assert_array_equal(saturate_twist([0.1, 0, 0, 0, 0.1, 0]), [0.1, 0, 0, 0, 0.1, 0])
    # Left for the commander to halt on (and count), not hidden as a zero twist.
    assert np.isnan(saturate_twist([np.nan, 0, 0, 0, 0, 0])[0])


def test_every_method_saturates_with_the_one_shared_rule():
    from dct_drake import saturation
    from dct_drake.systems import baselines, control_laws

    assert baselines.saturate_twist is saturation.saturate_twist
    assert control_laws.saturate_twist is saturation.saturate_twist
    # dct's pose law asks for a 1 m step in one 10 ms tick plus a 0.5 rad turn: the
    # command comes out at the linear limit, with the rotation scaled by the same factor.
    law = control_laws.PoseVelocityController(dt=0.01)
    context = law.CreateDefaultContext()
    X_WE = RigidTransform()
    X_WNext = RigidTransform(RotationMatrix.MakeZRotation(0.5), [1.0, 0.0, 0.0])
    law.GetInputPort("X_WE").FixValue(context, X_WE)
    law.GetInputPort("X_WE_desired").FixValue(context, X_WNext)
    V = law.get_output_port().Eval(context)
    raw = control_laws.pose_differential_velocity(X_WE, X_WNext, 0.01)
    np.testing.assert_allclose(np.linalg.norm(V[3:]), 0.5, rtol=1e-12)
    np.testing.assert_allclose(V, raw * (0.5 / 100.0), rtol=1e-12)


def _goal_velocity_after(first, second):
    """V_WGoal of a GoalVelocityEstimator that saw ``first`` at t = 0, ``second`` at 10 ms."""
    from pydrake.systems.analysis import Simulator

    estimator = GoalVelocityEstimator(period_s=0.01, alpha=0.3)
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    port = estimator.GetInputPort("X_WGoal")
    port.FixValue(context, first)
    simulator.Initialize()
    port.FixValue(context, second)
    simulator.AdvanceTo(0.01)
    return estimator.GetOutputPort("V_WGoal").Eval(context)


def test_goal_velocity_estimator_restarts_on_a_new_track_instead_of_a_velocity_kick():
    start = RigidTransform([0.4, 0.0, 0.4])
    # The goal appears 0.3 m away (first detection after the hold value): a new track, at rest.
    V = _goal_velocity_after(start, RigidTransform([0.6, 0.0, 0.15]))
    np.testing.assert_array_equal(V, np.zeros(6))
    # A quarter turn (the goal moved to another symmetric equivalent): also a new track.
    V = _goal_velocity_after(start, RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2),
                                                   start.translation()))
    np.testing.assert_array_equal(V, np.zeros(6))
    # A 3 cm step (as the scenarios script) is filtered as motion: beta / dt * 3 cm.
    V = _goal_velocity_after(start, RigidTransform([0.43, 0.0, 0.4]))
    beta = 0.3 * 0.3 / (2 - 0.3)
    np.testing.assert_allclose(V[3], beta / 0.01 * 0.03, rtol=1e-9)


def test_alpha_beta_filter_recovers_a_constant_goal_twist():
    dt = 0.01
    V_true = np.array([0.0, 0.0, np.deg2rad(12.0), 0.0, 0.04, -0.02])  # [w; v]
    f = AlphaBetaPoseFilter(dt=dt, alpha=0.3)
    X0 = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.6, 0.05, 0.13])
    state = AlphaBetaPoseFilter.initial_state(X0)
    for k in range(1, 201):
        angle = V_true[2] * k * dt
        X = RigidTransform(RotationMatrix(AngleAxis(angle, [0, 0, 1])).multiply(X0.rotation()),
                           X0.translation() + V_true[3:] * k * dt)
        state = f.step(state, X)
    _, V_hat = AlphaBetaPoseFilter.unpack(state)
    np.testing.assert_allclose(V_hat, V_true, atol=1e-4)


def test_interaction_matrix_matches_finite_differences_of_projected_features():
    intrinsics = CameraIntrinsics()
    rng = np.random.default_rng(3)
    p_CK = np.column_stack([rng.uniform(-0.08, 0.08, (6, 2)), rng.uniform(0.2, 0.5, 6)])
    w, v = np.array([0.3, -0.5, 0.2]), np.array([0.05, 0.02, -0.1])
    L = point_interaction_matrix(p_CK, intrinsics)
    dt = 1e-5
    # Static points seen from the moved camera: p_C1K = X_C0C1^-1 p_C0K.
    s_plus = pixel_features(_camera_moved(w, v, dt).inverse().multiply(p_CK.T).T, intrinsics)
    s_minus = pixel_features(_camera_moved(w, v, -dt).inverse().multiply(p_CK.T).T, intrinsics)
    s_dot = (s_plus - s_minus) / (2 * dt)
    np.testing.assert_allclose(L @ np.concatenate([w, v]), s_dot, rtol=1e-5, atol=1e-3)


def test_ibvs_twist_moves_the_camera_toward_the_desired_view():
    intrinsics = CameraIntrinsics()
    p_C_desired = np.array([[-0.03, -0.03, 0.25], [0.03, -0.03, 0.25], [0.03, 0.03, 0.28],
                            [-0.03, 0.03, 0.28]])
    # The camera was displaced by X_DC from the desired pose D; the law should undo it.
    X_DC = RigidTransform(RollPitchYaw(0.05, -0.04, 0.1), [0.01, -0.02, -0.03])
    p_CK = X_DC.inverse().multiply(p_C_desired.T).T
    V = ibvs_camera_twist(p_CK, pixel_features(p_C_desired, intrinsics), gain=1.0,
                          intrinsics=intrinsics)
    # To first order the camera twist is -log(X_DC) expressed in C.
    residual = pose_error_twist(X_DC, RigidTransform())
    expected = np.concatenate([X_DC.rotation().inverse() @ residual[:3],
                               X_DC.rotation().inverse() @ residual[3:]])
    assert np.dot(V, expected) > 0.9 * np.linalg.norm(V) * np.linalg.norm(expected)


def test_horizon_qp_respects_its_velocity_and_acceleration_bounds():
    qp = make_horizon_qp(0.01)
    V_prev = np.array([0.5, -0.3, 0.0, 0.2, -0.1, 0.3])
    V = qp.solve([0.8, -0.5, 1.2, 0.3, -0.4, 0.2], [0.1, 0.0, 0.0, 0.05, 0.0, 0.0], V_prev)
    assert V.shape == (qp.num_steps, 6)
    tol = 1e-6
    assert np.all(np.abs(V) <= qp.max_speed + tol)
    assert np.all(np.abs(V[0] - V_prev) <= qp.max_acceleration * qp.period_s + tol)
    assert np.all(np.abs(np.diff(V, axis=0)) <= qp.max_acceleration * qp.step_s + tol)
    # A large residual drives the plan onto the bounds (the bounds are what is tested here).
    assert np.any(np.abs(V) >= qp.max_speed - 1e-4)


def test_horizon_qp_follows_a_moving_goal_and_pulls_toward_a_static_one():
    qp = HorizonQp(period_s=0.01)
    V_goal = np.array([0.0, 0.0, 0.2, 0.03, -0.02, 0.0])
    np.testing.assert_allclose(qp.solve(np.zeros(6), V_goal, V_goal)[0], V_goal, atol=1e-6)
    e = np.array([0.0, 0.0, 0.0, 0.002, 0.0, 0.0])
    V = qp.solve(e, np.zeros(6), np.zeros(6))
    assert V[0, 3] > 0 and np.allclose(V[0, [0, 1, 2, 4, 5]], 0.0, atol=1e-8)


def test_min_jerk_timing_peaks_at_the_joint_speed_cap():
    waypoints = np.array([[0.0, 0.0], [1.0, -0.5], [1.2, 0.5]])
    cap = 1.0
    durations = min_jerk_durations(waypoints, cap)
    t = np.linspace(0.0, durations.sum(), 2001)
    q, v = map(np.array, zip(*(min_jerk_state(waypoints, durations, ti) for ti in t)))
    assert np.abs(v).max() == pytest.approx(cap, rel=1e-3)
    assert np.abs(v).max() <= cap + 1e-12
    np.testing.assert_allclose(q[-1], waypoints[-1])
    np.testing.assert_allclose(min_jerk_state(waypoints, durations, durations[0])[0],
                               waypoints[1], atol=1e-12)


def test_min_jerk_timing_keeps_a_short_step_within_the_acceleration_bound():
    cap, a_max = 1.0, 8.0
    short = np.array([[0.0, 0.0], [0.05, -0.02]])
    long = np.array([[0.0, 0.0], [1.0, 0.5]])
    for waypoints in (short, long):
        durations = min_jerk_durations(waypoints, cap, a_max)
        t = np.linspace(0.0, durations.sum(), 4001)
        v = np.array([min_jerk_state(waypoints, durations, ti)[1] for ti in t])
        a = np.diff(v, axis=0) / np.diff(t)[:, None]
        assert np.abs(a).max() <= a_max * (1 + 1e-3) and np.abs(v).max() <= cap + 1e-12
    # The short step peaks at the acceleration bound (0.19 s, not the cap's 0.09 s); the long
    # one keeps its speed-limited timing.
    assert min_jerk_durations(short, cap, a_max)[0] == pytest.approx(
        np.sqrt(10 / np.sqrt(3) * 0.05 / a_max))
    np.testing.assert_allclose(min_jerk_durations(long, cap, a_max),
                               min_jerk_durations(long, cap))


def test_global_planner_goes_around_the_wall_of_obstacle_arc():
    scenario = _scenario("obstacle_arc")
    planner = GlobalPlanner(scenario)
    q_start = np.asarray(scenario.robot.initial_q, dtype=float)
    X_WGoal = scenario.target.initial_pose.GetDeterministicValue().multiply(
        scenario.grasp_offset.GetDeterministicValue())
    q_direct = planner.solve_ik(X_WGoal, q_start)
    assert q_direct is not None
    assert not planner.edge_free(q_start, q_direct)
    waypoints = planner.plan(q_start, X_WGoal)
    assert waypoints is not None and len(waypoints) >= 3
    np.testing.assert_array_equal(waypoints[0], q_start)
    for q_a, q_b in zip(waypoints[:-1], waypoints[1:]):
        assert planner.edge_free(q_a, q_b)
    e = pose_error_twist(planner.grasp_pose(waypoints[-1]), X_WGoal)
    assert np.abs(e[3:]).max() <= IK_POSITION_TOLERANCE_M + 1e-6
    assert np.linalg.norm(e[:3]) <= IK_ANGLE_TOLERANCE_RAD + 1e-6


@pytest.mark.parametrize("method", BASELINES)
def test_baseline_converges_on_a_static_target_within_the_speed_cap(method):
    # 5 s: every baseline settles within 2.2 s here (pbvs-ff the last).
    scenario = _scenario("mixed_disturbance", "target: {motion: []}\nduration_s: 5.0")
    result = simulate_trial(scenario, method)
    log = result.log
    error = np.linalg.norm(log.p_WGoal[-1] - log.p_WG[-1])
    assert error < 0.005, f"{method}: final position error {1e3 * error:.2f} mm"
    cap = scenario.robot.max_joint_speed
    assert np.abs(log.v_commanded).max() <= cap * (1 + 1e-9)
    assert not result.metrics.collision


def test_a_non_finite_goal_reaches_the_commander_as_a_non_finite_twist():
    """The laws pass a NaN on (the commander halts on it and counts it, see test_safety);
    the predictive QP, which keeps its last twist, starts again from rest after one."""
    from pydrake.systems.analysis import Simulator

    from dct_drake.systems.baselines import PredictiveController
    from dct_drake.systems.control_laws import PoseVelocityController

    X_nan = RigidTransform([np.nan, 0.0, 0.0])
    law = PoseVelocityController(dt=0.01)
    context = law.CreateDefaultContext()
    law.GetInputPort("X_WE").FixValue(context, RigidTransform())
    law.GetInputPort("X_WE_desired").FixValue(context, X_nan)
    assert not np.all(np.isfinite(law.get_output_port().Eval(context)))

    predictive = PredictiveController(qp=make_horizon_qp(0.01), period_s=0.01)
    simulator = Simulator(predictive)
    context = simulator.get_mutable_context()
    predictive.GetInputPort("X_WE").FixValue(context, RigidTransform())
    predictive.GetInputPort("V_WGoal").FixValue(context, np.zeros(6))
    goal = predictive.GetInputPort("X_WGoal").FixValue(context, X_nan)
    simulator.AdvanceTo(0.015)
    assert not np.all(np.isfinite(predictive.get_output_port().Eval(context)))
    np.testing.assert_array_equal(context.get_discrete_state(0).get_value(), np.zeros(6))
    goal.GetMutableData().set_value(RigidTransform([0.05, 0.0, 0.0]))
    simulator.AdvanceTo(0.025)
    V = predictive.get_output_port().Eval(context)
    assert np.all(np.isfinite(V)) and V[3] > 0.0
