"""Convergence of the paper's model (Sec. III-A) with Drake's linear-systems tools.

One motion dimension has the state (x, x') and, with the time scale eta,

    x' = A_eta x + B_eta d,   A_eta = [[0, 1], [-k/(m eta^2), -c/(m eta)]],
                              B_eta = [0, k/(m eta^2)]^T,

which is the paper's ``A, B`` at eta = 1. Everything here is per dimension: the dimensions of
the primitive are decoupled and share (k, c, m, eta).
"""

import dataclasses
import time

import numpy as np

from pydrake.math import RealContinuousLyapunovEquation
from pydrake.solvers import (
    ClarabelSolver,
    CsdpSolver,
    MathematicalProgram,
    ScsSolver,
)
from pydrake.symbolic import Jacobian, MakeVectorVariable, Monomial, Polynomial, Variables
from pydrake.systems.primitives import (
    ControllabilityMatrix,
    IsControllable,
    Linearize,
    LinearSystem,
)

from dct_drake.primitive import DctParams
from dct_drake.systems.dct_model import DctModel


def _quiet_floating_point_flags():
    # Drake's symbolic arithmetic leaves the FE_INVALID flag raised, which numpy reports as a
    # spurious "invalid value encountered" warning after every object-array operation.
    return np.errstate(invalid="ignore")


def model_matrices(*, k, c, m, eta=1.0):
    """Returns (A_eta, B_eta) of one dimension: A is 2x2, B is 2x1 (input d, m)."""
    if not eta > 0:
        raise ValueError(f"eta must be > 0, got {eta}")
    if m == 0:
        raise ValueError("m must be nonzero")
    A = np.array([[0.0, 1.0], [-k / (m * eta**2), -c / (m * eta)]])
    B = np.array([[0.0], [k / (m * eta**2)]])
    return A, B


def make_dct_linear_system(*, k, c, m, eta=1.0, num_dims=1, full_state_output=False):
    """The model as a Drake LinearSystem with input ``d`` (D) and output ``x`` (D), or the
    whole state with ``full_state_output``.

    The state is ordered (x (D), x' (D)) as in ``DctModel_``, so the two simulate alike.
    """
    A1, B1 = model_matrices(k=k, c=c, m=m, eta=eta)
    eye = np.eye(num_dims)
    A = np.kron(A1, eye)
    B = np.kron(B1, eye)
    C = np.eye(2 * num_dims) if full_state_output else np.hstack([eye, 0 * eye])
    D = np.zeros((C.shape[0], num_dims))
    return LinearSystem(A=A, B=B, C=C, D=D)


def is_hurwitz(A):
    """Returns (all eigenvalues in the open left half plane, the largest real part)."""
    max_real = float(np.max(np.linalg.eigvals(A).real))
    return max_real < 0.0, max_real


def is_controllable(A, B):
    """Returns (Drake's IsControllable, rank of Drake's ControllabilityMatrix)."""
    system = LinearSystem(A=A, B=B, C=np.zeros((0, A.shape[0])), D=np.zeros((0, B.shape[1])))
    rank = int(np.linalg.matrix_rank(ControllabilityMatrix(system)))
    return bool(IsControllable(system)), rank


@dataclasses.dataclass(frozen=True, kw_only=True)
class UltimateBound:
    """The constants of the paper's ultimate bound (Sec. III-A) for one (A, B, Q, zeta).

    ``lim sup |d - d_f| <= zeta`` implies ``lim sup |x~| <= mu`` with x~ = (x - d_f, x'),
    hence ``lim sup |x - d_f| <= mu`` (same units as d).
    """

    M: np.ndarray
    """Solution of A^T M + M A = -Q."""
    Q: np.ndarray
    residual: float
    """max |A^T M + M A + Q|."""
    lambda_min_M: float
    lambda_max_M: float
    r: float
    """lambda_min(Q) / (2 lambda_max(M)), the decay rate of V (1/s)."""
    l: float
    """2 / lambda_min(Q)."""
    varsigma: float
    """|M B|^2 zeta^2, the bound on |M B~|^2 after T0."""
    zeta: float
    mu: float
    """sqrt(varsigma l / (r lambda_min(M)))."""


def ultimate_bound(A, B, *, zeta, Q=None):
    """Solves the Lyapunov equation with Drake and evaluates the paper's bound for ``zeta``."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    Q = np.eye(A.shape[0]) if Q is None else np.asarray(Q, dtype=float)
    lambda_Q = np.linalg.eigvalsh(Q)
    if lambda_Q[0] <= 0:
        raise ValueError(f"Q must be positive definite, its eigenvalues are {lambda_Q}")
    if zeta < 0:
        raise ValueError(f"zeta must be >= 0, got {zeta}")
    M = RealContinuousLyapunovEquation(A, Q)
    residual = float(np.max(np.abs(A.T @ M + M @ A + Q)))
    lambda_M = np.linalg.eigvalsh(0.5 * (M + M.T))
    r = lambda_Q[0] / (2.0 * lambda_M[-1])
    l = 2.0 / lambda_Q[0]
    varsigma = float(np.linalg.norm(M @ B) ** 2 * zeta**2)
    # With an unstable A the equation still has a (indefinite) solution; mu is then meaningless.
    mu = float(np.sqrt(varsigma * l / (r * lambda_M[0]))) if lambda_M[0] > 0 else float("nan")
    return UltimateBound(
        M=M, Q=Q, residual=residual, lambda_min_M=float(lambda_M[0]),
        lambda_max_M=float(lambda_M[-1]), r=float(r), l=float(l), varsigma=varsigma,
        zeta=float(zeta), mu=mu,
    )


def linearize_dct_model(*, k, c, m, eta, num_dims=1, primitive=None, goal=None):
    """Linearizes ``DctModel_`` with Drake's Linearize at its equilibrium x = d, x' = 0 (s = 0).

    Returns the LinearSystem (input d, output x); Linearize needs the AutoDiffXd conversion,
    so this also exercises the TemplateSystem.
    """
    model = DctModel(
        params=DctParams(k=k, c=c, m=m, eta=eta), num_dims=num_dims, primitive=primitive
    )
    context = model.CreateDefaultContext()
    d = np.zeros(num_dims) if goal is None else np.asarray(goal, dtype=float)
    model.get_input_port().FixValue(context, d)
    context.SetContinuousState(model.equilibrium_state(d))
    return Linearize(
        model, context,
        input_port_index=model.get_input_port().get_index(),
        output_port_index=model.GetOutputPort("x").get_index(),
    )


def symbolic_model_matrices(*, k, c, m, eta, num_dims=1):
    """(A, B) of ``DctModel_`` read off its ``ToSymbolic()`` time derivatives.

    The derivatives are evaluated on symbolic state and input variables and differentiated
    with ``Jacobian``; the model is linear, so the Jacobians are constant matrices.
    """
    model = DctModel(params=DctParams(k=k, c=c, m=m, eta=eta), num_dims=num_dims)
    symbolic = model.ToSymbolic()
    context = symbolic.CreateDefaultContext()
    z = MakeVectorVariable(2 * num_dims, "z")
    d = MakeVectorVariable(num_dims, "d")
    context.SetContinuousState(z)
    symbolic.get_input_port().FixValue(context, d)
    zdot = symbolic.EvalTimeDerivatives(context).CopyToVector()
    to_float = np.vectorize(lambda e: e.Evaluate(), otypes=[float])
    with _quiet_floating_point_flags():
        return to_float(Jacobian(zdot, z)), to_float(Jacobian(zdot, d))


@dataclasses.dataclass(frozen=True, kw_only=True)
class LyapunovCertificate:
    """Result of the SOS search for P(u) > 0 with A(u)^T P(u) + P(u) A(u) < 0, u = 1/eta."""

    found: bool
    """The solver succeeded and its P passed the independent grid check."""
    solver_success: bool
    degree: int
    """Degree of P in u; 0 is a common (eta-independent) quadratic Lyapunov function."""
    eta_range: tuple
    solver: str
    solution_result: str
    solve_time_s: float
    P_coefficients: list
    """[P_0, P_1, ...] with P(u) = sum_i u^i P_i (empty if not found)."""
    grid_min_eig_P: float
    """Smallest eigenvalue of P(eta) over the check grid (of the solver's answer)."""
    grid_min_eig_decrease: float
    """Smallest eigenvalue of -(A^T P + P A) over the check grid."""

    def P(self, eta):
        """P at the time scale ``eta``."""
        u = 1.0 / eta
        return sum(u**i * Pi for i, Pi in enumerate(self.P_coefficients))


def _make_solver(name):
    solvers = {"clarabel": ClarabelSolver, "csdp": CsdpSolver, "scs": ScsSolver}
    if name not in solvers:
        raise ValueError(f"solver must be one of {sorted(solvers)}, got {name!r}")
    solver = solvers[name]()
    if not solver.available() or not solver.enabled():
        raise RuntimeError(f"the SDP solver {name!r} is not available in this Drake build")
    return solver


def _certificate_program(*, k, c, m, lo, hi, degree, margin, bound):
    """The SOS program of ``find_lyapunov_certificate`` and its P coefficients."""
    prog = MathematicalProgram()
    u = prog.NewIndeterminates(1, "u")[0]
    y = prog.NewIndeterminates(2, "y")
    indeterminates = Variables([u, *y])
    coefficients = [
        prog.NewSymmetricContinuousVariables(2, f"P{i}") for i in range(degree + 1)
    ]
    for Pi in coefficients:
        prog.AddBoundingBoxConstraint(-bound, bound, Pi)
    P = sum(u**i * Pi for i, Pi in enumerate(coefficients))
    A = np.array([[0.0, 1.0], [-(k / m) * u**2, -(c / m) * u]], dtype=object)
    g = (u - 1.0 / hi) * (1.0 / lo - u)
    yy = y @ y

    def add_positive_on_interval(expr, poly_degree):
        # expr is quadratic in y and of degree poly_degree in u.
        half = (poly_degree + 1) // 2
        basis0 = [Monomial(yi) * Monomial(u, j) for yi in y for j in range(half + 1)]
        basis1 = [Monomial(yi) * Monomial(u, j) for yi in y for j in range(half)]
        remainder = Polynomial(expr, indeterminates)
        if basis1:
            s1, _ = prog.NewSosPolynomial(np.array(basis1))
            remainder -= Polynomial(g, indeterminates) * s1
        prog.AddSosConstraint(remainder, np.array(basis0))

    add_positive_on_interval(y @ P @ y - margin * yy, degree)
    add_positive_on_interval(-2.0 * (y @ P @ A @ y) - margin * yy, degree + 2)
    return prog, coefficients


def find_lyapunov_certificate(
    *, k, c, m, eta_range, degree=2, margin=1e-3, bound=1e3, solver="clarabel", grid_size=200
):
    """Searches for a Lyapunov function valid for every eta in ``eta_range``, exactly.

    With u = 1/eta, A_eta = [[0, 1], [-(k/m) u^2, -(c/m) u]] is polynomial in u, so with
    P(u) = sum_{i <= degree} u^i P_i both conditions are matrix polynomials in u that must be
    positive definite on the interval I = [1/hi, 1/lo]. For a vector y they are the scalar
    polynomials

        y^T P(u) y - margin |y|^2                               = s0 + g(u) s1,
        -y^T (A(u)^T P(u) + P(u) A(u)) y - margin |y|^2         = s2 + g(u) s3,

    with g(u) = (u - 1/hi)(1/lo - u) >= 0 on I and s_i sums of squares of y (x) [1, u, ...]:
    the S-procedure / Positivstellensatz multiplier for the interval. For univariate matrix
    polynomials of even degree this representation is also necessary (matrix Lukacs-Markov
    theorem), so infeasibility means no such P of this degree exists, not just that the
    relaxation failed. The problem is homogeneous in P: the fixed ``margin`` and the box
    ``|P_i| <= bound`` on the coefficients only normalise it (they exclude certificates whose
    condition number exceeds about bound / margin). Without the box CSDP removes the free
    variables itself (and warns); with a looser box (1e4, 1e6) CSDP was seen to report
    kSolutionFound on infeasible problems, which is why every solver answer is also checked
    on a dense eta grid before ``found`` is set.

    ``degree = 0`` asks for one common P (stability even for time-varying eta); the default
    ``degree = 2`` always exists for a stable (k, c, m) because P(u) = diag(u, 1) P_1 diag(u, 1)
    with P_1 a Lyapunov matrix of A_1 works (the time scaling is a similarity plus a scaling).
    """
    lo, hi = (float(v) for v in eta_range)
    if not 0 < lo <= hi:
        raise ValueError(f"eta_range must satisfy 0 < lo <= hi, got {eta_range}")
    if degree < 0:
        raise ValueError(f"degree must be >= 0, got {degree}")
    with _quiet_floating_point_flags():
        prog, coefficients = _certificate_program(
            k=k, c=c, m=m, lo=lo, hi=hi, degree=degree, margin=margin, bound=bound
        )
    solver_impl = _make_solver(solver)
    start = time.perf_counter()
    result = solver_impl.Solve(prog)
    solve_time = time.perf_counter() - start
    solver_success = result.is_success()
    P_coefficients = [result.GetSolution(Pi) for Pi in coefficients]
    min_P, min_decrease = float("nan"), float("nan")
    if solver_success:
        min_P, min_decrease = _min_eigenvalues_on_grid(
            P_coefficients, k=k, c=c, m=m, eta_range=(lo, hi), num=grid_size
        )
    found = solver_success and min_P > 0 and min_decrease > 0
    return LyapunovCertificate(
        found=found,
        solver_success=solver_success,
        degree=degree,
        eta_range=(lo, hi),
        solver=solver,
        solution_result=result.get_solution_result().name,
        solve_time_s=solve_time,
        P_coefficients=P_coefficients if found else [],
        grid_min_eig_P=min_P,
        grid_min_eig_decrease=min_decrease,
    )


def _min_eigenvalues_on_grid(P_coefficients, *, k, c, m, eta_range, num):
    """Smallest eigenvalues of P(eta) and of -(A^T P + P A) over a dense eta grid: a check of
    a solver's answer that does not trust the solver."""
    min_P, min_decrease = np.inf, np.inf
    for eta in np.linspace(*eta_range, num):
        A, _ = model_matrices(k=k, c=c, m=m, eta=eta)
        P = sum(eta ** (-i) * Pi for i, Pi in enumerate(P_coefficients))
        min_P = min(min_P, np.linalg.eigvalsh(P)[0])
        min_decrease = min(min_decrease, np.linalg.eigvalsh(-(A.T @ P + P @ A))[0])
    return float(min_P), float(min_decrease)


def common_lyapunov_pair_test(A1, A2):
    """Shorten and Narendra's test for two 2x2 Hurwitz matrices (IEEE TAC 2003): they share a
    quadratic Lyapunov function iff A1 A2 and A1 A2^-1 have no negative real eigenvalue.

    Needs no solver, so it cross-checks the degree-0 SOS verdict at the ends of an eta range
    (a common P for the whole range is in particular one for its two ends).
    """

    def has_negative_real_eigenvalue(X):
        w = np.linalg.eigvals(X)
        return bool(np.any((np.abs(w.imag) < 1e-9 * np.maximum(1.0, np.abs(w))) & (w.real < 0)))

    return not (
        has_negative_real_eigenvalue(A1 @ A2)
        or has_negative_real_eigenvalue(A1 @ np.linalg.inv(A2))
    )
