"""Ours: the dynamic constrained trajectory tracked by the pose-differential law."""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from dct_drake.demos import load_demonstration
from dct_drake.primitive import DctParams, DctPrimitive
from dct_drake.models import CAMERA_COLOR_FRAME
from dct_drake.systems.control_laws import KeypointVelocityController, PoseVelocityController
from dct_drake.systems.dct import ConstraintPointSelectorSystem, DctGenerator
from dct_drake.systems.diff_ik import DifferentialIkCommander
from dct_drake.target_motion import box_corners


MAX_JOINT_ACCELERATION = 8.0
"""Joint acceleration bound of the differential IK (rad/s^2): the cap is reached in 0.13 s,
which keeps the PD-tracked arm's speed within a few percent of the commanded one."""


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


def add_diff_ik(builder, inputs):
    """Adds the shared differential-IK commander; every method ends in it."""
    scenario = inputs.scenario
    return builder.AddNamedSystem(
        "diff_ik",
        DifferentialIkCommander(
            plant=inputs.plant,
            frame_E=inputs.frame_E,
            model_instance=inputs.model_instance,
            period_s=1.0 / scenario.control_rate_hz,
            max_joint_speed=scenario.robot.max_joint_speed,
            nominal_q=scenario.robot.initial_q,
            max_joint_acceleration=MAX_JOINT_ACCELERATION,
        ),
    )


def export_diff_ik(builder, diff_ik):
    """Exports the commander's ports that every method shares."""
    builder.ExportInput(diff_ik.GetInputPort("robot_state"), "robot_state")
    builder.ExportInput(diff_ik.GetInputPort("velocity_scale"), "velocity_scale")
    builder.ExportOutput(diff_ik.GetOutputPort("desired_state"), "desired_state")
    builder.ExportOutput(diff_ik.GetOutputPort("commanded_velocity"), "commanded_velocity")


def camera_in_gripper(inputs):
    """X_EC: the wrist camera's pose in the controlled gripper frame E (fixed)."""
    plant = inputs.plant
    camera = plant.GetFrameByName(CAMERA_COLOR_FRAME, inputs.model_instance)
    return plant.CalcRelativeTransform(plant.CreateDefaultContext(), inputs.frame_E, camera)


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
    diff_ik = add_diff_ik(builder, inputs)
    builder.Connect(generator.get_output_port(), selector.get_input_port())
    builder.Connect(selector.GetOutputPort("X_WNext"), law.GetInputPort("X_WE_desired"))
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    builder.ExportInput(generator.GetInputPort("X_WGoal"), "X_WGoal")
    builder.ExportInput(generator.GetInputPort("X_WE"), "X_WE")
    builder.ConnectInput("X_WE", law.GetInputPort("X_WE"))
    export_diff_ik(builder, diff_ik)
    builder.ExportOutput(selector.GetOutputPort("control_point"), "control_point")
    diagram = builder.Build()
    diagram.set_name("dct_controller")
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
