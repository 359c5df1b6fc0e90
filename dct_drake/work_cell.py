"""The simulated work cell: table, Kinova Gen3, the scenario's obstacles, and the arm model.

Shared by the tracking diagram and the planning model of the global-planning baseline
(``add_obstacles``), so both see the same geometry. The arm comes in two modes (``robot.plant``):

- ``dynamic``: a discrete MultibodyPlant (``PLANT_TIME_STEP_S``, SAP) with PD-controlled
  actuators (``PD_GAINS``) and ideal gravity compensation, commanded ``[q_d, v_d]``.
- ``kinematic``: the joint velocities follow the PD's velocity command through a first-order
  lag (``ACTUATOR_LAG``) and the positions integrate them: one discrete C++ ``LinearSystem``
  with state ``[q, v]``, exact at its samples (``make_kinematic_arm``). The MultibodyPlant
  then only serves kinematics and geometry: it is not a system of the diagram (never
  stepped), and ``MultibodyPositionToGeometryPose`` moves its geometry in SceneGraph for the
  collision queries and Meshcat. The Simulator then steps on the arm's sample grid (1/300 s
  for 100 Hz control and 30 Hz frames, ``kinematic_time_step``), with no 1 kHz plant step.

Both expose the same two ports (``WorkCell.state_output``: ``[q, v]`` of the arm;
``WorkCell.desired_state_input``: ``[q_d, v_d]``), so everything downstream is the same.
"""

from dataclasses import dataclass
from fractions import Fraction
import math

import numpy as np

from pydrake.geometry import Box, ProximityProperties, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import PdControllerGains, RpyFloatingJoint, SpatialInertia
from pydrake.planning import RobotDiagramBuilder
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.primitives import LinearSystem
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from dct_drake import models
from dct_drake.scenario import PLANT_MODES

PLANT_TIME_STEP_S = 1e-3
"""Discrete plant step of the dynamic mode (s)."""
PD_GAINS = (400.0, 40.0)
"""Joint PD gains (N m/rad, N m s/rad) of the dynamic mode's actuators; gravity is compensated."""
POSITION_GAIN = PD_GAINS[0] / PD_GAINS[1]
"""kp / kd (1/s): the position term of the kinematic arm's velocity command, the PD's own."""
MIN_ACTUATOR_LAG_S = 1e-3
"""Floor of the kinematic arm's velocity time constants (s)."""
ACTUATOR_LAG = "M(q0) / kd"
"""How the kinematic arm's time constants are chosen (``actuator_lags``).

The dynamic mode's arm under its PD, ``M q'' = kp (q_d - q) + kd (v_d - v)`` (gravity
compensated), is the kinematic model with ``T = M / kd``. So T is the plant's mass matrix at
the scenario's start configuration over kd (diagonal entries at least ``MIN_ACTUATOR_LAG_S``):
at the mixed-disturbance start pose its diagonal is 8.9, 22.9, 7.3, 7.9, 1, 1, 1 ms for joints
1..7, and the dynamic mode's measured step response (0.5 rad/s on one joint at a time, same
pose) reaches 63 % after 7, 21, 4, 7, 1, 1, 1 ms. The coupling matters: with the diagonal
alone the mixed-disturbance trial settled 1 s earlier than the dynamic one (its error hovers at
the 10 mm band while the target oscillates), with the full matrix 0.03 s. Left out: the
inertia's change with the configuration, velocity-product and contact forces, and the plant's
joint limits (the controllers keep the command inside them).
"""
OBSTACLE_RGBA = np.array([0.45, 0.45, 0.5, 0.6])


@dataclass
class WorkCell:
    """The finalized plant, its SceneGraph, and the arm's two ports in the diagram."""

    plant: object
    scene_graph: object
    model_instance: object
    state_output: object
    """Output port: ``[q, v]`` of the arm (rad, rad/s)."""
    desired_state_input: object
    """Input port: ``[q_d, v_d]`` (the kinematic mode reads only ``v_d``)."""
    mode: str
    arm: object = None
    """The kinematic arm's LinearSystem (None in the dynamic mode)."""


def add_obstacles(plant, obstacles, *, static_only=False, moving_as_bodies=False):
    """Welds each scenario obstacle (``ObstacleConfig``) to the world as a box with collision
    and visual geometry; returns the collision geometry ids. A moving obstacle (one with
    ``motion``) is welded at its pose as written (the planners' snapshot of the world), left
    out with ``static_only`` (the trial moves it: ``dct_drake.systems.obstacles``), or, with
    ``moving_as_bodies``, put on a free body of its name (a controller's model that is told
    where the box is: set its pose with ``SetFreeBodyPose``)."""
    ids = []
    for obstacle in obstacles:
        if static_only and obstacle.motion:
            continue
        X_WO = obstacle.pose.GetDeterministicValue()
        shape = Box(*obstacle.size)
        if moving_as_bodies and obstacle.motion:
            body = plant.AddRigidBody(
                obstacle.name, plant.AddModelInstance(obstacle.name),
                SpatialInertia.SolidBoxWithMass(1.0, *obstacle.size))
            ids.append(plant.RegisterCollisionGeometry(
                body, RigidTransform(), shape, obstacle.name, ProximityProperties()))
            continue
        ids.append(
            plant.RegisterCollisionGeometry(
                plant.world_body(), X_WO, shape, obstacle.name, ProximityProperties()
            )
        )
        plant.RegisterVisualGeometry(
            plant.world_body(), X_WO, shape, obstacle.name, OBSTACLE_RGBA
        )
    return ids


def make_commander_model(scenario):
    """The commander's own model of the work cell, for its collision constraint: a
    ``RobotDiagram`` of the Gen3, the table and the static obstacles (welded), and each moving
    obstacle as a box on a body of its name that moves on an ``RpyFloatingJoint`` (six
    positions, roll-pitch-yaw then xyz, and nq = nv, as Drake's differential IK needs).
    Returns ``(model, joints)``: the moving obstacles' joints in the scenario's order
    (the order of the station's ``obstacles.X_WO``), at the poses as written by default, whose
    positions the commander sets to the poses it is told."""
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    models.load_workcell(plant, parser=builder.parser())
    add_obstacles(plant, scenario.obstacles, moving_as_bodies=True)
    joints = []
    for obstacle in scenario.obstacles:
        if obstacle.motion:
            joint = plant.AddJoint(RpyFloatingJoint(
                f"{obstacle.name}_pose", plant.world_frame(),
                plant.GetBodyByName(obstacle.name).body_frame()))
            joint.SetDefaultPose(obstacle.pose.GetDeterministicValue())
            joints.append(joint)
    plant.Finalize()
    plant.SetDefaultPositions(
        plant.GetModelInstanceByName(models.GEN3_MODEL_NAME),
        np.asarray(scenario.robot.initial_q, dtype=float))
    return builder.Build(), joints


def make_kinematic_arm(*, initial_q, time_step, lag_s, position_gain=POSITION_GAIN):
    """The kinematic arm: the joint velocity follows the command through a first-order lag.

    ``q' = v`` and ``T v' = v_d + k (q_d - q) - v``: the velocity command is the PD's own
    (``v_d`` corrected by ``k = position_gain`` (1/s) times the position error), and the
    actuators reach it with the time-constant matrix ``T = lag_s`` (s; a scalar, one per joint,
    or a symmetric positive-definite nq x nq matrix). With ``T = M / kd`` this is the dynamic
    mode's joint PD on the arm's inertia M frozen at one configuration. The position term
    keeps q on q_d when q_d is not the integral of v_d (a planned trajectory with clipping and
    replans: without it the arm drifted 4 mrad off a global plan); for a q_d that integrates
    v_d it only removes the lag's trailing ``T v``.

    A discrete LinearSystem, the exact (zero-order hold) discretization of that model: the
    commands change only at control ticks, which lie on the ``time_step`` grid, so ``[q, v]``
    is the continuous solution at every sample, not an approximation. As for the dynamic
    mode's discrete plant, a command takes effect one sample after it is issued (the update
    at t reads the inputs from before t's other updates). Input ``[q_d, v_d]``, output and
    state ``[q, v]``, starting at rest at ``initial_q``.
    """
    q0 = np.asarray(initial_q, dtype=float)
    nq = len(q0)
    lag = np.asarray(lag_s, dtype=float)
    T = lag if lag.ndim == 2 else np.diag(np.broadcast_to(lag, (nq,)))
    if (
        T.shape != (nq, nq)
        or not np.all(np.isfinite(T))
        or not np.allclose(T, T.T)
        or np.linalg.eigvalsh(T).min() <= 0
    ):
        raise ValueError(f"kinematic arm: lag_s ({lag_s}) must be positive (definite)")
    k = float(position_gain)
    if not (np.isfinite(k) and k >= 0):
        raise ValueError(f"kinematic arm: position_gain ({position_gain}) must be >= 0")
    eye, zero = np.eye(nq), np.zeros((nq, nq))
    G = np.linalg.inv(T)
    continuous = LinearSystem(
        A=np.block([[zero, eye], [-k * G, -G]]),
        B=np.block([[zero, zero], [k * G, G]]),
        C=np.eye(2 * nq),
        D=np.zeros((2 * nq, 2 * nq)),
    )
    arm = DiscreteTimeApproximation(continuous, float(time_step))
    arm.configure_default_state(np.concatenate([q0, np.zeros(nq)]))
    return arm


def actuator_lags(plant, q):
    """The PD arm's time-constant matrix ``M(q) / kd`` (s) at configuration ``q``, each
    diagonal entry raised to at least ``MIN_ACTUATOR_LAG_S``: the kinematic arm's ``lag_s``
    (see ``ACTUATOR_LAG``)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.asarray(q, dtype=float))
    T = plant.CalcMassMatrix(context) / PD_GAINS[1]
    return T + np.diag(np.maximum(MIN_ACTUATOR_LAG_S - np.diag(T), 0.0))


def _load(plant, scenario):
    parser = Parser(plant)
    models.configure_parser(parser)
    models.load_workcell(plant, parser=parser)
    gen3 = plant.GetModelInstanceByName(models.GEN3_MODEL_NAME)
    add_obstacles(plant, scenario.obstacles, static_only=True)
    return gen3


def kinematic_time_step(scenario):
    """The kinematic arm's sample period (s): the longest period whose grid holds every
    control tick and every camera frame (1/300 s for 100 Hz control and 30 Hz frames), so
    each of them reads the arm's exact state; ``PLANT_TIME_STEP_S`` if that grid would be finer.
    """
    rates = [Fraction(scenario.control_rate_hz).limit_denominator(1000)]
    if scenario.perception.mode in ("camera", "rendered"):
        rates.append(Fraction(scenario.perception.frame_rate_hz).limit_denominator(1000))
    # The least common multiple of rational rates: lcm of numerators over gcd of denominators.
    numerator = math.lcm(*(r.numerator for r in rates))
    denominator = math.gcd(*(r.denominator for r in rates))
    grid_hz = numerator / denominator
    return PLANT_TIME_STEP_S if grid_hz > 1.0 / PLANT_TIME_STEP_S else 1.0 / grid_hz


def make_arm_model(scenario, *, plant_mode=None, scene_graph=None):
    """The arm's model alone, as a controller in another process sees it: a finalized
    MultibodyPlant (not in a diagram, never stepped) of the work cell's arm and static
    obstacles at the scenario's start, with the time step the work cell's arm has in mode
    ``plant_mode`` (default ``scenario.robot.plant``); returns (plant, the Gen3 instance).
    With ``scene_graph`` the plant registers its geometry there (place it with a
    ``MultibodyPositionToGeometryPose``)."""
    mode = scenario.robot.plant if plant_mode is None else plant_mode
    if mode not in PLANT_MODES:
        raise ValueError(f"robot.plant ({mode!r}) must be one of {PLANT_MODES}")
    plant = MultibodyPlant(
        time_step=PLANT_TIME_STEP_S if mode == "dynamic" else kinematic_time_step(scenario))
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    gen3 = _load(plant, scenario)
    plant.Finalize()
    plant.SetDefaultPositions(gen3, np.asarray(scenario.robot.initial_q, dtype=float))
    return plant, gen3


def add_work_cell(builder, scenario, *, plant_mode=None, lag_s=None, time_step=None):
    """Adds the work cell (arm at the scenario's start, obstacles) and its SceneGraph to
    ``builder``; returns a ``WorkCell``.

    ``plant_mode`` (default: ``scenario.robot.plant``) is ``"dynamic"`` or ``"kinematic"``
    (see the module docstring); ``lag_s`` (default: ``actuator_lags`` at the start pose) and
    ``time_step`` (default: ``kinematic_time_step(scenario)``) are the kinematic arm's
    time-constant matrix and sample period (s). The kinematic plant's ``time_step()`` is that
    period, so the methods' joint interpolator samples on the same grid (and adds no event of
    its own).
    """
    mode = scenario.robot.plant if plant_mode is None else plant_mode
    if mode not in PLANT_MODES:
        raise ValueError(f"robot.plant ({mode!r}) must be one of {PLANT_MODES}")
    q0 = np.asarray(scenario.robot.initial_q, dtype=float)
    if mode == "dynamic":
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=PLANT_TIME_STEP_S)
        gen3 = _load(plant, scenario)
        plant.set_gravity_enabled(gen3, False)
        kp, kd = PD_GAINS
        for index in plant.GetJointActuatorIndices():
            plant.get_joint_actuator(index).set_controller_gains(PdControllerGains(p=kp, d=kd))
        plant.Finalize()
        plant.SetDefaultPositions(gen3, q0)
        return WorkCell(
            plant=plant,
            scene_graph=scene_graph,
            model_instance=gen3,
            state_output=plant.get_state_output_port(gen3),
            desired_state_input=plant.get_desired_state_input_port(gen3),
            mode=mode,
        )

    # Kinematic: the plant is outside the diagram (never stepped); only its kinematics and
    # geometry are used.
    h = kinematic_time_step(scenario) if time_step is None else float(time_step)
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = MultibodyPlant(time_step=h)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    gen3 = _load(plant, scenario)
    plant.Finalize()
    plant.SetDefaultPositions(gen3, q0)
    if plant.num_positions() != len(q0) or plant.num_velocities() != len(q0):
        raise ValueError("kinematic arm: the plant must have only the arm's joints")
    if lag_s is None:
        lag_s = actuator_lags(plant, q0)
    arm = builder.AddNamedSystem(
        "kinematic_arm", make_kinematic_arm(initial_q=q0, time_step=h, lag_s=lag_s)
    )
    to_pose = builder.AddNamedSystem(
        "arm_geometry_pose", MultibodyPositionToGeometryPose(plant, input_multibody_state=True)
    )
    builder.Connect(arm.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id())
    )
    return WorkCell(
        plant=plant,
        scene_graph=scene_graph,
        model_instance=gen3,
        state_output=arm.get_output_port(),
        desired_state_input=arm.get_input_port(),
        mode=mode,
        arm=arm,
    )
