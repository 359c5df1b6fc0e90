"""Per-trial tracking metrics (paper Sec. IV, Table I): settling time, pose error, APE,
overshoot/oscillation count, success.

Pure numpy; every function is vectorized over the samples of a trial (n ~ 1e4).

Frames and notation: G is the grasp frame on the gripper, Goal the desired grasp pose (the true
target pose composed with the grasp offset), both measured in the world frame W.

Definitions (the documentation's Metrics page quotes these):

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
- Overshoot/oscillation count (``overshoot_oscillation``), the paper's OS/OC: "fluctuations
  exceeding 10 mm ... induced by relative motion during tracking", over the whole trial. With
  the band half-width ``overshoot_band_m`` (10 mm, the paper's grasp tolerance), it is the
  number of exits from the band: transitions of the position error from inside (``<= band``)
  at sample k-1 to outside (``> band``) at sample k, anywhere in the log. An exit needs an
  entry first (or a log that starts inside), so the approach from outside does not count.
  Each exit is attributed (``band_exits_target + band_exits_controller = overshoot_oscillation``)
  by splitting the growth of the error norm over the ``exit_cause_window_s`` (0.1 s) leading
  to the exit, clipped to the stay in the band that the exit ends, into the goal's share and
  the gripper's share. Per step j -> j+1, with g the goal and p the gripper position, the
  goal's share is the mean of the two one-at-a-time changes (a two-player Shapley split)::

      T_j = ( |g_j+1 - p_j| - |g_j - p_j|  +  |g_j+1 - p_j+1| - |g_j - p_j+1| ) / 2
      C_j = (|g_j+1 - p_j+1| - |g_j - p_j|) - T_j          (the gripper's share)

  so ``T_j + C_j`` is exactly the change of ``|e|``; a target step puts the whole jump in T,
  a gripper moving toward the goal makes C negative, and for smooth motion the sums tend to
  the integrals of ``e_hat . v_Goal`` and ``-e_hat . v_G``. Summed over the window, an exit
  is target-caused (``band_exits_target``) when ``T > C``: the goal's motion made more of the
  error growth than the gripper's motion away from the goal (in particular whenever the
  gripper was moving toward the goal when the band was left); otherwise (ties included) it
  is controller-caused (``band_exits_controller``).
- ``band_exits_after_disturbance``: the band exits of ``overshoot_oscillation`` whose last
  inside sample is at ``t[k-1] >= disturbance_end_s``, i.e. the gripper was still inside the
  band at or after the end of the scenario's last disturbance. A stay in the band that began
  before ``disturbance_end_s`` and lasts past it counts when it ends; an exit while the
  disturbance still acts (last inside sample before ``disturbance_end_s``) does not.
- ``goal_passes``: with ``u`` the unit vector from the gripper's initial position to the final
  goal position, the signed overshoot ``s = (p_WG - p_WGoal) . u`` (positive once the gripper
  is past the goal); each upward crossing of ``s`` from ``<= band`` to ``> band`` counts once,
  at any time, when the gripper made it: the gripper at that sample must also be past the
  previous sample's goal by more than ``band`` (a goal that steps back toward the gripper is
  the target's doing). A log that starts with ``s > band`` is not an event; when the gripper
  starts at the final goal (``u`` undefined) there are no passes. A pass usually also leaves
  the band, so it is reported beside the OS/OC count, not added to it.
- Grasp hold (``held_s``, ``grasp_held``): ``held_s`` is how long the gripper has been within
  the grasp tolerance (position and APE, as for settling) at the end of the log,
  ``t_end - t_settle``, 0 when not settled. The grasp holds (``grasp_held``) when ``held_s >=
  grasp_hold_s`` (``GRASP_HOLD_S`` = 0.5 s, the time the gripper takes to close).
- Target contact (``target_contact``): from the logged signed distances of the gripper's and
  of the arm's other geometries to the target box (m, negative inside), a sample is a contact
  when the arm touches the target (``arm_target_distance <= 0``), or when the gripper does
  (``gripper_target_distance <= 0``) while it is not within the grasp tolerance of the goal
  (position error ``<= position_tolerance_m`` and APE ``<= orientation_tolerance``): fingers
  closing around the box at the grasp pose are a grasp, anything else pushes the target.
  ``min_target_clearance_mm`` is the smallest of both distances over the log (mm).
- ``min_obstacle_distance_m``: the smallest signed distance of the arm or gripper to any
  obstacle, static or moving, over the log (m; SceneGraph pair queries at the control rate).
- ``collision``: ``environment_collision`` (any flag of the logged robot-environment
  penetration set) or ``target_contact``.
- ``success``: settled (``duration_s`` finite, and held for at least ``min_hold_s``), the grasp
  held for ``grasp_hold_s``, no collision (environment or target) and the target never lost.
- Success at other tolerances (``success_p5mm``, ``success_p15mm``, ``success_ape003``,
  ``success_ape008``; ``SUCCESS_TOLERANCES``): ``success`` recomputed with the grasp
  tolerance replaced, everything else as it is: the position tolerance 5 or 15 mm with the
  scenario's APE tolerance, or the APE tolerance 0.03 or 0.08 with the scenario's position
  tolerance. The tolerance enters wherever ``success`` uses it: settling, the hold, and the
  grasp pose of ``target_contact``. With the default tolerances (10 mm, APE 0.05) ``success``
  is the middle of both rows. One success rate at one tolerance can rank methods by how
  close to the edge their final error sits; the rows show whether a ranking holds.
- Tracking error (``tracking_error_mm``, ``tracking_error_max_mm``): the mean and the
  largest position-error norm (mm) over the tracking window, the samples from the first one
  inside the band (``|e| <= overshoot_band_m``) up to ``t <= disturbance_end_s``: the
  precision while the target moves, once the gripper has caught up with it. NaN (JSON
  ``null``) when the window is empty (the gripper never entered the band before the last
  disturbance ended, or the target never moved). ``position_error_mm`` is taken over the
  last second, after the target stopped: a method that waits, or averages its estimate
  longer, wins it without tracking any better.
- ``realtime_factor``: simulated duration ``t_end - t_0`` divided by the wall-clock time.
"""

from dataclasses import asdict, dataclass, fields
import math

import numpy as np

METRICS_VERSION = 2
"""Version of the definitions above, stored with every TrialMetrics. 2: OS/OC counts every
band exit of the whole trial (1 counted them after the last disturbance only, plus the goal
passes), success needs the grasp hold, target contact away from the grasp pose collides."""

GRASP_HOLD_S = 0.5
"""How long (s) the gripper must stay within the grasp tolerance for the grasp to close."""

SUCCESS_TOLERANCES = {
    "success_p5mm": (0.005, None),
    "success_p15mm": (0.015, None),
    "success_ape003": (None, 0.03),
    "success_ape008": (None, 0.08),
}
"""The other grasp tolerances success is recomputed at: TrialMetrics field -> (position
tolerance (m), APE tolerance), None for the scenario's own."""

EXIT_CAUSE_WINDOW_S = 0.1
"""Window (s) before a band exit over which its cause is decided: ten control ticks at
100 Hz, short against the arm's response (about 1 s) so that it sees the motion at the exit
and not the approach before it, long enough not to hinge on one sample."""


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
    is at ``t >= after_s`` (module docstring: ``band_exits_after_disturbance``)."""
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


def band_exit_indices(error, band):
    """Indices k (the first sample outside) of the exits from the band ``error <= band``:
    ``error[k-1] <= band < error[k]``. NaN counts as outside."""
    inside = np.asarray(error, dtype=float) <= band
    return np.flatnonzero(inside[:-1] & ~inside[1:]) + 1


def split_error_change(p_WG, p_WGoal):
    """Splits each step's change of ``|p_WGoal - p_WG|`` into the goal's and the gripper's share.

    Returns ``(T, C)``, each of shape (n - 1,), with ``T[j] + C[j] = |e[j+1]| - |e[j]|`` (m):
    ``T[j]`` is the mean of the change that the goal's step alone makes, taken with the
    gripper before and after its own step (the two-player Shapley value); ``C[j]`` the rest.
    """
    p = np.asarray(p_WG, dtype=float)
    g = np.asarray(p_WGoal, dtype=float)

    def distance(a, b):
        return np.linalg.norm(a - b, axis=-1)

    g0, g1, p0, p1 = g[:-1], g[1:], p[:-1], p[1:]
    T = 0.5 * ((distance(g1, p0) - distance(g0, p0)) + (distance(g1, p1) - distance(g0, p1)))
    C = (distance(g1, p1) - distance(g0, p0)) - T
    return T, C


def band_exit_causes(t, p_WG, p_WGoal, band, *, window_s=EXIT_CAUSE_WINDOW_S):
    """The band exits of the position error and whether the target caused each.

    Returns ``(k, target_caused)``: the exit indices (``band_exit_indices``) and, per exit, True
    when the goal's share of the error growth over the window exceeds the gripper's (module
    docstring). The window holds the steps from the last sample at or before
    ``t[k] - window_s`` (at least one step) to k, and starts no earlier than the first sample
    of the stay in the band that the exit ends.
    """
    t = np.asarray(t, dtype=float)
    error = position_error_norm(p_WG, p_WGoal)
    k = band_exit_indices(error, band)
    if k.size == 0:
        return k, np.zeros(0, dtype=bool)
    T, C = split_error_change(p_WG, p_WGoal)
    cumulative_T = np.concatenate([[0.0], np.cumsum(T)])
    cumulative_C = np.concatenate([[0.0], np.cumsum(C)])
    outside = ~(error <= band)
    # The stay that exit k ends starts after the last outside sample before k (or at 0).
    last_outside = np.maximum.accumulate(np.where(outside, np.arange(len(error)), -1))
    stay_start = last_outside[k - 1] + 1
    # Last sample at or before t[k] - window_s; 1 ns absorbs round-off on a uniform grid.
    window_start = np.searchsorted(t, t[k] - window_s + 1e-9, side="right") - 1
    a = np.minimum(np.maximum(window_start, stay_start), k - 1)
    target_share = cumulative_T[k] - cumulative_T[a]
    gripper_share = cumulative_C[k] - cumulative_C[a]
    return k, target_share > gripper_share


def held_time(t, settle_t):
    """How long (s) the signals have been within tolerance at the end of the log: ``t[-1] -
    settle_t``, 0 when ``settle_t`` is infinite (the last sample is outside)."""
    if not math.isfinite(settle_t):
        return 0.0
    return float(t[-1] - settle_t)


def target_contacts(gripper_target_distance, arm_target_distance, at_grasp):
    """Per sample: the arm touches the target, or the gripper does away from the grasp pose.

    Distances (m) are signed (negative inside) with contact at ``<= 0``; None means not logged
    (no contact). ``at_grasp`` (bool per sample) marks the gripper within the grasp tolerance.
    """
    at_grasp = np.asarray(at_grasp, dtype=bool)
    contact = np.zeros(at_grasp.shape, dtype=bool)
    if arm_target_distance is not None:
        contact |= np.asarray(arm_target_distance, dtype=float) <= 0.0
    if gripper_target_distance is not None:
        contact |= (np.asarray(gripper_target_distance, dtype=float) <= 0.0) & ~at_grasp
    return contact


def tracking_window(t, error, band, end_s):
    """Per sample: in the tracking window, from the first sample with ``error <= band`` up to
    ``t <= end_s`` (s; 1 ns allowance for round-off). All False when the error never enters
    the band."""
    t = np.asarray(t, dtype=float)
    inside = np.asarray(error, dtype=float) <= band
    if not inside.any():
        return np.zeros(t.shape, dtype=bool)
    first = int(np.argmax(inside))
    return (np.arange(len(t)) >= first) & (t <= end_s + 1e-9)


def tracking_error(t, error, band, end_s):
    """``(mean, max)`` of ``error`` over ``tracking_window``; ``(nan, nan)`` when it is
    empty."""
    window = tracking_window(t, error, band, end_s)
    if not window.any():
        return math.nan, math.nan
    values = np.asarray(error, dtype=float)[window]
    return float(values.mean()), float(values.max())


@dataclass(frozen=True, kw_only=True)
class GraspOutcome:
    """What ``success`` is made of at one grasp tolerance (module docstring)."""

    settle_t: float
    """Time (s, on the log's clock) after which both errors stay within the tolerance;
    ``math.inf`` when the last sample is outside."""
    settled: bool
    held_s: float
    grasp_held: bool
    target_contact: bool
    success: bool


def grasp_outcome(log, e_norm, ape_t, *, position_tolerance_m, orientation_tolerance,
                  min_hold_s, grasp_hold_s):
    """The GraspOutcome of ``log`` (its position-error norms ``e_norm`` (m) and APEs ``ape_t``
    per sample) at the tolerances given; the one definition of ``success`` at any of them."""
    t = log.t
    settle_t = max(
        settling_time(t, e_norm, position_tolerance_m),
        settling_time(t, ape_t, orientation_tolerance),
    )
    settled = math.isfinite(settle_t) and (t[-1] - settle_t >= min_hold_s)
    held_s = held_time(t, settle_t) if settled else 0.0
    grasp_held = settled and held_s >= grasp_hold_s
    at_grasp = (e_norm <= position_tolerance_m) & (ape_t <= orientation_tolerance)
    target_contact = bool(np.any(
        target_contacts(log.gripper_target_distance, log.arm_target_distance, at_grasp)
    ))
    environment_collision = bool(log.collision is not None and np.any(log.collision))
    target_lost = bool(log.target_lost is not None and np.any(log.target_lost))
    return GraspOutcome(
        settle_t=float(settle_t), settled=bool(settled), held_s=float(held_s),
        grasp_held=bool(grasp_held), target_contact=target_contact,
        success=bool(grasp_held and not (environment_collision or target_contact)
                     and not target_lost),
    )


def _mm(x):
    """``x`` (m) in mm; NaN as ``math.nan`` itself, which ``from_dict`` also gives: dataclass
    equality compares fields in a tuple, identity first, so equal metrics stay equal."""
    return math.nan if math.isnan(x) else 1e3 * x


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
    gripper_target_distance: np.ndarray | None = None
    """Smallest signed distance (m, negative inside) of the gripper's geometries to the
    target, shape (n,), at the samples ``t``; +inf without a target."""
    arm_target_distance: np.ndarray | None = None
    """The same for the arm's other geometries, shape (n,)."""
    obstacle_distance: np.ndarray | None = None
    """Smallest signed distance (m, negative inside) of the arm or gripper to any obstacle,
    static or moving, shape (n,); +inf without obstacles."""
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
        for name in ("gripper_target_distance", "arm_target_distance", "obstacle_distance"):
            value = getattr(self, name)
            if value is not None:
                array = _check_array(name, value, (n,))
                if np.any(np.isnan(array)):
                    raise ValueError(f"TrialLog.{name}: contains NaN")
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
    """Settled, grasp held, no collision (environment or target), target never lost."""
    success_p5mm: bool | None = None
    """``success`` at a 5 mm position tolerance (``SUCCESS_TOLERANCES``); None in a record
    written before these fields existed."""
    success_p15mm: bool | None = None
    """``success`` at a 15 mm position tolerance."""
    success_ape003: bool | None = None
    """``success`` at an APE tolerance of 0.03."""
    success_ape008: bool | None = None
    """``success`` at an APE tolerance of 0.08."""
    settled: bool
    duration_s: float
    """Settling time (s) from the first sample; ``math.inf`` when not settled."""
    held_s: float = 0.0
    """Time (s) within the grasp tolerance at the end of the log; 0 when not settled."""
    grasp_held: bool = False
    """``held_s >= grasp_hold_s``."""
    position_error_mm: float
    """Mean position-error norm over the last second (mm)."""
    position_error_xyz_mm: tuple[float, float, float]
    """Mean |e_x|, |e_y|, |e_z| over the last second (mm)."""
    tracking_error_mm: float = math.nan
    """Mean position-error norm over the tracking window, from the first entry into the band
    to ``disturbance_end_s`` (mm); NaN when the window is empty (or in an older record)."""
    tracking_error_max_mm: float = math.nan
    """Largest position-error norm over the same window (mm); NaN when it is empty."""
    ape: float
    """APE at the last sample."""
    overshoot_oscillation: int
    """The paper's OS/OC: exits from the 10 mm band over the whole trial."""
    band_exits_target: int = 0
    """Exits of ``overshoot_oscillation`` that the target's motion caused."""
    band_exits_controller: int = 0
    """Exits of ``overshoot_oscillation`` that the gripper's motion caused."""
    band_exits_after_disturbance: int = 0
    """Exits of ``overshoot_oscillation`` from a stay in the band at or after
    ``disturbance_end_s``."""
    goal_passes: int = 0
    """Times the gripper ran past the goal along the approach by more than the band."""
    disturbance_end_s: float
    collision: bool
    """``environment_collision or target_contact``."""
    environment_collision: bool = False
    """The arm or gripper penetrated the table or an obstacle."""
    target_contact: bool = False
    """The arm touched the target, or the gripper did away from the grasp pose."""
    min_target_clearance_mm: float | None = None
    """Smallest signed distance of the arm or gripper to the target (mm); None when not
    logged."""
    min_obstacle_distance_m: float | None = None
    """Smallest signed distance of the arm or gripper to any obstacle (m, negative:
    penetration); None without obstacles or when not logged."""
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
    grasp_hold_s: float = GRASP_HOLD_S
    exit_cause_window_s: float = EXIT_CAUSE_WINDOW_S
    metrics_version: int = METRICS_VERSION
    """``METRICS_VERSION`` of the definitions that computed this row."""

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
        if {"band_exits", "overshoot_passes"} & set(unknown):
            raise ValueError(
                "TrialMetrics: a record of the version-1 definitions (it has 'band_exits' or "
                "'overshoot_passes', and its overshoot_oscillation counted only the exits after "
                "the last disturbance); rerun the trial"
            )
        if unknown:
            raise ValueError(f"TrialMetrics: unknown fields {unknown}")
        data = dict(data)
        if data.get("duration_s", 0.0) is None:
            data["duration_s"] = math.inf
        for key in ("position_error_mm", "ape", "tracking_error_mm", "tracking_error_max_mm"):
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
    grasp_hold_s=GRASP_HOLD_S,
    exit_cause_window_s=EXIT_CAUSE_WINDOW_S,
    scenario="",
    method="",
    seed=None,
):
    """Computes the TrialMetrics of ``log`` (a TrialLog); definitions in the module docstring.

    ``position_tolerance_m`` (m) and ``orientation_tolerance`` (APE) define settling and the
    grasp pose (``SUCCESS_TOLERANCES`` adds others); ``overshoot_band_m`` (m) the
    oscillation band, the overshoot margin and the start of the tracking window;
    ``disturbance_end_s`` (s, on the log's clock) the end of the last disturbance and of the
    tracking window;
    ``final_window_s`` (s) the window of the final errors; ``min_hold_s`` (s) how long the
    gripper must stay settled before the end for the trial to count as settled;
    ``grasp_hold_s`` (s) how long it must stay for the grasp to hold (success);
    ``exit_cause_window_s`` (s) the window that attributes a band exit.
    """
    if not isinstance(log, TrialLog):
        raise TypeError(f"compute_metrics: log must be a TrialLog, got {type(log).__name__}")
    for name, value in (("grasp_hold_s", grasp_hold_s), ("min_hold_s", min_hold_s),
                        ("exit_cause_window_s", exit_cause_window_s)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"compute_metrics: {name} must be finite and >= 0, got {value}")
    t = log.t
    e = position_errors(log.p_WG, log.p_WGoal)
    e_norm = np.linalg.norm(e, axis=-1)
    ape_t = ape(log.R_WGoal, log.R_WG)

    def outcome(position_tolerance_m, orientation_tolerance):
        return grasp_outcome(log, e_norm, ape_t, position_tolerance_m=position_tolerance_m,
                             orientation_tolerance=orientation_tolerance,
                             min_hold_s=min_hold_s, grasp_hold_s=grasp_hold_s)

    grasp = outcome(position_tolerance_m, orientation_tolerance)
    duration_s = grasp.settle_t - t[0] if grasp.settled else math.inf
    success_at = {
        name: outcome(position_tolerance_m if p is None else p,
                      orientation_tolerance if a is None else a).success
        for name, (p, a) in SUCCESS_TOLERANCES.items()
    }
    tracking_mean_m, tracking_max_m = tracking_error(t, e_norm, overshoot_band_m,
                                                     disturbance_end_s)

    exits, target_caused = band_exit_causes(
        t, log.p_WG, log.p_WGoal, overshoot_band_m, window_s=exit_cause_window_s
    )
    band_exits_target = int(np.count_nonzero(target_caused))
    band_exits_after_disturbance = count_band_exits(
        t, e_norm, overshoot_band_m, after_s=disturbance_end_s
    )
    goal_passes = count_gripper_passes(log.p_WG, log.p_WGoal, overshoot_band_m)

    clearances = [d for d in (log.gripper_target_distance, log.arm_target_distance)
                  if d is not None]
    min_target_clearance_mm = (
        float(1e3 * min(np.min(d) for d in clearances)) if clearances else None
    )
    if min_target_clearance_mm is not None and not math.isfinite(min_target_clearance_mm):
        min_target_clearance_mm = None  # No target in the scene.
    min_obstacle_distance_m = None
    if log.obstacle_distance is not None and np.isfinite(np.min(log.obstacle_distance)):
        min_obstacle_distance_m = float(np.min(log.obstacle_distance))
    environment_collision = bool(log.collision is not None and np.any(log.collision))
    collision = environment_collision or grasp.target_contact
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
        success=grasp.success,
        **success_at,
        settled=grasp.settled,
        duration_s=float(duration_s),
        held_s=grasp.held_s,
        grasp_held=grasp.grasp_held,
        position_error_mm=float(1e3 * window_mean(t, e_norm, window_s=final_window_s)),
        position_error_xyz_mm=tuple(float(v) for v in xyz_mm),
        tracking_error_mm=_mm(tracking_mean_m),
        tracking_error_max_mm=_mm(tracking_max_m),
        ape=float(ape_t[-1]),
        overshoot_oscillation=int(exits.size),
        band_exits_target=band_exits_target,
        band_exits_controller=int(exits.size) - band_exits_target,
        band_exits_after_disturbance=band_exits_after_disturbance,
        goal_passes=goal_passes,
        disturbance_end_s=float(disturbance_end_s),
        collision=collision,
        environment_collision=environment_collision,
        target_contact=grasp.target_contact,
        min_target_clearance_mm=min_target_clearance_mm,
        min_obstacle_distance_m=min_obstacle_distance_m,
        target_lost=target_lost,
        max_joint_speed_rad_s=_max_abs(log.v_commanded),
        max_measured_joint_speed_rad_s=_max_abs(log.v_measured),
        realtime_factor=realtime_factor,
        sim_duration_s=sim_duration_s,
        position_tolerance_m=float(position_tolerance_m),
        orientation_tolerance=float(orientation_tolerance),
        overshoot_band_m=float(overshoot_band_m),
        grasp_hold_s=float(grasp_hold_s),
        exit_cause_window_s=float(exit_cause_window_s),
    )
