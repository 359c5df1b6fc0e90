"""The paper's continuous-time model (Sec. III-A, III-B) as a scalar-convertible Drake system.

The equations live in ``dct_drake.primitive.dct_acceleration``; this system only wires state,
input and outputs around it, so that Drake's ``Linearize``, ``ToAutoDiffXd`` and
``ToSymbolic`` (for the analysis package) see exactly the model the numpy core rolls out.
"""

import contextlib

import numpy as np

from pydrake.symbolic import Expression
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from dct_drake.primitive import DctParams, dct_acceleration


def _quiet_floating_point_flags(T):
    # Drake's symbolic arithmetic leaves the FE_INVALID flag raised, which numpy reports as a
    # spurious "invalid value encountered" warning after every object-array operation.
    return np.errstate(invalid="ignore") if T is Expression else contextlib.nullcontext()


@TemplateSystem.define("DctModel_")
def DctModel_(T):

    class Impl(LeafSystem_[T]):
        """The time-scaled spring-damper of every motion dimension, driven by the goal d.

        .. pydrake_system::

            name: DctModel
            input_ports:
            - d
            output_ports:
            - x
            - state

        Per dimension, ``eta^2 x'' = (c/m)((k/c)(d - x) - eta x') + f_c`` with ``d`` the goal
        (target coordinate, same units as x). Without a primitive ``f_c = 0``, which is the
        paper's ``x' = A_eta x + B_eta d``. With a fitted ``DctPrimitive`` the system also
        carries the phase ``s`` with ``s' = -gamma s / eta`` (s(0) = 1) and uses the
        primitive's forcing, by default the decoupled ``f_c = (shape(s) + (d - x0)) s``, which
        fades with the phase. Phase rate and forcing are the primitive's own methods, so the
        model and the rollouts share them.

        The continuous state is ``(x (D), x' (D))``, then ``s`` if there is a phase.
        ``x`` outputs the positions, ``state`` the whole continuous state.

        Linearized at rest on the goal (x = d, x' = 0, s = 0), the (x, x') block and B are
        the paper's A_eta and B_eta; with a phase, its column is (shape(0) + (d - x0)) / eta^2
        in the x'' rows and its row is -gamma / eta, so the spectrum only gains -gamma / eta.
        """

        def _construct(
            self, *, params=None, num_dims, eta=None, primitive=None, start=None,
            converter=None,
        ):
            """
            Args:
                params: the shared DctParams (k, c, m, eta); default the primitive's, else
                    DctParams().
                num_dims: D, the number of motion dimensions.
                eta: time scale overriding ``params.eta`` (dimensionless, > 0).
                primitive: a fitted ``dct_drake.primitive.DctPrimitive`` of D dimensions;
                    adds the phase state and its forcing.
                start: x0 (D), the start of the motion: the default position and the
                    reference of the amplitude term; default the primitive's demo start,
                    else zeros.
            """
            LeafSystem_[T].__init__(self, converter=converter)
            if params is None:
                params = DctParams() if primitive is None else primitive.params
            eta = params.eta if eta is None else eta
            if num_dims < 1:
                raise ValueError(f"DctModel: num_dims must be >= 1, got {num_dims}")
            if not eta > 0:
                raise ValueError(f"DctModel: eta must be > 0, got {eta}")
            if primitive is not None:
                if primitive.num_dims != num_dims:
                    raise ValueError(
                        f"DctModel: the primitive has {primitive.num_dims} dimensions, "
                        f"num_dims is {num_dims}"
                    )
                fitted = (primitive.params.k, primitive.params.c, primitive.params.m)
                if (params.k, params.c, params.m) != fitted:
                    raise ValueError(
                        f"DctModel: params (k, c, m) = {(params.k, params.c, params.m)} differ "
                        f"from those the primitive was fitted with, {fitted}"
                    )
            self._params = params
            self._num_dims = int(num_dims)
            self._eta = float(eta)
            self._primitive = primitive
            if start is None:
                start = np.zeros(num_dims) if primitive is None else primitive.start
            self._start = np.array(start, dtype=float)
            if self._start.shape != (num_dims,):
                raise ValueError(
                    f"DctModel: start must have shape ({num_dims},), got {self._start.shape}"
                )
            D = self._num_dims
            has_phase = primitive is not None
            initial = np.concatenate([self._start, np.zeros(D), [1.0] if has_phase else []])
            self._state_index = self.DeclareContinuousState(
                BasicVector_[T](initial), num_q=D, num_v=D, num_z=int(has_phase)
            )
            self._d_port = self.DeclareVectorInputPort("d", D)
            self.DeclareVectorOutputPort(
                "x", D, self._calc_x, prerequisites_of_calc={self.xc_ticket()}
            )
            self.DeclareVectorOutputPort(
                "state", initial.size, self._calc_state,
                prerequisites_of_calc={self.xc_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, params=other._params, num_dims=other._num_dims, eta=other._eta,
                primitive=other._primitive, start=other._start, converter=converter,
            )

        @property
        def params(self):
            return self._params

        @property
        def eta(self):
            return self._eta

        @property
        def num_dims(self):
            return self._num_dims

        @property
        def has_phase(self):
            return self._primitive is not None

        def equilibrium_state(self, d):
            """The state at rest on the goal: x = d, x' = 0 (and s = 0)."""
            d = np.asarray(d, dtype=float).reshape(self._num_dims)
            return np.concatenate(
                [d, np.zeros(self._num_dims), [0.0] if self.has_phase else []]
            )

        def forcing(self, s, d):
            """f_c (D) at phase ``s`` and goal ``d``; zeros without a primitive."""
            if self._primitive is None:
                return np.zeros(self._num_dims)
            return self._primitive.forcing(s, d, self._start)

        def DoCalcTimeDerivatives(self, context, derivatives):
            with _quiet_floating_point_flags(T):
                self._calc_time_derivatives(context, derivatives)

        def _calc_time_derivatives(self, context, derivatives):
            D = self._num_dims
            z = context.get_continuous_state_vector().CopyToVector()
            x, xdot = z[:D], z[D : 2 * D]
            d = self._d_port.Eval(context)
            p = self._params
            if self.has_phase:
                s = z[2 * D]
                f = self.forcing(s, d)
                sdot = [self._primitive.phase_rate(s, self._eta)]
            else:
                f = np.zeros(D)
                sdot = []
            xddot = dct_acceleration(x, xdot, d, f, k=p.k, c=p.c, m=p.m, eta=self._eta)
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([xdot, xddot, np.array(sdot, dtype=z.dtype)])
            )

        def _calc_x(self, context, output):
            z = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(z[: self._num_dims])

        def _calc_state(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    return Impl


DctModel = DctModel_[None]
"""The default (float) instantiation."""
