"""Ours: the dynamic constrained trajectory tracked by the pose-differential law.

Two generations:

- ``dct-paper`` / ``dct-keypoint-paper``: the paper's method as reproduced first (the raw
  perceived goal, a fixed eta, the position-only rule, the step to the control point in one
  tick: gain 1/dt).
- ``dct`` / ``dct-keypoint`` (the default): the same primitive and rule, with the
  improvements of the scenario's ``dct_tracker:`` section (``scenario.DctTrackerConfig``):
  eta chosen per tick for the joint speed cap, the control point's velocity as a
  feed-forward with a finite feedback gain, the goal's estimated twist driving the
  generator, and optionally the weighted SE(3) rule. The goal and its twist come from the
  estimation stage every method shares (``dct_drake.systems.goal_estimation``); the paper's
  version reads the raw goal.

The ablations are not factories of their own but these factories with a scenario overlay
(``dct_drake.methods.registry``): ``dct-no-filter`` (the raw goal), ``dct-no-feedforward``
and ``dct-fixed-eta`` switch one of the improvements off each (``dct-white-noise-filter``,
``dct-any-maneuver`` and ``dct-restart-each-frame`` one part of the shared filter's noise
model);
``dct-se3-rule`` turns the weighted SE(3) rule on (the default keeps the paper's position rule,
which measured better) and ``dct-ff-rate-limit`` the feed-forward's rate limit (a candidate
measured on too few trials to be the default); ``dct-classic-forcing`` and
``dct-no-timescale`` change the paper's version's ``dct:`` section.
"""

import dataclasses

import numpy as np

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dct_drake.demos import load_demonstration
from dct_drake.methods.common import add_diff_ik, camera_in_gripper, export_diff_ik
from dct_drake.primitive import DctPrimitive
from dct_drake.systems.control_laws import (
    KeypointVelocityController,
    PoseFeedforwardController,
    PoseVelocityController,
    TwistRateLimiter,
)
from dct_drake.systems.dct import (
    ConstraintPointSelectorSystem,
    DctGenerator,
    GoalSwitchingDmp,
    TimeScaledDctTracker,
)
from dct_drake.target_motion import box_corners
from dct_drake.time_scaling import TimeScalingLimits, eta_grid
from dct_drake.validation import InputError


def fit_scenario_primitive(scenario, **overrides):
    """Fits the scenario's demonstration with the scenario's ``dct:`` parameters (a
    ``DctParams``), ``overrides`` replacing some of them (e.g. ``forcing="classic"``)."""
    demo = load_demonstration(scenario.demonstration_path)
    params = dataclasses.replace(scenario.dct, **overrides) if overrides else scenario.dct
    return DctPrimitive.fit(demo.coordinates, demo.dt, params)


def _make(inputs, primitive, *, eta, law="pose"):
    period = 1.0 / inputs.scenario.control_rate_hz
    builder = DiagramBuilder()
    generator = builder.AddNamedSystem("dct_generator", DctGenerator(primitive=primitive, eta=eta))
    selector = builder.AddNamedSystem(
        "constraint_point_selector", ConstraintPointSelectorSystem(period_s=period)
    )
    if law == "pose":
        law = builder.AddNamedSystem(
            "pose_velocity_controller", PoseVelocityController(dt=period)
        )
    else:
        law = builder.AddNamedSystem(
            "keypoint_velocity_controller",
            KeypointVelocityController(
                X_EC=camera_in_gripper(inputs),
                dt=period,
                num_keypoints=len(box_corners(inputs.scenario.target.size)),
            ),
        )
        builder.ExportInput(law.GetInputPort("keypoints_W"), "keypoints_W")
    builder.Connect(generator.get_output_port(), selector.get_input_port())
    return _track_next_pose(
        builder,
        inputs,
        goal_input=generator.GetInputPort("X_WGoal"),
        pose_input=generator.GetInputPort("X_WE"),
        next_pose=selector.GetOutputPort("X_WNext"),
        control_point=selector.GetOutputPort("control_point"),
        law=law,
        name="dct_controller",
    )


def _track_next_pose(
    builder, inputs, *, goal_input, pose_input, next_pose, control_point, law, name
):
    """Sends the next pose through the velocity ``law`` into the shared differential IK,
    exports the method ports (``goal_input`` as X_WGoal, ``pose_input`` and the law's as
    X_WE) and builds the controller diagram."""
    diff_ik = add_diff_ik(builder, inputs)
    builder.Connect(next_pose, law.GetInputPort("X_WE_desired"))
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    builder.ExportInput(goal_input, "X_WGoal")
    builder.ExportInput(pose_input, "X_WE")
    builder.ConnectInput("X_WE", law.GetInputPort("X_WE"))
    export_diff_ik(builder, diff_ik)
    builder.ExportOutput(control_point, "control_point")
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram


def make_dct_paper_controller(inputs):
    """The paper's method with the scenario's parameters (``dct-paper``)."""
    scenario = inputs.scenario
    return _make(inputs, fit_scenario_primitive(scenario), eta=scenario.dct.eta)


def make_dct_keypoint_paper_controller(inputs):
    """The paper's method with its keypoint law: least squares over keypoint correspondences
    (``dct-keypoint-paper``)."""
    scenario = inputs.scenario
    return _make(inputs, fit_scenario_primitive(scenario), eta=scenario.dct.eta, law="keypoint")


def _make_tracker(inputs, *, law="pose"):
    """Our tracker, with the scenario's ``dct_tracker:`` settings."""
    scenario = inputs.scenario
    config = scenario.dct_tracker
    period = 1.0 / scenario.control_rate_hz
    primitive = fit_scenario_primitive(scenario)
    builder = DiagramBuilder()
    if config.time_optimal:
        etas = eta_grid(config.eta_min, config.eta_max)
    else:
        etas = [scenario.dct.eta]
    tracker = builder.AddNamedSystem(
        "dct_tracker",
        TimeScaledDctTracker(
            primitive=primitive,
            period_s=period,
            plant=inputs.plant,
            frame_E=inputs.frame_E,
            etas=etas,
            limits=TimeScalingLimits(
                max_joint_speed=scenario.robot.max_joint_speed,
                speed_margin=config.joint_speed_margin,
            ),
            rotation_weight=config.rotation_weight,
            max_lag_m=config.max_lag_m,
            eta_hold_ticks=config.eta_hold_ticks,
            confident_sigma_m=config.eta_confident_sigma_m or 0.0,
            confident_radius_m=config.eta_confident_radius_m or 0.0,
        ),
    )
    if inputs.estimator == "filtered":
        builder.ExportInput(tracker.GetInputPort("V_WGoal"), "V_WGoal")
    else:
        # The raw goal; no estimate of its motion either.
        zero = builder.AddNamedSystem("zero_goal_velocity", ConstantVectorSource(np.zeros(6)))
        builder.Connect(zero.get_output_port(), tracker.GetInputPort("V_WGoal"))
    if tracker.HasInputPort("sigma_WGoal"):
        if inputs.estimator != "filtered":
            raise InputError(f"{scenario.name}: dct_tracker.eta_confident_sigma_m needs the "
                             f"goal estimate's uncertainty, which estimator "
                             f"{inputs.estimator!r} does not give; leave it unset or use "
                             f"'filtered'")
        builder.ExportInput(tracker.GetInputPort("sigma_WGoal"), "sigma_WGoal")
    goal_input = tracker.GetInputPort("X_WGoal")
    # A gain above the control rate would overshoot the control point within a tick.
    gain = min(config.feedback_gain, 1.0 / period) if config.feedforward else None
    if law == "pose":
        if gain is None:
            law = builder.AddNamedSystem(
                "pose_velocity_controller", PoseVelocityController(dt=period)
            )
        else:
            law = builder.AddNamedSystem(
                "pose_velocity_controller", PoseFeedforwardController(dt=period, gain=gain)
            )
    else:
        law = builder.AddNamedSystem(
            "keypoint_velocity_controller",
            KeypointVelocityController(
                X_EC=camera_in_gripper(inputs),
                dt=period,
                num_keypoints=len(box_corners(scenario.target.size)),
                gain=gain,
            ),
        )
        builder.ExportInput(law.GetInputPort("keypoints_W"), "keypoints_W")
    next_pose, next_twist = tracker.GetOutputPort("X_WNext"), tracker.GetOutputPort("V_WNext")
    # The obstacle coupling (dct_drake.obstacle_coupling) on the control point, for moving
    # obstacles only; the rule's point itself is not changed.
    coupled = config.obstacle_coupling and any(o.motion for o in scenario.obstacles)
    if coupled:
        from dct_drake.systems.obstacles import add_obstacle_coupling

        builder.ExportInput(law.GetInputPort("X_WE"), "X_WE")
        next_pose, next_twist = add_obstacle_coupling(
            builder, scenario, next_pose, next_twist, tracker.GetInputPort("X_WE"),
            detour=config.resting_detour, detour_margin_m=config.detour_margin_m)
    if gain is not None:
        limits = (config.feedforward_max_linear_acceleration,
                  config.feedforward_max_angular_acceleration)
        if not config.control_point_velocity:
            # The feedback alone: the control point's velocity is not fed forward.
            zero = builder.AddNamedSystem("zero_feedforward", ConstantVectorSource(np.zeros(6)))
            next_twist = zero.get_output_port()
        elif any(limits):
            limiter = builder.AddNamedSystem("feedforward_rate_limiter", TwistRateLimiter(
                period_s=period,
                max_linear_acceleration=limits[0], max_angular_acceleration=limits[1]))
            builder.Connect(next_twist, limiter.get_input_port())
            next_twist = limiter.get_output_port()
        builder.Connect(next_twist, law.GetInputPort("V_WE_feedforward"))
    diff_ik = add_diff_ik(builder, inputs)
    builder.Connect(next_pose, law.GetInputPort("X_WE_desired"))
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    builder.ExportInput(goal_input, "X_WGoal")
    if coupled:
        builder.ConnectInput("X_WGoal", builder.GetSubsystemByName(
            "obstacle_coupling").GetInputPort("X_WGoal"))
    else:
        builder.ExportInput(tracker.GetInputPort("X_WE"), "X_WE")
        builder.ConnectInput("X_WE", law.GetInputPort("X_WE"))
    export_diff_ik(builder, diff_ik)
    builder.ConnectInput("robot_state", tracker.GetInputPort("robot_state"))
    builder.ExportOutput(tracker.GetOutputPort("control_point"), "control_point")
    diagram = builder.Build()
    diagram.set_name("dct_tracker_controller")
    return diagram


def make_dct_controller(inputs):
    """Ours (``dct``): the paper's DCT with the scenario's ``dct_tracker:`` improvements."""
    return _make_tracker(inputs)


def make_dct_keypoint_controller(inputs):
    """Ours with the keypoint law (``dct-keypoint``), the same improvements."""
    return _make_tracker(inputs, law="keypoint")


def make_dmp_goal_switch_controller(inputs):
    """Ablation: the classic DMP (multiplicative forcing) integrated online with the goal
    switched every tick; no generalized trajectory, no constraint-point selection."""
    scenario = inputs.scenario
    period = 1.0 / scenario.control_rate_hz
    primitive = fit_scenario_primitive(scenario, forcing="classic")
    builder = DiagramBuilder()
    dmp = builder.AddNamedSystem(
        "goal_switching_dmp",
        GoalSwitchingDmp(primitive=primitive, period_s=period, eta=scenario.dct.eta),
    )
    law = builder.AddNamedSystem("pose_velocity_controller", PoseVelocityController(dt=period))
    return _track_next_pose(
        builder,
        inputs,
        goal_input=dmp.GetInputPort("X_WGoal"),
        pose_input=dmp.GetInputPort("X_WE"),
        next_pose=dmp.GetOutputPort("X_WNext"),
        control_point=dmp.GetOutputPort("control_point"),
        law=law,
        name="dmp_goal_switch_controller",
    )
