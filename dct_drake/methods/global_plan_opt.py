"""Optimizing global planner (``global-plan-opt``), the OMPL-CHOMP / STOMP category as
trajectory optimization.

As ``global-plan`` (plan to the goal predicted at constant velocity, execute open loop, replan
on the same deviation and arrival rules, on the same planning model; see
``dct_drake.methods.global_plan``), but the joint path is optimized instead of a timed polyline:

1. seed: ``GlobalPlanner.plan`` (the IK goal, the straight joint-space line or the best free
   via configuration); its last configuration is the goal;
2. Drake ``KinematicTrajectoryOptimization``: a cubic B-spline of ``NUM_CONTROL_POINTS`` control
   points, minimizing duration plus ``PATH_LENGTH_WEIGHT`` times the joint-space path length,
   start at the commanded q and end at the IK goal, both at rest, position limits, the joint
   speed cap (``AddVelocityBounds``: on the derivative's control points, so it holds along the
   whole spline) and ``MAX_JOINT_ACCELERATION``, and ``MinimumDistanceLowerBoundConstraint``
   (``CLEARANCE_M``, every unfiltered pair) at ``NUM_COLLISION_SAMPLES`` normalized times;
   SNOPT, initial guess the seed path resampled along its length, duration the seed's
   minimum-jerk time;
3. the result is accepted when SNOPT succeeds and ``SceneGraphCollisionChecker`` finds the
   joint-space lines between ``CHECK_SAMPLES`` samples of it free with a robot-environment
   padding of ``ACCEPT_PADDING_M`` (5 mm: the 1 cm constraint holds only at the samples and
   may dip between them); otherwise the seed path is executed with ``global-plan``'s
   minimum-jerk timing (``fallback_plans`` counts these).

Planning time is charged in simulated time as a deterministic figure:
``CHARGE_PER_PLAN_S`` (IK and seed) plus ``CHARGE_PER_EVALUATION_S`` per SNOPT function
evaluation (counted by a trivial constraint on the duration variable that SNOPT evaluates with
every other function); SNOPT stops after ``MAJOR_ITERATIONS`` major iterations (about 200
evaluations, 2.2 s charged). The figures are round values of what this problem took on the
development machine: 12-19 ms of wall time per evaluation and about 0.6 s for the seed,
both with the machine's 2 cores shared by several jobs (an idle machine is faster); runs are
therefore reproducible and independent of the load, unlike ``global-plan``'s wall-clock
charge.
"""

import numpy as np

from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
from pydrake.planning import KinematicTrajectoryOptimization, SceneGraphCollisionChecker
from pydrake.solvers import SnoptSolver, SolverOptions
from pydrake.trajectories import BsplineTrajectory

from dct_drake import models
from dct_drake.methods.common import MAX_JOINT_ACCELERATION
from dct_drake.methods.global_plan import (
    CLEARANCE_M,
    EDGE_STEP_RAD,
    GlobalPlanController,
    GlobalPlanner,
    MinJerkPath,
    _build_planning_model,
    make_plan_controller_diagram,
    min_jerk_durations,
)

NUM_CONTROL_POINTS = 10
PATH_LENGTH_WEIGHT = 0.1
NUM_COLLISION_SAMPLES = 20
CHECK_SAMPLES = 50
ACCEPT_PADDING_M = 0.005
COLLISION_INFLUENCE_M = 0.05
CHARGE_PER_PLAN_S = 0.2
CHARGE_PER_EVALUATION_S = 0.01
MIN_DURATION_S = 0.1
MAJOR_ITERATIONS = 100
MAX_DURATION_S = 10.0


class _SplinePath:
    """A B-spline joint trajectory, held at its end after ``end_time``."""

    def __init__(self, trajectory):
        self._q = trajectory
        self._v = trajectory.MakeDerivative()

    def end_time(self):
        return self._q.end_time()

    def state(self, t):
        t = float(np.clip(t, self._q.start_time(), self._q.end_time()))
        if t >= self._q.end_time():
            return self._q.value(t).ravel(), np.zeros(self._q.rows())
        return self._q.value(t).ravel(), self._v.value(t).ravel()


def resample_path(waypoints, num_points):
    """``num_points`` configurations equally spaced along the polyline ``waypoints`` (by
    joint-space length), endpoints included."""
    waypoints = np.asarray(waypoints, dtype=float)
    lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0),
                                                               axis=1))])
    if lengths[-1] <= 0.0:
        return np.repeat(waypoints[:1], num_points, axis=0)
    s = np.linspace(0.0, lengths[-1], num_points)
    return np.stack([np.interp(s, lengths, waypoints[:, j]) for j in range(waypoints.shape[1])],
                    axis=1)


class OptimizingPlanner(GlobalPlanner):
    """``GlobalPlanner``'s seed refined by ``KinematicTrajectoryOptimization``.

    ``plan_trajectory(q_start, X_WGoal, max_joint_speed)`` returns ``(path, evaluations)``,
    path None when there is no seed; see the module docstring. Diagnostics (outside any
    Context, accumulating): ``fallback_plans``; ``log``, one tuple per optimization (seed
    waypoints, guess duration s, SNOPT info code, optimized duration s, evaluations, largest
    joint displacement rad); ``last_result``.
    """

    def __init__(self, scenario):
        super().__init__(scenario)
        self.fallback_plans = 0
        self._solver = SnoptSolver()
        self._options = SolverOptions()
        self._options.SetOption(SnoptSolver.id(), "Major iterations limit", MAJOR_ITERATIONS)
        self.log = []

    def _build(self, scenario):
        super()._build(scenario)
        gen3 = self._plant.GetModelInstanceByName(models.GEN3_MODEL_NAME)
        self._accept_checker = SceneGraphCollisionChecker(
            model=_build_planning_model(scenario),
            robot_model_instances=[gen3],
            edge_step_size=EDGE_STEP_RAD,
            env_collision_padding=ACCEPT_PADDING_M,
        )

    def optimize(self, seed, max_joint_speed):
        """The optimized B-spline from seed[0] to seed[-1], or None; and the SNOPT function
        evaluations it took."""
        nq = seed.shape[1]
        trajopt = KinematicTrajectoryOptimization(nq, NUM_CONTROL_POINTS, spline_order=4)
        prog = trajopt.get_mutable_prog()
        trajopt.AddDurationCost(1.0)
        trajopt.AddPathLengthCost(PATH_LENGTH_WEIGHT)
        trajopt.AddPositionBounds(self._lower, self._upper)
        cap = np.full(nq, float(max_joint_speed))
        trajopt.AddVelocityBounds(-cap, cap)
        a_max = np.full(nq, MAX_JOINT_ACCELERATION)
        trajopt.AddAccelerationBounds(-a_max, a_max)
        trajopt.AddDurationConstraint(MIN_DURATION_S, MAX_DURATION_S)
        trajopt.AddPathPositionConstraint(seed[0], seed[0], 0.0)
        trajopt.AddPathPositionConstraint(seed[-1], seed[-1], 1.0)
        zero = np.zeros(nq)
        trajopt.AddPathVelocityConstraint(zero, zero, 0.0)
        trajopt.AddPathVelocityConstraint(zero, zero, 1.0)
        distance = MinimumDistanceLowerBoundConstraint(
            self._plant, CLEARANCE_M, self._plant_context,
            influence_distance_offset=COLLISION_INFLUENCE_M)
        for s in np.linspace(0.0, 1.0, NUM_COLLISION_SAMPLES):
            trajopt.AddPathPositionConstraint(distance, s)
        evaluations = [0]

        def count(duration):
            evaluations[0] += 1
            return duration

        prog.AddConstraint(count, [0.0], [np.inf], [trajopt.duration()])
        guess_duration = max(float(np.sum(min_jerk_durations(seed, max_joint_speed))),
                             MIN_DURATION_S)
        control_points = resample_path(seed, NUM_CONTROL_POINTS).T
        trajopt.SetInitialGuess(BsplineTrajectory(
            trajopt.basis(), [control_points[:, [i]] for i in range(NUM_CONTROL_POINTS)]))
        prog.SetInitialGuess(trajopt.duration(), guess_duration)
        result = self._solver.Solve(prog, None, self._options)
        self.last_result = result
        self.log.append((len(seed), guess_duration, result.get_solver_details().info,
                         float(result.GetSolution(trajopt.duration())), evaluations[0],
                         float(np.abs(seed[-1] - seed[0]).max())))
        if not result.is_success():
            return None, evaluations[0]
        trajectory = trajopt.ReconstructTrajectory(result)
        times = np.linspace(trajectory.start_time(), trajectory.end_time(), CHECK_SAMPLES)
        samples = [trajectory.value(t).ravel() for t in times]
        for q_a, q_b in zip(samples[:-1], samples[1:]):
            if not self._accept_checker.CheckEdgeCollisionFree(q_a, q_b):
                return None, evaluations[0]
        return trajectory, evaluations[0]

    def plan_trajectory(self, q_start, X_WGoal, max_joint_speed):
        seed = self.plan(q_start, X_WGoal)
        if seed is None:
            return None, 0
        trajectory, evaluations = self.optimize(seed, max_joint_speed)
        if trajectory is None:
            self.fallback_plans += 1
            return MinJerkPath(seed, max_joint_speed), evaluations
        return _SplinePath(trajectory), evaluations


class OptimizedPlanController(GlobalPlanController):
    """``GlobalPlanController`` executing ``OptimizingPlanner`` paths, the planning time
    charged deterministically (module docstring). Same ports.

    ``evaluations`` and ``charged_times_s`` collect each plan's SNOPT function evaluations
    and charged time (diagnostics, outside the Context).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.evaluations = []
        self.charged_times_s = []

    def make_plan(self, q_start, X_WAim):
        path, evaluations = self._planner.plan_trajectory(q_start, X_WAim, self._cap)
        path = self._timed(path)
        charged = CHARGE_PER_PLAN_S + CHARGE_PER_EVALUATION_S * evaluations
        self.evaluations.append(evaluations)
        self.charged_times_s.append(charged)
        return path, charged


def make_global_plan_opt_controller(inputs):
    """Plan-execute-replan with a trajectory-optimized, collision-constrained joint path."""
    return make_plan_controller_diagram(
        inputs, name="global_plan_opt", controller_class=OptimizedPlanController,
        planner=OptimizingPlanner(inputs.scenario))
