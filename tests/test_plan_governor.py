"""The planners' path clock and its tracking governor (``dct_drake.methods.global_plan``)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from dct_drake.faults import apply_fault
from dct_drake.methods import MethodInputs
from dct_drake.methods.common import tracking_model
from dct_drake.methods.global_plan import (
    CHARGE_PER_EDGE_S,
    CHARGE_PER_IK_S,
    GlobalPlanController,
    GlobalPlanner,
    MinJerkPath,
    PlanningWork,
    StretchedPath,
    _PlanState,
    twist_limit_factor,
)
from dct_drake.models import CARTESIAN_LINEAR_SPEED_LIMIT, GRASP_FRAME, scenarios_dir
from dct_drake.safety import CAP_TOLERANCE
from dct_drake.scenario import BaselineGains, load_scenario
from dct_drake.sweep.variants import apply_variant
from dct_drake.trial import simulate_trial
from dct_drake.work_cell import add_work_cell

CAP = np.pi / 3


def test_the_path_clock_scales_time_and_velocity():
    path = MinJerkPath(np.array([np.zeros(7), np.full(7, 0.5)]), CAP)
    plan = _PlanState(q_hold=np.zeros(7), t_exec=1.0, path=path, t_clock=1.0)
    slowed = _PlanState(q_hold=np.zeros(7), t_exec=1.0, path=path, clock_s=0.2,
                        t_clock=1.2, rate=0.5)
    # Before t_exec the arm holds; at rate 0.5, 0.2 s after t_clock the path is 0.1 s on.
    np.testing.assert_array_equal(plan.state_at(0.5)[1], np.zeros(7))
    q, v = slowed.state_at(1.4)
    q_path, v_path = path.state(0.3)
    np.testing.assert_allclose(q, q_path)
    np.testing.assert_allclose(v, 0.5 * v_path)
    end = path.end_time()
    assert not plan.finished(1.0 + end - 1e-6) and plan.finished(1.0 + end + 1e-6)
    assert not slowed.finished(1.0 + end + 1e-6)
    assert slowed.finished(1.2 + 2 * (end - 0.2) + 1e-6)


class _FixedPlanner:
    """Always the same joint line (a stand-in for ``GlobalPlanner``)."""

    def __init__(self, q_goal):
        self.q_goal = q_goal
        self.work = PlanningWork()

    def plan(self, q_start, X_WGoal):
        return np.array([q_start, self.q_goal])


def _run_controller(*, tracked, v_measured, t_end=0.6):
    """A GlobalPlanController planning a 1 rad move of joint 2 from the scenario's start,
    with the measured arm state held at the start (``v_measured`` on joint 2)."""
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    cell = add_work_cell(DiagramBuilder(), scenario, plant_mode="dynamic")
    plant = cell.plant
    inputs = MethodInputs(scenario=scenario, plant=plant, model_instance=cell.model_instance,
                          frame_E=plant.GetFrameByName(GRASP_FRAME, cell.model_instance))
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    q_goal = q0.copy()
    q_goal[1] += 1.0
    controller = GlobalPlanController(
        planner=_FixedPlanner(q_goal), period_s=0.01, max_joint_speed=CAP,
        position_limits=(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()),
        charged_planning_time_s=0.0, plant=plant,
        tracking_model=tracking_model(inputs) if tracked else None,
    )
    context = controller.CreateDefaultContext()
    v = np.zeros(7)
    v[1] = v_measured
    controller.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, v]))
    controller.GetInputPort("X_WGoal").FixValue(context, RigidTransform())
    controller.GetInputPort("V_WGoal").FixValue(context, np.zeros(6))
    controller.GetInputPort("X_WE").FixValue(context, RigidTransform())
    Simulator(controller, context).AdvanceTo(t_end)
    plan = context.get_abstract_state(0).get_value().value
    return controller, context, plan


def test_the_governor_slows_the_path_clock_when_the_arm_lags_at_speed():
    # The measured arm stays at the start moving at 0.9 of the cap toward the goal: as the
    # command runs ahead, the PD error would drive it past the cap, so the clock slows.
    controller, context, plan = _run_controller(tracked=True, v_measured=0.9 * CAP)
    assert controller.safety_counts(context)["tracking_governor"] > 0
    assert plan.path_time(0.6) < 0.6 - 1e-6
    free_controller, free_context, free_plan = _run_controller(tracked=False,
                                                               v_measured=0.9 * CAP)
    assert free_controller.safety_counts(free_context)["tracking_governor"] == 0
    assert free_plan.path_time(0.6) == pytest.approx(0.6)


def test_planning_time_is_charged_per_ik_solve_and_edge_check_reproducibly():
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    planner = GlobalPlanner(scenario)
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    X_WGoal = planner.grasp_pose(q0).multiply(RigidTransform([0.0, 0.05, 0.0]))
    assert planner.plan(q0, X_WGoal) is not None
    first = planner.work
    assert first.ik_solves >= 1 and first.edge_checks >= 1
    assert first.charged_s() >= CHARGE_PER_IK_S + CHARGE_PER_EDGE_S
    planner.plan(q0, X_WGoal)
    assert planner.work == first


def test_global_plan_keeps_the_measured_arm_within_the_cap_under_dropouts():
    # Before the governor this trial reached 1.041 of the cap (47 plant-rate samples over 1 %).
    base = load_scenario(scenarios_dir() / "mixed_disturbance.yaml",
                         overrides="duration_s: 8.0")
    scenario = apply_fault(base, "dropout_rate", 0.5)
    result = simulate_trial(scenario, "global-plan", seed=0)
    assert result.safety["measured_rate_hz"] == pytest.approx(1000.0)
    assert result.safety["max_measured_speed_over_cap"] <= 1.0 + CAP_TOLERANCE
    assert result.safety["measured_cap_violations"] == 0
    assert result.safety["ticks"]["tracking_governor"] > 0


def test_the_servo_phase_keeps_the_measured_arm_within_the_cap():
    # The default fault matrix's trial with the target 0.3 m out of view: before the servo
    # phase had the governor, the lagging kinematic arm ran joint 4 at 1.0116 of its cap
    # for 13 ms while the servo commanded it at the cap (5 samples over 1 %).
    base = load_scenario(scenarios_dir() / "mixed_disturbance.yaml")
    scenario = apply_variant(base, (("fault", "leave_view_m", 0.3), ("plant", "kinematic")))
    result = simulate_trial(scenario, "global-plan", seed=0)
    assert result.safety["measured_rate_hz"] == pytest.approx(300.0)
    assert result.safety["max_measured_speed_over_cap"] <= 1.0 + CAP_TOLERANCE
    assert result.safety["measured_cap_violations"] == 0


SERVO_GAIN = 4.0
"""The servo phase's gain in these tests (1/s)."""


class _CountingPlanner(_FixedPlanner):
    def __init__(self, q_goal):
        super().__init__(q_goal)
        self.plans = 0

    def plan(self, q_start, X_WGoal):
        self.plans += 1
        return super().plan(q_start, X_WGoal)


def _controller(q_step_rad):
    """A GlobalPlanController on a fixed planner moving joint 2 by ``q_step_rad``, its
    context at the scenario's start, and the plant (for the grasp frame's Jacobian)."""
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    cell = add_work_cell(DiagramBuilder(), scenario, plant_mode="dynamic")
    plant = cell.plant
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    q_goal = q0.copy()
    q_goal[1] += q_step_rad
    planner = _CountingPlanner(q_goal)
    controller = GlobalPlanController(
        planner=planner, period_s=0.01, max_joint_speed=CAP,
        position_limits=(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()),
        charged_planning_time_s=0.0, plant=plant, servo_gain=SERVO_GAIN)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("robot_state").FixValue(context, np.concatenate([q0, np.zeros(7)]))
    controller.GetInputPort("V_WGoal").FixValue(context, np.zeros(6))
    return controller, context, planner, plant


def test_a_deviation_replans_only_once_it_has_held_for_the_hold_time():
    REPLAN_HOLD_S = BaselineGains().global_plan_replan_hold_s
    controller, context, planner, _ = _controller(1.0)  # a 2 s path: still executing
    goal, off = RigidTransform(), RigidTransform([0.05, 0.0, 0.0])  # 5 cm > 2 cm
    controller.GetInputPort("X_WGoal").FixValue(context, goal)
    controller.GetInputPort("X_WE").FixValue(context, goal)
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(0.3)
    assert planner.plans == 1
    # Off for 5 ticks (half the hold), then back: one bad burst of frames, no replan.
    controller.GetInputPort("X_WGoal").FixValue(context, off)
    simulator.AdvanceTo(0.3 + 0.5 * REPLAN_HOLD_S)
    controller.GetInputPort("X_WGoal").FixValue(context, goal)
    simulator.AdvanceTo(0.5)
    assert planner.plans == 1
    # Off for longer than the hold: replanned once, after the hold, not before.
    controller.GetInputPort("X_WGoal").FixValue(context, off)
    simulator.AdvanceTo(0.5 + REPLAN_HOLD_S - 0.02)
    assert planner.plans == 1
    simulator.AdvanceTo(0.5 + REPLAN_HOLD_S + 0.015)
    assert planner.plans == 2


def test_a_finished_plan_hands_over_to_a_servo_that_moves_toward_the_goal():
    from pydrake.multibody.tree import JacobianWrtVariable

    controller, context, planner, plant = _controller(0.05)  # about 0.15 s of path
    X_WE = RigidTransform([0.4, 0.0, 0.3])
    X_WGoal = RigidTransform([0.41, 0.005, 0.3])  # 11 mm away: inside the replan band
    controller.GetInputPort("X_WGoal").FixValue(context, X_WGoal)
    controller.GetInputPort("X_WE").FixValue(context, X_WE)
    Simulator(controller, context).AdvanceTo(1.0)
    plan = context.get_abstract_state(0).get_value().value
    assert planner.plans == 1 and plan.servo is not None and plan.servo_ticks > 50
    q, v = plan.state_at(1.0)
    assert np.all(np.abs(v) <= CAP + 1e-12)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    J = plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, plant.GetFrameByName(GRASP_FRAME),
        np.zeros(3), plant.world_frame(), plant.world_frame())
    v_WE = (J @ v)[3:]
    e = X_WGoal.translation() - X_WE.translation()
    # The measured pose is held fixed, so the servo keeps commanding the pose law's twist:
    # the gain times the 11 mm error, toward the goal.
    assert np.dot(v_WE, e) / (np.linalg.norm(v_WE) * np.linalg.norm(e)) > 0.99
    np.testing.assert_allclose(np.linalg.norm(v_WE), SERVO_GAIN * np.linalg.norm(e),
                               rtol=0.02)
    # A NaN goal zeroes the servo's command target (it brakes at the acceleration bound).
    controller.GetInputPort("X_WGoal").FixValue(
        context, RigidTransform(np.full(3, np.nan)))
    Simulator(controller, context).AdvanceTo(1.5)
    plan = context.get_abstract_state(0).get_value().value
    assert np.all(plan.state_at(1.5)[1] == 0.0)


def test_a_stretched_path_is_the_same_joint_path_slower():
    path = MinJerkPath(np.array([np.zeros(7), np.full(7, 0.5), np.full(7, 0.2)]), CAP)
    slow = StretchedPath(path, 1.5)
    assert slow.end_time() == pytest.approx(1.5 * path.end_time())
    for t in np.linspace(0.0, path.end_time(), 7):
        q, v = path.state(t)
        q_slow, v_slow = slow.state(1.5 * t)
        np.testing.assert_allclose(q_slow, q)
        np.testing.assert_allclose(v_slow, v / 1.5)


def test_the_twist_limit_slows_a_fast_plan_to_the_cartesian_limits():
    """A plan whose grasp frame would pass 0.5 m/s is slowed until its fastest tick is at the
    limit (checked at 1 ms, between the 10 ms samples of the rule); a slower plan is kept."""
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    planner = GlobalPlanner(scenario)
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    X_W0 = planner.grasp_pose(q0)

    def peak_speed(path):
        times = np.arange(0.0, path.end_time(), 0.001)
        return max(np.linalg.norm(planner.grasp_twist(*path.state(t))[3:]) for t in times)

    def plan_to(offset):
        waypoints = planner.plan(q0, RigidTransform(X_W0.rotation(), X_W0.translation() + offset))
        return MinJerkPath(waypoints, CAP)

    fast = plan_to([0.15, -0.2, -0.25])
    assert peak_speed(fast) > 1.1 * CARTESIAN_LINEAR_SPEED_LIMIT
    factor = twist_limit_factor(fast, planner.grasp_twist, period_s=0.01)
    assert factor > 1.1
    assert peak_speed(StretchedPath(fast, factor)) == pytest.approx(
        CARTESIAN_LINEAR_SPEED_LIMIT, rel=2e-3)
    slow = plan_to([0.0, 0.3, 0.0])
    assert peak_speed(slow) < 0.95 * CARTESIAN_LINEAR_SPEED_LIMIT
    assert twist_limit_factor(slow, planner.grasp_twist, period_s=0.01) == 1.0


def test_on_the_drake_commander_the_planners_command_the_cartesian_limits():
    """``robot.commander: drake``: every tick's commanded joint velocity moves the grasp frame
    within 0.5 m/s, to ``CAP_TOLERANCE`` (taken at the measured configuration, not the
    commanded one; 0.816 m/s measured on the legacy commander in this trial). The measured
    arm, catching up its tracking error, went up to 6 % faster in it."""
    scenario = load_scenario(scenarios_dir() / "mixed_disturbance.yaml",
                             overrides="{duration_s: 3.0, robot: {commander: drake}}")
    planner = GlobalPlanner(scenario)
    for method in ("global-plan", "global-plan-opt"):
        series = simulate_trial(scenario, method, plant="kinematic").series
        speeds = [np.linalg.norm(planner.grasp_twist(x[:7], v)[3:])
                  for x, v in zip(series["robot_state"], series["commanded_velocity"])]
        assert 0.4 < max(speeds) <= CARTESIAN_LINEAR_SPEED_LIMIT * (1 + CAP_TOLERANCE), method
