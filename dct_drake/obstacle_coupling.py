"""The obstacle coupling term of the movement primitive, as numpy functions (no Diagram).

A DMP's transformation system ``m x'' = k (g - x) - c x' + f(s)`` takes obstacles into
account through an added acceleration, the *coupling term* ``C_t``:

- **steering angle** (Hoffmann, Pastor, Park & Schaal, "Biologically-inspired dynamical
  systems for movement generation: automatic real-time goal adaptation and obstacle
  avoidance", ICRA 2009): ``C = gamma R v phi exp(-beta phi)``, with ``v`` the velocity of the
  moving point relative to the obstacle, ``phi`` the angle between ``v`` and the direction from
  the point to the obstacle, and ``R`` the rotation by +90 deg about ``(o - x) x v``: the
  velocity is turned away from the obstacle, most for a point heading almost at it. The
  original term ignores the distance; here it is weighted by ``exp(-d / steering_length_m)``
  (``d`` the signed distance between the closest points), so that far obstacles do not steer,
  and ``v`` is the *relative* velocity, so that an obstacle moving into a still point steers it.
- **potential field** (Park, Hoffmann, Pastor & Schaal, "Movement reproduction and obstacle
  avoidance with dynamic movement primitives and potential fields", Humanoids 2008; the static
  potential is Khatib's FIRAS function): ``U = eta / 2 (1/d - 1/d0)^2`` for ``d < d0``, whose
  negative gradient ``eta (1/d - 1/d0) / d^2 n`` pushes along the unit normal ``n`` from the
  obstacle to the point.

Both use the closest points of geometry pairs, as SceneGraph's signed-distance queries give
them (``dct_drake.systems.obstacles``), one pair per (robot geometry, obstacle geometry).
Three changes of ours for *moving* boxes, each measured necessary on
``scenarios/obstacle_moving_*.yaml``:

- the field acts on the distance predicted ``lookahead_s`` ahead when the gap closes
  (``d + min(d', 0) lookahead_s``), so a box at 0.4 m/s is met 8 cm earlier;
- the push is turned from the normal toward the shortest way out of the box's swept path
  (``escape_direction``), by as much as the box moves at the point: along the normal a
  sweeping rod only chased the gripper ahead of it (obstacle_moving_swing, attempt 2: hit);
- the term fades to zero within ``goal_fade_m`` of the goal (``ObstacleCouplingSystem``):
  the field of a box resting beside the goal held the gripper 8 mm off it.

**Where it acts.** The DCT re-rolls its trajectory from the latched start every tick, so the
coupling cannot live inside the rollout (it depends on where the arm really is). It is
integrated as an offset ``delta`` of the control point through the primitive's own spring and
damper, ``m delta'' = C - k delta - c delta'`` (``CouplingOffset``): the transformation system
is linear in x, so the coupled system's response is the uncoupled trajectory plus this offset.
The commanded reference is the control point plus ``delta``, its velocity plus ``delta'``.

**The monotone rule.** The rule (``dct_drake.selector``) picks, on each new uncoupled
trajectory, the first point closer to the goal than the last one; the coupling is added after
the pick and never enters the rule's state. So the *nominal* control point still approaches the
goal monotonically, while the *commanded* point may move away from it when an obstacle pushes:
the coupling wins on the command (a collision costs more than a detour), the rule keeps the
progress. When the obstacle is gone the spring pulls ``delta`` back to zero and the command
rejoins the nominal point, which has kept advancing; the rule never stalls on a pushed point.
The time scaling, which slows down while the gripper lags its control point, is given the
measured pose minus ``delta`` (``X_WE_nominal``), so a deliberate detour is not read as lag
(read as lag, it crawled at the slowest eta behind a box that stopped in the way).

**A box come to rest in the way** is the potential field's local minimum: the point stops at
the equilibrium of the spring and the push, at the box's face. While such a box lies across
the straight way from the gripper to the coupled point, the commanded point is replaced by a
via point over the box (``resting_detour``: climb, then cross; ``ObstacleCouplingSystem``).
The rule's nominal point is not changed by it either; it keeps advancing (slowly: the time
scaling reads the detour as lag) and is commanded again once the way to it is clear.
Left out: the gripper's orientation (only its position is coupled), and static obstacles
(they are left to the demonstration's shape).
"""

import dataclasses as dc

import numpy as np


@dc.dataclass(frozen=True, kw_only=True)
class CouplingParams:
    """Gains of the coupling term (SI units)."""

    gamma: float = 300.0
    """Steering gain (1/s): Hoffmann et al. use 1000 on their (time-scaled) DMP; ours moves at
    up to 0.5 m/s, so 1000 saturated the term at a few cm."""
    beta: float = 20.0 / np.pi
    """Steering decay with the angle (1/rad), Hoffmann et al.'s value."""
    steering_length_m: float = 0.04
    """Distance scale of the steering weight exp(-d / steering_length_m) (m)."""
    eta: float = 2e-3
    """Potential-field gain (m^3/s^2): 1 cm inside a 10 cm influence it pushes 18 m/s^2."""
    influence_m: float = 0.10
    """d0: the potential field's influence distance (m); pairs farther are ignored."""
    lookahead_s: float = 0.2
    """The field acts on the distance predicted this far ahead (s) when the gap closes."""
    escape_margin_m: float = 0.05
    """How far beyond a moving box's face the escape direction aims (m): about the
    gripper's half width."""
    min_distance_m: float = 0.005
    """Distances are floored at this (m): the field stays finite in contact."""
    max_acceleration: float = 40.0
    """Cap on the norm of the summed coupling acceleration (m/s^2)."""
    max_offset_m: float = 0.15
    """Cap on the norm of the offset delta (m)."""
    detour: bool = True
    """Go over a box resting across the way to the commanded point (``resting_detour``)."""
    detour_margin_m: float = 0.04
    """Clearance (m) of the grasp frame the detour keeps from a resting box's faces (the via
    point aims 20 % beyond it). 6 cm held the arm near a singularity over the box
    (obstacle_moving_stop, attempt 2, one run); 4 cm passed 19 mm clear of it (the test
    ``test_dct_goes_over_a_box_come_to_rest_in_its_way``)."""
    rest_speed_m_s: float = 0.01
    """A box whose witness point moves slower than this (m/s) is at rest."""


def steering_acceleration(v_rel, to_obstacle, distance, params):
    """Hoffmann et al.'s steering term (m/s^2, (3,)) for a point moving at ``v_rel`` (m/s,
    relative to the obstacle) with the obstacle in direction ``to_obstacle`` (any length),
    weighted by ``exp(-distance / steering_length_m)``; zero without a defined angle."""
    v = np.asarray(v_rel, dtype=float)
    o = np.asarray(to_obstacle, dtype=float)
    speed, length = np.linalg.norm(v), np.linalg.norm(o)
    if speed < 1e-9 or length < 1e-12:
        return np.zeros(3)
    cos_phi = float(np.clip(o @ v / (length * speed), -1.0, 1.0))
    phi = np.arccos(cos_phi)
    axis = np.cross(o, v)
    axis_norm = np.linalg.norm(axis)
    if axis_norm < 1e-12:
        if cos_phi < 0:
            return np.zeros(3)  # heading straight away from the obstacle
        # Heading straight at it: the angle is 0 and every side is as good; pick one
        # perpendicular to v (a fixed choice, so the term stays deterministic).
        helper = np.array([0.0, 0.0, 1.0]) if abs(v[2]) < 0.9 * speed else np.array([1.0, 0, 0])
        axis = np.cross(helper, v)
        axis_norm = np.linalg.norm(axis)
    r = axis / axis_norm
    # R v: v rotated by +90 deg about r (r is perpendicular to v).
    Rv = np.cross(r, v)
    weight = np.exp(-max(float(distance), 0.0) / params.steering_length_m)
    return params.gamma * weight * phi * np.exp(-params.beta * phi) * Rv


def potential_acceleration(distance, n_W, params):
    """The potential field's push (m/s^2, (3,)) along ``n_W`` (unit, obstacle -> point) at
    signed distance ``distance`` (m); zero beyond the influence distance."""
    d0 = params.influence_m
    if distance >= d0:
        return np.zeros(3)
    d = max(float(distance), params.min_distance_m)
    magnitude = params.eta * (1.0 / d - 1.0 / d0) / d**2
    return magnitude * np.asarray(n_W, dtype=float)


@dc.dataclass(frozen=True)
class ObstaclePair:
    """The closest points of one robot geometry and one obstacle geometry (world, SI)."""

    distance: float
    """Signed distance (m), negative in penetration."""
    p_WR: np.ndarray
    """The robot's witness point."""
    n_W: np.ndarray
    """Unit normal from the obstacle to the robot."""
    v_WO: np.ndarray
    """Velocity of the obstacle's material point at its witness point (m/s)."""
    X_WO: np.ndarray | None = None
    """The obstacle box's pose as a 3x4 matrix ``[R | p]`` (its centre), or None."""
    half_size: np.ndarray | None = None
    """The box's half edge lengths (m), or None."""


def escape_direction(p_WR, X_WO, half_size, u_W, margin):
    """The unit direction (world) by which the point ``p_WR`` leaves the path swept by a box
    (pose ``X_WO`` as 3x4, ``half_size``) moving along the unit ``u_W`` soonest: among the box
    axes across the motion (``|a . u| < 0.7``), the side that needs the shortest move to put
    the point ``margin`` (m) beyond that face. None when no axis lies across the motion."""
    R, p = X_WO[:, :3], X_WO[:, 3]
    r = R.T @ (np.asarray(p_WR, dtype=float) - p)
    u = R.T @ np.asarray(u_W, dtype=float)
    best, direction = np.inf, None
    for i in range(3):
        if abs(u[i]) >= 0.7:
            continue
        for sign in (1.0, -1.0):
            need = half_size[i] + margin - sign * r[i]
            if need < best:
                best, direction = need, sign * R[:, i]
    return direction


def push_direction(pair, params):
    """The potential field's direction: the normal, turned toward ``escape_direction`` as
    far as the box moves at the point (weight ``clip(n . u, 0, 1)``), so that the point
    leaves the box's path instead of being chased along it."""
    n = np.asarray(pair.n_W, dtype=float)
    speed = float(np.linalg.norm(pair.v_WO))
    if pair.X_WO is None or pair.half_size is None or speed < 1e-3:
        return n
    u = np.asarray(pair.v_WO, dtype=float) / speed
    w = float(np.clip(n @ u, 0.0, 1.0))
    if w == 0.0:
        return n
    e = escape_direction(pair.p_WR, np.asarray(pair.X_WO), np.asarray(pair.half_size), u,
                         params.escape_margin_m)
    if e is None:
        return n
    blended = (1.0 - w) * n + w * e
    norm = np.linalg.norm(blended)
    return n if norm < 1e-9 else blended / norm


def _segment_hits_box(a, b, h):
    """Whether the segment a-b (box frame) meets the axis-aligned box |x_i| <= h_i (slabs)."""
    t0, t1 = 0.0, 1.0
    d = b - a
    for i in range(3):
        if abs(d[i]) < 1e-12:
            if abs(a[i]) > h[i]:
                return False
            continue
        lo, hi = sorted(((-h[i] - a[i]) / d[i], (h[i] - a[i]) / d[i]))
        t0, t1 = max(t0, lo), min(t1, hi)
        if t0 > t1:
            return False
    return True


def resting_detour(p_WG, p_WCommand, X_WO, half_size, margin, up_W=(0.0, 0.0, 1.0)):
    """A via point (world, (3,)) over a resting box (pose ``X_WO`` as 3x4, ``half_size``)
    that lies across the straight way from the gripper ``p_WG`` to the commanded point
    ``p_WCommand``, or None when the way is clear (by ``margin``, m) or the box is not below
    the gripper's way over it.

    The potential field holds a point against a box resting in its way (the equilibrium of
    its push and the spring: a local minimum). The detour climbs and then crosses: while
    the gripper is below the box's upper face plus ``margin`` the via point is straight above
    it at that height; once there, it is the point at that height over the box nearest the
    commanded point. Over, not under or beside: the arm hangs above the gripper, so a way
    under the box drags the wrist through it, and the wrist camera looks down at a target
    beyond the box (beside it, the target left the view in the earlier measurements)."""
    R, c = X_WO[:, :3], X_WO[:, 3]
    g = R.T @ (np.asarray(p_WG, dtype=float) - c)
    e = R.T @ (np.asarray(p_WCommand, dtype=float) - c)
    h = np.asarray(half_size, dtype=float) + margin
    if not _segment_hits_box(g, e, h):
        return None
    up = R.T @ np.asarray(up_W, dtype=float)
    i = int(np.argmax(np.abs(up)))
    s = 1.0 if up[i] > 0 else -1.0
    across = [j for j in range(3) if j != i]
    if s * g[i] < -h[i] + margin:
        return None  # the gripper is under the box: climbing would cross it
    # The via point aims a little beyond the tested margin, so that reaching it clears the
    # test (hysteresis).
    h_via = h + 0.2 * margin
    if s * g[i] < h[i]:
        if all(abs(g[j]) <= half_size[j] for j in across):
            return None  # over the box's footprint and below its top: inside it
        via = g.copy()
    else:
        via = np.clip(e, -h_via, h_via)
    via[i] = s * h_via[i]
    return c + R @ via


def coupling_acceleration(pairs, v_point, params):
    """The summed coupling term (m/s^2, (3,)) on a point moving at ``v_point`` (m/s) from the
    ``pairs`` (``ObstaclePair``) within the influence distance, its norm capped at
    ``max_acceleration``."""
    total = np.zeros(3)
    for pair in pairs:
        if not np.isfinite(pair.distance):
            continue
        v_rel = np.asarray(v_point, dtype=float) - pair.v_WO
        n = np.asarray(pair.n_W, dtype=float)
        # The gap's rate; a closing gap is met at the distance it will have shortly.
        rate = float(n @ v_rel)
        distance = pair.distance + min(rate, 0.0) * params.lookahead_s
        if distance >= params.influence_m:
            continue
        # The obstacle lies against the normal; the direction is what the angle needs.
        total += steering_acceleration(v_rel, -n, pair.distance, params)
        total += potential_acceleration(distance, push_direction(pair, params), params)
    norm = np.linalg.norm(total)
    if not np.isfinite(norm):
        return np.zeros(3)
    if norm > params.max_acceleration:
        total *= params.max_acceleration / norm
    return total


@dc.dataclass(kw_only=True)
class CouplingOffset:
    """The offset ``delta`` of the control point driven by the coupling term through the
    primitive's spring and damper: ``m delta'' = C - k delta - c delta'`` (k, c, m of the
    scenario's ``dct:``), integrated one control period at a time (semi-implicit Euler, in
    substeps short enough for the primitive's stiffness and damping)."""

    k: float
    c: float
    m: float
    params: CouplingParams = dc.field(default_factory=CouplingParams)
    delta: np.ndarray = dc.field(default_factory=lambda: np.zeros(3))
    delta_dot: np.ndarray = dc.field(default_factory=lambda: np.zeros(3))

    def step(self, C, dt):
        """Advances by ``dt`` (s) under the coupling acceleration ``C`` (m/s^2); returns
        ``(delta, delta_dot)`` after the step. ``delta`` is kept within ``max_offset_m``."""
        C = np.asarray(C, dtype=float)
        if not np.all(np.isfinite(C)):
            C = np.zeros(3)
        # Substeps keep the explicit part stable for stiff or light primitives.
        rate = max(np.sqrt(self.k / self.m), self.c / self.m)
        n = max(1, int(np.ceil(dt * rate / 0.5)))
        h = dt / n
        for _ in range(n):
            a = (C - self.k * self.delta - self.c * self.delta_dot) / self.m
            self.delta_dot = self.delta_dot + h * a
            self.delta = self.delta + h * self.delta_dot
        norm = np.linalg.norm(self.delta)
        if norm > self.params.max_offset_m:
            self.delta = self.delta * (self.params.max_offset_m / norm)
            # No further speed outward at the cap.
            u = self.delta / np.linalg.norm(self.delta)
            self.delta_dot = self.delta_dot - max(float(self.delta_dot @ u), 0.0) * u
        return self.delta.copy(), self.delta_dot.copy()
