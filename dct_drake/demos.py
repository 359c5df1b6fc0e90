"""Demonstration files: CSV format, validation and loading.

Format (documented in scenarios/demos/README.md):

- Optional comment lines starting with ``#`` (anywhere), blank lines ignored.
- A header line, exactly ``t,x,y,z,rx,ry,rz`` (spaces around names allowed).
- One sample per line: time t (s), position x, y, z (m), orientation as the rotation vector
  rx, ry, rz (rad, angle * axis) of R_0^T R(t), R_0 being the first sample's orientation. The
  first sample's rotation is therefore zero (checked to 1e-6 rad). These are the primitive's
  default pose coordinates (``dct_drake.poses``, kind "rotation_vector", R_ref = start).
- Times strictly increasing, at least ``MIN_SAMPLES`` samples, every value finite.

Time steps that differ from their mean by more than ``uniform_tol`` (relative) are resampled
by linear interpolation onto a uniform grid with the same first time, the same number of
samples and dt = mean step; ``Demonstration.resampled`` tells. Linear interpolation is
adequate for densely sampled smooth demos; the primitive differentiates the result twice, so
ship uniformly sampled demos where possible.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

COLUMNS = ("t", "x", "y", "z", "rx", "ry", "rz")
MIN_SAMPLES = 10
_FIRST_ROTATION_TOL = 1e-6  # rad


class DemonstrationError(ValueError):
    """A demonstration file is malformed; the message names the file, the line and the
    problem."""


@dataclass(frozen=True, kw_only=True)
class Demonstration:
    """A demonstrated end-effector motion sampled at a uniform step."""

    t: np.ndarray
    """Sample times (n,), s."""
    positions: np.ndarray
    """Positions (n, 3), m."""
    rotations: np.ndarray
    """Rotation vectors of R_0^T R(t) (n, 3), rad."""
    dt: float
    """Time step, s (the mean step of the file)."""
    resampled: bool = False
    """Whether the file's time steps were non-uniform and the samples were interpolated."""
    source: str = ""
    """The file the demonstration was read from, if any."""

    @property
    def coordinates(self):
        """The (n, 6) pose coordinates [x, y, z, rx, ry, rz]."""
        return np.hstack([self.positions, self.rotations])

    @property
    def duration(self):
        """t[-1] - t[0], s."""
        return float(self.t[-1] - self.t[0])

    def __len__(self):
        return len(self.t)


def _fail(path, line, problem):
    raise DemonstrationError(f"{path}: line {line}: {problem}")


def load_demonstration(path, *, uniform_tol=0.01):
    """Reads and validates a demonstration CSV file (format in the module docstring).

    ``uniform_tol`` is the largest relative deviation of a time step from the mean step that
    is accepted without resampling. Raises DemonstrationError (a ValueError) naming the file,
    the line and the problem for a missing header, a wrong column count, a non-numeric or
    non-finite value, a non-increasing time, a non-zero first rotation, or too few samples.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise DemonstrationError(f"{path}: cannot read the file: {e}") from e

    header_seen = False
    rows = []
    row_lines = []
    last_line = 0
    expected_header = ",".join(COLUMNS)
    for line_number, raw in enumerate(text.splitlines(), start=1):
        last_line = line_number
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [cell.strip() for cell in line.split(",")]
        if not header_seen:
            if tuple(cells) != COLUMNS:
                _fail(path, line_number,
                      f"missing header: expected '{expected_header}', got '{line}'")
            header_seen = True
            continue
        if len(cells) != len(COLUMNS):
            _fail(path, line_number,
                  f"wrong column count: expected {len(COLUMNS)} ({expected_header}), "
                  f"got {len(cells)}")
        values = []
        for name, cell in zip(COLUMNS, cells):
            try:
                value = float(cell)
            except ValueError:
                _fail(path, line_number, f"column '{name}': '{cell}' is not a number")
            if not math.isfinite(value):
                _fail(path, line_number, f"column '{name}': '{cell}' is not finite")
            values.append(value)
        if rows and values[0] <= rows[-1][0]:
            _fail(path, line_number,
                  f"non-increasing time: t = {values[0]:g} s does not exceed the previous "
                  f"t = {rows[-1][0]:g} s (line {row_lines[-1]})")
        rows.append(values)
        row_lines.append(line_number)

    if not header_seen:
        _fail(path, max(last_line, 1), f"missing header: expected '{expected_header}'")
    if len(rows) < MIN_SAMPLES:
        _fail(path, last_line,
              f"too few samples: {len(rows)}, at least {MIN_SAMPLES} are required")
    data = np.array(rows)
    if np.linalg.norm(data[0, 4:7]) > _FIRST_ROTATION_TOL:
        _fail(path, row_lines[0],
              "the first sample's rotation (rx, ry, rz) must be zero: rotations are relative "
              "to the first sample's orientation")

    t = data[:, 0]
    steps = np.diff(t)
    dt = float((t[-1] - t[0]) / (len(t) - 1))
    resampled = bool(np.max(np.abs(steps - dt)) > uniform_tol * dt)
    if resampled:
        t_uniform = t[0] + dt * np.arange(len(t))
        t_uniform[-1] = t[-1]  # Exact end despite rounding.
        data = np.column_stack(
            [t_uniform] + [np.interp(t_uniform, t, data[:, c]) for c in range(1, 7)]
        )
    return Demonstration(
        t=data[:, 0].copy(),
        positions=data[:, 1:4].copy(),
        rotations=data[:, 4:7].copy(),
        dt=dt,
        resampled=resampled,
        source=str(path),
    )


def write_demonstration(path, *, t, positions, rotations, comment=None, digits=8):
    """Writes a demonstration CSV file in the format ``load_demonstration`` reads.

    ``digits`` significant digits per value (8 keeps the quantization noise of a twice
    differentiated 100 Hz demo below 1 mm/s^2); ``comment`` lines are written first, prefixed
    with ``#``.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    positions = np.asarray(positions, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    n = len(t)
    if positions.shape != (n, 3) or rotations.shape != (n, 3):
        raise ValueError(f"positions, rotations: expected shapes ({n}, 3), got "
                         f"{positions.shape} and {rotations.shape}")
    lines = []
    if comment:
        lines += [f"# {c}".rstrip() for c in comment.splitlines()]
    lines.append(",".join(COLUMNS))
    data = np.column_stack([t, positions, rotations])
    fmt = f"{{:.{digits}g}}"
    for row in data:
        lines.append(",".join(fmt.format(v + 0.0) for v in row))  # + 0.0: no "-0".
    Path(path).write_text("\n".join(lines) + "\n")
