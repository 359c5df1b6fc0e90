"""The safety layer of the differential-IK commander, as numpy functions (no Diagram).

Every method's joint command passes through it (``dct_drake.systems.diff_ik``). MoveIt Servo
is the reference design; per control tick:

- **stale input**: a non-finite twist halts the arm (the command ramps to zero at the
  acceleration bound);
- **workspace**: the grasp frame may approach the table top (z = 0 plus a margin) and the
  sphere of the arm's reach about the shoulder only at a speed proportional to its distance
  from them (a barrier: ``d' >= -rate d``), so it never crosses them and does not chase a goal
  beyond them; a goal outside is flagged;
- **joint limits**: inside ``position_margin_rad`` of a position limit, the speed toward it
  ramps down linearly to zero at the limit;
- **velocity cap**: per joint, ``min(scenario cap, URDF velocity limit)``;
- **singularities**: MoveIt Servo's rule: when the commanded motion increases the Jacobian's
  condition number, it is scaled by ``1 - (cond - 17) / (30 - 17)`` above 17 and halted at 30;
  motion that lowers it is never slowed (so the arm can always back out);
- **acceleration**: the step to the new command is scaled to ``max_joint_acceleration``
  (the QP has the same bound as a window around the last command; when it finds no solution
  in it, the command drops to zero at once, as the commander always did);
- **tracking governor**: the measured arm is a PD-tracked MultibodyPlant; without a torque
  feed-forward its velocity overshoots a commanded velocity step (joint 2 of the Gen3 by 9 %
  after a ramp at 8 rad/s^2). The governor predicts the measured joint velocities over the next
  ``horizon_s`` from the measured state, the commanded state and the PD error dynamics at the
  current inertia, and slows the new command along its direction (``GOVERNOR_SCALES``) until
  the full step to it keeps the prediction within the cap; if none does, it shortens the step.
  Holding the previous command was predicted safe at the previous tick, so a safe step always
  exists (a reference governor).

- **moving obstacles**: within ``ObstacleSlowdown.slowdown_m`` of the closest moving
  obstacle, a motion toward it is slowed linearly with the clearance (``obstacle_speed_scale``).

``SafetyReason`` names what acted in a tick; the commander counts ticks per reason.
"""

import dataclasses as dc
import enum
import math

import numpy as np


class SafetyReason(enum.IntEnum):
    """Why the safety layer changed a tick's command (an index into the flag vector)."""

    STALE_INPUT = 0
    """The commanded twist was not finite: halt."""
    SOLVER_FAILURE = 1
    """The differential IK found no velocity within its acceleration window that realizes
    the twist's direction: the command drops to zero (unramped, as without the layer)."""
    SINGULARITY_SLOWDOWN = 2
    """Moving toward a singularity with the condition number above the slowdown threshold."""
    SINGULARITY_STOP = 3
    """Moving toward a singularity with the condition number above the stop threshold."""
    JOINT_LIMIT = 4
    """A joint inside its limit margin moved toward the limit (ramped down)."""
    WORKSPACE = 5
    """The twist toward the table or beyond the reach was cut by the workspace barrier."""
    GOAL_OUTSIDE_WORKSPACE = 6
    """The goal the method is given lies outside the workspace (held off by the barrier)."""
    ACCELERATION = 7
    """The step to the new command was shortened to the acceleration bound."""
    TRACKING_GOVERNOR = 8
    """The step was shortened so that the measured speed stays within the cap."""
    TARGET_LOST = 9
    """The perception side's velocity scale was below 1 (target lost: ramp to rest)."""
    OBSTACLE_PROXIMITY = 10
    """A moving obstacle was within ``ObstacleSlowdown.slowdown_m`` and the gripper moved
    toward it: the command was slowed."""


NUM_REASONS = len(SafetyReason)


def _clip(x, lo, hi):
    """``float(np.clip(x, lo, hi))`` for an x that is not NaN, without numpy's overhead on a
    scalar (microseconds a call). x first: like numpy's, it returns x itself at a bound, so
    -0.0 stays -0.0 at lo = 0."""
    return float(min(max(x, lo), hi))


def _norm(x):
    """``np.linalg.norm(x)`` of a vector, as it computes it (the square root of ``x.dot(x)``),
    without its wrapper."""
    return math.sqrt(x.dot(x))


def all_finite(*vectors):
    """Whether every number of some small vectors is finite: ``np.isfinite(v).all()`` of
    each, in plain Python (numpy's reduction costs more than a loop over 7 numbers)."""
    return all(all(map(math.isfinite, v.tolist())) for v in vectors)


@dc.dataclass(frozen=True, kw_only=True)
class ObstacleSlowdown:
    """Speed and separation monitoring for moving obstacles (the idea of ISO/TS 15066): the
    closer the nearest moving obstacle, the slower the arm may move toward it."""

    slowdown_m: float = 0.03
    """Below this clearance (m) a motion toward the obstacle is slowed."""
    stop_m: float = 0.005
    """At or below this clearance (m) the slowdown reaches ``min_scale``."""
    min_scale: float = 0.0
    """The factor at ``stop_m``."""


def obstacle_speed_scale(distance, n_W, v_WE, params):
    """The factor in [min_scale, 1] for a command whose grasp-frame linear velocity is
    ``v_WE`` (m/s) with the closest moving obstacle at signed ``distance`` (m) along the unit
    normal ``n_W`` (obstacle -> robot): 1 when farther than ``slowdown_m`` or when moving away
    from it (so the arm can always back off), linear down to ``min_scale`` at ``stop_m``. The
    gripper's velocity stands in for the closest point's (an approximation for arm links)."""
    if not math.isfinite(distance) or distance >= params.slowdown_m:
        return 1.0
    toward = -float(np.asarray(n_W, dtype=float) @ np.asarray(v_WE, dtype=float))
    if not toward > 0.0:
        return 1.0
    ramp = (distance - params.stop_m) / (params.slowdown_m - params.stop_m)
    return _clip(ramp, params.min_scale, 1.0)


@dc.dataclass(frozen=True, kw_only=True)
class Workspace:
    """Where the grasp frame may go: above the table and within reach of the shoulder."""

    p_WShoulder: np.ndarray
    """The shoulder (joint 2 axis) in world (m)."""
    max_reach_m: float = 0.9
    """Reach about the shoulder (m), the Gen3's published 902 mm."""
    table_z_m: float = 0.0
    """The table top (m)."""
    table_margin_m: float = 0.05
    """The grasp frame (between the fingertips) stays this far above the table (m)."""
    barrier_rate: float = 6.0
    """Largest speed toward a boundary per metre of distance from it (1/s)."""

    @property
    def z_min_m(self):
        return self.table_z_m + self.table_margin_m


@dc.dataclass(frozen=True, kw_only=True)
class SafetyParams:
    """The limits of the safety layer (rad, rad/s, rad/s^2 per joint unless noted)."""

    max_joint_speed: np.ndarray
    """Per-joint cap: min(scenario cap, URDF velocity limit)."""
    position_lower: np.ndarray
    position_upper: np.ndarray
    position_margin_rad: float = 0.1
    """Ramp zone inside each finite position limit (MoveIt Servo's joint_limit_margin)."""
    max_joint_acceleration: float = 8.0
    condition_slowdown: float = 17.0
    condition_stop: float = 30.0
    """MoveIt Servo's lower_singularity_threshold and hard_stop_singularity_threshold."""
    workspace: Workspace = None


def joint_speed_caps(scenario_cap, urdf_velocity_limits):
    """Per-joint cap: the scenario's (one number) and the URDF's limit, whichever is lower."""
    limits = np.asarray(urdf_velocity_limits, dtype=float)
    limits = np.where(np.isfinite(limits) & (limits > 0), limits, np.inf)
    return np.minimum(float(scenario_cap), limits)


def joint_velocity_bounds(q, params):
    """``(v_lo, v_hi, in_margin_lo, in_margin_hi)``: the velocity box at q.

    The bound toward a finite limit is the cap scaled by the distance to the limit over the
    margin (clipped to [0, 1]); the away bound is the full cap. Infinite limits (continuous
    joints) never ramp. ``in_margin_*`` mark the joints whose bound is ramped.
    """
    cap = params.max_joint_speed
    margin = params.position_margin_rad
    with np.errstate(invalid="ignore"):
        up = np.clip((params.position_upper - q) / margin, 0.0, 1.0)
        down = np.clip((q - params.position_lower) / margin, 0.0, 1.0)
    up = np.where(np.isfinite(params.position_upper), up, 1.0)
    down = np.where(np.isfinite(params.position_lower), down, 1.0)
    return -cap * down, cap * up, down < 1.0, up < 1.0


def singularity_scale(condition, condition_next, params):
    """MoveIt Servo's slowdown factor in [0, 1] for a motion from a configuration with Jacobian
    condition number ``condition`` to one with ``condition_next``: 1 when moving away from the
    singularity (``condition_next <= condition``) or below the slowdown threshold, linear down
    to 0 at the stop threshold, 0 above it."""
    if not math.isfinite(condition):
        return 0.0
    if math.isfinite(condition_next) and condition_next <= condition:
        return 1.0
    lo, hi = params.condition_slowdown, params.condition_stop
    return _clip((hi - condition) / (hi - lo), 0.0, 1.0)


def jacobian_condition(J):
    """sigma_max / sigma_min of J (inf when rank deficient or not finite)."""
    if not np.isfinite(J).all():
        return np.inf
    s = np.linalg.svd(J, compute_uv=False)
    largest, smallest = float(s[0]), float(s[-1])
    return np.inf if smallest <= 1e-12 * largest else largest / smallest


_DOWN = np.array([0.0, 0.0, -1.0])
"""The table's outward normal (the workspace's lower boundary)."""


def joint_cap_scale(J, V, cap, *, damping=1e-3):
    """The factor in (0, 1] that brings the minimum-norm joint velocity of the twist V,
    damped (``J^T (J J^T + damping^2 I)^-1 V``), within the per-joint ``cap``: about the
    fastest the twist's own direction can be realized. A least-squares commander given more
    trades what the cap cannot give (a fast wrist turn) for errors in the other axes (a
    linear velocity nobody asked for)."""
    v = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(len(J)), V)
    largest = float(np.max(np.abs(v) / cap))
    return 1.0 if largest <= 1.0 else 1.0 / largest


def workspace_guard(p_WE, V_WE, workspace):
    """``(V_WE, cut)``: the twist ``[w, v]`` with the linear velocity toward each workspace
    boundary limited to ``barrier_rate`` times the distance to it (negative outside: back in).
    ``cut`` tells whether the twist was changed."""
    V = np.array(V_WE, dtype=float)
    v = V[3:]
    cut = False
    r = p_WE - workspace.p_WShoulder
    distance = _norm(r)
    boundaries = [(_DOWN, p_WE[2] - workspace.z_min_m)]
    if distance > 1e-9:
        boundaries.append((r / distance, workspace.max_reach_m - distance))
    for n_out, d in boundaries:
        allowed = workspace.barrier_rate * d
        toward = float(v.dot(n_out))
        if toward > allowed:
            v = v - (toward - allowed) * n_out
            cut = True
    if cut:
        V[3:] = v
    return V, cut


def goal_in_workspace(p_WGoal, workspace):
    """Whether a goal position can be reached without leaving the workspace."""
    p = np.asarray(p_WGoal, dtype=float)
    # No finiteness check needed: a NaN or infinite coordinate fails one of the comparisons.
    return bool(p[2] >= workspace.z_min_m
                and _norm(p - workspace.p_WShoulder) <= workspace.max_reach_m)


def acceleration_fraction(step, dt, max_joint_acceleration):
    """The largest fraction in [0, 1] of the velocity step that keeps every joint's
    acceleration within the bound (one factor for all joints: the direction is kept)."""
    largest = float(np.abs(step).max(initial=0.0))
    limit = max_joint_acceleration * dt
    return 1.0 if largest <= limit else limit / largest


@dc.dataclass(frozen=True, kw_only=True)
class TrackingModel:
    """The PD-tracked arm as the governor predicts it (``dct_drake.diagram``'s actuators)."""

    kp: float
    """Position gain (N m/rad)."""
    kd: float
    """Velocity gain (N m s/rad)."""
    plant_time_step_s: float
    """The plant's discrete step (s): the prediction steps the same implicit PD update."""
    horizon_s: float = 0.3
    """How far ahead the governor checks the predicted speed (s): a few times the slow
    error mode's time constant kd/kp (0.1 s)."""
    sample_steps: int = 3
    """Plant steps between two checked samples of the prediction."""
    cap_fraction: float = 0.997
    """The predicted speed is kept within this fraction of the cap (model error)."""
    linear_arm: "LinearArmMaps | None" = dc.field(default=None, compare=False)
    """The kinematic arm's exact prediction maps, or None: the implicit PD step at the
    plant's M(q) (the dynamic arm)."""

    @property
    def num_samples(self):
        """The number of checked samples over the horizon."""
        return int(np.ceil(self.horizon_s / (self.sample_steps * self.plant_time_step_s)))


@dc.dataclass(frozen=True, kw_only=True)
class LinearArmMaps:
    """The measured velocity of a linear discrete arm fed by the joint interpolator, at each
    checked sample, as maps of the state at a control tick.

    The arm ``[q+, v+] = A [q, v] + B [q_d, v_c]`` and the interpolator
    ``q_d+ = q_d + h v_c`` (``dct_drake.systems.diff_ik.make_joint_interpolator``) are one
    linear system in ``X = [q, v, q_d]``. The arm reads a new command one sample after the
    tick that issues it, so the first step still runs on ``v_prev``. The arm's dynamics
    depend on q only through ``q_d - q``, so X is taken with q = 0 and q_d = e0.
    """

    state: np.ndarray
    """(num_samples, n, 3n): v at sample m from X at the tick, ``S F^m``."""
    held: np.ndarray
    """(num_samples, n, n): v from the command of every step, ``S sum_{l<m} F^l G``."""
    response: np.ndarray
    """(num_samples, n, n): v from the new command's step, ``S sum_{l<m-1} F^l G``."""

    @classmethod
    def from_arm(cls, A, B, *, time_step, num_samples, sample_steps):
        """The maps of the arm ``(A, B)`` with sample period ``time_step`` (s)."""
        A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
        n = len(A) // 2
        F = np.zeros((3 * n, 3 * n))
        F[: 2 * n, : 2 * n] = A
        F[: 2 * n, 2 * n :] = B[:, :n]
        F[2 * n :, 2 * n :] = np.eye(n)
        G = np.vstack([B[:, n:], time_step * np.eye(n)])
        state, held, response = [], [], []
        power = np.eye(3 * n)  # F^l
        total = np.zeros((3 * n, n))  # sum_{l' < l} F^l' G
        for m in range(1, num_samples * sample_steps + 1):
            previous = total.copy()
            total = total + power @ G
            power = F @ power
            if m % sample_steps == 0:
                state.append(power[n : 2 * n])
                held.append(total[n : 2 * n])
                response.append(previous[n : 2 * n])
        return cls(state=np.array(state), held=np.array(held), response=np.array(response))

    def prediction(self, *, e0, v_measured, v_prev):
        """The ``GovernorPrediction`` from the tick's tracking error e0 (``q_d - q``)."""
        X0 = np.concatenate([np.zeros_like(e0), v_measured, e0])
        return GovernorPrediction(free=self.state @ X0 + self.held @ v_prev,
                                  response=self.response)


def screened_prediction(model, *, plant, plant_context, q_desired, x_measured, v_prev, v_new,
                        cap):
    """The governed arm's ``GovernorPrediction`` for a command ``v_prev`` held from the tick
    and then changed toward ``v_new``, from the measured state ``[q, v]`` and the configuration
    ``q_desired`` the arm is fed; None when the state is not finite or ``governor_needed``
    (against ``cap``) says no prediction can reach the cap. By the kinematic arm's exact maps
    when the model has them, else the implicit PD step at the plant's M(q) (``plant_context``
    is scratch)."""
    x = np.asarray(x_measured)
    if not all_finite(x):
        return None
    n = len(q_desired)
    q_measured, v_measured = x[:n], x[n:]
    e0 = q_desired - q_measured
    if not governor_needed(e0=e0, v_measured=v_measured, v_new=v_new, cap=cap, model=model):
        return None
    if model.linear_arm is not None:
        return model.linear_arm.prediction(e0=e0, v_measured=v_measured, v_prev=v_prev)
    plant.SetPositions(plant_context, q_measured)
    Phi = tracking_transition(plant.CalcMassMatrix(plant_context), model)
    return governor_prediction(Phi=Phi, num_samples=model.num_samples, e0=e0,
                               v_measured=v_measured, v_prev=v_prev)


def governor_needed(*, e0, v_measured, v_new, cap, model):
    """False when no prediction can reach the cap: the command plus three times the tracking
    error (rate error and position error times kp/kd) stays within it. A cheap screen that
    spares the prediction at moderate speeds; ``tests/test_safety.py`` checks on random
    states that it never skips a step the governor would shorten."""
    error = np.abs(v_new - v_measured).max() + model.kp / model.kd * np.abs(e0).max()
    return bool((np.abs(v_new) + 3.0 * error > model.cap_fraction * cap).any())


def tracking_transition(M, model):
    """Transition ``Phi`` over ``model.sample_steps`` plant steps of the PD tracking error
    ``x = [q_d - q, v_d - v]`` with v_d held, at inertia M (the plant's implicit PD step:
    ``M (v+ - v) / h = kp (q_d+ - q+) + kd (v_d - v+)``, ``q+ = q + h v+``)."""
    n = len(M)
    h = model.plant_time_step_s
    eye = np.eye(n)
    S_inv = np.linalg.inv(M / h + (model.kd + model.kp * h) * eye)
    de_e = -S_inv * model.kp
    de_de = S_inv @ (M / h)
    step = np.block([[eye + h * de_e, h * de_de], [de_e, de_de]])
    return np.linalg.matrix_power(step, model.sample_steps)


def _rate_error_maps(Phi, num_samples):
    """``P_k``, the lower half (the rate error e') of ``Phi^k`` for k = 1..num_samples, shape
    (num_samples, n, 2n): through the eigendecomposition of Phi when it is well conditioned
    (one vectorized product instead of a loop of matrix products), else by iteration."""
    n = len(Phi) // 2
    lam, V = np.linalg.eig(Phi)
    if np.linalg.cond(V) < 1e8:
        powers = lam[None, :] ** np.arange(1, num_samples + 1)[:, None]
        return np.matmul(V[n:] * powers[:, None, :], np.linalg.inv(V)).real
    out = np.empty((num_samples, n, 2 * n))
    X = np.eye(2 * n)
    for k in range(num_samples):
        X = Phi @ X
        out[k] = X[n:]
    return out


@dc.dataclass(frozen=True, kw_only=True)
class GovernorPrediction:
    """The measured joint velocities predicted for a command ``v_prev + step`` held from now:
    ``free + response @ step`` at each sample (affine in the step)."""

    free: np.ndarray
    """(num_samples, n): the prediction for ``step = 0``."""
    response: np.ndarray
    """(num_samples, n, n): its change per unit of step."""

    def max_fraction(self, step, cap):
        """The largest beta in [0, 1] for which ``v_prev + beta step`` keeps the prediction
        within ``cap`` (per joint). A bound already broken at beta = 0 only forbids steps
        that make it worse."""
        c = self.free
        d = self.response @ step
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(d > 0, (cap - c) / d, np.inf)
            down = np.where(d < 0, (-cap - c) / d, np.inf)
        return _clip(min(1.0, up.min(), down.min()), 0.0, 1.0)


def governor_prediction(*, Phi, num_samples, e0, v_measured, v_prev):
    """The prediction of the measured velocity under a held command (see
    ``GovernorPrediction``).

    With the command held at ``v_new = v_prev + step`` the measured velocity is
    ``v_new - e'(t)``, where the error ``[e, e']`` starts at ``[e0, v_new - v_measured]`` and
    evolves by ``Phi`` per sample.
    """
    n = len(v_prev)
    P = _rate_error_maps(Phi, num_samples)
    x0 = np.concatenate([e0, v_prev - v_measured])
    free = v_prev[None, :] - P @ x0
    response = np.eye(n)[None] - P[:, :, n:]
    return GovernorPrediction(free=free, response=response)


def governor_fraction(*, Phi, num_samples, e0, v_measured, v_prev, step, cap):
    """The largest fraction ``beta`` in [0, 1] of the step ``v_prev -> v_prev + step`` for
    which the predicted measured joint velocities stay within ``cap`` (per joint)."""
    prediction = governor_prediction(
        Phi=Phi, num_samples=num_samples, e0=e0, v_measured=v_measured, v_prev=v_prev
    )
    return prediction.max_fraction(step, cap)


GOVERNOR_SCALES = (1.0, 0.9, 0.8, 0.6, 0.4, 0.2, 0.0)
"""The scalings of the new command the governor tries, in order, before shortening the step:
slowing along the method's direction keeps its path, where holding the previous command
(a shortened step) would continue the old direction (it cut the corner of obstacle_arc into
the wall)."""


def governed_step(prediction, v_target, bounded_step, cap):
    """``(step, beta, governed)``: the tracking governor's next command ``v_prev + beta step``
    toward ``v_target``, where ``bounded_step(v)`` gives the step from v_prev to v and its
    fraction within the acceleration bound. It is the first of ``GOVERNOR_SCALES`` times
    ``v_target`` whose bounded step keeps ``prediction`` (a ``GovernorPrediction`` from
    v_prev) within ``cap``; failing all, the unscaled step shortened until it does.
    ``governed`` tells whether the command differs from the ungoverned one."""
    step, beta = bounded_step(v_target)
    for gamma in GOVERNOR_SCALES:
        step_g, beta_g = bounded_step(gamma * v_target)
        if prediction.max_fraction(beta_g * step_g, cap) >= 1.0:
            return step_g, beta_g, gamma != 1.0
    return step, beta * prediction.max_fraction(beta * step, cap), True


CAP_TOLERANCE = 0.01
"""A joint speed counts as over its cap when above ``(1 + CAP_TOLERANCE)`` times it."""


def safety_summary(*, counts, v_measured, v_commanded, caps, plant_rate_hz):
    """The ``safety`` section of a trial's metrics: ticks per reason, NaN counts, and the
    measured (plant-rate samples ``v_measured``, (n, nq)) and commanded (control-rate
    ``v_commanded``) joint speeds against the per-joint ``caps``.

    ``counts`` is the commander's ticks per reason (None for a method without the commander).
    """
    caps = np.asarray(caps, dtype=float)
    v_measured = np.asarray(v_measured, dtype=float)
    v_commanded = np.asarray(v_commanded, dtype=float)

    def over(v):
        finite = np.where(np.isfinite(v), np.abs(v), 0.0)
        ratio = finite / caps[None, :]
        return ratio.max(initial=0.0), int(np.sum(np.any(ratio > 1 + CAP_TOLERANCE, axis=1)))

    measured_ratio, measured_violations = over(v_measured)
    commanded_ratio, commanded_violations = over(v_commanded)
    finite_measured = np.where(np.isfinite(v_measured), np.abs(v_measured), 0.0)
    return {
        "ticks": None if counts is None else dict(counts),
        "max_measured_joint_speed_rad_s": float(finite_measured.max(initial=0.0)),
        "max_measured_speed_over_cap": float(measured_ratio),
        "max_commanded_speed_over_cap": float(commanded_ratio),
        "measured_cap_violations": measured_violations,
        "commanded_cap_violations": commanded_violations,
        "nan_measured": int(np.sum(~np.all(np.isfinite(v_measured), axis=1))),
        "nan_commanded": int(np.sum(~np.all(np.isfinite(v_commanded), axis=1))),
        "measured_rate_hz": float(plant_rate_hz),
        "joint_speed_caps_rad_s": caps.tolist(),
    }
