"""Ours: the dynamic constrained trajectory tracked by the pose-differential law."""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from dct_drake.demos import load_demonstration
from dct_drake.methods.common import add_diff_ik, camera_in_gripper, export_diff_ik
from dct_drake.primitive import DctParams, DctPrimitive
from dct_drake.systems.control_laws import KeypointVelocityController, PoseVelocityController
from dct_drake.systems.dct import (
    ConstraintPointSelectorSystem,
    DctGenerator,
    GoalSwitchingDmp,
)
from dct_drake.target_motion import box_corners


def dct_params(config, **overrides):
    """The primitive's parameters from a scenario's ``dct:`` section."""
    values = {
        field.name: getattr(config, field.name)
        for field in dataclasses.fields(DctParams)
        if hasattr(config, field.name)
    }
    values.update(overrides)
    return DctParams(**values)


def fit_scenario_primitive(scenario, **overrides):
    """Fits the scenario's demonstration with the scenario's DCT parameters."""
    demo = load_demonstration(scenario.demonstration_path)
    return DctPrimitive.fit(demo.coordinates, demo.dt, dct_params(scenario.dct, **overrides))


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


def make_dct_controller(inputs):
    """The paper's method with the scenario's parameters."""
    scenario = inputs.scenario
    return _make(inputs, fit_scenario_primitive(scenario), eta=scenario.dct.eta)


def make_dct_keypoint_controller(inputs):
    """The paper's method with its keypoint law: least squares over keypoint correspondences."""
    scenario = inputs.scenario
    return _make(inputs, fit_scenario_primitive(scenario), eta=scenario.dct.eta, law="keypoint")


def make_dct_classic_forcing_controller(inputs):
    """Ablation: the classic multiplicative forcing ``f = shape * s * (d - x0)``."""
    scenario = inputs.scenario
    return _make(
        inputs, fit_scenario_primitive(scenario, forcing="classic"), eta=scenario.dct.eta
    )


def make_dct_no_timescale_controller(inputs):
    """Ablation: the rollout keeps the demonstration's own timing (eta = 1)."""
    return _make(inputs, fit_scenario_primitive(inputs.scenario, eta=1.0), eta=1.0)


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
