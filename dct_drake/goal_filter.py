"""A constant-velocity Kalman filter of a pose measured at irregular times, on SE(3).

The DCT generator rolls its trajectory toward the goal it is given, and the control point at
the trajectory's end *is* that goal: a raw camera goal puts the camera's noise straight onto
the arm. This filter estimates the goal's pose and twist from the accepted measurements and
predicts them to the present, which also takes up the camera's latency.

Model, per axis of the 6 tangent coordinates (3 rotation, 3 position; world frame), a white
noise acceleration of spectral density q (``process_noise``: rad^2/s^3, m^2/s^3):

    x = [e, e'],  F(dt) = [[1, dt], [0, 1]],  Q(dt) = q [[dt^3/3, dt^2/2], [dt^2/2, dt]],

measured with variance r. The rotation is carried on SO(3): the prediction is
``R <- exp([w] dt) R``, the innovation the rotation vector of ``R_meas R_pred^T`` and the
correction ``R <- exp([K0 nu]) R_pred``; the axes are treated as independent (the 2 x 2
Riccati recursion per axis), which is exact for the position and first-order for rotations of
a few degrees between frames.

Two things make it adapt without knowing the camera:

- the measurement variance r is estimated per axis from the innovations accepted as
  ordinary (an exponentially weighted mean of ``nu^2 - P_00``, floored at ``min_variance``);
- a *maneuver* (a step, a start): when two innovations in a row are beyond ``gate_sigma``
  standard deviations of their prediction on some axis, the velocity and position
  uncertainty of the whole pose are inflated so that the correction follows the measurement
  within a frame or two, instead of smoothing a step over a second. A single one is an
  outlier and is left out.

Written by hand (numpy): Drake has Kalman *design* (``SteadyStateKalmanFilter``) for LTI
systems but no estimator on SE(3) with irregular sampling, and a full EKF buys nothing here.
"""

import copy
import dataclasses
from dataclasses import dataclass
import math

import numpy as np

from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.poses import rotation_from_vector, rotation_vector


def _copy_state(obj):
    """A shallow copy of ``obj`` with its own arrays and lists: what ``update`` may change in
    place (parameters and grids are shared, being never changed)."""
    new = copy.copy(obj)
    for name, value in vars(obj).items():
        if isinstance(value, np.ndarray):
            setattr(new, name, value.copy())
        elif isinstance(value, list):
            setattr(new, name, list(value))
    return new


@dataclass(frozen=True, kw_only=True)
class GoalFilterParams:
    """Tuning of ``PoseKalmanFilter`` (units: rad and m, seconds)."""

    process_noise: tuple = (0.1, 3e-3)
    """White acceleration spectral density q for (rotation, position): rad^2/s^3, m^2/s^3.
    3e-3 m^2/s^3 follows a 0.5 Hz, 2 cm sine within about a millimetre at 30 Hz frames."""
    initial_variance: tuple = (1e-4, 1e-6)
    """Prior measurement variance r (rad^2, m^2) before any innovation was seen."""
    min_variance: tuple = (1e-8, 1e-9)
    """Floor of the estimated measurement variance (rad^2, m^2)."""
    variance_time_constant_s: float = 1.0
    """Time constant of the measurement-variance estimate (s)."""
    gate_sigma: float | None = 4.0
    """An innovation beyond this many predicted standard deviations is a maneuver (None:
    never)."""
    maneuver_velocity_sigma: tuple = (1.0, 0.3)
    """Velocity standard deviation (rad/s, m/s) the covariance is inflated to on a maneuver."""
    maneuver_agreement: bool = False
    """True: the second of two gated innovations in a row is a maneuver only if its
    measurement agrees with the first one's (within ``gate_sigma`` of twice the innovation
    variance on every axis): a step moves both frames to the same new pose, while two
    outliers in a row (a detector's bad frames) do not agree; a disagreeing one is another
    outlier."""
    constant_velocity: bool = True
    """False: a constant-position (random walk) model, velocity held at zero and q the
    position's random-walk density (rad^2/s, m^2/s): a plain running average of a target at
    rest, with no velocity noise in its prediction."""

    def __post_init__(self):
        for name in ("process_noise", "initial_variance", "min_variance",
                     "maneuver_velocity_sigma"):
            value = getattr(self, name)
            if len(value) != 2 or not all(math.isfinite(v) and v > 0 for v in value):
                raise ValueError(
                    f"GoalFilterParams.{name}: expected two finite values > 0 "
                    f"(rotation, position), got {value!r}")
        for name in ("variance_time_constant_s", "gate_sigma"):
            value = getattr(self, name)
            if value is None and name == "gate_sigma":
                continue
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"GoalFilterParams.{name}: must be finite and > 0, "
                                 f"got {value!r}")


def _per_axis(pair):
    """(rotation, position) -> 6 values in the [w; v] order."""
    return np.repeat(np.asarray(pair, dtype=float), 3)


@dataclass(frozen=True)
class GoalEstimate:
    """The filter's estimate at time ``t``: pose, twist [w; v] (world, about the pose's
    origin; rad/s, m/s), the per-axis standard deviation of the pose part (rad, m) and of the
    twist (rad/s, m/s; zero where the model holds the twist at zero)."""

    t: float
    X: RigidTransform
    V: np.ndarray
    sigma: np.ndarray
    V_sigma: np.ndarray = None

    def shrunk_twist(self):
        """The twist with each component v scaled by v^2 / (v^2 + sigma_v^2): the scale
        that minimizes the mean squared error of ``s v`` for a true component of v's size
        measured with sigma_v's noise. A twist the filter cannot tell from its noise is fed
        on at a fraction of itself; a well-determined one nearly unchanged."""
        if self.V_sigma is None:
            return self.V.copy()
        v2 = self.V * self.V
        denominator = v2 + self.V_sigma**2
        return np.divide(self.V * v2, denominator, out=np.zeros(6), where=denominator > 0)


class PoseKalmanFilter:
    """The constant-velocity pose filter of the module docstring; numpy only, no Diagram.

    Usage: ``update(t_capture, X_meas)`` for each new measurement (times increasing), and
    ``predict(t)`` for the estimate at any time after the last measurement.
    """

    def __init__(self, params=None):
        self.params = GoalFilterParams() if params is None else params
        self._q = _per_axis(self.params.process_noise)
        self._r_min = _per_axis(self.params.min_variance)
        self._v_maneuver = _per_axis(self.params.maneuver_velocity_sigma) ** 2
        self.reset()

    def reset(self):
        """Forgets everything; the next measurement initializes the estimate."""
        self._t = None
        self._R = None
        self._p = None
        self._V = np.zeros(6)
        # Per axis [[P00, P01], [P01, P11]] as three arrays.
        self._P00 = np.zeros(6)
        self._P01 = np.zeros(6)
        self._P11 = np.zeros(6)
        self._r = _per_axis(self.params.initial_variance)
        self._r_nis = None
        self.num_updates = 0
        self.num_maneuvers = 0
        self.num_outliers = 0
        self.last_nis = 0.0
        self._gated_last = False
        self._gated_measurement = None

    @property
    def initialized(self):
        return self._t is not None

    @property
    def last_time(self):
        """Time (s) of the last measurement taken, or None."""
        return self._t

    @property
    def measurement_variance(self):
        """The current per-axis estimate of the measurement variance r ([w; v] order)."""
        return self._r.copy()

    def copy_from(self, other):
        """Takes over the estimate and covariance of ``other`` (its velocity too, unless
        this one is a constant-position model)."""
        for name in ("_t", "_R", "_p", "_V", "_P00", "_P01", "_P11", "_r"):
            value = getattr(other, name)
            setattr(self, name, value.copy() if isinstance(value, np.ndarray) else value)
        if not self.params.constant_velocity:
            self._V = np.zeros(6)
            self._P01 = np.zeros(6)
            self._P11 = np.zeros(6)
        self.num_updates = 1

    def set_measurement_variance(self, r, *, inflation=1.0):
        """Uses ``r`` (6, [w; v] order) as the measurement variance from now on.

        ``inflation`` (>= 1, a scalar or 6 values) multiplies it for the gains and the
        covariance but not for the normalized innovation: with time-correlated noise of
        marginal variance r, the mean of n frames has the variance of n / inflation
        independent ones, while one frame's innovation still has variance r."""
        r = np.maximum(np.asarray(r, dtype=float), self._r_min)
        inflation = np.broadcast_to(np.asarray(inflation, dtype=float), r.shape)
        self._r = r * inflation
        self._r_nis = None if np.all(inflation == 1.0) else r

    def _propagate(self, dt):
        """(R, p, P00, P01, P11) predicted dt seconds ahead (nothing is stored)."""
        q = self._q
        if not self.params.constant_velocity:
            zero = np.zeros(6)
            return self._R.copy(), self._p.copy(), self._P00 + q * dt, zero, zero
        w, v = self._V[:3], self._V[3:]
        R = rotation_from_vector(w * dt) @ self._R
        p = self._p + v * dt
        P00 = self._P00 + 2 * dt * self._P01 + dt * dt * self._P11 + q * dt**3 / 3
        P01 = self._P01 + dt * self._P11 + q * dt * dt / 2
        P11 = self._P11 + q * dt
        return R, p, P00, P01, P11

    def update(self, t, X_meas):
        """Takes the measurement ``X_meas`` (RigidTransform) of time ``t`` (s). Returns True
        when it was treated as a maneuver."""
        X_meas = X_meas if isinstance(X_meas, RigidTransform) else RigidTransform(X_meas)
        R_m = X_meas.rotation().matrix()
        p_m = X_meas.translation()
        if not (np.all(np.isfinite(R_m)) and np.all(np.isfinite(p_m)) and math.isfinite(t)):
            raise ValueError("PoseKalmanFilter.update: non-finite measurement or time")
        if self._t is None:
            self._t, self._R, self._p = float(t), R_m.copy(), p_m.copy()
            self._V = np.zeros(6)
            self._P00 = self._r.copy()
            self._P01 = np.zeros(6)
            self._P11 = self._v_maneuver.copy() if self.params.constant_velocity else np.zeros(6)
            self.num_updates = 1
            return False
        dt = float(t) - self._t
        if dt < 0:
            raise ValueError(f"PoseKalmanFilter.update: time {t} is before the last "
                             f"measurement's {self._t}")
        R, p, P00, P01, P11 = self._propagate(dt)
        nu = np.concatenate([rotation_vector(R_m @ R.T), p_m - p])
        S = P00 + self._r
        S_nis = S if self._r_nis is None else P00 + self._r_nis
        self.last_nis = float(np.mean(nu * nu / S_nis))
        gate = self.params.gate_sigma
        gated = gate is not None and bool(np.any(nu * nu > gate**2 * S))
        # One innovation beyond the gate is an outlier (PnP has heavy tails) and is left
        # out; two in a row are a maneuver.
        maneuver = gated and self._gated_last
        if maneuver and self.params.maneuver_agreement:
            R_g, p_g = self._gated_measurement
            nu_g = np.concatenate([rotation_vector(R_m @ R_g.T), p_m - p_g])
            maneuver = bool(np.all(nu_g * nu_g <= gate**2 * 2.0 * S))
        self._gated_last = gated
        self._gated_measurement = (R_m.copy(), p_m.copy()) if gated else None
        if gated and not maneuver:
            self.num_outliers += 1
            return False
        if maneuver:
            # Inflate the whole pose: a step in position often comes with one in rotation.
            P11 = P11 + self._v_maneuver
            P00 = P00 + np.maximum(nu * nu, self._r)
            S = P00 + self._r
            self.num_maneuvers += 1
        else:
            alpha = 1.0 - math.exp(-dt / self.params.variance_time_constant_s) if dt > 0 else 0.0
            r_sample = np.maximum(nu * nu - P00, self._r_min)
            self._r = np.maximum((1 - alpha) * self._r + alpha * r_sample, self._r_min)
            S = P00 + self._r
        K0 = P00 / S
        K1 = P01 / S
        correction = K0 * nu
        self._R = RotationMatrix.ProjectToRotationMatrix(
            rotation_from_vector(correction[:3]) @ R).matrix()
        self._p = p + correction[3:]
        self._V = self._V + K1 * nu
        self._P00, self._P01, self._P11 = (
            (1 - K0) * P00, (1 - K0) * P01, P11 - K1 * P01)
        if not self.params.constant_velocity:
            self._V = np.zeros(6)
        self._t = float(t)
        self.num_updates += 1
        return maneuver

    def predict(self, t):
        """The ``GoalEstimate`` at time ``t`` (>= the last measurement's time: the latency
        compensation), or None before the first measurement."""
        if self._t is None:
            return None
        dt = max(0.0, float(t) - self._t)
        R, p, P00, _, P11 = self._propagate(dt)
        return GoalEstimate(
            t=float(t), X=RigidTransform(RotationMatrix(R), p), V=self._V.copy(),
            sigma=np.sqrt(P00), V_sigma=np.sqrt(P11))

    def state_vector(self):
        """A flat snapshot (for logging): [t, p (3), rotation vector (3), V (6), r (6)]."""
        if self._t is None:
            return np.full(19, np.nan)
        return np.concatenate([[self._t], self._p, rotation_vector(self._R), self._V, self._r])


class NoiseCorrelationEstimator:
    """The lag-one correlation rho and the marginal variance r of a pose measurement's noise,
    from the differences of successive frames; numpy only.

    A learned keypoint detector's error persists over frames (AR(1)-like: the noise of frame
    k is rho times that of frame k-1 plus a fresh part). Per axis of the 6 tangent
    coordinates (rotation vector of ``R_k R_{k-1}^T``, position difference; world frame),
    with d_k the difference of frames k-1 and k and v the mean of the ``velocity_frames``
    differences before d_{k-1} (the target's own motion, so that a constant velocity does
    not count as noise):

        e1 = d_k - v,   e2 = d_k + d_{k-1} - 2 v.

    Both are fixed linear combinations of the last frames, so under AR(1) noise their variances are
    D1 = r c1(rho) and D2 = r c2(rho), with c1, c2 computed exactly from the combination's
    coefficients; rho is read off the measured D2 / D1 (a monotone function of rho, tabulated once)
    and r = D1 / c1(rho). D1 and D2 are exponentially weighted means (``time_constant_s``); a
    difference beyond ``gate_sigma`` of its estimate (a step, a reacquisition, an outlier) is left
    out and restarts the velocity. Only differences over one frame period (the smallest spacing
    seen) are taken, so that dropped frames do not mix spacings; across a dropped frame the velocity
    is the mean of the older ones. rho is pooled over the 6 axes (the median of their ratios),
    clipped to [0, ``max_correlation``], and valid after ``min_frames`` differences.

    Written by hand: what is needed is two running moments of a difference sequence.
    """

    def __init__(self, *, time_constant_s=4.0, velocity_frames=8, gate_sigma=5.0,
                 max_correlation=0.9, min_frames=15):
        for name, value in (("time_constant_s", time_constant_s), ("gate_sigma", gate_sigma)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"NoiseCorrelationEstimator.{name}: must be finite and > 0, "
                                 f"got {value!r}")
        if not 0 <= max_correlation < 1:
            raise ValueError(f"NoiseCorrelationEstimator.max_correlation: must be in [0, 1), "
                             f"got {max_correlation!r}")
        if int(velocity_frames) < 1 or int(min_frames) < 1:
            raise ValueError("NoiseCorrelationEstimator: velocity_frames and min_frames "
                             "must be >= 1")
        self.time_constant_s = float(time_constant_s)
        self.velocity_frames = int(velocity_frames)
        self.gate_sigma = float(gate_sigma)
        self.max_correlation = float(max_correlation)
        self.min_frames = int(min_frames)
        self._rho_grid, self._ratio_grid, self._c1_grid = self._calibration()
        self.reset()

    def _calibration(self):
        """c2(rho) / c1(rho) and c1(rho) on a grid of rho, from the coefficients of e1, e2
        on the frames z_{k-W-2} .. z_k (W = ``velocity_frames``)."""
        W = self.velocity_frames
        n = W + 3

        def d(j):
            c = np.zeros(n)
            c[j] += 1.0
            c[j - 1] -= 1.0
            return c

        k = n - 1
        v = sum(d(j) for j in range(k - 1 - W, k - 1)) / W
        a, b = d(k) - v, d(k) + d(k - 1) - 2.0 * v
        rho = np.linspace(0.0, 0.99, 100)
        lags = np.abs(np.subtract.outer(np.arange(n), np.arange(n)))
        c1 = np.array([a @ (x**lags) @ a for x in rho])
        c2 = np.array([b @ (x**lags) @ b for x in rho])
        ratio = c2 / c1
        assert np.all(np.diff(ratio) > 0), "NoiseCorrelationEstimator: ratio not monotone"
        return rho, ratio, c1

    def reset(self):
        self._last = None  # (t, R, p) of the last frame
        self._adjacent = False  # the last difference ends at the last frame
        self._period = None
        self._diffs = []  # the last differences at one period
        self._D1 = None
        self._D2 = None
        self._rho = None  # ``correlation`` of the current moments, once computed
        self.num_frames = 0

    def restart_differences(self):
        """Forgets the frames (not the moments): the next differences start afresh, for a
        frame that is not noise (a step, an outlier)."""
        self._last = None
        self._diffs = []
        self._adjacent = False

    @property
    def ready(self):
        return self.num_frames >= self.min_frames

    @property
    def correlation(self):
        """rho (lag one frame period), 0 before ``ready``."""
        if not self.ready:
            return 0.0
        if self._rho is None:
            ratio = float(np.median(self._D2 / np.maximum(self._D1, 1e-30)))
            rho = float(np.interp(ratio, self._ratio_grid, self._rho_grid))
            self._rho = min(rho, self.max_correlation)
        return self._rho

    @property
    def inflation(self):
        """(1 + rho) / (1 - rho): how many frames count as one independent one."""
        rho = self.correlation
        return (1.0 + rho) / (1.0 - rho)

    @property
    def variance(self):
        """Marginal variance r per axis ([w; v] order), or None before ``ready``."""
        if not self.ready:
            return None
        return self._D1 / float(np.interp(self.correlation, self._rho_grid, self._c1_grid))

    def update(self, t, R, p):
        """Takes a frame of capture time ``t`` (s): rotation ``R`` (3x3) and position ``p``."""
        R = np.asarray(R, dtype=float)
        p = np.asarray(p, dtype=float)
        last, self._last = self._last, (float(t), R.copy(), p.copy())
        if last is None:
            return
        dt = float(t) - last[0]
        if dt <= 1e-9:
            return
        if self._period is None or dt < 0.9 * self._period:
            self._period = dt
            self._diffs = []
        if dt > 1.1 * self._period:
            # A dropped frame: no difference over the gap, and the next one has no
            # neighbour; the older ones still give the velocity (with 20 % of the frames
            # dropped, 9 in a row are rare).
            self._adjacent = False
            return
        d = np.concatenate([rotation_vector(R @ last[1].T), p - last[2]])
        W = self.velocity_frames
        adjacent, self._adjacent = self._adjacent, True
        if len(self._diffs) >= W + 1 and adjacent:
            v = np.mean(self._diffs[-W - 1:-1], axis=0)
            e1 = d - v
            if self.ready and np.any(e1 * e1 > self.gate_sigma**2 * self._D1):
                self._diffs = []
                self._adjacent = False
                return
            e2 = d + self._diffs[-1] - 2.0 * v
            self.num_frames += 1
            # A plain mean over the first frames, then the exponential one.
            alpha = max(1.0 - math.exp(-dt / self.time_constant_s), 1.0 / self.num_frames)
            if self._D1 is None:
                self._D1, self._D2 = e1 * e1, e2 * e2
            else:
                self._D1 += alpha * (e1 * e1 - self._D1)
                self._D2 += alpha * (e2 * e2 - self._D2)
            self._rho = None
        self._diffs.append(d)
        del self._diffs[:-W - 1]


class GoalFilter:
    """Two ``PoseKalmanFilter`` models run side by side, the output taken from the one that
    fits: an *agile* constant-velocity one (``agile`` parameters, with the maneuver gate) and
    a *steady* constant-position one (``steady``: almost no process noise, no gate) that
    averages a target at rest over all its frames since it last moved.

    The steady model's normalized innovation squared (NIS, mean over the 6 axes, 1 when the
    model fits) is averaged over the last frames (``nis_frames``); while the average stays
    below ``nis_threshold`` and the steady model has seen ``min_steady_frames`` frames its
    estimate is the output, otherwise the agile one's, and the steady model is restarted
    from the agile one whenever its average goes over the threshold or the two models'
    estimates disagree (``disagreement_sigma``) on ``disagreement_frames`` frames in a row.
    The steady model uses
    the agile one's estimate of the measurement variance. It is a two-model switch in the
    spirit of an IMM, without its probabilistic mixing.

    ``correlated_noise``: the tests above assume white noise, and a learned detector's
    error persists over frames: the steady model's covariance is then several times too
    small, its tests fire on the slow noise and it is restarted every few frames (measured:
    in use 0 % of the last 4 s of a trial at rest). With it, a ``NoiseCorrelationEstimator``
    reads rho, and a weight ramping from 0 to 1 over ``correlation_ramp`` of rho brings in:
    the steady model's variance times (1 + rho) / (1 - rho) for its gain and covariance (not
    its NIS), the NIS average over that many times more frames, ``correlated_nis_threshold``
    and ``correlated_disagreement_sigma``; the disagreement test is also divided by the two
    models' spread measured while the steady one is in use (a mean over
    ``disagreement_scale_frames``, never below 1), and the agile model's outlier frames are
    left out of the steady average. ``maneuver_agreement``: the agile model's maneuvers need
    two gated frames that agree (``GoalFilterParams.maneuver_agreement``).

    ``disagreement_frames``: one heavy-tailed frame (a PnP pose off by a few outlier
    keypoints, inside the gate) pulls the agile model away for a frame or two, while a motion
    keeps it away. Measured on background_distractors with learned keypoints (7 seeds,
    replayed offline, ``benchmarks/replay_goal_filter.py``): with a restart on every
    disagreeing frame the steady model was in use in 0-89 % of the last 8 s at rest (18-27
    restarts); with 5 frames in a row the estimate's mean error there fell from 4.1 to 2.2 mm
    and from 0.035 to 0.020 APE.
    """

    def __init__(self, *, agile=None, steady=None, nis_threshold=1.5, nis_frames=10,
                 min_steady_frames=30, disagreement_sigma=3.0, correlated_noise=False,
                 correlation=None, correlated_disagreement_sigma=4.0,
                 correlated_nis_threshold=2.5, correlation_ramp=(0.1, 0.25),
                 disagreement_scale_frames=100, maneuver_agreement=False,
                 disagreement_frames=1):
        agile = GoalFilterParams() if agile is None else agile
        if maneuver_agreement:
            agile = dataclasses.replace(agile, maneuver_agreement=True)
        self.agile = PoseKalmanFilter(agile)
        self.steady = PoseKalmanFilter(steady if steady is not None else GoalFilterParams(
            process_noise=(1e-6, 1e-8), gate_sigma=None, constant_velocity=False))
        if not (math.isfinite(nis_threshold) and nis_threshold > 0):
            raise ValueError(f"GoalFilter: nis_threshold must be > 0, got {nis_threshold!r}")
        self.nis_threshold = float(nis_threshold)
        self._nis_weight = 1.0 / max(1.0, float(nis_frames))
        self.min_steady_frames = int(min_steady_frames)
        self.disagreement_sigma = float(disagreement_sigma)
        self.correlated_noise = bool(correlated_noise)
        self.correlated_disagreement_sigma = float(correlated_disagreement_sigma)
        self.correlated_nis_threshold = float(correlated_nis_threshold)
        lo, hi = (float(v) for v in correlation_ramp)
        if not 0 <= lo < hi < 1:
            raise ValueError(f"GoalFilter: correlation_ramp must be 0 <= lo < hi < 1, "
                             f"got {correlation_ramp!r}")
        self.correlation_ramp = (lo, hi)
        self.disagreement_scale_weight = 1.0 / max(1.0, float(disagreement_scale_frames))
        if int(disagreement_frames) != disagreement_frames or disagreement_frames < 1:
            raise ValueError(f"GoalFilter: disagreement_frames must be an integer >= 1, "
                             f"got {disagreement_frames!r}")
        self.disagreement_frames = int(disagreement_frames)
        self.correlation = (correlation if correlation is not None
                            else NoiseCorrelationEstimator())
        self.reset()

    def copy(self):
        """An independent copy, for copy on write: updating it leaves this one as it is.
        ``copy.deepcopy`` gives the same at several times the cost (it copies the
        parameters and the correlation estimator's calibration grids too)."""
        new = _copy_state(self)
        for name in ("agile", "steady", "correlation"):
            setattr(new, name, _copy_state(getattr(self, name)))
        return new

    def reset(self):
        self.agile.reset()
        self.steady.reset()
        self.correlation.reset()
        self._inflation = np.ones(6)
        self._correlated = 0.0
        self._disagreement_scale = np.ones(6)
        self._nis = 0.0
        self._steady_frames = 0
        self._disagreeing = 0
        self.num_restarts = 0

    @property
    def initialized(self):
        return self.agile.initialized

    @property
    def last_time(self):
        """Time (s) of the last measurement taken, or None."""
        return self.agile.last_time

    def _nis_threshold(self):
        return self.nis_threshold + self._correlated * max(
            0.0, self.correlated_nis_threshold - self.nis_threshold)

    def _disagreement_sigma(self):
        return self.disagreement_sigma + self._correlated * max(
            0.0, self.correlated_disagreement_sigma - self.disagreement_sigma)

    @property
    def using_steady(self):
        return (self._steady_frames >= self.min_steady_frames
                and self._nis < self._nis_threshold())

    def update(self, t, X_meas):
        """Takes the measurement ``X_meas`` of capture time ``t`` (s)."""
        first = not self.agile.initialized
        outliers = self.agile.num_outliers
        maneuver = self.agile.update(t, X_meas)
        if self.correlated_noise and self.agile.num_outliers > outliers:
            # The agile model left this frame out as an outlier (a swapped or missed
            # keypoint's PnP pose): the steady average and its NIS test skip it too.
            self.correlation.restart_differences()
            return
        if self.correlated_noise:
            if maneuver:  # a step, the first detection: no noise to learn from
                self.correlation.restart_differences()
            X = X_meas if isinstance(X_meas, RigidTransform) else RigidTransform(X_meas)
            self.correlation.update(t, X.rotation().matrix(), X.translation())
        if first:
            self.steady.copy_from(self.agile)
            return
        self._inflation = np.ones(6)
        self._correlated = 0.0
        if self.correlated_noise and self.correlation.ready:
            # How far the noise is from white: 0 below the ramp (the estimate of a white
            # noise's rho scatters up to about 0.3), 1 above it.
            lo, hi = self.correlation_ramp
            self._correlated = float(np.clip((self.correlation.correlation - lo) / (hi - lo),
                                             0.0, 1.0))
            self._inflation = 1.0 + self._correlated * (self.correlation.inflation - 1.0)
            r = np.maximum(self.agile.measurement_variance, self.correlation.variance)
            self.steady.set_measurement_variance(r, inflation=self._inflation)
        else:
            self.steady.set_measurement_variance(self.agile.measurement_variance)
        self.steady.update(t, X_meas)
        # Correlated innovations: the same evidence takes ``inflation`` times the frames.
        self._nis += (self._nis_weight / float(np.mean(self._inflation))
                      * (self.steady.last_nis - self._nis))
        self._steady_frames += 1
        nis_over = self._nis > self._nis_threshold()
        if not nis_over:
            self._disagreeing = self._disagreeing + 1 if self._disagree(t) else 0
        if nis_over or self._disagreeing >= self.disagreement_frames:
            self.steady.copy_from(self.agile)
            self._nis = 0.0
            self._steady_frames = 0
            self._disagreeing = 0
            self.num_restarts += 1

    def _disagree(self, t):
        """True when the two models' estimates differ by more than ``disagreement_sigma``
        of their combined uncertainty on an axis: a motion that the noise hides from the
        NIS test (a 2 cm sine under 4 mm of noise) still pulls the agile model away."""
        a, s = self.agile.predict(t), self.steady.predict(t)
        delta = np.concatenate([rotation_vector(a.X.rotation().matrix()
                                                @ s.X.rotation().matrix().T),
                                a.X.translation() - s.X.translation()])
        # With correlated noise the agile model's own sigma is that of white noise; its
        # estimate wanders as the mean of fewer independent frames.
        z = delta * delta / (self._inflation * a.sigma**2 + s.sigma**2)
        sigma = self._disagreement_sigma()
        disagree = bool(np.any(z > sigma**2 * self._disagreement_scale))
        if self.correlated_noise and not disagree and self.using_steady:
            # How far apart the two models are while the target is at rest, against what
            # their covariances say: under time-correlated noise the agile model wanders
            # more than its white-noise covariance knows. A slow mean (never below 1, so the
            # test never becomes more sensitive than the covariances make it) that a motion,
            # growing within a few frames, does not keep up with.
            self._disagreement_scale = np.maximum(
                1.0, self._disagreement_scale
                + self.disagreement_scale_weight * (z - self._disagreement_scale))
        return disagree

    def predict(self, t):
        """The ``GoalEstimate`` at time ``t`` of the model in use, or None before the first
        measurement."""
        return (self.steady if self.using_steady else self.agile).predict(t)


def latest_capture_time(t_seen, *, frame_rate_hz, latency_s, delay_s=0.0):
    """Capture time (s) of the newest frame that can have reached the controller by ``t_seen``.

    Frames are captured at k / frame_rate_hz and delivered ``latency_s`` later; ``delay_s``
    is what the perception side adds on top (the controller reads the estimate that the
    previous control tick committed: one control period). The perception output carries no
    capture time, so the controller infers it from the camera's known schedule, as a real
    controller would from its camera's timing.
    """
    k = math.floor((t_seen - latency_s - delay_s) * frame_rate_hz + 1e-6)
    return max(0.0, k / frame_rate_hz)


__all__ = [
    "GoalEstimate", "GoalFilter", "GoalFilterParams", "NoiseCorrelationEstimator",
    "PoseKalmanFilter", "latest_capture_time",
]
