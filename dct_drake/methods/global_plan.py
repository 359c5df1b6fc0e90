"""Global-planning baseline (``global-plan``), the OMPL-CHOMP / STOMP category.

Plan a whole collision-free joint trajectory to the target's predicted grasp pose, execute it,
and replan when the target has moved away from what the plan expected. The planner runs on a
separate planning model (the work cell and the scenario's obstacles in a Drake
``RobotDiagram``):

1. goal configuration: Drake ``InverseKinematics`` with the grasp frame's position (within
   ``IK_POSITION_TOLERANCE_M``) and orientation (``IK_ANGLE_TOLERANCE_RAD``), a
   ``MinimumDistanceLowerBoundConstraint`` of ``CLEARANCE_M`` against every unfiltered
   geometry pair, and a cost that keeps the solution near the start configuration, every
   joint within ``IK_JOINT_WINDOW_RAD`` (pi) of it (the continuous joints could otherwise
   come back wrapped by whole turns);
2. path: the straight joint-space line if ``SceneGraphCollisionChecker`` finds it free
   (robot-environment padding ``CLEARANCE_M``, 0.02 rad edge steps), else through one via
   configuration: of the candidates whose two edges are free, the one with the shortest
   execution time. Candidates: IK solutions (as in 1., seeded part way along the joint-space
   line) for poses part way (0.5, 0.3, 0.7) from the start to the goal position, raised to
   the higher of the two plus 0, 0.07 or 0.15 m, with the orientation slerped as far; the
   goal pose raised by 0.10 or 0.20 m. If none is free, the first of ``RANDOM_VIAS`` random
   configurations about the joint-space midpoint (fixed seed) with free edges;
3. timing: each segment is a minimum-jerk blend (at rest at its ends, so the arm stops at a
   via point), its duration chosen so that the fastest joint peaks at the joint speed cap,
   or at the commander's acceleration bound (8 rad/s^2, the twist methods' bound) for a
   short step. Joint-space lines between configurations within the position limits stay
   within them (and are clipped again as a hard promise). With ``robot.commander: drake``
   the timed path is then slowed as a whole, if need be, until the grasp frame's twist at
   every control tick is within the saturation rule's Cartesian limits (0.5 m/s, 1.74 rad/s;
   ``twist_limit_factor``): the limits the twist methods get from that commander.

The trajectory is sent as ``desired_state`` directly (no differential IK: that would not
follow the planned, collision-checked joint path), with ``commanded_velocity`` its
derivative, on a path clock that the shared tracking governor (``dct_drake.safety``) slows
when it predicts the PD-tracked arm would overshoot the cap (a replan starts from rest while
the arm still moves). The goal is predicted at constant velocity (the shared estimate's twist,
as pbvs-ff) over the previous plan's planning-plus-execution time, at most ``MAX_PREDICTION_S``.

Planning time is charged in simulated time, as the real robot waits for its planner: the arm
holds still (zero velocity, at its commanded position) for ``PlanningWork.charged_s``, a fixed
time per IK solve and collision check (``CHARGE_PER_IK_S``, ...), so runs are reproducible
and independent of the machine's load (the wall-clock times are kept as diagnostics).

Replanning, with hysteresis: while a plan executes, when the goal deviates from the plan's
constant-velocity expectation by more than ``REPLAN_DISTANCE_M`` (2 cm) or
``REPLAN_ANGLE_RAD`` (10 deg) for ``replan_hold_s`` (0.1 s, 3 camera frames) without a
break, so one bad frame does not restart the arm. A replan stops the arm where it is
commanded to be. Once a plan has finished, a servo phase holds the goal, as a planner's
pipeline hands over to a servo for the last centimetres: the pose law of pbvs
(``servo_gain`` 8 1/s, plus the goal's estimated twist) on the measured grasp pose, turned into
joint velocities by Drake's ``DoDifferentialInverseKinematics`` within the joint-speed box
(ramped near the position limits), each step bounded by the commander's acceleration bound
and scaled by ``velocity_scale``. It replans when the goal has been farther than the
replanning thresholds from the measured grasp pose for ``replan_hold_s``. Both are in the
scenario's ``baselines:`` section (``scenario.BaselineGains``). (Before the servo
phase, a finished plan replanned whenever the raw goal was 5 mm / 1 deg off the gripper:
7.75 controller-caused band exits per trial and 1 success in 200 with the learned-keypoint
detector.)

Moving obstacles: the controller is told the boxes' poses every tick (as ``dct`` and
``predictive-obstacle`` are); each plan is made against a snapshot, the boxes welded where
they are (the planning model is rebuilt when they moved), and a box that moved more than
``REPLAN_DISTANCE_M`` / ``REPLAN_ANGLE_RAD`` since the plan forces a replan. The planner does
not predict their motion.

The parameters above are fixed for every trial. The target box itself is not an obstacle of
the planning model (the grasp pose is 10 cm above its centre).
"""

from dataclasses import dataclass, field, replace
import time

import numpy as np

from pydrake.common.schema import Transform
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
    InverseKinematics,
)
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from dct_drake import models, safety
from dct_drake.methods.common import MAX_JOINT_ACCELERATION
from dct_drake.obstacles import is_moving
from dct_drake.saturation import saturate_twist, twist_scale
from dct_drake.systems.sensing import vector_to_pose
from dct_drake.poses import rotation_matrix_from_vector
from dct_drake.systems.baselines import pose_error_twist
from dct_drake.systems.shared_state import Shared, declare_scratch_plant_context
from dct_drake.time_scaling import grasp_jacobian

CLEARANCE_M = 0.01
IK_POSITION_TOLERANCE_M = 0.0005
IK_ANGLE_TOLERANCE_RAD = 0.005
IK_JOINT_WINDOW_RAD = np.pi
VIA_MIDWAY_LIFTS_M = (0.0, 0.07, 0.15)
VIA_FRACTIONS = (0.5, 0.3, 0.7)
VIA_GOAL_LIFTS_M = (0.10, 0.20)
RANDOM_VIAS = 100
RANDOM_VIA_SCALE_RAD = 0.5
EDGE_STEP_RAD = 0.02
REPLAN_DISTANCE_M = 0.02
REPLAN_ANGLE_RAD = np.deg2rad(10.0)
MAX_PREDICTION_S = 1.0
MIN_SEGMENT_S = 0.05
# Peaks of the minimum-jerk blend's first and second derivatives: max d/dtau and
# max d^2/dtau^2 of 10 tau^3 - 15 tau^4 + 6 tau^5 (at tau = 1/2 and 1/2 -+ sqrt(3)/6).
_MIN_JERK_PEAK = 1.875
_MIN_JERK_ACCELERATION_PEAK = 10.0 / np.sqrt(3.0)
def _build_planning_model(scenario, *, moving_as_bodies=False):
    """A controller's own model of the work cell and the scenario's obstacles; the moving
    ones welded at their pose as written, or on free bodies (``add_obstacles``)."""
    # Imported here: dct_drake.diagram imports the method registry, which imports this module.
    from dct_drake.work_cell import add_obstacles

    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    models.load_workcell(plant, parser=builder.parser())
    add_obstacles(plant, scenario.obstacles, moving_as_bodies=moving_as_bodies)
    plant.Finalize()
    return builder.Build()


CHARGE_PER_IK_S = 0.02
CHARGE_PER_EDGE_S = 0.01
CHARGE_PER_CONFIG_S = 0.001
"""The planning time charged per IK solve, edge check and configuration check (s): round
values of a least-squares fit to 24 plans on the development machine (10.7 ms per IK solve,
12.2 ms per edge check, 9 ms fixed; a one-edge plan took 14-59 ms, a 12-IK, 23-edge plan
419 ms, with the machine's 2 cores shared)."""


@dataclass
class PlanningWork:
    """What one plan took: IK solves, collision-checked edges and configurations."""

    ik_solves: int = 0
    edge_checks: int = 0
    config_checks: int = 0

    def charged_s(self):
        """The planning time charged for it (s): deterministic, independent of the load."""
        return (CHARGE_PER_IK_S * self.ik_solves + CHARGE_PER_EDGE_S * self.edge_checks
                + CHARGE_PER_CONFIG_S * self.config_checks)


class GlobalPlanner:
    """Collision-free joint paths to a grasp pose, on its own model of the work cell.

    ``plan(q_start, X_WGoal)`` returns the waypoints (m, 7) from ``q_start`` to a goal
    configuration, or None. See the module docstring for the steps.
    """

    def __init__(self, scenario):
        self._scenario = scenario
        self._moving = [i for i, o in enumerate(scenario.obstacles) if is_moving(o)]
        # The moving boxes' poses the model was built with (None: as written), and the
        # newest ones told (``set_moving_poses``); the model is rebuilt for a plan when the
        # boxes have moved.
        self._built_poses = None
        self._told_poses = None
        self.rebuilds = 0
        self._build(scenario)
        self.work = PlanningWork()

    def _build(self, scenario):
        """(Re)builds the planning model and the collision checker of ``scenario``."""
        self._model = _build_planning_model(scenario)
        self._plant = self._model.plant()
        self._context = self._model.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._context)
        gen3 = self._plant.GetModelInstanceByName(models.GEN3_MODEL_NAME)
        self._frame_E = self._plant.GetFrameByName(models.GRASP_FRAME, gen3)
        self._lower = self._plant.GetPositionLowerLimits()
        self._upper = self._plant.GetPositionUpperLimits()
        self._checker = SceneGraphCollisionChecker(
            model=_build_planning_model(scenario),
            robot_model_instances=[gen3],
            edge_step_size=EDGE_STEP_RAD,
            env_collision_padding=CLEARANCE_M,
        )

    @property
    def num_moving(self):
        """How many of the scenario's obstacles move."""
        return len(self._moving)

    def set_moving_poses(self, X_WO):
        """The moving boxes' current poses (12 numbers each, p then R row-major, in the
        scenario's order: ``MovingObstacleSource``'s ``X_WO``); the next plan is made against
        them (each box welded where it is: a snapshot, not a prediction). Non-finite rows are
        ignored."""
        rows = np.asarray(X_WO, dtype=float).reshape(self.num_moving, 12)
        if np.all(np.isfinite(rows)):
            self._told_poses = rows.copy()

    def _update_world(self):
        told = self._told_poses
        if told is None or (self._built_poses is not None
                            and np.array_equal(told, self._built_poses)):
            return
        obstacles = list(self._scenario.obstacles)
        for i, row in zip(self._moving, told):
            obstacles[i] = replace(obstacles[i], pose=Transform(vector_to_pose(row)))
        self._build(replace(self._scenario, obstacles=obstacles))
        self._built_poses = told
        self.rebuilds += 1

    def config_free(self, q):
        """True when ``q`` is collision-free with the environment padding."""
        self.work.config_checks += 1
        return bool(self._checker.CheckConfigCollisionFree(np.asarray(q, dtype=float)))

    def edge_free(self, q_a, q_b):
        """True when the joint-space line from q_a to q_b is collision-free."""
        self.work.edge_checks += 1
        return bool(self._checker.CheckEdgeCollisionFree(
            np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)))

    def solve_ik(self, X_WGoal, q_seed):
        """A configuration near ``q_seed`` with the grasp frame at X_WGoal, clear of obstacles."""
        self.work.ik_solves += 1
        ik = InverseKinematics(self._plant, self._plant_context)
        p = X_WGoal.translation()
        tolerance = np.full(3, IK_POSITION_TOLERANCE_M)
        world = self._plant.world_frame()
        ik.AddPositionConstraint(self._frame_E, np.zeros(3), world, p - tolerance, p + tolerance)
        ik.AddOrientationConstraint(
            self._frame_E, RotationMatrix(), world, X_WGoal.rotation(), IK_ANGLE_TOLERANCE_RAD
        )
        ik.AddMinimumDistanceLowerBoundConstraint(CLEARANCE_M, CLEARANCE_M)
        q = ik.q()
        prog = ik.get_mutable_prog()
        q_seed = np.asarray(q_seed, dtype=float)
        prog.AddQuadraticErrorCost(np.eye(len(q_seed)), q_seed, q)
        # Joints 1, 3, 5, 7 are continuous: without a window SNOPT may wrap them by turns.
        prog.AddBoundingBoxConstraint(
            np.maximum(self._lower, q_seed - IK_JOINT_WINDOW_RAD),
            np.minimum(self._upper, q_seed + IK_JOINT_WINDOW_RAD),
            q,
        )
        prog.SetInitialGuess(q, q_seed)
        result = Solve(prog)
        if not result.is_success():
            return None
        q_goal = result.GetSolution(q)
        return q_goal if self.config_free(q_goal) else None

    def grasp_pose(self, q):
        """X_WE of the grasp frame at configuration q."""
        self._plant.SetPositions(self._plant_context, q)
        return self._frame_E.CalcPoseInWorld(self._plant_context)

    def grasp_twist(self, q, v):
        """V_WE = [w; v] (rad/s, m/s, world) of the grasp frame at configuration q moving at
        joint velocities v."""
        self._plant.SetPositions(self._plant_context, q)
        return grasp_jacobian(self._plant, self._plant_context, self._frame_E) @ v

    @staticmethod
    def via_poses(X_WStart, X_WGoal):
        """Candidate via poses with their fraction of the way from start to goal.

        Part way between start and goal above both, then above the goal.
        """
        Q_start, Q_goal = X_WStart.rotation().ToQuaternion(), X_WGoal.rotation().ToQuaternion()
        p_start, p_goal = X_WStart.translation(), X_WGoal.translation()
        z_top = max(p_start[2], p_goal[2])
        for lift in VIA_MIDWAY_LIFTS_M:
            for f in VIA_FRACTIONS:
                p = (1 - f) * p_start + f * p_goal
                p[2] = z_top + lift
                yield RigidTransform(RotationMatrix(Q_start.slerp(f, Q_goal)), p), f
        for lift in VIA_GOAL_LIFTS_M:
            yield RigidTransform(X_WGoal.rotation(), p_goal + [0.0, 0.0, lift]), 1.0

    @staticmethod
    def path_cost(waypoints):
        """Sum over the segments of the largest joint displacement (rad): at a fixed joint
        speed cap, proportional to the execution time."""
        return float(np.abs(np.diff(waypoints, axis=0)).max(axis=1).sum())

    def plan(self, q_start, X_WGoal):
        """Waypoints (m, 7) from q_start to a configuration at X_WGoal, or None. ``work``
        counts what it took."""
        self.work = PlanningWork()
        self._update_world()
        q_start = np.asarray(q_start, dtype=float)
        q_goal = self.solve_ik(X_WGoal, q_start)
        if q_goal is None:
            return None
        if self.edge_free(q_start, q_goal):
            return np.array([q_start, q_goal])
        # Every candidate is tried and the fastest free path kept: IK may put a via far away
        # in joint space.
        best = None
        for X_via, f in self.via_poses(self.grasp_pose(q_start), X_WGoal):
            q_via = self.solve_ik(X_via, (1 - f) * q_start + f * q_goal)
            if (q_via is None or not self.edge_free(q_start, q_via)
                    or not self.edge_free(q_via, q_goal)):
                continue
            path = np.array([q_start, q_via, q_goal])
            if best is None or self.path_cost(path) < self.path_cost(best):
                best = path
        if best is not None:
            return best
        # Last resort: random via configurations around the joint-space midpoint, seeded so
        # that a plan is reproducible.
        rng = np.random.default_rng(0)
        q_mid = 0.5 * (q_start + q_goal)
        for _ in range(RANDOM_VIAS):
            q_via = np.clip(q_mid + rng.normal(scale=RANDOM_VIA_SCALE_RAD, size=len(q_mid)),
                            self._lower, self._upper)
            if (self.config_free(q_via) and self.edge_free(q_start, q_via)
                    and self.edge_free(q_via, q_goal)):
                return np.array([q_start, q_via, q_goal])
        return None


def min_jerk_durations(waypoints, max_joint_speed, max_joint_acceleration=None):
    """Segment durations (s) at which the fastest joint of each blend peaks at the speed cap,
    or at ``max_joint_acceleration`` (rad/s^2) when a short step would otherwise be faster."""
    steps = np.abs(np.diff(np.asarray(waypoints, dtype=float), axis=0)).max(axis=1)
    durations = np.maximum(_MIN_JERK_PEAK * steps / max_joint_speed, MIN_SEGMENT_S)
    if max_joint_acceleration is not None:
        durations = np.maximum(
            durations, np.sqrt(_MIN_JERK_ACCELERATION_PEAK * steps / max_joint_acceleration))
    return durations


def min_jerk_state(waypoints, durations, t):
    """``(q, v)`` at time t (s) from the start of the waypoints' minimum-jerk blends."""
    waypoints = np.asarray(waypoints, dtype=float)
    for i, T in enumerate(durations):
        if t < T:
            tau = max(t, 0.0) / T
            s = tau**3 * (10 - 15 * tau + 6 * tau**2)
            ds = 30 * tau**2 * (1 - tau) ** 2 / T
            delta = waypoints[i + 1] - waypoints[i]
            return waypoints[i] + s * delta, ds * delta
        t -= T
    return waypoints[-1].copy(), np.zeros(waypoints.shape[1])


def _extrapolate(X, V, dt):
    """X moved for dt (s) at the constant twist V = [w; v] (world, about X's origin)."""
    return RigidTransform(rotation_matrix_from_vector(V[:3] * dt).multiply(X.rotation()),
                          X.translation() + V[3:] * dt)


def _boxes_moved(planned, now):
    """Whether a moving box is more than ``REPLAN_DISTANCE_M`` / ``REPLAN_ANGLE_RAD`` away
    from where the plan assumed it (rows of 12: p, then R row-major)."""
    if planned is None or now is None or not np.all(np.isfinite(now)):
        return False
    for a, b in zip(planned, now):
        distance, angle = _deviation(vector_to_pose(a), vector_to_pose(b))
        if distance > REPLAN_DISTANCE_M or angle > REPLAN_ANGLE_RAD:
            return True
    return False


def _deviation(X_a, X_b):
    e = pose_error_twist(X_a, X_b)
    return float(np.linalg.norm(e[3:])), float(np.linalg.norm(e[:3]))


class MinJerkPath:
    """A polyline of joint waypoints timed as minimum-jerk blends for ``max_joint_speed`` and
    the commander's joint acceleration bound (the twist methods' bound, 8 rad/s^2)."""

    def __init__(self, waypoints, max_joint_speed):
        self._waypoints = np.asarray(waypoints, dtype=float)
        self._durations = min_jerk_durations(self._waypoints, max_joint_speed,
                                             MAX_JOINT_ACCELERATION)

    def end_time(self):
        return float(np.sum(self._durations))

    def state(self, t):
        return min_jerk_state(self._waypoints, self._durations, t)


class StretchedPath:
    """``path`` (``state(t)``, ``end_time()``) run ``factor`` (>= 1) times slower: the same
    joint path, every joint velocity divided by ``factor``."""

    def __init__(self, path, factor):
        self._path = path
        self._factor = float(factor)

    def end_time(self):
        return self._factor * self._path.end_time()

    def state(self, t):
        q, v = self._path.state(t / self._factor)
        return q, v / self._factor


def twist_limit_factor(path, grasp_twist, *, period_s):
    """How many times slower (>= 1) ``path`` must run for the grasp frame's twist
    (``grasp_twist(q, v)``), sampled every ``period_s`` along it, to keep within the
    saturation rule's Cartesian limits (``saturation.twist_scale``: 0.5 m/s, 1.74 rad/s). The
    twist is linear in the joint velocities, so slowing by the factor brings the fastest
    sample to its limit."""
    times = np.linspace(0.0, path.end_time(), int(np.ceil(path.end_time() / period_s)) + 1)
    scale = min(twist_scale(grasp_twist(*path.state(t))) for t in times)
    return 1.0 / scale


@dataclass(frozen=True)
class _PlanState:
    """What the controller is doing: holding at ``q_hold`` until ``t_exec``, then running
    ``path`` (``state(s)``, ``end_time()``; None: hold) on its own clock.

    The path clock reads ``clock_s`` at ``t_clock`` and advances at ``rate`` (path seconds per
    second; the tracking governor sets it each tick), so the command at time t is the path's
    state at ``clock_s + rate (t - t_clock)`` with its velocity times ``rate``.
    """

    q_hold: np.ndarray
    t_exec: float = 0.0
    path: object = None
    t_plan: float = 0.0
    X_WGoal_planned: RigidTransform = None
    V_WGoal_planned: np.ndarray = field(default_factory=lambda: np.zeros(6))
    horizon_s: float = 0.0
    last_total_s: float = 0.0
    clock_s: float = 0.0
    t_clock: float = 0.0
    rate: float = 1.0
    governed_ticks: int = 0
    obstacle_poses: np.ndarray = None
    """The moving boxes' poses the path was planned against (None: no moving boxes)."""
    off_since: float = None
    """Since when (s) the replanning test has held, without a break (None: it does not)."""
    servo: tuple = None
    """The servo phase's ``(t_k, q_k, v_k)``: commanded q_k at t_k, moving at v_k (None:
    not servoing)."""
    servo_ticks: int = 0

    def path_time(self, t):
        return self.clock_s + self.rate * max(t - max(self.t_clock, self.t_exec), 0.0)

    def state_at(self, t):
        if self.servo is not None:
            t_k, q_k, v_k = self.servo
            return q_k + v_k * max(t - t_k, 0.0), v_k.copy()
        if self.path is None or t < self.t_exec:
            return self.q_hold.copy(), np.zeros_like(self.q_hold)
        q, v = self.path.state(self.path_time(t))
        return q, self.rate * v

    def finished(self, t):
        return self.servo is None and self.path is not None and t >= self.t_exec and (
            self.path_time(t) >= self.path.end_time())


PLAN_RATES = (1.0, 0.9, 0.8, 0.6, 0.4, 0.2, 0.0)
"""The path-clock rates the tracking governor tries, fastest first (as the commander's
``safety.GOVERNOR_SCALES``): slowing the clock keeps the planned, collision-checked path."""


class GlobalPlanController(LeafSystem):
    """Plans, waits out the planning time, executes, and replans when the target moves.

    .. pydrake_system::

        name: GlobalPlanController
        input_ports:
        - X_WGoal
        - V_WGoal
        - X_WE
        - robot_state
        - velocity_scale (optional)
        - moving_obstacle_poses (when the scenario has moving obstacles)
        output_ports:
        - desired_state
        - commanded_velocity
        - safety_counts

    ``moving_obstacle_poses`` (12 numbers per moving box, ``MovingObstacleSource``'s
    ``X_WO``; the information ``dct`` and ``predictive-obstacle`` get) places the boxes in
    the planner's model before each plan, and a box that moved more than
    ``REPLAN_DISTANCE_M`` or ``REPLAN_ANGLE_RAD`` since the path was planned forces a replan
    (the plan assumed it where it was). ``X_WE`` (measured grasp pose) is used only once a
    plan has finished, for the arrival check; between replans the plan runs open loop.
    ``robot_state`` seeds the hold position at initialization and feeds the tracking
    governor; otherwise the controller plans from its own commanded configuration.
    When connected, ``velocity_scale`` < 1 (the perception side has lost the target) suspends
    replanning: the goal is then a held, stale estimate; the current plan runs to its end.

    These planners command a joint path, not a twist, so they bypass the differential-IK
    commander; with a ``tracking_model`` (the PD-tracked arm of ``dct_drake.safety``) they get
    its tracking governor on the path clock instead: each tick the fastest of ``PLAN_RATES``
    whose command the governor predicts keeps the measured arm within the cap (the path is
    only slowed, never left). The servo phase's commands get the commander's form of it
    (``safety.governed_step``): without it the arm, lagging its command, overshot the cap by
    1.2 % in the fault matrix. ``safety_counts`` reports the ticks it slowed.

    ``limit_twist``: each path slowed for the Cartesian limits (``twist_limit_factor``).
    ``charged_planning_time_s`` replaces the planner's charge (``PlanningWork.charged_s``) by
    a fixed time per plan. ``planning_times_s`` (the measured wall-clock times) and
    ``failed_plans`` collect the measured time of every plan and the failures (diagnostics
    only, outside the Context: they accumulate over simulations).
    """

    def __init__(self, *, planner, period_s, max_joint_speed, position_limits,
                 charged_planning_time_s=None, plant=None, tracking_model=None,
                 servo_gain=8.0, replan_hold_s=0.1, limit_twist=False):
        super().__init__()
        self._limit_twist = bool(limit_twist)
        self._servo_gain = float(servo_gain)
        self._replan_hold_s = float(replan_hold_s)
        self._planner = planner
        self._cap = float(max_joint_speed)
        self._lower, self._upper = (np.asarray(x, dtype=float) for x in position_limits)
        self._nq = len(self._lower)
        self._charged = charged_planning_time_s
        self._period = float(period_s)
        self._tracking = tracking_model
        self._plant = plant
        if plant is not None:
            self._plant_scratch = declare_scratch_plant_context(self, plant)
            self._frame_E = plant.GetFrameByName(models.GRASP_FRAME)
            self._servo_limits = safety.SafetyParams(
                max_joint_speed=safety.joint_speed_caps(self._cap,
                                                        plant.GetVelocityUpperLimits()),
                position_lower=self._lower, position_upper=self._upper)
        if tracking_model is not None:
            self._governor_cap = tracking_model.cap_fraction * np.minimum(
                self._cap, plant.GetVelocityUpperLimits())
        self.planning_times_s = []
        self.failed_plans = 0
        self._goal = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._goal_velocity = self.DeclareVectorInputPort("V_WGoal", 6)
        self._measured = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._state = self.DeclareVectorInputPort("robot_state", 2 * self._nq)
        self._scale = self.DeclareVectorInputPort("velocity_scale", 1)
        self._obstacles = None
        num_moving = getattr(planner, "num_moving", 0)  # a planner of a static world has none
        if num_moving:
            self._obstacles = self.DeclareVectorInputPort(
                "moving_obstacle_poses", 12 * num_moving)
        self._plan_index = self.DeclareAbstractState(
            Value[object](Shared(_PlanState(q_hold=np.zeros(self._nq)))))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("desired_state", 2 * self._nq, self._calc_desired_state)
        self.DeclareVectorOutputPort("commanded_velocity", self._nq, self._calc_velocity)
        self.DeclareAbstractOutputPort(
            "safety_counts", lambda: Value[object]({}),
            lambda context, output: output.set_value(self.safety_counts(context)),
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)})

    def safety_counts(self, context):
        """Ticks per safety reason so far (only the tracking governor acts here)."""
        plan = context.get_abstract_state(self._plan_index).get_value().value
        return {"tracking_governor": int(plan.governed_ticks)}

    def _initialize(self, context, state):
        q = self._state.Eval(context)[: self._nq].copy()
        state.get_mutable_abstract_state(self._plan_index).set_value(Shared(_PlanState(q_hold=q)))

    def _needs_plan(self, plan, t, X_WGoal, context):
        """Whether the goal is off what the controller does (``_update`` adds the hold)."""
        if t < plan.t_exec:
            return False  # still waiting for the planner
        if self._scale.HasValue(context) and not self._scale.Eval(context)[0] >= 1.0:
            return False  # target lost: do not plan to a stale estimate
        if plan.path is None:
            return True
        if _boxes_moved(plan.obstacle_poses, self._obstacle_poses(context)):
            return True
        if plan.servo is not None or plan.finished(t):
            # Arrived: the servo phase holds the goal unless it is out of its reach.
            distance, angle = _deviation(self._measured.Eval(context), X_WGoal)
            return distance > REPLAN_DISTANCE_M or angle > REPLAN_ANGLE_RAD
        elapsed = min(t - plan.t_plan, plan.horizon_s)
        expected = _extrapolate(plan.X_WGoal_planned, plan.V_WGoal_planned, elapsed)
        distance, angle = _deviation(expected, X_WGoal)
        return distance > REPLAN_DISTANCE_M or angle > REPLAN_ANGLE_RAD

    def _obstacle_poses(self, context):
        """The moving boxes' poses now ((n, 12)), or None (none, or not connected)."""
        if self._obstacles is None or not self._obstacles.HasValue(context):
            return None
        return np.asarray(self._obstacles.Eval(context), dtype=float).reshape(-1, 12)

    def make_plan(self, q_start, X_WAim):
        """``(path, charged_s)``: a timed joint path from q_start to X_WAim (None when the
        planner finds none) and the planning time charged to the arm (s)."""
        start = time.perf_counter()
        waypoints = self._planner.plan(q_start, X_WAim)
        self.planning_times_s.append(time.perf_counter() - start)
        charged = (self._planner.work.charged_s() if self._charged is None
                   else float(self._charged))
        if waypoints is None:
            return None, charged
        return self._timed(MinJerkPath(waypoints, self._cap)), charged

    def _timed(self, path):
        """``path``, slowed for the Cartesian limits when ``limit_twist`` (a path, or None)."""
        if path is None or not self._limit_twist:
            return path
        factor = twist_limit_factor(path, self._planner.grasp_twist, period_s=self._period)
        return StretchedPath(path, factor) if factor > 1.0 else path

    def _update(self, context, state):
        t = context.get_time()
        plan = context.get_abstract_state(self._plan_index).get_value().value
        X_WGoal = self._goal.Eval(context)
        off = self._needs_plan(plan, t, X_WGoal, context)
        off_since = (t if plan.off_since is None else plan.off_since) if off else None
        plan = replace(plan, off_since=off_since)
        # A first plan (or one after a failure) at once; a replan once the deviation held.
        if off and (plan.path is None or t - off_since >= self._replan_hold_s - 1e-9):
            q_hold, _ = plan.state_at(t)
            q_hold = np.clip(q_hold, self._lower, self._upper)
            V_WGoal = np.array(self._goal_velocity.Eval(context))
            horizon = min(plan.last_total_s, MAX_PREDICTION_S)
            X_WAim = _extrapolate(X_WGoal, V_WGoal, horizon)
            obstacle_poses = self._obstacle_poses(context)
            if obstacle_poses is not None:
                self._planner.set_moving_poses(obstacle_poses)
            path, charged = self.make_plan(q_hold, X_WAim)
            if path is None:
                self.failed_plans += 1
                plan = replace(plan, q_hold=q_hold, t_exec=t + charged, path=None,
                               obstacle_poses=obstacle_poses)
            else:
                plan = _PlanState(
                    q_hold=q_hold, t_exec=t + charged, path=path, t_plan=t,
                    # A copy: the input port's value changes under a shared state.
                    X_WGoal_planned=RigidTransform(X_WGoal), V_WGoal_planned=V_WGoal,
                    horizon_s=horizon,
                    last_total_s=charged + path.end_time(), t_clock=t + charged,
                    governed_ticks=plan.governed_ticks, obstacle_poses=obstacle_poses,
                    servo_ticks=plan.servo_ticks,
                )
        elif plan.servo is not None or plan.finished(t):
            plan = self._servo_step(context, plan, t, X_WGoal)
        state.get_mutable_abstract_state(self._plan_index).set_value(
            Shared(self._govern(context, plan, t)))

    def _servo_step(self, context, plan, t, X_WGoal):
        """``plan`` in its servo phase at t: the pose law's twist on the measured pose (plus
        the goal's twist), into joint velocities by Drake's differential IK within the
        joint-speed box (ramped near the position limits), the step from the last velocity
        shortened to the acceleration bound, as the commander's."""
        if plan.servo is None:
            q_end, _ = plan.state_at(t)
            plan = replace(plan, servo=(t, q_end, np.zeros(self._nq)))
        t_k, q_k, v_k = plan.servo
        q = np.clip(q_k + v_k * (t - t_k), self._lower, self._upper)
        V_WE = saturate_twist(
            self._servo_gain * pose_error_twist(self._measured.Eval(context), X_WGoal)
            + np.asarray(self._goal_velocity.Eval(context)))
        v_target = np.zeros(self._nq)
        if np.all(np.isfinite(V_WE)) and np.all(np.isfinite(q)):
            plant_context = self._plant_scratch.Eval(context)
            self._plant.SetPositions(plant_context, q)
            J = grasp_jacobian(self._plant, plant_context, self._frame_E)
            v_lo, v_hi, _, _ = safety.joint_velocity_bounds(q, self._servo_limits)
            params = DifferentialInverseKinematicsParameters(self._nq, self._nq)
            params.set_time_step(self._period)
            params.set_joint_position_limits((self._lower, self._upper))
            params.set_joint_velocity_limits((v_lo, v_hi))
            result = DoDifferentialInverseKinematics(q, v_k, V_WE, J, params)
            v = np.asarray(result.joint_velocities).ravel()
            if (result.status != DifferentialInverseKinematicsStatus.kNoSolutionFound
                    and np.all(np.isfinite(v))):
                v_target = np.clip(v, v_lo, v_hi)
        if self._scale.HasValue(context):
            v_target = float(np.clip(self._scale.Eval(context)[0], 0.0, 1.0)) * v_target

        def bounded_step(v_new):
            step = v_new - v_k
            return step, safety.acceleration_fraction(step, self._period,
                                                      MAX_JOINT_ACCELERATION)

        step, beta = bounded_step(v_target)
        governed = False
        prediction = (self._servo_prediction(context, q, v_k, v_k + beta * step)
                      if step.any() else None)
        if prediction is not None:
            step, beta, governed = safety.governed_step(prediction, v_target, bounded_step,
                                                        self._governor_cap)
        v = v_k + beta * step
        return replace(plan, servo=(t, q, v), servo_ticks=plan.servo_ticks + 1,
                       governed_ticks=plan.governed_ticks + governed)

    def _servo_prediction(self, context, q, v_prev, v_new):
        """The tracking governor's prediction of the measured arm under the servo command
        held from ``v_prev`` at commanded configuration q (None: no tracking model, a state
        that is not finite, or a screen that says the cap is out of reach)."""
        if self._tracking is None:
            return None
        return safety.screened_prediction(
            self._tracking, plant=self._plant, plant_context=self._plant_scratch.Eval(context),
            q_desired=q, x_measured=self._state.Eval(context), v_prev=v_prev, v_new=v_new,
            cap=self._governor_cap)

    def _govern(self, context, plan, t):
        """``plan`` with its clock restarted at t and the rate for the next tick."""
        if plan.servo is not None:
            return plan
        if plan.path is None or t < plan.t_exec or plan.finished(t):
            return plan
        s = plan.path_time(t)
        rate = 1.0
        if self._tracking is not None:
            rate = self._governed_rate(context, plan, s)
        governed = plan.governed_ticks + (rate < 1.0)
        return replace(plan, clock_s=s, t_clock=t, rate=rate, governed_ticks=governed)

    def _governed_rate(self, context, plan, s):
        x = np.asarray(self._state.Eval(context))
        if not np.all(np.isfinite(x)):
            return 0.0
        q_d, v_path = plan.path.state(s)
        v_prev = plan.rate * v_path
        prediction = safety.screened_prediction(
            self._tracking, plant=self._plant, plant_context=self._plant_scratch.Eval(context),
            q_desired=q_d, x_measured=x, v_prev=v_prev, v_new=v_path, cap=self._governor_cap)
        if prediction is None:  # the state is finite: the screen cleared the path's command
            return 1.0
        # Unlike the commander's, the held command need not have been checked at the last
        # tick (a new plan starts while the arm still moves), so each rate is checked whole.
        excess = []
        for rate in PLAN_RATES:
            v_predicted = prediction.free + prediction.response @ (rate * v_path - v_prev)
            peak = float(np.max(np.abs(v_predicted) / self._governor_cap))
            if peak <= 1.0:
                return rate
            excess.append(peak)
        return PLAN_RATES[int(np.argmin(excess))]

    def _commanded(self, context):
        plan = context.get_abstract_state(self._plan_index).get_value().value
        q, v = plan.state_at(context.get_time())
        return np.clip(q, self._lower, self._upper), np.clip(v, -self._cap, self._cap)

    def _calc_desired_state(self, context, output):
        q, v = self._commanded(context)
        output.SetFromVector(np.concatenate([q, v]))

    def _calc_velocity(self, context, output):
        output.SetFromVector(self._commanded(context)[1])


def make_plan_controller_diagram(inputs, *, name, controller_class, planner):
    """The plan-execute-replan controller ``controller_class`` (a ``GlobalPlanController``)
    on ``planner``, behind the goal-velocity estimator, with the method ports exported."""
    from dct_drake.methods.common import connect_goal_velocity, tracking_model

    scenario = inputs.scenario
    period = 1.0 / scenario.control_rate_hz
    plant = inputs.plant
    builder = DiagramBuilder()
    controller = builder.AddNamedSystem(
        name,
        controller_class(
            planner=planner,
            period_s=period,
            max_joint_speed=scenario.robot.max_joint_speed,
            position_limits=(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()),
            plant=plant,
            tracking_model=tracking_model(inputs),
            servo_gain=scenario.baselines.global_plan_servo_gain,
            replan_hold_s=scenario.baselines.global_plan_replan_hold_s,
            limit_twist=scenario.robot.commander == "drake",
        ),
    )
    builder.ExportInput(controller.GetInputPort("X_WGoal"), "X_WGoal")
    connect_goal_velocity(builder, inputs, controller.GetInputPort("V_WGoal"))
    builder.ExportInput(controller.GetInputPort("X_WE"), "X_WE")
    builder.ExportInput(controller.GetInputPort("robot_state"), "robot_state")
    builder.ExportInput(controller.GetInputPort("velocity_scale"), "velocity_scale")
    if controller.HasInputPort("moving_obstacle_poses"):
        builder.ExportInput(controller.GetInputPort("moving_obstacle_poses"),
                            "moving_obstacle_poses")
    builder.ExportOutput(controller.GetOutputPort("desired_state"), "desired_state")
    builder.ExportOutput(controller.GetOutputPort("commanded_velocity"), "commanded_velocity")
    builder.ExportOutput(controller.GetOutputPort("safety_counts"), "safety_counts")
    diagram = builder.Build()
    diagram.set_name(f"{name}_controller")
    return diagram


def make_global_plan_controller(inputs):
    """Plan-execute-replan with IK, collision-checked joint paths and min-jerk timing."""
    return make_plan_controller_diagram(
        inputs, name="global_plan", controller_class=GlobalPlanController,
        planner=GlobalPlanner(inputs.scenario))
