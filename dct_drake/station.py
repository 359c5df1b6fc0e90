"""The tracking station: everything of a trial but the controller, behind named ports.

``make_tracking_station`` adds the work cell (the Gen3, the table, static obstacles), the
moving target and the moving obstacles, what perceives them (the wrist camera, the gate and
the target estimator: the goal every method sees), and the monitors (collisions, clearance)
to a builder, and returns its ports by name, as ``MakeHardwareStation`` of manipulation does.
A controller attaches to those ports from outside (``attach_controller``); the trial reads
them and their loggers, never a subsystem by name.

Port names (``TrackingStation.outputs``):

- ``target.X_WT``, ``target.keypoints_W``: the true target, for metrics only;
- ``goal.X_WGoal_true`` (abstract) and ``goal.X_WGoal_true_vector``: the true grasp goal;
- ``goal.X_WGoal_measured`` (abstract), ``goal.X_WGoal_measured_vector``,
  ``goal.keypoints_W_measured``: the goal and keypoints as perceived, held between accepted
  frames (ground truth when ``perception.mode`` is ``ground_truth``);
- ``goal.X_WGoal`` (abstract), ``goal.X_WGoal_vector``, ``goal.keypoints_W``: the goal every
  controller reads, from the goal-estimation stage (``systems.goal_estimation``): filtered and
  predicted to the present, with keypoints consistent with it, or the measured ones (``raw``);
- ``goal.V_WGoal``, ``goal.sigma_WGoal``: the filtered goal's twist and standard deviation
  (only with ``estimator: filtered``);
- ``goal.velocity_scale``, ``goal.status``, ``goal.gate_counts``: the perception side's ramp
  to rest, its status and the gate's counts (absent with ground truth);
- ``goal.detection`` (abstract): the last accepted frame as measured, before the box
  symmetry is resolved (``systems.perception.AcceptedFrame``, or None; absent with ground
  truth): what a detector hands a controller in another process;
- ``arm.state`` ([q, v]), ``arm.X_WE`` (abstract), ``arm.X_WE_vector``: the measured arm;
- ``monitor.penetration``, and with obstacles ``monitor.obstacle_clearance``,
  ``obstacles.closest_moving``, ``obstacles.report``, ``obstacles.X_WO`` (moving ones);
- ``camera.saved_frames`` with the rendered camera.

Input: ``arm.desired_state`` ([q_d, v_d]).
"""

from dataclasses import dataclass, field

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role

from dct_drake import models
from dct_drake.estimators import DEFAULT_ESTIMATOR
from dct_drake.obstacles import moving_obstacle_motions
from dct_drake.systems.goal import GraspGoal, box_symmetries
from dct_drake.systems.goal_estimation import add_goal_estimation
from dct_drake.systems.obstacles import (
    COUPLED_BODIES,
    MovingObstacleSource,
    ObstacleClearanceMonitor,
)
from dct_drake.systems.perception import (
    CameraPerception,
    FrameFaultInjector,
    SymmetricKeypoints,
    TargetEstimator,
    make_camera,
    make_gate_params,
)
from dct_drake.systems.rendered_camera import add_rendered_camera
from dct_drake.systems.sensing import CollisionMonitor, FramePoseSensor
from dct_drake.systems.target import TargetMotionSource
from dct_drake.target_motion import randomized_motion
from dct_drake.work_cell import WorkCell, add_work_cell

CONTROLLER_INPUTS = {
    "X_WGoal": "goal.X_WGoal",
    "V_WGoal": "goal.V_WGoal",
    "sigma_WGoal": "goal.sigma_WGoal",
    "X_WE": "arm.X_WE",
    "robot_state": "arm.state",
    "keypoints_W": "goal.keypoints_W",
    "velocity_scale": "goal.velocity_scale",
    "obstacle_distance": "obstacles.closest_moving",
    "moving_obstacle_poses": "obstacles.X_WO",
    "obstacle_report": "obstacles.report",
}
"""A controller's input port name -> the station port it reads (when both exist)."""


@dataclass
class TrackingStation:
    """The station's ports and the models a controller factory needs."""

    outputs: dict
    """Station output ports by name (see the module docstring)."""
    inputs: dict
    """Station input ports by name: ``arm.desired_state``."""
    work_cell: WorkCell
    frame_E: object
    """The controlled gripper frame (``grasp_frame``)."""
    target_motion: object
    """The target's ``TargetMotion`` of this attempt (its disturbance times, for metrics)."""
    estimator: str = DEFAULT_ESTIMATOR
    """The goal estimate the controllers read (``goal.X_WGoal``): filtered or raw."""
    collision_ids: tuple = field(default=((), ()))
    """(arm geometries, environment geometries) of the plant's proximity role."""

    @property
    def plant(self):
        return self.work_cell.plant

    @property
    def scene_graph(self):
        return self.work_cell.scene_graph

    @property
    def model_instance(self):
        return self.work_cell.model_instance


def collision_ids(plant, scene_graph, model_instance):
    """Proximity geometries of the arm and of everything welded to the world."""
    inspector = scene_graph.model_inspector()
    robot, environment = [], []
    for body_index in plant.GetBodyIndices(model_instance):
        robot += plant.GetCollisionGeometriesForBody(plant.get_body(body_index))
    for geometry_id in inspector.GetAllGeometryIds(Role.kProximity):
        frame = inspector.GetFrameId(geometry_id)
        body = plant.GetBodyFromFrameId(frame)
        if body is not None and body.model_instance() != model_instance:
            environment.append(geometry_id)
    return robot, environment


def _add_perception(builder, scenario, plant, gen3, outputs, target, true_goal, *, seed):
    """What the controller sees of the target: the grasp goal, the keypoints, the gate.

    With the camera the goal is built from the measured target pose (the camera pose at
    capture composed with PnP); ground truth is then used only by the metrics.
    """
    X_TG = scenario.grasp_offset.GetDeterministicValue()
    config = scenario.perception
    robot_state, gripper_pose = outputs["arm.state"], outputs["arm.X_WE"]
    # The box symmetry is resolved toward the gripper by one rule (goal.resolve_symmetry)
    # for the true goal here and for the perceived one in the estimator.
    symmetries = box_symmetries(scenario.target.size)
    true_goal.set_symmetries(symmetries)
    builder.Connect(gripper_pose, true_goal.GetInputPort("X_WE"))
    if config.mode == "ground_truth":
        relabel = builder.AddNamedSystem(
            "symmetric_keypoints",
            SymmetricKeypoints(X_TG=X_TG, p_TK=target.motion.p_TK, symmetries=symmetries),
        )
        builder.Connect(target.GetOutputPort("X_WT"), relabel.GetInputPort("X_WT"))
        builder.Connect(target.GetOutputPort("keypoints_W"), relabel.GetInputPort("keypoints_W"))
        builder.Connect(gripper_pose, relabel.GetInputPort("X_WE"))
        outputs["goal.X_WGoal_measured"] = true_goal.GetOutputPort("X_WGoal")
        outputs["goal.X_WGoal_measured_vector"] = true_goal.GetOutputPort("X_WGoal_vector")
        outputs["goal.keypoints_W_measured"] = relabel.get_output_port()
        return
    p_TK = target.motion.p_TK
    if config.mode == "rendered":
        # The box's markers are detected in rendered images; its 8 corners stay the keypoints.
        camera = add_rendered_camera(builder, scenario, plant=plant, model_instance=gen3,
                                     robot_state=robot_state, target=target, seed=seed)
        if camera.HasOutputPort("saved_frames"):
            outputs["camera.saved_frames"] = camera.GetOutputPort("saved_frames")
    else:
        camera = builder.AddNamedSystem(
            "camera",
            CameraPerception(
                plant=plant,
                camera_frame=plant.GetFrameByName(models.CAMERA_COLOR_FRAME, gen3),
                model_instance=gen3,
                camera=make_camera(config, seed=seed),
                p_TK=p_TK,
            ),
        )
        builder.Connect(robot_state, camera.GetInputPort("robot_state"))
        builder.Connect(target.GetOutputPort("keypoints_W"), camera.GetInputPort("keypoints_W"))
    estimator = builder.AddNamedSystem(
        "target_estimator",
        TargetEstimator(
            gate_params=make_gate_params(config),
            X_TG=X_TG,
            p_TK=p_TK,
            symmetries=symmetries,
            period_s=1.0 / scenario.control_rate_hz,
        ),
    )
    builder.Connect(gripper_pose, estimator.GetInputPort("X_WE"))
    frames = camera.GetOutputPort("frame")
    if config.faults:
        injector = builder.AddNamedSystem(
            "fault_injector", FrameFaultInjector(
                faults=config.faults, period_s=1.0 / scenario.control_rate_hz)
        )
        builder.Connect(frames, injector.get_input_port())
        frames = injector.get_output_port()
    builder.Connect(frames, estimator.GetInputPort("frame"))
    goal = builder.AddNamedSystem("perceived_goal", GraspGoal(X_TG=X_TG))
    builder.Connect(estimator.GetOutputPort("X_WT"), goal.GetInputPort("X_WT"))
    outputs["goal.X_WGoal_measured"] = goal.GetOutputPort("X_WGoal")
    outputs["goal.X_WGoal_measured_vector"] = goal.GetOutputPort("X_WGoal_vector")
    outputs["goal.keypoints_W_measured"] = estimator.GetOutputPort("keypoints_W")
    outputs["goal.velocity_scale"] = estimator.GetOutputPort("velocity_scale")
    outputs["goal.status"] = estimator.GetOutputPort("status")
    outputs["goal.gate_counts"] = estimator.GetOutputPort("gate_counts")
    outputs["goal.detection"] = estimator.GetOutputPort("detection")


def _add_monitors(builder, scenario, station, target, moving_source):
    plant, scene_graph, gen3 = station.plant, station.scene_graph, station.model_instance
    outputs = station.outputs
    robot_ids, environment_ids = collision_ids(plant, scene_graph, gen3)
    station.collision_ids = (tuple(robot_ids), tuple(environment_ids))
    # The plant only accepts contacts between its own geometries: the target (another
    # geometry source) is filtered out of every pair, and its clearance to the gripper is
    # watched with a pair query instead.
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(
            GeometrySet(target.geometry_id), GeometrySet(robot_ids + environment_ids)
        )
    )
    if moving_source is not None:
        # As the target: out of the plant's contact, watched by pair queries.
        moving_ids = GeometrySet(moving_source.geometry_ids)
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration()
            .ExcludeWithin(moving_ids)
            .ExcludeBetween(
                moving_ids, GeometrySet(robot_ids + environment_ids + [target.geometry_id])
            )
        )
    if scenario.obstacles:
        obstacle_monitor = builder.AddNamedSystem(
            "obstacle_clearance_monitor",
            ObstacleClearanceMonitor(
                robot_ids=robot_ids,
                static_ids=plant.GetCollisionGeometriesForBody(plant.world_body()),
                moving_motions={} if moving_source is None else moving_source.motions,
                coupled_ids=[
                    geometry_id
                    for name in COUPLED_BODIES
                    for geometry_id in plant.GetCollisionGeometriesForBody(
                        plant.GetBodyByName(name, gen3))
                ],
            ),
        )
        builder.Connect(scene_graph.get_query_output_port(), obstacle_monitor.get_input_port())
        outputs["monitor.obstacle_clearance"] = obstacle_monitor.GetOutputPort("clearance")
        if moving_source is not None:
            outputs["obstacles.closest_moving"] = obstacle_monitor.GetOutputPort(
                "closest_moving")
            outputs["obstacles.report"] = obstacle_monitor.GetOutputPort("report")
    gripper_ids = [
        geometry_id
        for name in models.GRIPPER_BODIES
        for geometry_id in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, gen3))
    ]
    collisions = builder.AddNamedSystem(
        "collision_monitor",
        CollisionMonitor(
            robot_ids=robot_ids,
            environment_ids=environment_ids,
            target_id=target.geometry_id,
            target_watch_ids=gripper_ids,
        ),
    )
    builder.Connect(scene_graph.get_query_output_port(), collisions.get_input_port())
    outputs["monitor.penetration"] = collisions.get_output_port()


def _add_goal_estimation(builder, scenario, outputs, *, estimator, goal_filter, p_TK):
    estimation = add_goal_estimation(
        builder, estimator=estimator, goal_filter_config=goal_filter,
        perception=scenario.perception, control_rate_hz=scenario.control_rate_hz,
        X_WGoal=outputs["goal.X_WGoal_measured"],
        X_WGoal_vector=outputs["goal.X_WGoal_measured_vector"],
        keypoints_W=outputs["goal.keypoints_W_measured"],
        X_TG=scenario.grasp_offset.GetDeterministicValue(),
        p_TK=p_TK)
    outputs["goal.X_WGoal"] = estimation.X_WGoal
    outputs["goal.X_WGoal_vector"] = estimation.X_WGoal_vector
    outputs["goal.keypoints_W"] = estimation.keypoints_W
    if estimation.V_WGoal is not None:
        outputs["goal.V_WGoal"] = estimation.V_WGoal
        outputs["goal.sigma_WGoal"] = estimation.sigma_WGoal


def make_tracking_station(builder, scenario, *, seed=None, estimator=None,
                          goal_filter=None) -> TrackingStation:
    """Adds the station of ``scenario`` (attempt ``seed``, default the scenario's: it drives
    every random stream) to ``builder``; returns its ports.

    ``estimator`` (``filtered`` or ``raw``) and ``goal_filter`` (a ``GoalFilterConfig``)
    choose the goal estimate the controllers read; default: the scenario's (``filtered`` when
    it sets none)."""
    seed = scenario.seed if seed is None else int(seed)
    estimator = estimator or scenario.estimator or DEFAULT_ESTIMATOR
    goal_filter = scenario.goal_filter if goal_filter is None else goal_filter
    cell = add_work_cell(builder, scenario)
    plant, scene_graph, gen3 = cell.plant, cell.scene_graph, cell.model_instance
    frame_E = plant.GetFrameByName(models.GRASP_FRAME, gen3)

    motion = randomized_motion(scenario.target, seed)
    target = builder.AddNamedSystem(
        "target",
        TargetMotionSource(motion=motion, size=scenario.target.size, scene_graph=scene_graph),
    )
    builder.Connect(
        target.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(target.source_id)
    )
    outputs = {
        "target.X_WT": target.GetOutputPort("X_WT"),
        "target.keypoints_W": target.GetOutputPort("keypoints_W"),
        "arm.state": cell.state_output,
    }
    moving = moving_obstacle_motions(scenario.obstacles, seed)
    moving_source = None
    if moving:
        moving_source = builder.AddNamedSystem(
            "moving_obstacles", MovingObstacleSource(motions=moving, scene_graph=scene_graph)
        )
        builder.Connect(
            moving_source.GetOutputPort("geometry_pose"),
            scene_graph.get_source_pose_port(moving_source.source_id),
        )
        outputs["obstacles.X_WO"] = moving_source.GetOutputPort("X_WO")
    goal = builder.AddNamedSystem(
        "grasp_goal", GraspGoal(X_TG=scenario.grasp_offset.GetDeterministicValue())
    )
    builder.Connect(target.GetOutputPort("X_WT"), goal.GetInputPort("X_WT"))
    outputs["goal.X_WGoal_true"] = goal.GetOutputPort("X_WGoal")
    outputs["goal.X_WGoal_true_vector"] = goal.GetOutputPort("X_WGoal_vector")
    gripper = builder.AddNamedSystem(
        "gripper_pose", FramePoseSensor(plant=plant, frame=frame_E, model_instance=gen3)
    )
    builder.Connect(cell.state_output, gripper.get_input_port())
    outputs["arm.X_WE"] = gripper.GetOutputPort("X_WF")
    outputs["arm.X_WE_vector"] = gripper.GetOutputPort("X_WF_vector")

    station = TrackingStation(
        outputs=outputs,
        inputs={"arm.desired_state": cell.desired_state_input},
        work_cell=cell,
        frame_E=frame_E,
        target_motion=motion,
        estimator=estimator,
    )
    _add_perception(builder, scenario, plant, gen3, outputs, target, goal, seed=seed)
    _add_goal_estimation(builder, scenario, outputs, estimator=estimator,
                         goal_filter=goal_filter, p_TK=motion.p_TK)
    _add_monitors(builder, scenario, station, target, moving_source)
    return station


def attach_controller(builder, station, controller):
    """Connects ``controller`` (a system added to ``builder``) to the station: each of its
    inputs named in ``CONTROLLER_INPUTS`` to that station port when the station has it, and
    its ``desired_state`` output to the arm."""
    for name, port_name in CONTROLLER_INPUTS.items():
        if controller.HasInputPort(name) and port_name in station.outputs:
            builder.Connect(station.outputs[port_name], controller.GetInputPort(name))
    builder.Connect(controller.GetOutputPort("desired_state"),
                    station.inputs["arm.desired_state"])
