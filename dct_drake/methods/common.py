"""Pieces every method shares: the differential-IK commander and its joint interpolator."""

from dct_drake.models import CAMERA_COLOR_FRAME
from dct_drake.systems.diff_ik import DifferentialIkCommander, make_joint_interpolator

MAX_JOINT_ACCELERATION = 8.0
"""Joint acceleration bound of the differential IK (rad/s^2): the cap is reached in 0.13 s,
which keeps the PD-tracked arm's speed within a few percent of the commanded one."""


def add_diff_ik(builder, inputs):
    """Adds the shared differential-IK commander and its joint interpolator; returns the
    commander. Every method that commands a twist ends in it."""
    scenario = inputs.scenario
    diff_ik = builder.AddNamedSystem(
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
    interpolator = builder.AddNamedSystem(
        "joint_interpolator",
        make_joint_interpolator(
            initial_q=scenario.robot.initial_q, time_step=inputs.plant.time_step()
        ),
    )
    builder.Connect(diff_ik.GetOutputPort("commanded_velocity"), interpolator.get_input_port())
    return diff_ik


def export_diff_ik(builder, diff_ik):
    """Exports the commander's ports that every method shares."""
    builder.ExportInput(diff_ik.GetInputPort("robot_state"), "robot_state")
    builder.ExportInput(diff_ik.GetInputPort("velocity_scale"), "velocity_scale")
    builder.ExportOutput(
        builder.GetSubsystemByName("joint_interpolator").get_output_port(), "desired_state"
    )
    builder.ExportOutput(diff_ik.GetOutputPort("commanded_velocity"), "commanded_velocity")


def camera_in_gripper(inputs):
    """X_EC: the wrist camera's pose in the controlled gripper frame E (fixed)."""
    plant = inputs.plant
    camera = plant.GetFrameByName(CAMERA_COLOR_FRAME, inputs.model_instance)
    return plant.CalcRelativeTransform(plant.CreateDefaultContext(), inputs.frame_E, camera)


