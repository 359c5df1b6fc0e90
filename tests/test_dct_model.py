"""DctModel_: the paper's continuous-time model as a scalar-converting Drake system."""

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Linearize, LogVectorOutput

from dct_drake.analysis.lyapunov import model_matrices
from dct_drake.primitive import DctParams, DctPrimitive, dct_acceleration
from dct_drake.systems.dct_model import DctModel, DctModel_

PARAMS = DctParams(k=100.0, c=20.0, m=1.0)
DT = 0.01


@pytest.fixture(scope="module")
def primitive():
    """A 2-D primitive fitted to a minimum-jerk reach plus a bump that starts and ends at 0."""
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    tau = t / 2.0
    reach = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    demo = np.stack([0.3 * reach, 0.1 * np.sin(np.pi * tau)], axis=1)
    return DctPrimitive.fit(demo, DT, PARAMS)


def _simulate(model, goal, t_end, *, x0=None, period=DT, accuracy=1e-10):
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(goal))
    builder.AddSystem(model)
    builder.Connect(source.get_output_port(), model.get_input_port())
    log = LogVectorOutput(model.GetOutputPort("state"), builder, publish_period=period)
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    if x0 is not None:
        model.GetMyMutableContextFromRoot(simulator.get_mutable_context()).SetContinuousState(x0)
    simulator.AdvanceTo(t_end)
    data = log.FindLog(simulator.get_context())
    return data.sample_times(), data.data()


def _linearize(model, goal):
    context = model.CreateDefaultContext()
    model.get_input_port().FixValue(context, goal)
    context.SetContinuousState(model.equilibrium_state(goal))
    return Linearize(
        model, context,
        input_port_index=model.get_input_port().get_index(),
        output_port_index=model.GetOutputPort("x").get_index(),
    )


def test_ports_and_state_layout():
    model = DctModel(params=PARAMS, num_dims=3, start=[0.1, 0.2, 0.3])
    assert model.get_input_port().get_name() == "d"
    assert model.get_input_port().size() == 3
    assert model.GetOutputPort("x").size() == 3
    assert model.GetOutputPort("state").size() == 6
    assert model.num_continuous_states() == 6
    context = model.CreateDefaultContext()
    # Default state: at rest on the start.
    np.testing.assert_array_equal(
        context.get_continuous_state_vector().CopyToVector(), [0.1, 0.2, 0.3, 0, 0, 0]
    )
    context.SetContinuousState([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    np.testing.assert_array_equal(model.GetOutputPort("x").Eval(context), [1.0, 2.0, 3.0])
    # The outputs read the state only, so the model can close a loop with its input.
    assert not model.HasAnyDirectFeedthrough()


@pytest.mark.parametrize("with_primitive", [False, True])
def test_scalar_conversion(with_primitive, primitive):
    model = DctModel(params=PARAMS, num_dims=2, primitive=primitive if with_primitive else None)
    autodiff = model.ToAutoDiffXd()
    symbolic = model.ToSymbolic()
    assert isinstance(autodiff, DctModel_[AutoDiffXd])
    assert isinstance(symbolic, DctModel_[Expression])
    assert symbolic.num_continuous_states() == (5 if with_primitive else 4)
    # The converted model evaluates the same derivatives (AutoDiffXd values equal the floats).
    goal = np.array([0.4, -0.1])
    z = np.array([0.1, 0.05, 0.3, -0.2] + ([0.7] if with_primitive else []))
    derivatives = []
    for system in (model, autodiff):
        context = system.CreateDefaultContext()
        system.get_input_port().FixValue(context, goal)
        context.SetContinuousState(z)
        derivatives.append(system.EvalTimeDerivatives(context).CopyToVector())
    autodiff_values = np.array([v.value() for v in derivatives[1]])
    np.testing.assert_allclose(autodiff_values, derivatives[0], rtol=0, atol=1e-12)


def test_float_simulation_matches_dct_acceleration_integration():
    """Drake's simulation of the model equals a hand-rolled RK4 of dct_acceleration."""
    eta = 1.7
    goal = np.array([0.5, -0.3])
    x0 = np.array([0.0, 0.2])
    v0 = np.array([0.4, 0.0])
    model = DctModel(params=PARAMS, num_dims=2, eta=eta)
    t, z = _simulate(model, goal, 1.0, x0=np.concatenate([x0, v0]))

    def f(state):
        x, xdot = state[:2], state[2:]
        return np.concatenate([
            xdot,
            dct_acceleration(x, xdot, goal, 0.0, k=PARAMS.k, c=PARAMS.c, m=PARAMS.m, eta=eta),
        ])

    h = 5e-4
    state = np.concatenate([x0, v0])
    reference = [state]
    for _ in range(int(round(1.0 / h))):
        k1 = f(state)
        k2 = f(state + 0.5 * h * k1)
        k3 = f(state + 0.5 * h * k2)
        k4 = f(state + h * k3)
        state = state + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        reference.append(state)
    reference = np.array(reference)[:: int(round(DT / h))]
    assert reference.shape == z.T.shape
    np.testing.assert_allclose(z.T, reference, rtol=0, atol=1e-7)
    # And it moved: the check is not met by a model that stays put.
    assert np.max(np.abs(z[:2, -1] - x0)) > 0.2


def test_simulation_with_primitive_matches_rollout(primitive):
    """With a fitted primitive the phase and forcing are the primitive's: the continuous model
    reproduces DctPrimitive.rollout (a first-order-hold discretisation, O(dt^2))."""
    eta = 1.5
    goal = np.array([0.5, -0.2])
    start = np.array([0.0, 0.1])
    reference = primitive.rollout(start, goal, eta)
    model = DctModel(num_dims=2, primitive=primitive, start=start, eta=eta)
    t, z = _simulate(model, goal, (len(reference) - 1) * DT, accuracy=1e-7)
    x = z[:2].T
    assert x.shape == reference.shape
    np.testing.assert_allclose(x, reference, rtol=0, atol=2e-5)
    # The phase state follows exp(-gamma t / eta).
    np.testing.assert_allclose(z[4], np.exp(-primitive.gamma * t / eta), rtol=1e-6)
    # The forcing matters: the rollout differs from the unforced spring by centimetres.
    unforced = _simulate(DctModel(params=PARAMS, num_dims=2, start=start, eta=eta), goal,
                         (len(reference) - 1) * DT, accuracy=1e-6)[1][:2].T
    assert np.max(np.abs(unforced - reference)) > 0.01


@pytest.mark.parametrize("eta", [0.5, 1.0, 3.0])
def test_linearize_without_phase_is_the_paper_model(eta):
    A, B = model_matrices(k=PARAMS.k, c=PARAMS.c, m=PARAMS.m, eta=eta)
    linear = _linearize(DctModel(params=PARAMS, num_dims=1, eta=eta), np.array([0.3]))
    np.testing.assert_allclose(linear.A(), A, rtol=0, atol=1e-9)
    np.testing.assert_allclose(linear.B(), B, rtol=0, atol=1e-9)


def test_linearize_with_phase(primitive):
    """At the equilibrium x = d, x' = 0, s = 0 the (x, x') block and B are the paper's; the
    phase column is d f_c / d s = shape(0) + (d - x0) over eta^2, the phase row -gamma / eta."""
    eta = 1.5
    goal = np.array([0.5, -0.2])
    start = np.array([0.0, 0.1])
    model = DctModel(num_dims=2, primitive=primitive, start=start, eta=eta)
    linear = _linearize(model, goal)
    A1, B1 = model_matrices(k=PARAMS.k, c=PARAMS.c, m=PARAMS.m, eta=eta)
    A_expected = np.kron(A1, np.eye(2))
    B_expected = np.kron(B1, np.eye(2))
    np.testing.assert_allclose(linear.A()[:4, :4], A_expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(linear.B()[:4], B_expected, rtol=0, atol=1e-9)
    phase_column = (primitive.shape_term(0.0) + (goal - start)) / eta**2
    assert np.max(np.abs(phase_column)) > 1e-3  # the column is not trivially zero
    np.testing.assert_allclose(linear.A()[2:4, 4], phase_column, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(linear.A()[4], [0, 0, 0, 0, -primitive.gamma / eta], atol=1e-12)
    np.testing.assert_allclose(linear.B()[4], [0, 0], atol=1e-12)


def test_bad_arguments_are_named(primitive):
    with pytest.raises(ValueError, match="num_dims"):
        DctModel(params=PARAMS, num_dims=0)
    with pytest.raises(ValueError, match="eta"):
        DctModel(params=PARAMS, num_dims=1, eta=-1.0)
    with pytest.raises(ValueError, match="start"):
        DctModel(params=PARAMS, num_dims=2, start=[0.0])
    with pytest.raises(ValueError, match="2 dimensions"):
        DctModel(num_dims=3, primitive=primitive)
    with pytest.raises(ValueError, match="fitted with"):
        DctModel(params=DctParams(k=50.0), num_dims=2, primitive=primitive)
