"""The paper's time-scaled spring-damper primitive (Sec. III-A, III-B).

SEED FILE: the DCT-core helper extends this module (fit, rollout, forcing). The names below
are an agreed interface: ``DctParams`` and ``dct_acceleration`` are imported by the
continuous-time model system and the analysis package.
"""

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class DctParams:
    """Parameters of the primitive, shared by every dimension.

    With ``m = 1`` the gains read as 1/s^2 (k) and 1/s (c); ``c = 2 sqrt(k m)`` is critical
    damping.
    """

    k: float = 100.0
    """Spring stiffness."""
    c: float = 20.0
    """Damping."""
    m: float = 1.0
    """Mass."""
    eta: float = 1.0
    """Time scale: a rollout lasts eta times the demonstration (dimensionless, > 0)."""


def dct_acceleration(x, xdot, d, f, *, k, c, m, eta):
    """Acceleration x'' of ``eta^2 x'' = (c/m)((k/c)(d - x) - eta x') + f``.

    Plain arithmetic only, so it evaluates on floats, numpy arrays and numpy object arrays of
    AutoDiffXd or symbolic Expression alike (the continuous-time system scalar-converts).
    """
    return ((k / m) * (d - x) - (c / m) * eta * xdot + f) / (eta * eta)
