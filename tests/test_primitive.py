"""The primitive reproduces, time-scales and generalizes demos; the fast rollout is exact."""

import math

import numpy as np
import pytest

from dct_drake.primitive import DctParams, DctPrimitive, dct_acceleration

DT = 0.01  # s
T = 2.0  # s, demo duration


def _min_jerk_profile(num_samples):
    tau = np.linspace(0.0, 1.0, num_samples)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def _approach_demo():
    """A 0.5 m minimum-jerk straight approach in 3D."""
    phi = _min_jerk_profile(round(T / DT) + 1)
    p_start = np.array([0.4, -0.1, 0.3])
    p_goal = p_start + np.array([0.3, 0.4, 0.0])
    return p_start + np.outer(phi, p_goal - p_start)


def _arc_demo(height=0.1, rise=0.0):
    """A 0.5 m approach along x that arcs ``height`` up in z over an obstacle, ending
    ``rise`` higher than it starts."""
    phi = _min_jerk_profile(round(T / DT) + 1)
    demo = np.zeros((phi.size, 3))
    demo[:, 0] = 0.5 * phi
    demo[:, 2] = rise * phi + 4.0 * height * phi * (1.0 - phi)
    return demo


def _clearance(X, goal):
    """Height of the arc above the higher of its start and goal (m)."""
    return X[:, 2].max() - max(X[0, 2], goal[2])


def _loop_demo(radius=0.1):
    """A closed loop in the xy plane: same start and end, peak distance 2 * radius."""
    phi = _min_jerk_profile(round(T / DT) + 1)
    angle = 2.0 * np.pi * phi
    return np.stack(
        [radius * np.sin(angle), radius * (1.0 - np.cos(angle)), np.zeros_like(angle)], axis=1
    )


def _rmse(a, b):
    return math.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))


@pytest.mark.parametrize("make_demo", [_approach_demo, _arc_demo], ids=["approach", "arc"])
def test_rollout_reproduces_demo(make_demo):
    demo = make_demo()
    primitive = DctPrimitive.fit(demo, DT)
    X = primitive.rollout(demo[0], demo[-1])
    assert X.shape == demo.shape
    assert _rmse(X, demo) <= 2e-3
    assert np.linalg.norm(X[-1] - demo[-1]) <= 0.5e-3


def test_decoupled_forcing_keeps_loop_classic_collapses():
    demo = _loop_demo()
    demo_peak = np.linalg.norm(demo - demo[0], axis=1).max()

    decoupled = DctPrimitive.fit(demo, DT, DctParams(forcing="decoupled"))
    X = decoupled.rollout(demo[0], demo[-1])
    peak = np.linalg.norm(X - X[0], axis=1).max()
    assert abs(peak - demo_peak) <= 0.1 * demo_peak
    assert _rmse(X, demo) <= 2e-3

    classic = DctPrimitive.fit(demo, DT, DctParams(forcing="classic"))
    X_classic = classic.rollout(demo[0], demo[-1])
    assert np.linalg.norm(X_classic - X_classic[0], axis=1).max() <= 1e-3


def test_classic_forcing_reproduces_point_to_point_demo():
    # The ablation baseline is a working DMP where d != x0.
    demo = _approach_demo()
    classic = DctPrimitive.fit(demo, DT, DctParams(forcing="classic"))
    X = classic.rollout(demo[0], demo[-1])
    assert _rmse(X, demo) <= 2e-3


def _time_to_fraction(X, start, goal, fraction):
    """Time (s) at which the progress along start -> goal first reaches ``fraction``."""
    direction = goal - start
    progress = (X - start) @ direction / (direction @ direction)
    j = int(np.argmax(progress >= fraction))
    assert j > 0 and progress[j] >= fraction
    # Linear interpolation between the samples either side.
    alpha = (fraction - progress[j - 1]) / (progress[j] - progress[j - 1])
    return (j - 1 + alpha) * DT


def test_time_to_95_percent_scales_with_eta():
    demo = _approach_demo()
    primitive = DctPrimitive.fit(demo, DT)
    t_95 = {}
    for eta in (0.5, 1.0, 2.0, 3.0):
        X = primitive.rollout(demo[0], demo[-1], eta)
        assert X.shape[0] == round(eta * (demo.shape[0] - 1)) + 1
        t_95[eta] = _time_to_fraction(X, demo[0], demo[-1], 0.95)
    for eta in (0.5, 2.0, 3.0):
        assert t_95[eta] / t_95[1.0] == pytest.approx(eta, rel=0.05)


def test_new_start_and_goal_are_reached():
    demo = _approach_demo()
    primitive = DctPrimitive.fit(demo, DT)
    start = demo[0] + np.array([0.05, -0.03, 0.02])
    goal = demo[-1] + np.array([-0.1, 0.08, 0.12])
    for eta in (1.0, 1.5):
        X, V = primitive.rollout(start, goal, eta, return_velocity=True)
        np.testing.assert_array_equal(X[0], start)
        assert np.linalg.norm(X[-1] - goal) <= 0.5e-3
        assert np.linalg.norm(V[-1]) <= 5e-3  # m/s: at rest


def test_arc_height_is_kept_when_goal_moves():
    # The goal offset is taken up by the spring within about 0.5 s, so the arc rides on the
    # offset: its clearance over the higher end point is kept for goals moved sideways or up.
    demo = _arc_demo(height=0.1)
    demo_clearance = _clearance(demo, demo[-1])
    primitive = DctPrimitive.fit(demo, DT)
    for offset in ([0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]):
        goal = demo[-1] + np.array(offset)
        X = primitive.rollout(demo[0], goal)
        assert abs(_clearance(X, goal) - demo_clearance) <= 0.1 * demo_clearance
        assert np.linalg.norm(X[-1] - goal) <= 0.5e-3


def test_classic_forcing_scales_arc_with_goal_distance():
    # With d != x0 in z both forcings reproduce the demo; moving the goal 10 cm up triples
    # d - x0, which the classic forcing multiplies into the arc and the decoupled one does not.
    demo = _arc_demo(height=0.1, rise=0.05)
    demo_clearance = _clearance(demo, demo[-1])
    goal = demo[-1] + np.array([0.0, 0.0, 0.1])
    clearance = {}
    for forcing in ("decoupled", "classic"):
        primitive = DctPrimitive.fit(demo, DT, DctParams(forcing=forcing))
        assert _rmse(primitive.rollout(demo[0], demo[-1]), demo) <= 2e-3
        clearance[forcing] = _clearance(primitive.rollout(demo[0], goal), goal)
    assert abs(clearance["decoupled"] - demo_clearance) <= 0.1 * demo_clearance
    assert clearance["classic"] >= 2.0 * demo_clearance


@pytest.mark.parametrize("forcing", ["decoupled", "classic"])
def test_fast_rollout_equals_step_by_step_integration(forcing):
    demo = _arc_demo()
    primitive = DctPrimitive.fit(demo, DT, DctParams(forcing=forcing))
    start = demo[0] + np.array([0.02, 0.01, -0.03])
    goal = demo[-1] + np.array([0.05, -0.1, 0.02])
    v0 = np.array([0.1, -0.2, 0.05])
    for eta in (0.7, 1.0, 2.3):
        X, V = primitive.rollout(start, goal, eta, start_velocity=v0, return_velocity=True)
        X_ref, V_ref = primitive.rollout_reference(
            start, goal, eta, start_velocity=v0, return_velocity=True
        )
        np.testing.assert_allclose(X, X_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(V, V_ref, rtol=0, atol=1e-9)
        # Cached maps give the same numbers on a second call.
        np.testing.assert_array_equal(primitive.rollout(start, goal, eta, start_velocity=v0), X)


def test_discrete_scheme_matches_continuous_model():
    # The continuous-time system will integrate dct_acceleration + forcing; the sampled
    # rollout must be the same trajectory.
    demo = _approach_demo()
    primitive = DctPrimitive.fit(demo, DT)
    p = primitive.params
    start, goal, eta = demo[0], demo[-1] + 0.05, 1.5
    X = primitive.rollout(start, goal, eta)

    def rate(t, z):
        x, v = z
        f = primitive.forcing(primitive.phase(t, eta), goal, start)
        return np.array([v, dct_acceleration(x, v, goal, f, k=p.k, c=p.c, m=p.m, eta=eta)])

    substeps = 10
    h = DT / substeps
    z = np.array([start, np.zeros(3)])
    X_rk4 = [start]
    for j in range(X.shape[0] - 1):
        for i in range(substeps):
            t = (j * substeps + i) * h
            k1 = rate(t, z)
            k2 = rate(t + h / 2, z + h / 2 * k1)
            k3 = rate(t + h / 2, z + h / 2 * k2)
            k4 = rate(t + h, z + h * k3)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X_rk4.append(z[0])
    assert np.abs(X - np.array(X_rk4)).max() <= 0.05e-3


def test_moving_goal_converges_to_final_goal():
    demo = _approach_demo()
    primitive = DctPrimitive.fit(demo, DT)
    num = 2 * demo.shape[0]
    t = DT * np.arange(num)
    # The goal drifts 0.2 m sideways at 0.2 m/s for 1 s, then stops (the paper's d_f).
    drift = np.minimum(t, 1.0)[:, np.newaxis] * np.array([0.0, -0.2, 0.1])
    goals = demo[-1] + drift
    d_f = goals[-1]
    X = primitive.integrate(goals, demo[0])
    assert X.shape == (num, 3)
    # Still far from d_f while the goal moves, converged at the end.
    assert np.linalg.norm(X[50] - d_f) >= 0.1
    assert np.linalg.norm(X[-1] - d_f) <= 0.1e-3
    # And the fixed-goal rollout is integrate() with a constant goal.
    np.testing.assert_allclose(
        primitive.integrate(np.tile(d_f, (demo.shape[0], 1)), demo[0]),
        primitive.rollout(demo[0], d_f),
        rtol=0,
        atol=1e-9,
    )


def test_forcing_evaluates_on_autodiff():
    from pydrake.autodiffutils import AutoDiffXd

    demo = _arc_demo()
    primitive = DctPrimitive.fit(demo, DT)
    s, ds = 0.4, 1e-6
    f_ad = primitive.forcing(AutoDiffXd(s, [1.0]), demo[-1], demo[0])
    value = np.array([f.value() for f in f_ad])
    derivative = np.array([f.derivatives()[0] for f in f_ad])
    np.testing.assert_allclose(value, primitive.forcing(s, demo[-1], demo[0]), atol=1e-12)
    fd = (
        primitive.forcing(s + ds, demo[-1], demo[0]) - primitive.forcing(s - ds, demo[-1], demo[0])
    ) / (2 * ds)
    np.testing.assert_allclose(derivative, fd, rtol=1e-5, atol=1e-6)


def test_fit_stores_demo_facts():
    demo = _approach_demo()
    primitive = DctPrimitive.fit(demo, DT, DctParams(num_basis=20))
    assert primitive.weights.shape == (20, 3)
    np.testing.assert_array_equal(primitive.start, demo[0])
    np.testing.assert_array_equal(primitive.goal, demo[-1])
    assert primitive.num_samples == demo.shape[0]
    assert primitive.dt == DT
    assert primitive.duration == pytest.approx(T)
    # Default gamma: the phase has decayed to 0.01 at the end of the demo.
    assert primitive.phase(T, eta=1.0) == pytest.approx(0.01)


@pytest.mark.parametrize(
    "field, value",
    [
        ("k", 0.0),
        ("c", -1.0),
        ("m", float("nan")),
        ("eta", 0.0),
        ("gamma", -1.0),
        ("num_basis", 1),
        ("num_basis", 2.5),
        ("width_scale", 0.0),
        ("forcing", "hybrid"),
    ],
)
def test_params_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=f"DctParams.{field}"):
        DctParams(**{field: value})


def test_fit_and_rollout_reject_bad_input():
    demo = _approach_demo()
    with pytest.raises(ValueError, match="demo"):
        DctPrimitive.fit(demo[:3], DT)
    with pytest.raises(ValueError, match="dt"):
        DctPrimitive.fit(demo, 0.0)
    primitive = DctPrimitive.fit(demo, DT)
    with pytest.raises(ValueError, match="goal"):
        primitive.rollout(demo[0], demo[-1, :2])
    with pytest.raises(ValueError, match="eta"):
        primitive.rollout(demo[0], demo[-1], -1.0)


def test_online_step_equals_integrate_with_a_constant_goal():
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    tau = t / t[-1]
    demo = np.column_stack([0.3 * (10 * tau**3 - 15 * tau**4 + 6 * tau**5), 0.1 * np.sin(np.pi * tau)])
    primitive = DctPrimitive.fit(demo, 0.01)
    start, goal = np.array([0.05, -0.02]), np.array([0.4, 0.1])
    reference = primitive.integrate(np.tile(goal, (120, 1)), start, return_velocity=True)
    x, v = start.copy(), np.zeros(2)
    for j in range(119):
        x, v = primitive.step(x, v, j, goal, start)
    np.testing.assert_allclose(x, reference[0][-1], atol=1e-12)
    np.testing.assert_allclose(v, reference[1][-1], atol=1e-12)


@pytest.mark.parametrize("forcing", ["decoupled", "classic"])
@pytest.mark.parametrize("eta", [0.3, 1.0, 2.5])
def test_goal_sensitivity_is_the_derivative_of_the_rollout(forcing, eta):
    primitive = DctPrimitive.fit(_arc_demo(), 0.01, DctParams(forcing=forcing))
    start = np.array([0.0, 0.0, 0.0])
    goal = np.array([0.4, 0.1, -0.05])
    S = primitive.goal_sensitivity(eta)
    h = 1e-4
    for axis in range(3):
        bumped = goal.copy()
        bumped[axis] += h
        dX = (primitive.rollout(start, bumped, eta) - primitive.rollout(start, goal, eta)) / h
        np.testing.assert_allclose(dX[:, axis], S[:, axis], atol=1e-6)
        others = [i for i in range(3) if i != axis]
        np.testing.assert_allclose(dX[:, others], 0.0, atol=1e-9)
    # A sample at the start does not move with the goal; the last one moves with it.
    assert abs(S[0, 0]) < 1e-12
    assert S[-1, 0] == pytest.approx(1.0, abs=0.02)


def test_fits_of_one_demo_share_their_rollout_maps_read_only():
    """A sweep fits the same demonstration in every trial: the second fit reuses the
    first one's maps (the same arrays), which nothing can modify, and rolls out the same;
    a fit with other parameters gets its own."""
    demo = _approach_demo()
    first = DctPrimitive.fit(demo, DT)
    X_first = first.rollout(demo[0], demo[-1] + 0.05, eta=1.3)
    second = DctPrimitive.fit(demo, DT)
    X_second = second.rollout(demo[0], demo[-1] + 0.05, eta=1.3)
    np.testing.assert_array_equal(X_second, X_first)
    maps = second._maps[1.3]
    assert maps is first._maps[1.3]
    with pytest.raises(ValueError):
        maps.L_x[0, 0] = 1.0
    other = DctPrimitive.fit(demo, DT, DctParams(num_basis=12))
    other.rollout(demo[0], demo[-1], eta=1.3)
    assert other._maps[1.3] is not maps
