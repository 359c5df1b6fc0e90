"""Per-trial tracking metrics (paper Sec. IV, Table I): settling time, pose error, APE,
overshoot/oscillation count, success.

Pure numpy; every function is vectorized over the samples of a trial (n ~ 1e4).

Frames and notation: G is the grasp frame on the gripper, Goal the desired grasp pose (the true
target pose composed with the grasp offset), both measured in the world frame W.

Definitions (the README quotes these):

- Position error, per axis: ``e = p_WGoal - p_WG`` (m), the paper's ``e_x = x_e - x``
  (expected minus actual). Its norm ``|e|`` is "the position error".
- APE: ``||R_WGoal^-1 R_WG - I||_F`` (Frobenius norm, dimensionless), the SLAM tools' absolute
  pose error of the rotation. For a relative rotation by theta it equals
  ``2 sqrt(2) |sin(theta / 2)|``, so the default tolerance 0.05 is about 2.0 degrees.
- Settling time (``duration_s``): the earliest time after which the position error stays
  <= ``position_tolerance_m`` and the APE stays <= ``orientation_tolerance`` until the end of the
  log, counted from the log's first sample. Each signal's crossing is located by linear
  interpolation between the last sample outside and the first sample inside its tolerance; the
  settling time is the later of the two. ``math.inf`` (JSON ``null``) when the last sample is
  outside either tolerance.
- ``position_error_mm``: mean position-error norm over the last second of the log (every sample
  with ``t >= t_end - 1 s``), in mm; ``position_error_xyz_mm`` is the mean of ``|e_x|, |e_y|,
  |e_z|`` over the same window.
- ``ape``: the APE at the last sample.
- Overshoot/oscillation count (``overshoot_oscillation``) = ``band_exits + overshoot_passes``
  with, for the band half-width ``overshoot_band_m`` (10 mm, the paper's grasp tolerance):

  (a) ``band_exits``: transitions of the position error from inside the band (``<= band``) at
      sample k-1 to outside (``> band``) at sample k that count only when ``t[k-1] >=
      disturbance_end_s``, i.e. the gripper was still inside the band at or after the end of the
      scenario's last disturbance. Hence a stay in the band that began before
      ``disturbance_end_s`` and lasts past it does count when it ends; an exit while the
      disturbance still acts (last inside sample before ``disturbance_end_s``) does not.
  (b) ``overshoot_passes``: with ``u`` the unit vector from the gripper's initial position to
      the final goal position, the signed overshoot ``s = (p_WG - p_WGoal) . u`` (positive once
      the gripper is past the goal); each upward crossing of ``s`` from ``<= band`` to ``> band``
      counts once, at any time, when the gripper made it: the gripper at that sample must also
      be past the previous sample's goal by more than ``band`` (a goal that steps back toward
      the gripper is the target's doing). A log that starts with ``s > band`` is not an event;
      when the gripper starts at the final goal (``u`` undefined) there are no passes.

  A pass after the disturbance also leaves the band, so it may count in both (a) and (b); the
  two parts are reported separately as well.
- ``success``: settled (``duration_s`` finite, and held for at least ``min_hold_s``) and no
  collision flag set and the target never lost.
- ``realtime_factor``: simulated duration ``t_end - t_0`` divided by the wall-clock time.
"""

from dataclasses import asdict, dataclass, fields
import math

import numpy as np


def position_errors(p_WG, p_WGoal):
    """Per-axis position errors ``e = p_WGoal - p_WG`` (m), shape (n, 3) (or (3,))."""
    return np.asarray(p_WGoal, dtype=float) - np.asarray(p_WG, dtype=float)


def position_error_norm(p_WG, p_WGoal):
    """Position error ``|p_WGoal - p_WG|`` (m) per sample."""
    return np.linalg.norm(position_errors(p_WG, p_WGoal), axis=-1)


def ape(R_e, R):
    """Absolute pose error ``||R_e^-1 R - I||_F`` of rotation matrices.

    ``R_e`` (expected) and ``R`` (actual) are (..., 3, 3) arrays that broadcast. For a relative
    rotation by theta this is ``2 sqrt(2) |sin(theta / 2)|``, in [0, 2 sqrt(2)]; computing it
    from ``E - I`` rather than from an angle keeps full precision near zero.
    """
    R_e = np.asarray(R_e, dtype=float)
    R = np.asarray(R, dtype=float)
    # R_e^-1 = R_e^T for a rotation matrix.
    E = np.einsum("...ji,...jk->...ik", R_e, R)
    return np.linalg.norm(E - np.eye(3), axis=(-2, -1))


def settling_time(t, error, tolerance):
    """The earliest time after which ``error <= tolerance`` holds until the last sample.

    The crossing is interpolated linearly between the last sample outside the tolerance and the
    next one. Returns ``t[0]`` when every sample is inside and ``math.inf`` when the last one is
    outside (NaN counts as outside).
    """
    t = np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    outside = ~(error <= tolerance)
    if outside[-1]:
        return math.inf
    outside_indices = np.flatnonzero(outside)
    if outside_indices.size == 0:
        return float(t[0])
    j = outside_indices[-1]  # Last sample outside; j + 1 is inside from here on.
    e0, e1 = error[j], error[j + 1]
    if not (np.isfinite(e0) and e0 != e1):
        return float(t[j + 1])
    fraction = (e0 - tolerance) / (e0 - e1)
    return float(t[j] + fraction * (t[j + 1] - t[j]))


def window_mean(t, values, *, window_s=1.0):
    """Mean of ``values`` over the samples with ``t >= t[-1] - window_s`` (along axis 0)."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    # A 1 ns allowance keeps the sample exactly window_s before the end despite round-off.
    in_window = t >= t[-1] - window_s - 1e-9
    return values[in_window].mean(axis=0)


def count_upward_crossings(x, level):
    """Number of k with ``x[k-1] <= level < x[k]``: each excursion above ``level`` counts once."""
    x = np.asarray(x, dtype=float)
    return int(np.count_nonzero((x[:-1] <= level) & (x[1:] > level)))


def count_band_exits(t, error, band, *, after_s=-math.inf):
    """Exits of ``error`` from the band ``error <= band``, counted when the last sample inside
    is at ``t >= after_s`` (see the module docstring, item (a))."""
    t = np.asarray(t, dtype=float)
    inside = np.asarray(error, dtype=float) <= band
    exits = inside[:-1] & ~inside[1:] & (t[:-1] >= after_s)
    return int(np.count_nonzero(exits))


def approach_overshoot(p_WG, p_WGoal):
    """Signed distance (m) of the gripper past the goal along the approach direction.

    ``s = (p_WG - p_WGoal) . u`` with ``u`` the unit vector from ``p_WG[0]`` to
    ``p_WGoal[-1]``; negative while approaching, positive once past. All zeros when the gripper
    starts at the final goal (no approach direction).
    """
    p_WG = np.asarray(p_WG, dtype=float)
    p_WGoal = np.asarray(p_WGoal, dtype=float)
    approach = p_WGoal[-1] - p_WG[0]
    distance = np.linalg.norm(approach)
    if not distance > 1e-12:
        return np.zeros(len(p_WG))
    return (p_WG - p_WGoal) @ (approach / distance)


def count_gripper_passes(p_WG, p_WGoal, band):
    """Upward crossings of ``approach_overshoot`` above ``band`` that the gripper makes.

    A crossing at sample k counts when the gripper at k is past the goal of sample k - 1 by
    more than ``band`` too: a goal that jumps back toward the gripper (a target step) puts the
    gripper "past" it without the gripper moving, and that is the target's doing, not an
    overshoot of the controller.
    """
    p_WG = np.asarray(p_WG, dtype=float)
    p_WGoal = np.asarray(p_WGoal, dtype=float)
    s = approach_overshoot(p_WG, p_WGoal)
    if len(s) < 2 or not np.any(s):
        return 0
    approach = p_WGoal[-1] - p_WG[0]
    u = approach / np.linalg.norm(approach)
    s_held_goal = (p_WG[1:] - p_WGoal[:-1]) @ u
    crossings = (s[:-1] <= band) & (s[1:] > band) & (s_held_goal > band)
    return int(np.count_nonzero(crossings))


def _max_abs(x):
    return None if x is None else float(np.max(np.abs(x)))


def _check_array(name, value, shape):
    """Returns ``value`` as a float array of ``shape`` (None entries are free)."""
    array = np.asarray(value, dtype=float)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape)
    ):
        shown = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"TrialLog.{name}: expected shape {shown}, got {array.shape}")
    return array


@dataclass(kw_only=True)
class TrialLog:
    """Time series of one trial, as collected by the trial runner.

    Arrays are converted to float (bool for flags) and checked on construction; errors name the
    field. Optional fields may be None.
    """

    t: np.ndarray
    """Sample times (s), shape (n,), non-decreasing."""
    p_WG: np.ndarray
    """Grasp-frame positions (m), shape (n, 3)."""
    R_WG: np.ndarray
    """Grasp-frame rotation matrices, shape (n, 3, 3)."""
    p_WGoal: np.ndarray
    """Goal grasp positions (true target pose composed with the grasp offset) (m), (n, 3)."""
    R_WGoal: np.ndarray
    """Goal grasp rotation matrices, shape (n, 3, 3)."""
    v_commanded: np.ndarray | None = None
    """Commanded joint speeds (rad/s), shape (m, nv); may be sampled at its own rate."""
    v_measured: np.ndarray | None = None
    """Measured joint speeds (rad/s), shape (m, nv)."""
    collision: np.ndarray | bool | None = None
    """Collision flags, any shape (e.g. one per sample); a single True marks a collision."""
    target_lost: np.ndarray | bool | None = None
    """Target-lost flag (bool) or flags; a single True marks the target lost."""
    wall_time_s: float | None = None
    """Wall-clock time the simulation took (s)."""

    def __post_init__(self):
        self.t = _check_array("t", self.t, (None,))
        n = len(self.t)
        if n == 0:
            raise ValueError("TrialLog.t: no samples")
        if not np.all(np.isfinite(self.t)):
            raise ValueError("TrialLog.t: contains non-finite times")
        if np.any(np.diff(self.t) < 0):
            raise ValueError("TrialLog.t: times decrease")
        self.p_WG = _check_array("p_WG", self.p_WG, (n, 3))
        self.p_WGoal = _check_array("p_WGoal", self.p_WGoal, (n, 3))
        for name in ("R_WG", "R_WGoal"):
            R = _check_array(name, getattr(self, name), (n, 3, 3))
            deviation = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max()
            if not deviation <= 1e-6:
                raise ValueError(
                    f"TrialLog.{name}: not rotation matrices (max |R^T R - I| = {deviation:g})"
                )
            setattr(self, name, R)
        for name in ("v_commanded", "v_measured"):
            value = getattr(self, name)
            if value is not None:
                array = _check_array(name, value, (None, None))
                if array.size == 0:
                    raise ValueError(f"TrialLog.{name}: no samples")
                setattr(self, name, array)
        for name in ("collision", "target_lost"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, np.asarray(value, dtype=bool))
        if self.wall_time_s is not None and not self.wall_time_s >= 0:
            raise ValueError(
                f"TrialLog.wall_time_s: must be >= 0, got {self.wall_time_s}"
            )


@dataclass(kw_only=True)
class TrialMetrics:
    """The metrics of one trial (one row of the results table). See the module docstring."""

    scenario: str = ""
    method: str = ""
    seed: int | None = None
    success: bool
    """Settled, no collision, target never lost."""
    settled: bool
    duration_s: float
    """Settling time (s) from the first sample; ``math.inf`` when not settled."""
    position_error_mm: float
    """Mean position-error norm over the last second (mm)."""
    position_error_xyz_mm: tuple[float, float, float]
    """Mean |e_x|, |e_y|, |e_z| over the last second (mm)."""
    ape: float
    """APE at the last sample."""
    overshoot_oscillation: int
    """``band_exits + overshoot_passes``."""
    band_exits: int
    overshoot_passes: int
    disturbance_end_s: float
    collision: bool
    target_lost: bool
    max_joint_speed_rad_s: float | None = None
    """Max |commanded joint speed| (rad/s); None when not logged."""
    max_measured_joint_speed_rad_s: float | None = None
    """Max |measured joint speed| (rad/s); None when not logged."""
    realtime_factor: float | None = None
    """Simulated over wall-clock time; None when the wall time is unknown or zero."""
    sim_duration_s: float = 0.0
    """``t_end - t_0`` (s)."""
    position_tolerance_m: float = 0.010
    orientation_tolerance: float = 0.05
    overshoot_band_m: float = 0.010

    def to_dict(self):
        """A JSON-ready dict of built-in types; infinities and NaNs become None (null)."""
        result = {}
        for key, value in asdict(self).items():
            if isinstance(value, tuple):
                value = [_json_scalar(v) for v in value]
            else:
                value = _json_scalar(value)
            result[key] = value
        return result

    @classmethod
    def from_dict(cls, data):
        """Inverse of ``to_dict`` (a null ``duration_s`` reads back as ``math.inf``)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"TrialMetrics: unknown fields {unknown}")
        data = dict(data)
        if data.get("duration_s", 0.0) is None:
            data["duration_s"] = math.inf
        for key in ("position_error_mm", "ape"):
            if key in data and data[key] is None:
                data[key] = math.nan
        if "position_error_xyz_mm" in data:
            data["position_error_xyz_mm"] = tuple(
                math.nan if v is None else float(v) for v in data["position_error_xyz_mm"]
            )
        return cls(**data)


def _json_scalar(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def compute_metrics(
    log,
    *,
    position_tolerance_m=0.010,
    orientation_tolerance=0.05,
    overshoot_band_m=0.010,
    disturbance_end_s=0.0,
    final_window_s=1.0,
    min_hold_s=0.0,
    scenario="",
    method="",
    seed=None,
):
    """Computes the TrialMetrics of ``log`` (a TrialLog); definitions in the module docstring.

    ``position_tolerance_m`` (m) and ``orientation_tolerance`` (APE) define settling;
    ``overshoot_band_m`` (m) the oscillation band and the overshoot margin;
    ``disturbance_end_s`` (s, on the log's clock) the end of the last disturbance;
    ``final_window_s`` (s) the window of the final errors; ``min_hold_s`` (s) how long the
    gripper must stay settled before the end for the trial to count as settled.
    """
    if not isinstance(log, TrialLog):
        raise TypeError(f"compute_metrics: log must be a TrialLog, got {type(log).__name__}")
    t = log.t
    e = position_errors(log.p_WG, log.p_WGoal)
    e_norm = np.linalg.norm(e, axis=-1)
    ape_t = ape(log.R_WGoal, log.R_WG)

    settle_t = max(
        settling_time(t, e_norm, position_tolerance_m),
        settling_time(t, ape_t, orientation_tolerance),
    )
    settled = math.isfinite(settle_t) and (t[-1] - settle_t >= min_hold_s)
    duration_s = settle_t - t[0] if settled else math.inf

    band_exits = count_band_exits(t, e_norm, overshoot_band_m, after_s=disturbance_end_s)
    overshoot_passes = count_gripper_passes(
        log.p_WG, log.p_WGoal, overshoot_band_m
    )
    collision = bool(log.collision is not None and np.any(log.collision))
    target_lost = bool(log.target_lost is not None and np.any(log.target_lost))

    sim_duration_s = float(t[-1] - t[0])
    realtime_factor = None
    if log.wall_time_s:
        realtime_factor = sim_duration_s / log.wall_time_s

    xyz_mm = 1e3 * window_mean(t, np.abs(e), window_s=final_window_s)
    return TrialMetrics(
        scenario=scenario,
        method=method,
        seed=None if seed is None else int(seed),
        success=settled and not collision and not target_lost,
        settled=settled,
        duration_s=float(duration_s),
        position_error_mm=float(1e3 * window_mean(t, e_norm, window_s=final_window_s)),
        position_error_xyz_mm=tuple(float(v) for v in xyz_mm),
        ape=float(ape_t[-1]),
        overshoot_oscillation=band_exits + overshoot_passes,
        band_exits=band_exits,
        overshoot_passes=overshoot_passes,
        disturbance_end_s=float(disturbance_end_s),
        collision=collision,
        target_lost=target_lost,
        max_joint_speed_rad_s=_max_abs(log.v_commanded),
        max_measured_joint_speed_rad_s=_max_abs(log.v_measured),
        realtime_factor=realtime_factor,
        sim_duration_s=sim_duration_s,
        position_tolerance_m=float(position_tolerance_m),
        orientation_tolerance=float(orientation_tolerance),
        overshoot_band_m=float(overshoot_band_m),
    )
