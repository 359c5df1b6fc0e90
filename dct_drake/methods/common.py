"""Pieces every method shares: the goal's twist, the differential-IK commander and its joint
interpolator."""

import dataclasses as dc

from dct_drake.models import CAMERA_COLOR_FRAME
from dct_drake.safety import LinearArmMaps, TrackingModel
from dct_drake.systems.baselines import GoalVelocityEstimator
from dct_drake.systems.diff_ik import DifferentialIkCommander, make_joint_interpolator
from dct_drake.systems.drake_diff_ik import DrakeDiffIkCommander
from dct_drake.work_cell import (
    PD_GAINS,
    actuator_lags,
    make_commander_model,
    make_kinematic_arm,
)

MAX_JOINT_ACCELERATION = 8.0
"""Joint acceleration bound of the commander (rad/s^2): the cap is reached in 0.13 s. The
tracking governor (``dct_drake.safety``) keeps the PD-tracked arm's measured speed within the
cap, which this bound alone does not (joint 2 overshoots by up to 9 %)."""

POSITION_MARGIN_RAD = 0.1
"""Inside this distance of a position limit the speed toward it ramps down (rad)."""


RAW_GOAL_VELOCITY_ALPHA = 0.3
"""With the raw goal (``estimator: raw``, the ablation) a baseline differentiates it itself: an
alpha-beta filter of this position gain on the held goal at the control rate
(``GoalVelocityEstimator``; beta = alpha^2 / (2 - alpha) = 0.053). Of 0.1, 0.2 and 0.3, 0.3
lagged the mixed scenario's 0.5 Hz sine least (marker camera, before the shared estimator)."""


def connect_goal_velocity(builder, inputs, destination):
    """Feeds ``destination`` (an input port of a subsystem in ``builder``) the goal's twist
    [w; v]: with the filtered goal the shared estimate, exported as input ``V_WGoal``; with the
    raw goal the alpha-beta estimate of the goal samples (``RAW_GOAL_VELOCITY_ALPHA``), made
    here from the controller's ``X_WGoal`` input (export it first)."""
    if inputs.estimator == "filtered":
        builder.ExportInput(destination, "V_WGoal")
        return
    estimator = builder.AddNamedSystem("goal_velocity_estimator", GoalVelocityEstimator(
        period_s=1.0 / inputs.scenario.control_rate_hz, alpha=RAW_GOAL_VELOCITY_ALPHA))
    builder.ConnectInput("X_WGoal", estimator.GetInputPort("X_WGoal"))
    builder.Connect(estimator.GetOutputPort("V_WGoal"), destination)


def tracking_model(inputs):
    """The governor's model of the measured arm: the work cell's PD actuators at the plant
    step; on the kinematic arm that arm's own exact update (``safety.LinearArmMaps``; with
    the PD step at M(q) the governor held two trials' peaks at 0.97 of the cap, not 0.99);
    None when the plant is not discrete (no PD tracking to predict)."""
    h = inputs.plant.time_step()
    if not h > 0:
        return None
    kp, kd = PD_GAINS
    model = TrackingModel(kp=kp, kd=kd, plant_time_step_s=h)
    if inputs.scenario.robot.plant != "kinematic":
        return model
    q0 = inputs.scenario.robot.initial_q
    arm = make_kinematic_arm(initial_q=q0, time_step=h, lag_s=actuator_lags(inputs.plant, q0))
    maps = LinearArmMaps.from_arm(arm.A(), arm.B(), time_step=h,
                                  num_samples=model.num_samples,
                                  sample_steps=model.sample_steps)
    return dc.replace(model, linear_arm=maps)


def add_diff_ik(builder, inputs, *, tracking=True):
    """Adds the shared differential-IK commander (with its safety layer; the one
    ``robot.commander`` names) and its joint interpolator; returns the commander. Every method
    that commands a twist ends in it.
    ``tracking=False`` drops the tracking governor (for an arm that follows its command
    exactly)."""
    scenario = inputs.scenario
    arguments = dict(
        plant=inputs.plant,
        frame_E=inputs.frame_E,
        model_instance=inputs.model_instance,
        period_s=1.0 / scenario.control_rate_hz,
        max_joint_speed=scenario.robot.max_joint_speed,
        nominal_q=scenario.robot.initial_q,
        max_joint_acceleration=MAX_JOINT_ACCELERATION,
        position_margin_rad=POSITION_MARGIN_RAD,
        tracking_model=tracking_model(inputs) if tracking else None,
        interpolator_time_step=inputs.plant.time_step(),
    )
    if scenario.robot.commander == "drake":
        model, moving_joints = make_commander_model(scenario)
        commander = DrakeDiffIkCommander(
            collision_model=model, moving_obstacle_joints=moving_joints, **arguments)
    else:
        commander = DifferentialIkCommander(**arguments)
    diff_ik = builder.AddNamedSystem("diff_ik", commander)
    interpolator = builder.AddNamedSystem(
        "joint_interpolator",
        make_joint_interpolator(
            initial_q=scenario.robot.initial_q, time_step=inputs.plant.time_step()
        ),
    )
    builder.Connect(diff_ik.GetOutputPort("commanded_velocity"), interpolator.get_input_port())
    builder.Connect(interpolator.get_output_port(), diff_ik.GetInputPort("desired_state"))
    return diff_ik


def export_diff_ik(builder, diff_ik):
    """Exports the commander's ports that every method shares; connects the method's
    ``X_WGoal`` input (when already exported) to the commander's workspace check."""
    builder.ExportInput(diff_ik.GetInputPort("robot_state"), "robot_state")
    builder.ExportInput(diff_ik.GetInputPort("velocity_scale"), "velocity_scale")
    builder.ExportInput(diff_ik.GetInputPort("obstacle_distance"), "obstacle_distance")
    if diff_ik.HasInputPort("moving_obstacle_poses"):
        # One exported input for the commander and a method's own law that reads the poses.
        poses = diff_ik.GetInputPort("moving_obstacle_poses")
        if any(system is not diff_ik and system.HasInputPort("moving_obstacle_poses")
               and builder.IsConnectedOrExported(system.GetInputPort("moving_obstacle_poses"))
               for system in builder.GetSystems()):
            builder.ConnectInput("moving_obstacle_poses", poses)
        else:
            builder.ExportInput(poses, "moving_obstacle_poses")
    try:
        builder.ConnectInput("X_WGoal", diff_ik.GetInputPort("X_WGoal"))
    except RuntimeError:
        pass  # the method exports no goal (yet): the goal check stays off
    builder.ExportOutput(
        builder.GetSubsystemByName("joint_interpolator").get_output_port(), "desired_state"
    )
    builder.ExportOutput(diff_ik.GetOutputPort("commanded_velocity"), "commanded_velocity")
    builder.ExportOutput(diff_ik.GetOutputPort("safety_status"), "safety_status")
    builder.ExportOutput(diff_ik.GetOutputPort("safety_counts"), "safety_counts")


def camera_in_gripper(inputs):
    """X_EC: the wrist camera's pose in the controlled gripper frame E (fixed)."""
    plant = inputs.plant
    camera = plant.GetFrameByName(CAMERA_COLOR_FRAME, inputs.model_instance)
    return plant.CalcRelativeTransform(plant.CreateDefaultContext(), inputs.frame_E, camera)
