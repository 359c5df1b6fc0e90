"""Image-based visual servoing baseline (``ibvs``), the RTMPose4VSG category.

The target's keypoints (input ``keypoints_W``: the 8 box corners in world, the same ones
dct-keypoint gets; with the filtered goal the model corners at the shared estimate's target
pose, with the raw goal the last accepted frame's RANSAC/reprojection inliers, NaN
elsewhere; ``dct_drake.systems.goal_estimation``) are servoed in the image of the wrist
camera ``camera_color_frame``: the pixel residual ``s - s*`` goes to a camera twist through
the pseudo-inverse of the point-feature interaction matrix with the measured depth, ``V_C =
-lambda L^+ (s - s*)``, which is then moved to the grasp frame and saturated to the
Cartesian limits (0.5 m/s, 1.74 rad/s; one common scale on the whole twist,
``dct_drake.saturation``) before the shared differential-IK commander. ``s*`` are the
keypoints' pixels with the grasp frame at the goal (fixed by the grasp offset and the
camera mount); the perception side labels the keypoints by the box symmetry nearest the
gripper (``goal.resolve_symmetry``), so ``s*`` corresponds to the same resolved goal the
other methods get, at most a 45 deg turn away. There is no trajectory constraint: the
features move straight toward ``s*`` in the image. The grasp goal ``X_WGoal`` is not used:
IBVS servos on the keypoints alone (the port is kept for the common method interface).
Fewer than 4 measured keypoints command no motion.

Parameter, fixed for every trial:

- lambda, ``baselines.ibvs_gain`` (``scenario.BaselineGains``), 5 1/s: of 5, 10 and 20,
  swept on dev seeds with both detector profiles by ``benchmarks/tune_methods.py``
  (``experiments/tuning-dev/``), the value its fixed rule picks (highest SR, then fewer
  controller-caused band exits, then shorter Dur.). An earlier sweep with the marker camera
  alone (``scripts/ibvs_gain_sweep.py``) had chosen 10.
"""

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from dct_drake.methods.common import add_diff_ik, camera_in_gripper, export_diff_ik
from dct_drake.systems.baselines import IbvsController
from dct_drake.target_motion import box_corners



def make_ibvs_controller(inputs):
    """Feature-residual servoing on the target box corners."""
    scenario = inputs.scenario
    perception = scenario.perception
    builder = DiagramBuilder()
    law = builder.AddNamedSystem(
        "ibvs",
        IbvsController(
            gain=scenario.baselines.ibvs_gain,
            X_EC=camera_in_gripper(inputs),
            X_TG=scenario.grasp_offset.GetDeterministicValue(),
            p_TK=box_corners(scenario.target.size),
            intrinsics=perception.intrinsics,
        ),
    )
    # Terminates the interface's goal input, which IBVS does not use.
    goal = builder.AddNamedSystem("unused_goal", PassThrough(Value(RigidTransform())))
    diff_ik = add_diff_ik(builder, inputs)
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    builder.ExportInput(goal.get_input_port(), "X_WGoal")
    builder.ExportInput(law.GetInputPort("X_WE"), "X_WE")
    builder.ExportInput(law.GetInputPort("keypoints_W"), "keypoints_W")
    export_diff_ik(builder, diff_ik)
    diagram = builder.Build()
    diagram.set_name("ibvs_controller")
    return diagram
