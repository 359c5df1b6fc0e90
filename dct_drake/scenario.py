"""Scenarios: one tracking trial described in YAML, loaded into typed dataclasses.

Modelled on Drake's ``examples/hardware_sim``: the schema is a tree of
``@dataclass(kw_only=True)`` classes read by ``yaml_load_typed``, a YAML overlay string can
override any field (handy for smoke tests and sweeps), and ``yaml_dump_typed`` writes the
effective scenario back out.

Conventions (units are SI unless a field name says otherwise, e.g. ``_deg``):

- World frame W: the robot base frame; +z up. The table top is the plane z = 0.
- Target frame T: at the centre of the target box, axes along its edges. A box of height h
  resting on the table therefore has its origin at z = h/2 (0.03 m for the 6 cm box).
- Poses are ``pydrake.common.schema.Transform`` written as
  ``{translation: [x, y, z], rotation: !Rpy {deg: [r, p, y]}}``.
- ``grasp_offset`` is X_TG, the grasp frame G (the controlled gripper frame at the grasp) in
  the target frame.
- Target motion segments are superposed (see ``dct_drake.target_motion``); an untagged motion
  entry is read as ``!Translate``, the first alternative of the variant, as Drake does.

As in hardware_sim, a section that configures a component is the component's own parameter
dataclass (``dct: DctParams``, ``perception.intrinsics: CameraIntrinsics``,
``perception.noise: CameraNoise``, ``perception.learned_keypoints: LearnedKeypointNoise``),
handed to the component as it is; its range rows live beside it and are applied here under
the section's name (``validation.Section``).

Any field can be overridden from the command line, ``--override KEY=VALUE`` with a dotted
field path (``override_yaml`` turns it into an overlay): ``dct-drake run`` applies it to the
file, ``dct-drake bench`` to every trial as a variant step (``("set", KEY, VALUE)``, stored
apart from the base trials). For example the wrist camera's hand-eye calibration error,
``perception.noise.extrinsic_bias_position_m=0.003`` and
``perception.noise.extrinsic_bias_angle_rad=0.0175`` (3 mm and 1 degree, in directions drawn
once per trial from its seed; ``camera.extrinsic_bias``), runs a table with the camera pose
the perception believes off the true one. Both default to null, no error, which the dump
leaves out: the digests of the scenarios without them stay as they were.
"""

import collections.abc
import dataclasses as dc
import hashlib
import math
from pathlib import Path
import typing

import numpy as np
import yaml

from pydrake.common.schema import Transform
from pydrake.common.yaml import (
    yaml_dump,
    yaml_dump_typed,
    yaml_load_typed,
)

from dct_drake.camera import (
    CAMERA_INTRINSICS_RANGES,
    CAMERA_NOISE_RANGES,
    LEARNED_KEYPOINT_NOISE_RANGES,
    CameraIntrinsics,
    CameraNoise,
    LearnedKeypointNoise,
)
from dct_drake.demos import DEMO_RANGES, DemonstrationError, load_demonstration
from dct_drake.estimators import ESTIMATORS
from dct_drake.metrics import GRASP_HOLD_S
from dct_drake.models import gen3_joint_limits
from dct_drake.motion_segments import (  # noqa: F401 (the schema's segment types)
    MotionSegment,
    Rotate,
    Sine,
    Step,
    Translate,
    scaled_segment,
    segment_end_s,
)
from dct_drake.obstacle_coupling import CouplingParams
from dct_drake.primitive import DCT_PARAMS_RANGES, DctParams
from dct_drake.suite import SCENARIO_CATEGORIES
from dct_drake.target_motion import TargetMotion
from dct_drake.validation import (
    MAX_SCENARIO_BYTES,
    MAX_SEED,
    Bound,
    Choice,
    InputError,
    Rule,
    Section,
    check_table,
    check_yaml_text,
    load_yaml_raw,
    one_line,
    ranges_markdown,
    read_text_file,
    show,
    yaml_error_message,
)


class ScenarioError(InputError):
    """A scenario file is malformed or holds a bad value. The message (one line) names the
    file, the field and the allowed range."""


def _zeros3():
    return np.zeros(3)


def _top_down_grasp() -> Transform:
    X_TG = Transform(translation=[0.0, 0.0, 0.10])
    X_TG.set_rotation_rpy_deg([180.0, 0.0, 0.0])
    return X_TG


# --- The scenario tree. ---------------------------------------------------------------------


@dc.dataclass(kw_only=True)
class RobotConfig:
    """The arm's start and its speed cap."""

    initial_q: np.ndarray = dc.field(
        default_factory=lambda: np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])
    )
    """Joint positions at t = 0 (rad), joints 1..7 of the Gen3."""
    max_joint_speed: float = math.pi / 3
    """Cap on every joint speed (rad/s); the paper uses pi/3."""
    plant: str = "dynamic"
    """Arm model: "dynamic" (1 ms MultibodyPlant, PD actuators) or "kinematic" (the commanded
    joint velocity through a first-order lag; see ``dct_drake.work_cell``)."""
    commander: str = "drake"
    """The commander every method's twist goes through: "drake" (Drake's
    ``DifferentialInverseKinematicsSystem``, least squares with a collision constraint;
    ``systems.drake_diff_ik``) or "legacy" (Drake's ``DoDifferentialInverseKinematics``,
    exact direction, in an acceleration window, which stops when no velocity in the window
    has that direction; ``systems.diff_ik``; the default until the switch recorded in
    ``experiments/twist-shrinkage-dev``)."""


@dc.dataclass(kw_only=True)
class MotionRandomization:
    """Per-attempt variation of the scripted disturbance, drawn from the trial seed.

    Each draw is uniform in [-value, +value]; all zeros (the default) replays the script as
    written. The same seed gives the same variation for every method.
    """

    speed_scale: float = 0.0
    """Relative change of every segment's speed, amplitude and step (e.g. 0.2 = +-20 %)."""
    time_shift_s: float = 0.0
    """Shift of every segment's timing (s); segments never start before 0."""
    initial_offset_m: float = 0.0
    """Offset of the initial target position along world x and y (m)."""
    initial_yaw_deg: float = 0.0
    """Change of the initial target yaw (deg)."""


@dc.dataclass(kw_only=True)
class TargetConfig:
    """The scripted target: a box that moves by superposed motion segments."""

    initial_pose: Transform = dc.field(
        default_factory=lambda: Transform(translation=[0.60, 0.0, 0.03])
    )
    """X_WT at t = 0."""
    size: np.ndarray = dc.field(default_factory=lambda: np.full(3, 0.06))
    """Box edge lengths along the target axes (m)."""
    motion: typing.List[MotionSegment] = dc.field(default_factory=list)
    randomization: MotionRandomization = dc.field(default_factory=MotionRandomization)


@dc.dataclass(kw_only=True)
class ObstacleConfig:
    """A static box in the work cell."""

    name: str = ""
    size: np.ndarray = dc.field(default_factory=lambda: np.full(3, 0.1))
    """Box edge lengths (m)."""
    pose: Transform = dc.field(default_factory=Transform)
    """X_WO of the box centre."""
    motion: typing.List[MotionSegment] = dc.field(default_factory=list)
    """Superposed motion segments, as the target's (``dct_drake.target_motion``), about the
    box centre; empty (the default): a static box welded to the world."""
    randomization: MotionRandomization = dc.field(default_factory=MotionRandomization)
    """Per-attempt variation of ``motion`` (``dct_drake.obstacles``), its own draws."""


@dc.dataclass(kw_only=True)
class SuccessConfig:
    """When a trial counts as a grasp."""

    position_tolerance_m: float = 0.010
    """Grasp position tolerance (m); the paper's +-10 mm."""
    orientation_tolerance: float = 0.05
    """Bound on APE = |R_e^-1 R - I|_F (dimensionless)."""
    grasp_hold_s: float = GRASP_HOLD_S
    """How long (s) the gripper must stay within both tolerances before the end of the trial
    for the grasp to close (``dct_drake.metrics.GRASP_HOLD_S``)."""


@dc.dataclass(kw_only=True)
class GoalFilterConfig:
    """The noise model of the shared goal filter (``estimator: filtered``;
    ``dct_drake.systems.goal_estimation``), the same for every method that reads it."""

    correlated_noise: bool = True
    """The filter estimates the time correlation of the measurement noise
    (``goal_filter.NoiseCorrelationEstimator``) and averages a target at rest accordingly;
    False: it treats the noise as white (method ``dct-white-noise-filter``)."""
    maneuver_agreement: bool = True
    """The filter takes two gated frames in a row for a maneuver (a step) only when they
    agree with each other; two disagreeing ones are outliers (a detector's bad frames).
    False: any two in a row (method ``dct-any-maneuver``)."""
    disagreement_frames: int = 5
    """The filter restarts its at-rest model when the two models disagree on this many
    frames in a row (``GoalFilter``): a heavy-tailed frame pulls the agile model away for a
    frame or two, a motion keeps it away. 1: on every disagreeing frame (method
    ``dct-restart-each-frame``)."""
    min_steady_frames: int = 30
    """Frames (30 Hz) the at-rest model must have taken since its last restart before its
    estimate is the filter's output again (``GoalFilter``); until then the agile model's
    is."""
    twist_shrinkage: bool = True
    """True (default): the twist every method reads is the estimate's, each component scaled
    by v^2 / (v^2 + sigma_v^2) (``GoalEstimate.shrunk_twist``), so that a method feeding it
    forward does not feed the detector's noise (``experiments/twist-shrinkage-dev``). False:
    the estimate's twist, as in the records before the switch."""


@dc.dataclass(kw_only=True)
class BaselineGains:
    """The baselines' tuned parameters, in the scenario so that a sweep can set them
    (``--override baselines.pbvs_gain=6``) as it sets ``dct_tracker:``'s. The defaults were
    chosen on dev seeds for the drake commander by ``benchmarks/tune_methods.py`` with one
    rule for every method (``experiments/commander-retuned-dev/choice_drake.md``; the first
    round, for the legacy commander: ``experiments/tuning-dev/``, 8, 2, 5 and 0.1)."""

    pbvs_gain: float = 4.0
    """lambda (1/s) of ``pbvs``."""
    pbvs_ff_gain: float = 1.0
    """lambda (1/s) of ``pbvs-ff``."""
    ibvs_gain: float = 2.5
    """lambda (1/s) of ``ibvs``'s feature-residual law."""
    predictive_smoothness: float = 0.5
    """``predictive``'s weight on |V_k - V_k-1|^2 against |e_k|^2 (m, rad)."""
    predictive_terminal_weight: float = 5.0
    """``predictive``'s weight of the horizon's last error."""
    global_plan_servo_gain: float = 8.0
    """lambda (1/s) of ``global-plan``'s servo phase."""
    global_plan_replan_hold_s: float = 0.1
    """How long (s) a deviation must hold before ``global-plan`` replans."""


@dc.dataclass(kw_only=True)
class DctTrackerConfig:
    """Our tracker's improvements over the paper's DCT (method ``dct``; ``dct-paper`` ignores
    this section). Each can be switched off, which is what the ablation methods do.

    A section of its own, beside ``dct:`` (the primitive's own ``DctParams``).
    """

    feedforward: bool = True
    """Command the control point's own velocity plus ``feedback_gain`` times the remaining
    error; False: the paper's law (the step to the control point in one tick)."""
    feedback_gain: float = 10.0
    """Gain (1/s) of the feedback on the control point; a gain above the control rate is
    clamped to it (the paper's law, the step to the control point in one tick). Chosen on dev
    seeds with the baselines' gains (``experiments/tuning-dev/``)."""
    control_point_velocity: bool = False
    """With ``feedforward``: whether the law adds the control point's velocity (the path's
    own and what the goal's estimated motion adds) to the feedback. False (default): the
    feedback alone at ``feedback_gain``, which low-passes the noise the goal estimate puts
    into the re-rolled path at that gain; both terms of the velocity carry that noise, and
    the drake commander passes it on (``experiments/dct-jitter-dev``). True: the law of the
    records before the switch to the drake commander (``experiments/twist-shrinkage-dev``)."""
    feedforward_max_linear_acceleration: float = 0.0
    """With the feed-forward: its linear part may change by at most this (m/s^2) per second
    (``control_laws.TwistRateLimiter``; the feedback is not limited); 0 (default): no
    limit. Method ``dct-ff-rate-limit`` sets 3."""
    feedforward_max_angular_acceleration: float = 0.0
    """The same for the angular part (rad/s^2); ``dct-ff-rate-limit`` sets 6."""
    time_optimal: bool = True
    """Choose eta each tick, the fastest within the joint speed cap
    (``dct_drake.time_scaling``); False: the fixed ``dct.eta``."""
    eta_min: float = 0.1
    """Smallest (fastest) time scale the choice may take."""
    eta_max: float = 4.0
    """Largest (slowest) time scale the choice may take. Large values are needed: the spring
    takes up a goal offset from the demonstration in about 0.5 s of rollout time, so a start
    orientation far from the demonstration's turns the wrist fast at the start."""
    joint_speed_margin: float = 0.9
    """Fraction of the joint speed cap that the time scaling plans for."""
    eta_hold_ticks: int = 0
    """A faster eta is taken only once the per-tick choice asked for one this many ticks in a
    row (a slower one at once); 0 (default): at once, as the choice says."""
    eta_confident_sigma_m: typing.Optional[float] = None
    """While the goal estimate's position standard deviation (its largest axis, m; the shared
    estimator's ``sigma_WGoal``) is above this, eta is not made faster (a slower one is
    taken at once): the estimate is least sure exactly where it is furthest off, and a
    faster eta there chases its error. Unset or 0 (default): off. Needs the filtered
    estimator. (Unset, the dump leaves it out, so the digests that key stored sweep trials
    do not change.)"""
    eta_confident_radius_m: typing.Optional[float] = None
    """With ``eta_confident_sigma_m``: hold eta back only while the gripper is within this
    distance (m) of the goal estimate, where the estimate's error can push it out of the band;
    unset or 0 (default): at any distance."""
    max_lag_m: float = 0.03
    """While the gripper lags its control point by more than this (m; weighted SE(3)
    distance), the time scaling only slows down: the feedback must not cut the corner of a
    demonstrated detour."""
    rotation_weight: float = 0.0
    """Length scale (m/rad) of the orientation in the rule's SE(3) distance; 0 (default): the
    paper's position-only distance. 0.1 m/rad (method ``dct-se3-rule``) counts 10 degrees as
    17 mm; measured, it was slower on mixed_disturbance and lost the target on obstacle_arc
    (it advances the point along the early wrist turn while the position still climbs)."""
    obstacle_coupling: bool = True
    """Add the obstacle coupling term (``dct_drake.obstacle_coupling``) to the control point
    for the scenario's moving obstacles; False (method ``dct-no-coupling``): none. Static
    obstacles are left to the demonstration's shape, as before."""
    resting_detour: bool = True
    """With the coupling: go over a moving obstacle that has come to rest across the way
    (``obstacle_coupling.resting_detour``); False (method ``dct-no-detour``): the potential
    field alone, which holds the gripper at the box's face."""
    detour_margin_m: float = CouplingParams.detour_margin_m
    """Clearance (m) the detour keeps the grasp frame from a resting box's faces
    (``obstacle_coupling.CouplingParams.detour_margin_m``)."""

PLANT_MODES = ("dynamic", "kinematic")
COMMANDERS = ("legacy", "drake")


PERCEPTION_MODES = ("camera", "ground_truth", "rendered")
FAULT_KINDS = ("nan", "too_few", "collinear", "jump", "stale", "blackout")


@dc.dataclass(kw_only=True)
class PerceptionFault:
    """A window in which every delivered camera frame is corrupted, to test the safeguards.

    ``kind``: "nan" (non-finite keypoints and pose), "too_few" (2 keypoints left),
    "collinear" (keypoints on a line), "jump" (target 0.5 m farther along the view),
    "stale" (an old frame delivered again), "blackout" (no frame at all).
    """

    kind: str = "blackout"
    t_start: float = 0.0
    t_end: float = 0.0


PERCEPTION_PROFILES = ("marker", "learned_keypoints")


OCCLUDER_FRAMES = ("world", "target")


@dc.dataclass(kw_only=True)
class OccluderConfig:
    """A box only the rendered camera sees (no collision): something in the line of sight
    that the arm does not touch, or, fixed to the target, a label or tape over part of it."""

    size: np.ndarray = dc.field(default_factory=lambda: np.array([0.02, 0.02, 0.02]))
    """Box edge lengths (m)."""
    pose: Transform = dc.field(default_factory=Transform)
    """Pose of the box centre in ``frame``."""
    frame: str = "world"
    """"world" (fixed in the work cell) or "target" (moves with the target box)."""
    rgba: np.ndarray = dc.field(default_factory=lambda: np.array([0.35, 0.35, 0.38, 1.0]))
    """Colour (0..1)."""


@dc.dataclass(kw_only=True)
class RenderedCameraConfig:
    """What changes the rendered image (``perception.mode: rendered``; see
    ``dct_drake.rendering``). The target box carries one ArUco marker per face."""

    light_intensity: float = 1.0
    """Intensity of the key light, a directional light fixed in the world (1 = full)."""
    light_color: np.ndarray = dc.field(default_factory=lambda: np.ones(3))
    """Colour of the key and fill lights (r, g, b in 0..1)."""
    light_direction: np.ndarray = dc.field(default_factory=lambda: np.array([0.3, 0.2, -1.0]))
    """Direction the key light travels, world axes (normalised; -z shines down)."""
    fill_intensity: float = 0.4
    """Intensity of a fill light travelling along the camera's optical axis (a headlight)."""
    ambient_intensity: float = 0.25
    """Light from every side (six weak directional lights along the world axes, of this
    intensity each), standing in for the room's indirect light: without it a face turned
    from both the key and the fill light renders black (measured: the side face the camera
    sees at the grasp, which then carries the only whole markers)."""
    background_color: np.ndarray = dc.field(
        default_factory=lambda: np.array([0.8, 0.898, 1.0]))
    """Colour where nothing is seen (r, g, b in 0..1)."""
    shadows: bool = False
    """Let the key light cast shadows (VTK shadow map)."""
    exposure_gain: float = 1.0
    """Gain on the rendered image before 8-bit clipping: > 1 over-exposes (white faces
    saturate), < 1 under-exposes."""
    image_noise_std: float = 2.0
    """Sensor read noise added before the gain (grey levels of 255, standard deviation)."""
    depth_image: bool = False
    """Also render depth and read the keypoints' depth from it (with the stereo noise of
    ``depth_subpixel_px``); False: each face's depth from its own marker's pose (monocular),
    which saves the depth render."""
    marker_grid: int = 3
    """Markers per face edge: each face carries grid x grid ArUco markers. At the grasp the
    wrist camera sees only the far third of the top face: 3 keeps a row of markers whole
    there (with 2 the mixed-disturbance trial lost the target in the last centimetres)."""
    marker_fraction: float = 0.8
    """Side of each marker over its grid cell's shorter edge (the rest is white margin)."""
    textured_table: bool = False
    """Cover the table top with a wood-like texture."""
    clutter_boxes: int = 0
    """Textured boxes on the table around the target's start (camera-only geometry)."""
    clutter_radius_m: float = 0.25
    """Farthest distance of a clutter box from the target's start (m)."""
    clutter_seed: int = 0
    """Seed of the clutter layout and textures (the same for every trial of a scenario)."""
    occluders: typing.List[OccluderConfig] = dc.field(default_factory=list)
    """Camera-only boxes that can hide part of the target."""
    save_frames: bool = True
    """Keep camera frames (the first, one at each detection loss, the last) with the
    detected markers drawn; ``dct-drake run`` writes them as PNGs into the trial's folder."""


@dc.dataclass(kw_only=True)
class PerceptionConfig:
    """How the controller sees the target: the simulated wrist camera, or ground truth.

    Defaults are paper-like: the Kinova vision module's 640x480 colour calibration, 0.5 px
    pixel noise, a D400-class depth error growing with the square of range, 30 Hz frames
    delivered 30 ms late. The camera is the arm's ``camera_color_frame``. The camera's
    parameters are the camera model's own dataclasses (``dct_drake.camera``), which the
    camera is built with as they are.
    """

    mode: str = "camera"
    """"camera" (simulated wrist camera + PnP, the default) or "ground_truth" (the true
    target pose and keypoints, no delay), or "rendered" (Drake's RgbdSensor renders the
    work cell, ArUco markers on the box are detected and PnP solved on them; ``rendered``)."""
    intrinsics: CameraIntrinsics = dc.field(default_factory=CameraIntrinsics)
    """Image size, focal lengths and principal point (px) of the colour stream."""
    noise: CameraNoise = dc.field(default_factory=CameraNoise)
    """Pixel and depth noise, frame dropouts, keypoint outliers and the hand-eye calibration
    error (``extrinsic_bias_position_m``, ``extrinsic_bias_angle_rad``: a fixed error of the
    camera pose the perception composes its measurements with, drawn once per trial); the
    rendered camera takes only the depth model, the dropouts and the calibration error from
    it (its pixels come from the image). Ground truth has no camera, hence no error."""
    frame_rate_hz: float = 30.0
    """Frames captured per second (Hz)."""
    latency_s: float = 0.030
    """Delay from capture to delivery (s)."""
    min_depth_m: float = 0.07
    """Points closer than this are not measured (m)."""
    lost_timeout_s: float = 0.5
    """Without a valid frame for this long the target is lost and the arm ramps to rest (s)."""
    max_target_speed_m_s: float = 0.5
    """Fastest plausible target (m/s): a jump between accepted frames beyond twice what this
    speed allows (plus 1 cm) is rejected."""
    faults: typing.List[PerceptionFault] = dc.field(default_factory=list)
    """Injected measurement faults (none by default)."""
    profile: str = "marker"
    """Detector error model: "marker" (the noise above only) or "learned_keypoints" (plus
    the time-correlated errors, misses, swaps and confidence of ``learned_keypoints``)."""
    learned_keypoints: LearnedKeypointNoise = dc.field(default_factory=LearnedKeypointNoise)
    """The detector errors used with ``profile: learned_keypoints`` (its defaults and their
    sources: ``camera.LearnedKeypointNoise``)."""
    rendered: typing.Optional[RenderedCameraConfig] = None
    """Used with ``mode: rendered``: lights, exposure, clutter, occluders; None (not written)
    means the defaults (``rendered_config``), so other scenarios' dumps stay as they were."""

    @property
    def rendered_config(self) -> RenderedCameraConfig:
        """``rendered``, or the default settings when it is not given."""
        return self.rendered if self.rendered is not None else RenderedCameraConfig()


@dc.dataclass(kw_only=True)
class Scenario:
    """Everything that defines one trial, apart from the method under test."""

    name: str = ""
    description: str = ""
    category: str = ""
    """Which of the paper's conditions the scenario stands for (translation, rotation, mixed,
    illumination, background; obstacle for the ablation; perception); informational, used to
    group results."""
    method: str = "dct"
    """The method ``dct-drake run`` uses when no ``--method`` is given."""
    duration_s: float = 15.0
    """Simulated time (s)."""
    control_rate_hz: float = 100.0
    seed: int = 0
    """Seed for every random draw of the trial (noise, perception)."""
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    target: TargetConfig = dc.field(default_factory=TargetConfig)
    grasp_offset: Transform = dc.field(default_factory=_top_down_grasp)
    """X_TG, the grasp frame in the target frame. Default: 10 cm above the target origin,
    gripper z pointing down (world -z for an upright target)."""
    demonstration: str = ""
    """Demonstration CSV. Relative paths are taken relative to the scenario file;
    ``load_scenario`` rewrites the field to the resolved absolute path."""
    obstacles: typing.List[ObstacleConfig] = dc.field(default_factory=list)
    success: SuccessConfig = dc.field(default_factory=SuccessConfig)
    dct: DctParams = dc.field(default_factory=DctParams)
    """The primitive's parameters (``dct_drake.primitive.DctParams``)."""
    dct_tracker: DctTrackerConfig = dc.field(default_factory=DctTrackerConfig)
    perception: PerceptionConfig = dc.field(default_factory=PerceptionConfig)
    estimator: typing.Optional[str] = None
    """The goal estimate every method reads (``dct_drake.systems.goal_estimation``):
    ``filtered`` (the shared SE(3) filter, latency-compensated) or ``raw`` (the held perceived
    goal). Unset: each method's own (its spec's ``estimator``; ``filtered`` for all but the
    paper's version, ``dct-paper``, and ``dct-no-filter``). Set (here or ``--estimator``): the
    same for every method of the trial."""
    goal_filter: GoalFilterConfig = dc.field(default_factory=GoalFilterConfig)
    baselines: BaselineGains = dc.field(default_factory=BaselineGains)

    @property
    def demonstration_path(self) -> Path:
        """The demonstration CSV as a Path (absolute after ``load_scenario``)."""
        return Path(self.demonstration)


NUM_JOINTS = 7


def disturbance_end_s(scenario: Scenario) -> float:
    """End of the last target motion segment (s); 0 for a static target."""
    return max((segment_end_s(s) for s in scenario.target.motion), default=0.0)


def scenario_to_yaml(scenario: Scenario) -> str:
    """The scenario as YAML text that ``load_scenario`` reads back to equal values."""
    return yaml_dump_typed(scenario)


def scenario_digest(scenario: Scenario) -> str:
    """A short digest (16 hex digits) of the scenario's typed YAML dump: equal scenarios have
    equal digests (the sweep keys its stored trials by it). The demonstration enters by its
    file's content, not its path (``load_scenario`` makes that absolute): a store resumes from
    a checkout in another folder, and a changed demonstration is a changed scenario."""
    demo = scenario.demonstration_path
    if scenario.demonstration and demo.is_file():
        content = hashlib.sha256(demo.read_bytes()).hexdigest()
        scenario = dc.replace(scenario, demonstration=f"sha256:{content}")
    return hashlib.sha256(yaml_dump_typed(scenario).encode()).hexdigest()[:16]


def with_plant(scenario: Scenario, mode: str | None) -> Scenario:
    """A copy of ``scenario`` with ``robot.plant = mode`` (``scenario`` itself if mode is None);
    raises ScenarioError for a mode not in ``PLANT_MODES``."""
    if mode is None:
        return scenario
    if mode not in PLANT_MODES:
        raise ScenarioError(f"plant ({mode!r}) must be one of {PLANT_MODES}")
    return dc.replace(scenario, robot=dc.replace(scenario.robot, plant=mode))


def with_commander(scenario: Scenario, commander: str | None) -> Scenario:
    """A copy of ``scenario`` with ``robot.commander = commander`` (``scenario`` itself if
    None); raises ScenarioError for a name not in ``COMMANDERS``."""
    if commander is None:
        return scenario
    if commander not in COMMANDERS:
        raise ScenarioError(f"commander ({commander!r}) must be one of {COMMANDERS}")
    return dc.replace(scenario, robot=dc.replace(scenario.robot, commander=commander))


def with_profile(scenario: Scenario, profile: str | None) -> Scenario:
    """A copy of ``scenario`` with ``perception.profile = profile`` (``scenario`` itself if
    profile is None); raises ScenarioError for a profile not in ``PERCEPTION_PROFILES``."""
    if profile is None:
        return scenario
    if profile not in PERCEPTION_PROFILES:
        raise ScenarioError(f"profile ({profile!r}) must be one of {PERCEPTION_PROFILES}")
    return dc.replace(scenario, perception=dc.replace(scenario.perception, profile=profile))


def override_yaml(assignments) -> str:
    """The YAML overlay of ``KEY=VALUE`` assignments (``--override``): each KEY a dotted field
    path, each VALUE YAML (a number, a name, a list), e.g.
    ``perception.noise.extrinsic_bias_position_m=0.003`` gives
    ``{perception: {noise: {extrinsic_bias_position_m: 0.003}}}``. Raises ScenarioError for a
    malformed assignment; the fields and values are checked where the overlay is applied."""
    tree = {}
    for assignment in assignments:
        key, sep, value = str(assignment).partition("=")
        path = key.strip().split(".")
        if not sep or not all(part.strip() for part in path):
            raise ScenarioError(f"override {show(assignment)}: must be KEY=VALUE with KEY a "
                                "dotted field path, e.g. perception.noise.dropout_rate=0.1")
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError as e:
            raise ScenarioError(f"override {show(assignment)}: the value is not YAML: "
                                f"{yaml_error_message(e)}") from None
        node = tree
        for part in path[:-1]:
            node = node.setdefault(part.strip(), {})
            if not isinstance(node, dict):
                raise ScenarioError(f"override {show(assignment)}: {key} is inside a value set "
                                    "by another override")
        if isinstance(node.get(path[-1].strip()), dict):
            raise ScenarioError(f"override {show(assignment)}: another override sets a field "
                                f"inside {key}")
        node[path[-1].strip()] = parsed
    return yaml.safe_dump(tree, default_flow_style=True, width=math.inf).strip()


def with_overrides(scenario: Scenario, overrides: str, *, where="overrides",
                   method_names=None) -> Scenario:
    """A copy of a loaded ``scenario`` with the YAML overlay ``overrides`` applied, as
    ``load_scenario(overrides=)`` applies it to the file, and checked again; raises
    ScenarioError naming ``where`` and the field."""
    changed = _load_typed(where=where, text=overrides, defaults=scenario)
    validate_scenario(changed, where=where, method_names=method_names)
    return changed


def load_scenario(path, *, overrides: str | None = None, method_names=None) -> Scenario:
    """Loads and validates the scenario in ``path``.

    ``overrides`` is an optional YAML overlay applied on top of the file (as in Drake's
    hardware_sim), e.g. ``"duration_s: 2.0"``; lists given there replace the file's lists.
    ``method_names``, when given (the method registry's names, passed in as data by the
    caller), are the allowed values of ``method``; else only its form is checked.
    Raises ScenarioError naming the file and the field on any unknown field, wrong type or
    bad value, including a bad demonstration file. Every check runs before anything is built:
    the raw text (size, UTF-8), the YAML events (syntax, duplicate keys, alias expansion,
    depth), the raw structure against the schema (types, shapes, NaN/inf), then the typed
    values against ``SCENARIO_RANGES`` and the demonstration (``dct_drake.demos``).
    """
    path = Path(path)
    text = read_text_file(path, what="scenario", max_bytes=MAX_SCENARIO_BYTES,
                          error=ScenarioError)
    scenario = _load_typed(where=str(path), text=text)
    if overrides:
        where = f"{path} (overrides)"
        if len(overrides.encode()) > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{where}: more than {MAX_SCENARIO_BYTES} bytes")
        scenario = _load_typed(where=where, text=overrides, defaults=scenario)
    if scenario.demonstration:
        demo = Path(scenario.demonstration)
        if not demo.is_absolute():
            demo = path.resolve().parent / demo
        scenario.demonstration = str(demo)
    validate_scenario(scenario, where=path, method_names=method_names)
    return scenario


_LOAD_ERRORS = (RuntimeError, ValueError, TypeError, AssertionError)


def _load_typed(*, where, text, defaults=None) -> Scenario:
    check_yaml_text(text, where=where, error=ScenarioError)
    try:
        # Keeping "_" keys: Drake's own dropping of them assumes every root key is text.
        raw = load_yaml_raw(text)
    except yaml.YAMLError as e:  # A tag on a scalar, a bad merge key, ...
        raise ScenarioError(f"{where}: {yaml_error_message(e)}") from None
    if raw is None:
        # An empty document sets nothing.
        raw, text = {}, "{}"
    if isinstance(raw, dict):
        for key in raw:
            if not isinstance(key, str):
                raise ScenarioError(f"{where}: {show(key)}: a field name must be text")
        # Drake ignores root keys starting with "_" (anchors, templates).
        raw = {k: v for k, v in raw.items() if not k.startswith("_")}
    _check_raw(Scenario, raw, "", lambda field, problem: _raise(where, field, problem))
    try:
        return yaml_load_typed(schema=Scenario, data=text, defaults=defaults)
    except _LOAD_ERRORS as e:
        # yaml_load_typed names neither the file nor, for some errors, the field.
        field = _locate_error(Scenario, raw)
        prefix = f"{where}: {field}:" if field else f"{where}:"
        raise ScenarioError(f"{prefix} {_short_message(e)}") from None


def _raise(where, field, problem):
    raise ScenarioError(f"{where}: {field}: {problem}" if field else f"{where}: {problem}")


# --- The raw YAML against the schema, before the typed loader sees it. ---------------------
# yaml_load_typed fails on a wrong shape with an AssertionError or a pybind11 overload list
# that names no field, and it accepts NaN anywhere; these checks name the field instead.

_POSE_FORM = "{translation: [x, y, z], rotation: !Rpy {deg: [r, p, y]}}"
_ROTATION_TAGS = {"!Rpy": {"deg": 3}, "!AngleAxis": {"angle_deg": 1, "axis": 3},
                  "!Identity": {}}


def _number(raw, field, fail, *, integer=False):
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        fail(field, f"{show(raw)} is not a number")
    try:
        value = int(raw) if integer and not isinstance(raw, float) else float(raw)
    except ValueError:
        fail(field, f"{show(raw)} is not {'a whole number' if integer else 'a number'}")
    if not math.isfinite(value):
        fail(field, f"{show(raw)} is not finite (NaN and infinity are not allowed)")
    if integer and value != int(value):
        fail(field, f"{show(raw)} is not a whole number")


def _numbers(raw, field, fail, n=None):
    if not isinstance(raw, list):
        fail(field, f"{show(raw)} must be a list of {n or 'several'} numbers")
    if n is not None and len(raw) != n:
        fail(field, f"{show(raw)} must have {n} entries")
    for i, item in enumerate(raw):
        _number(item, f"{field}[{i}]", fail)


def _check_transform(raw, field, fail):
    if not isinstance(raw, dict):
        fail(field, f"a pose must be written {_POSE_FORM}, not {show(raw)}")
    unknown = set(raw) - {"base_frame", "translation", "rotation"}
    if unknown:
        fail(f"{field}.{sorted(map(str, unknown))[0]}",
             f"unknown pose field; a pose is written {_POSE_FORM}")
    if "translation" in raw:
        _numbers(raw["translation"], f"{field}.translation", fail, 3)
    if "rotation" in raw:
        rotation = raw["rotation"]
        where = f"{field}.rotation"
        if not isinstance(rotation, dict):
            fail(where, f"a rotation must be written !Rpy {{deg: [r, p, y]}}, not {show(rotation)}")
        tag = rotation.get("_tag", "!Identity" if not rotation else None)
        if tag not in _ROTATION_TAGS:
            fail(where, f"tag {show(tag)} is not allowed; allowed one of "
                        f"{', '.join(_ROTATION_TAGS)} (e.g. !Rpy {{deg: [r, p, y]}})")
        fields = _ROTATION_TAGS[tag]
        for key, value in rotation.items():
            if key == "_tag":
                continue
            if key not in fields:
                fail(f"{where}.{key}", f"unknown field of {tag}; allowed {', '.join(fields)}")
            if fields[key] == 1:
                _number(value, f"{where}.{key}", fail)
            else:
                _numbers(value, f"{where}.{key}", fail, fields[key])


def _check_raw(schema, raw, field, fail):
    """Checks the untyped YAML value ``raw`` against the type ``schema`` (recursively)."""
    origin = typing.get_origin(schema)
    if origin is typing.Union:
        args = [a for a in typing.get_args(schema) if a is not type(None)]
        if raw is None and len(args) < len(typing.get_args(schema)):
            return
        if len(args) == 1:
            return _check_raw(args[0], raw, field, fail)
        item_schema = _variant_schema(schema, raw)
        if item_schema is None:
            fail(field, f"tag {show(raw.get('_tag'))} is not allowed; allowed one of "
                        + ", ".join(f"!{a.__name__}" for a in args))
        return _check_raw(item_schema, _untagged(raw), field, fail)
    if origin in (list, typing.List):
        if not isinstance(raw, list):
            fail(field, f"{show(raw)} must be a list")
        (item_type,) = typing.get_args(schema)
        for i, item in enumerate(raw):
            _check_raw(item_type, item, f"{field}[{i}]", fail)
        return
    if origin in (dict, typing.Dict, collections.abc.Mapping):
        if not isinstance(raw, dict):
            fail(field, f"{show(raw)} must be a mapping {{name: value, ...}}")
        _, value_type = typing.get_args(schema)
        for key, value in raw.items():
            if not isinstance(key, str):
                fail(f"{field}.{key}", "a name must be text")
            _check_raw(value_type, value, f"{field}.{key}", fail)
        return
    if schema is bool:
        if not isinstance(raw, bool):
            fail(field, f"{show(raw)} must be true or false")
        return
    if schema is Transform:
        return _check_transform(raw, field, fail)
    if schema is np.ndarray:
        return _numbers(raw, field, fail)
    if schema in (float, int):
        return _number(raw, field, fail, integer=schema is int)
    if schema is str:
        if not isinstance(raw, str):
            fail(field, f"{show(raw)} must be text")
        return
    if dc.is_dataclass(schema):
        if not isinstance(raw, dict):
            fail(field, f"{show(raw)} must be a mapping {{field: value, ...}}")
        types = {f.name: f.type for f in dc.fields(schema)}
        for key, value in raw.items():
            if key == "_tag":
                continue
            name = f"{field}.{key}" if field else str(key)
            if not isinstance(key, str):
                fail(name, "a field name must be text")
            if key not in types:
                fail(name, f"unknown field; allowed {', '.join(types)}")
            _check_raw(types[key], value, name, fail)


def _short_message(error):
    """The loader's message, without pybind11's listing of overloads."""
    message = str(error)
    if isinstance(error, TypeError) and "incompatible function arguments" in message:
        return "wrong type or size (translations and !Rpy angles take 3 numbers)"
    return one_line(message, 300)


def _locate_error(schema, raw, prefix=""):
    """The dotted path of the deepest YAML entry that ``schema`` does not accept, or None.

    yaml_load_typed raises without the path of the offending entry, so we reload the document
    one entry at a time with the same loader and descend into the first entry that fails.
    """
    if not (dc.is_dataclass(schema) and isinstance(raw, dict)):
        return None
    field_types = {f.name: f.type for f in dc.fields(schema)}
    for key, value in raw.items():
        if key == "_tag":
            continue
        path = f"{prefix}{key}"
        if key not in field_types:
            return path
        try:
            yaml_load_typed(schema=schema, data=yaml_dump({key: value}))
            continue
        except _LOAD_ERRORS:
            pass
        field_type = field_types[key]
        if typing.get_origin(field_type) in (list, typing.List) and isinstance(value, list):
            (item_type,) = typing.get_args(field_type)
            for i, item in enumerate(value):
                item_schema = _variant_schema(item_type, item)
                try:
                    if item_schema is None:
                        raise RuntimeError("unknown tag")
                    yaml_load_typed(schema=item_schema, data=yaml_dump(_untagged(item)))
                except _LOAD_ERRORS:
                    return _locate_error(item_schema, item, f"{path}[{i}].") or f"{path}[{i}]"
            return path
        return _locate_error(field_type, value, f"{path}.") or path
    return None


def _variant_schema(item_type, item):
    """The alternative of a (possibly Union) schema that a tagged YAML item selects."""
    if typing.get_origin(item_type) is not typing.Union:
        return item_type
    choices = typing.get_args(item_type)
    tag = item.get("_tag") if isinstance(item, dict) else None
    if tag is None:
        return choices[0]
    return next((c for c in choices if c.__name__ == tag[1:]), None)


def _untagged(item):
    if isinstance(item, dict):
        return {k: v for k, v in item.items() if k != "_tag"}
    return item


# --- The value ranges. -----------------------------------------------------------------------
# One row per field: the range and why. To add a field, add a row to the table of its section
# (a Bound for a number or vector, a Choice for a name, a Rule for a condition across fields);
# a section that is a component's own dataclass (``dct``, ``perception.noise``, ...) is a
# Section row of the component's table, which lives beside the component and which it checks
# itself with. The documentation's "Input ranges" page is generated from these rows
# (``dct_drake.reference``).

MAX_DURATION_S = 600.0
MIN_CONTROL_TICKS = 10
MAX_CONTROL_TICKS = 60_000
"""At most 600 s at 100 Hz or 60 s at 1 kHz: the loggers keep about 60 numbers a tick."""
MAX_TIME_S = 3600.0
"""Largest time of a motion segment or fault window (s)."""
MAX_MOTION_SEGMENTS = 100
MAX_OBSTACLES = 20
MAX_FAULTS = 50
MAX_OCCLUDERS = 10
WORKSPACE_HALF_WIDTH_M = 1.5
"""Targets and obstacles lie within |x|, |y| <= this and 0 <= z <= this (m); the Gen3 reaches
0.9 m."""
TABLE_TOLERANCE_M = 1e-3
"""How far the target box may dip into the table top (z = 0) (m), for rounding in a file."""
CONTINUOUS_JOINT_LIMIT = 2 * math.pi
"""Range of a continuous joint's start angle (rad): one turn either way."""
_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-")
_METHOD_CHARS = _NAME_CHARS | {":"}


def _check_method_name(s):
    if not s.method or len(s.method) > 200 or not set(s.method) <= _METHOD_CHARS:
        return "method", (f"{show(s.method)} is not a method name; allowed 1-200 of "
                          "A-Z a-z 0-9 _ . - : (a registered name or module:factory)")
    return None


def _check_estimator(s):
    if s.estimator is not None and s.estimator not in ESTIMATORS:
        return "estimator", f"{show(s.estimator)} must be one of {', '.join(ESTIMATORS)} or unset"
    return None


def _method_choice(method_names):
    return Choice("method", tuple(sorted(method_names)),
                  "the registered controllers (`dct-drake run --help`)")


def _check_name(s):
    if not s.name:
        return "name", "must not be empty; allowed 1-80 of A-Z a-z 0-9 _ . -"
    if len(s.name) > 80 or not set(s.name) <= _NAME_CHARS or s.name.startswith("."):
        return "name", (f"{show(s.name)} is not allowed; allowed 1-80 of A-Z a-z 0-9 _ . - not "
                        "starting with '.' (it names the output folder)")
    return None


def _check_ticks(s):
    ticks = s.duration_s * s.control_rate_hz
    if not MIN_CONTROL_TICKS <= ticks <= MAX_CONTROL_TICKS:
        return "duration_s", (f"{show(s.duration_s)} s holds {ticks:.3g} control ticks at "
                              f"{show(s.control_rate_hz)} Hz; allowed {MIN_CONTROL_TICKS} to "
                              f"{MAX_CONTROL_TICKS} ticks (the metrics need samples; the logs "
                              "keep every tick)")
    return None


def _check_initial_q(s):
    q = np.asarray(s.robot.initial_q, dtype=float)
    lower, upper, _ = gen3_joint_limits()
    lower = np.where(np.isfinite(lower), lower, -CONTINUOUS_JOINT_LIMIT)
    upper = np.where(np.isfinite(upper), upper, CONTINUOUS_JOINT_LIMIT)
    if q.shape != lower.shape:
        return "robot.initial_q", f"{show(q)} must have {len(lower)} entries (joints 1..7)"
    for i, (value, lo, hi) in enumerate(zip(q, lower, upper)):
        if not lo <= value <= hi:
            return f"robot.initial_q[{i}]", (
                f"{show(float(value))} rad is out of range; allowed [{lo:.4g}, {hi:.4g}] rad "
                f"(joint_{i + 1}'s URDF position limits)")
    return None


def _initial_q_doc():
    lower, upper, _ = gen3_joint_limits()
    limited = [f"joint_{i + 1} [{lo:g}, {hi:g}]" for i, (lo, hi) in enumerate(zip(lower, upper))
               if np.isfinite(lo) and np.isfinite(hi)]
    continuous = [str(i + 1) for i, lo in enumerate(lower) if not np.isfinite(lo)]
    return (f"{len(lower)} angles (rad) inside the URDF position limits: {', '.join(limited)}; "
            f"continuous joints {', '.join(continuous)} within +-2 pi")


def _max_velocity_limit(_=None):
    return float(np.min(gen3_joint_limits()[2]))


def _pose_translation(X):
    return X.GetDeterministicValue().translation()


def _in_workspace(field, p, *, z_min=-WORKSPACE_HALF_WIDTH_M):
    w = WORKSPACE_HALF_WIDTH_M
    if np.any(np.abs(p[:2]) > w) or not z_min <= p[2] <= w:
        return field, (f"{show(np.round(p, 4))} m is out of range; allowed |x|, |y| <= {w:g} m "
                       f"and {z_min:g} <= z <= {w:g} m (the work cell)")
    return None


def _lowest_corner_z(X_WT, size):
    """z of the lowest corner of a box of edge lengths ``size`` at pose X_WT (m)."""
    R = X_WT.rotation().matrix()
    return X_WT.translation()[2] - 0.5 * np.abs(R[2]) @ np.asarray(size, dtype=float)


def _check_target_path(s):
    """The target box stays above the table top and in the work cell, at t = 0 and over its
    scripted motion (at both ends of the speed randomization): positions sampled at the
    control rate, orientations at 20 Hz."""
    X_WT0 = s.target.initial_pose.GetDeterministicValue()
    problem = _in_workspace("target.initial_pose.translation", X_WT0.translation(), z_min=0.0)
    if problem:
        return problem
    z0 = _lowest_corner_z(X_WT0, s.target.size)
    if z0 < -TABLE_TOLERANCE_M:
        return "target.initial_pose", (
            f"the box's lowest corner is at z = {z0:.4f} m, inside the table; allowed "
            f"z >= 0 (table top), i.e. translation z >= half the box height when upright")
    if not s.target.motion:
        return None
    period = 1.0 / s.control_rate_hz
    times = np.arange(0.0, s.duration_s + period, period)
    for scale in sorted({1.0 - s.target.randomization.speed_scale,
                         1.0 + s.target.randomization.speed_scale}):
        segments = [scaled_segment(m, scale, 0.0) for m in s.target.motion]
        motion = TargetMotion(X_WT0, segments, size=s.target.size)
        positions = motion.positions(times)
        w = WORKSPACE_HALF_WIDTH_M
        # Below the table is the table check's (it knows the box's corners).
        outside = np.any(np.abs(positions[:, :2]) > w, axis=1) | (positions[:, 2] > w)
        if np.any(outside):
            k = int(np.argmax(outside))
            return "target.motion", (
                f"moves the target to {show(np.round(positions[k], 3))} m at t = {times[k]:.2f} "
                f"s; allowed |x|, |y| <= {w:g} m and 0 <= z <= {w:g} m (the work cell)")
        # The orientation only matters when a segment rotates the box; poses are costly in
        # Python, so they are sampled at 20 Hz and at every segment's start and end.
        if any(isinstance(m, (Rotate, Step)) for m in segments):
            breaks = [getattr(m, name) for m in segments for name in ("t", "t_start", "t_end")
                      if hasattr(m, name)]
            coarse = np.union1d(np.arange(0.0, s.duration_s, 0.05),
                                np.clip(breaks + [s.duration_s], 0.0, s.duration_s))
            lowest = [(_lowest_corner_z(motion.pose(t), s.target.size), t) for t in coarse]
        else:
            k = int(np.argmin(positions[:, 2]))
            lowest = [(positions[k, 2] + z0 - X_WT0.translation()[2], times[k])]
        z, t = min(lowest)
        if z < -TABLE_TOLERANCE_M:
            return "target.motion", (
                f"moves the box into the table (lowest corner z = {z:.4f} m at t = {t:.2f} s, "
                f"speed scale {scale:g}); allowed z >= 0 (table top)")
    return None


def _check_translation_norm(field, X, limit):
    p = _pose_translation(X)
    if np.linalg.norm(p) > limit:
        return field, f"{show(np.round(p, 4))} m is out of range; allowed norm <= {limit:g} m"
    return None


def _check_demonstration(s):
    if not s.demonstration:
        return "demonstration", "must name a demonstration CSV file"
    return None


def _check_frames_arrive(s):
    p = s.perception
    if p.mode not in ("camera", "rendered"):
        return None
    if p.latency_s >= s.duration_s:
        return "perception.latency_s", (
            f"{show(p.latency_s)} s is not below duration_s ({show(s.duration_s)} s): no frame "
            "would arrive; allowed latency_s < duration_s")
    dropout_rate = p.noise.dropout_rate
    expected = (1.0 - dropout_rate) * p.frame_rate_hz * (s.duration_s - p.latency_s)
    if expected < 1.0:
        return "perception.noise.dropout_rate", (
            f"with frame_rate_hz {show(p.frame_rate_hz)}, latency_s {show(p.latency_s)} and "
            f"noise.dropout_rate {show(dropout_rate)} about {expected:.2g} frames would arrive in "
            f"{show(s.duration_s)} s; allowed settings that deliver at least 1")
    return None


class _Problem(Exception):
    pass


def _check_occluders(p):
    """The first occluder field out of ``OCCLUDER_RANGES``, as (field, problem), or None."""
    def fail(field, problem):
        raise _Problem(field, problem)

    for i, occluder in enumerate(p.rendered.occluders):
        try:
            check_table(occluder, OCCLUDER_RANGES, fail, f"rendered.occluders[{i}].")
        except _Problem as problem:
            return problem.args
    return None


def _check_rendered_profile(p):
    if p.mode == "rendered" and p.profile != "marker":
        return "profile", (f"{show(p.profile)} is not allowed with mode rendered; allowed "
                           "marker (the rendered camera's errors come from its images)")
    return None


def _check_lost_timeout(p):
    if p.lost_timeout_s <= 1.0 / p.frame_rate_hz:
        return "lost_timeout_s", (
            f"{show(p.lost_timeout_s)} s is not longer than one frame period "
            f"({1.0 / p.frame_rate_hz:.3g} s): the target would be lost between two frames; "
            "allowed lost_timeout_s > 1 / frame_rate_hz")
    return None


def _check_window(obj, start="t_start", end="t_end"):
    if getattr(obj, end) < getattr(obj, start):
        return end, (f"({getattr(obj, end)}) is before {start} ({getattr(obj, start)}); allowed "
                     f"{end} >= {start}")
    return None


def _count(field, limit):
    def test(obj):
        n = len(_get_attr(obj, field))
        if n > limit:
            return field, f"has {n} entries; allowed at most {limit}"
        return None

    return Rule(field, test, f"at most {limit} entries", "bounded build and step time")


def _get_attr(obj, dotted):
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return obj


_TIMES = dict(lo=0.0, hi=MAX_TIME_S, unit="s", why="times from the trial start")

SCENARIO_RANGES = [
    Rule("name", _check_name, "1-80 of `A-Z a-z 0-9 _ . -`, not starting with `.`",
         "it names the output folder `out/<name>-<method>`"),
    Rule("method", _check_method_name, "a registered method's name (checked against the "
         "registry by the caller that passes its names)", "the controller of `dct-drake run`"),
    Choice("category", ("", *SCENARIO_CATEGORIES), "the paper's conditions; results are "
                                                   "grouped by it (empty: uncategorised)"),
    Bound("duration_s", 0.0, MAX_DURATION_S, "s", lo_open=True,
          why="simulated time; a 12 s trial takes about 4 s of CPU"),
    Bound("control_rate_hz", 10.0, 1000.0, "Hz",
          why="the plant steps at 1 kHz, so faster ticks see no new state; 10 Hz is a tenth "
              "of the paper's 100 Hz (and 1e5 Hz ran for minutes)"),
    Rule("duration_s", _check_ticks,
         f"duration_s x control_rate_hz in [{MIN_CONTROL_TICKS}, {MAX_CONTROL_TICKS}] ticks",
         "the metrics need samples; the logs (about 30 MB at the most) keep every tick"),
    Bound("seed", 0, MAX_SEED, integer=True, why="32-bit seeds in the results"),
    Rule("robot.initial_q", _check_initial_q, _initial_q_doc,
         "read from the model (`dct_drake.models.gen3_joint_limits`); the differential IK "
         "fails outside its own limits"),
    Bound("robot.max_joint_speed", 0.0, _max_velocity_limit, "rad/s", lo_open=True,
          doc="(0, the lowest URDF velocity limit] rad/s",
          why="one cap for every joint; above the wrist joints' limit the arm is commanded "
              "faster than it can move"),
    Choice("robot.plant", PLANT_MODES, "the PD-tracked MultibodyPlant, or its kinematic model "
                                       "(`dct_drake.work_cell`)"),
    Choice("robot.commander", COMMANDERS, "the differential-IK commander of every method: "
           "exact direction (`systems.diff_ik`) or Drake's least-squares system with collision "
           "constraints (`systems.drake_diff_ik`)"),
    Bound("target.size", 0.005, 0.5, "m", shape=(3,), why="a graspable box seen by the camera"),
    _count("target.motion", MAX_MOTION_SEGMENTS),
    Bound("target.randomization.speed_scale", 0.0, 1.0, hi_open=True,
          why="a relative change; 1 could stop or reverse a segment"),
    Bound("target.randomization.time_shift_s", 0.0, 10.0, "s", why="within a trial"),
    Bound("target.randomization.initial_offset_m", 0.0, 0.2, "m",
          why="the target must stay in the camera's view"),
    Bound("target.randomization.initial_yaw_deg", 0.0, 180.0, "deg", why="half a turn"),
    Rule("target.motion", _check_target_path,
         f"the box above the table (z >= 0, tolerance {TABLE_TOLERANCE_M * 1e3:g} mm) and its "
         f"centre within abs(x), abs(y), z <= {WORKSPACE_HALF_WIDTH_M:g} m, at t = 0 and over "
         "the motion (both ends of the speed randomization)",
         "a target inside the table or out of reach is not a tracking task"),
    Rule("grasp_offset", lambda s: _check_translation_norm("grasp_offset.translation",
                                                           s.grasp_offset, 0.5),
         "translation norm <= 0.5 m", "a grasp near the box"),
    Rule("demonstration", _check_demonstration, "a `.csv` file (see Demonstration ranges)",
         "the primitive is fitted to it"),
    _count("obstacles", MAX_OBSTACLES),
    Bound("success.position_tolerance_m", 0.0, 0.1, "m", lo_open=True,
          why="the paper's grasp tolerance is 0.01 m"),
    Bound("success.orientation_tolerance", 0.0, 2 * math.sqrt(2), lo_open=True,
          why="APE of a 180 deg error is 2 sqrt 2"),
    Bound("success.grasp_hold_s", 0.0, 5.0, "s",
          why="the grasp closes while the gripper holds the tolerance this long"),
    Section("dct", DCT_PARAMS_RANGES),
    Bound("dct_tracker.feedback_gain", 0.0, 1000.0, "1/s", lo_open=True,
          why="above the control rate it is clamped to it: the paper's law, gain 1/dt"),
    Bound("dct_tracker.feedforward_max_linear_acceleration", 0.0, 100.0, "m/s^2",
          why="0: the feed-forward is not rate-limited"),
    Bound("dct_tracker.feedforward_max_angular_acceleration", 0.0, 100.0, "rad/s^2",
          why="0: the feed-forward is not rate-limited"),
    Bound("dct_tracker.eta_min", 0.05, 10.0, why="a rollout lasts eta x the demonstration"),
    Bound("dct_tracker.eta_max", lambda s: s.dct_tracker.eta_min, 10.0,
          doc="[eta_min, 10]", why="the slowest time scale the choice may take"),
    Bound("dct_tracker.joint_speed_margin", 0.0, 1.0, lo_open=True,
          why="the fraction of the joint cap the time scaling plans for"),
    Bound("dct_tracker.eta_hold_ticks", 0, 1000, "ticks", integer=True,
          why="0: a faster eta at once, as the per-tick choice says"),
    Bound("dct_tracker.eta_confident_sigma_m", 0.0, 1.0, "m", optional=True,
          why="null or 0: eta's choice ignores the goal estimate's uncertainty"),
    Bound("dct_tracker.eta_confident_radius_m", 0.0, 10.0, "m", optional=True,
          why="null or 0: the uncertainty hold at any distance from the goal"),
    Bound("dct_tracker.max_lag_m", 0.0, 1.0, "m", lo_open=True,
          why="lag beyond which the time scaling only slows down"),
    Bound("dct_tracker.rotation_weight", 0.0, 10.0, "m/rad",
          why="0: the paper's position-only distance in the rule"),
    Bound("dct_tracker.detour_margin_m", 0.0, 0.3, "m",
          why="the detour's clearance from a resting box's faces"),
    Bound("baselines.pbvs_gain", 0.0, 100.0, "1/s", lo_open=True,
          why="above the control rate the law overshoots within a tick"),
    Bound("baselines.pbvs_ff_gain", 0.0, 100.0, "1/s", lo_open=True,
          why="above the control rate the law overshoots within a tick"),
    Bound("baselines.ibvs_gain", 0.0, 100.0, "1/s", lo_open=True,
          why="above the control rate the law overshoots within a tick"),
    Bound("baselines.predictive_smoothness", 0.0, 100.0, why="a weight of the QP's cost"),
    Bound("baselines.predictive_terminal_weight", 0.0, 1000.0, why="a weight of the QP's cost"),
    Bound("baselines.global_plan_servo_gain", 0.0, 100.0, "1/s", lo_open=True,
          why="above the control rate the law overshoots within a tick"),
    Bound("baselines.global_plan_replan_hold_s", 0.0, 5.0, "s",
          why="0: replan on the first deviating tick"),
    Rule("estimator", _check_estimator, "unset, `filtered` or `raw`",
         "the goal estimate every method reads"),
    Bound("goal_filter.disagreement_frames", 1, 300, integer=True,
          why="frames in a row of the goal filter's two models disagreeing; 300 is 10 s "
              "at 30 Hz"),
    Bound("goal_filter.min_steady_frames", 1, 300, integer=True,
          why="frames the goal filter's at-rest model takes before it gives the estimate; "
              "300 is 10 s at 30 Hz"),
    Rule("perception", _check_frames_arrive,
         "camera mode: latency_s < duration_s and at least 1 expected frame "
         "((1 - noise.dropout_rate) frame_rate_hz (duration_s - latency_s) >= 1)",
         "perception that can never deliver a frame"),
]

PERCEPTION_RANGES = [
    Choice("mode", PERCEPTION_MODES),
    Section("intrinsics", CAMERA_INTRINSICS_RANGES),
    Section("noise", CAMERA_NOISE_RANGES),
    Bound("frame_rate_hz", 1.0, 120.0, "Hz", why="a wrist camera; each frame costs a PnP"),
    Bound("latency_s", 0.0, 1.0, "s", why="a frame older than 1 s is no measurement"),
    Bound("min_depth_m", 0.0, 1.0, "m", lo_open=True),
    Bound("lost_timeout_s", 0.0, 10.0, "s", lo_open=True),
    Rule("lost_timeout_s", _check_lost_timeout, "> 1 / frame_rate_hz",
         "else the target is lost between two frames"),
    Bound("max_target_speed_m_s", 0.0, 10.0, "m/s", lo_open=True,
          why="the gate's plausibility bound"),
    _count("faults", MAX_FAULTS),
    Choice("profile", PERCEPTION_PROFILES, "the analytic marker model, or a learned detector's"),
    Section("learned_keypoints", LEARNED_KEYPOINT_NOISE_RANGES),
    Rule("profile", _check_rendered_profile, "`marker` with `mode: rendered`",
         "the rendered camera's errors come from its image, not from a noise profile"),
    Bound("rendered.light_intensity", 0.0, 5.0,
          why="the key light; 0 leaves only the fill light"),
    Bound("rendered.light_color", 0.0, 1.0, shape=(3,), why="r, g, b"),
    Bound("rendered.light_direction", 0.0, 1e3, shape=(3,), norm=True, lo_open=True,
          why="a direction (normalised); the zero vector has none"),
    Bound("rendered.fill_intensity", 0.0, 5.0, why="the camera's headlight"),
    Bound("rendered.ambient_intensity", 0.0, 2.0, why="light from every side"),
    Bound("rendered.background_color", 0.0, 1.0, shape=(3,), why="r, g, b"),
    Bound("rendered.exposure_gain", 0.01, 20.0,
          why="a gain on the image; 20 saturates everything but black"),
    Bound("rendered.image_noise_std", 0.0, 50.0, "grey levels",
          why="read noise of an 8-bit image"),
    Bound("rendered.marker_grid", 1, 4, integer=True,
          why="markers per face edge; 6 x 4 x 4 = 96 of the dictionary's 100 ids"),
    Bound("rendered.marker_fraction", 0.3, 0.95,
          why="the detector needs a white margin around each marker, and bits to read"),
    Bound("rendered.clutter_boxes", 0, 20, integer=True,
          why="camera-only boxes; each costs render time"),
    Bound("rendered.clutter_radius_m", 0.05, 1.0, "m", why="on the table near the target"),
    Bound("rendered.clutter_seed", 0, MAX_SEED, integer=True),
    _count("rendered.occluders", MAX_OCCLUDERS),
    Rule("rendered.occluders", lambda p: _check_occluders(p),
         "each: `frame` world or target, `size` [0.001, 2] m (3), `rgba` [0, 1] (4), `pose` "
         f"translation within abs(x), abs(y), abs(z) <= {WORKSPACE_HALF_WIDTH_M:g} m",
         "camera-only boxes in the work cell"),
]

OCCLUDER_RANGES = [
    Choice("frame", OCCLUDER_FRAMES, "fixed in the work cell, or moving with the target"),
    Bound("size", 0.001, 2.0, "m", shape=(3,)),
    Bound("rgba", 0.0, 1.0, shape=(4,), why="colour and opacity"),
    Rule("pose", lambda o: _in_workspace("pose.translation", _pose_translation(o.pose)),
         f"abs(x), abs(y), abs(z) <= {WORKSPACE_HALF_WIDTH_M:g} m", "in the work cell"),
]

FAULT_RANGES = [
    Choice("kind", FAULT_KINDS),
    Bound("t_start", **_TIMES),
    Bound("t_end", **_TIMES),
    Rule("t_end", _check_window, "t_end >= t_start"),
]

def _check_obstacle_name(o):
    if not o.name or len(o.name) > 80 or not set(o.name) <= _NAME_CHARS:
        return "name", (f"{show(o.name)} is not allowed; allowed 1-80 of A-Z a-z 0-9 _ . - "
                        "(it names the obstacle's geometry)")
    return None


def _check_obstacle_path(o, duration_s, control_rate_hz):
    """A moving obstacle's centre stays in the work cell over the trial, at both ends of its
    speed randomization and its largest start offset (positions at the control rate)."""
    if not o.motion:
        return None
    X_WO = o.pose.GetDeterministicValue()
    times = np.arange(0.0, duration_s + 1.0 / control_rate_hz, 1.0 / control_rate_hz)
    r = o.randomization
    w = WORKSPACE_HALF_WIDTH_M
    for scale in sorted({1.0 - r.speed_scale, 1.0 + r.speed_scale}):
        motion = TargetMotion(X_WO, [scaled_segment(m, scale, 0.0) for m in o.motion])
        p = motion.positions(times)
        margin = r.initial_offset_m
        outside = (np.any(np.abs(p[:, :2]) + margin > w, axis=1)) | (np.abs(p[:, 2]) > w)
        if np.any(outside):
            k = int(np.argmax(outside))
            return "motion", (
                f"moves the obstacle to {show(np.round(p[k], 3))} m at t = {times[k]:.2f} s "
                f"(speed scale {scale:g}, start offset up to {margin:g} m); allowed abs(x), "
                f"abs(y), abs(z) <= {w:g} m (the work cell)")
    return None


OBSTACLE_RANGES = [
    Rule("name", _check_obstacle_name, "1-80 of `A-Z a-z 0-9 _ . -`, unique",
         "it names the geometry (Drake trims spaces, so 'a' and 'a ' would clash)"),
    Bound("size", 0.001, 2.0, "m", shape=(3,)),
    Rule("pose", lambda o: _in_workspace("pose.translation", _pose_translation(o.pose)),
         f"abs(x), abs(y), abs(z) <= {WORKSPACE_HALF_WIDTH_M:g} m", "in the work cell"),
    _count("motion", MAX_MOTION_SEGMENTS),
    Bound("randomization.speed_scale", 0.0, 1.0, hi_open=True,
          why="as the target's: 1 could stop or reverse a segment"),
    Bound("randomization.time_shift_s", 0.0, 10.0, "s", why="within a trial"),
    Bound("randomization.initial_offset_m", 0.0, 0.2, "m", why="as the target's"),
    Bound("randomization.initial_yaw_deg", 0.0, 180.0, "deg", why="half a turn"),
]

_WINDOW_RANGES = [Bound("t_start", **_TIMES), Bound("t_end", **_TIMES),
                  Rule("t_end", _check_window, "t_end >= t_start")]

SEGMENT_RANGES = {
    Translate: _WINDOW_RANGES + [
        Bound("velocity", 0.0, 2.0, "m/s", shape=(3,), norm=True,
              why="4x the camera gate's plausible speed")],
    Rotate: _WINDOW_RANGES + [
        Bound("angular_velocity_deg", 0.0, 720.0, "deg/s", shape=(3,), norm=True)],
    Sine: _WINDOW_RANGES + [
        Bound("amplitude", 0.0, 0.5, "m", shape=(3,), norm=True),
        Bound("frequency_hz", 0.0, 10.0, "Hz", lo_open=True,
              why="a third of the 30 Hz camera's frame rate")],
    Step: [Bound("t", **_TIMES),
           Bound("translation", 0.0, 0.5, "m", shape=(3,), norm=True),
           Bound("rotation_deg", 0.0, 360.0, "deg", shape=(3,), norm=True)],
}


def _check_pose_form(field, X, fail, *, world_pose):
    if not X.IsDeterministic():
        fail(field, "must be deterministic (random poses are not supported)")
    allowed = (None, "world") if world_pose else (None,)
    if X.base_frame not in allowed:
        fail(field + ".base_frame", f"{show(X.base_frame)} is not allowed; allowed "
                                    f"{' or '.join(map(str, allowed))}")
    # Drake builds an !AngleAxis with a zero (or overflowing) axis into a matrix that is not
    # a rotation, without complaint.
    R = X.GetDeterministicValue().rotation().matrix()
    if not (np.all(np.isfinite(R)) and np.allclose(R.T @ R, np.eye(3), atol=1e-9)
            and np.linalg.det(R) > 0):
        fail(field + ".rotation", "is not a rotation; allowed !Rpy {deg: [r, p, y]}, or "
                                  "!AngleAxis {angle_deg: a, axis: [x, y, z]} with a non-zero "
                                  "axis whose squared norm is finite")


def validate_scenario(s: Scenario, *, where="scenario", method_names=None):
    """Checks every field of a loaded scenario against the range tables and loads its
    demonstration; raises ScenarioError naming ``where``, the field and the allowed range.
    ``method_names``: as in ``load_scenario``."""
    with np.errstate(all="ignore"):  # An overflow is a value out of range, not a warning.
        _validate(s, lambda field, problem: _raise(where, field, problem), method_names)


def _validate(s, fail, method_names=None):
    _check_pose_form("target.initial_pose", s.target.initial_pose, fail, world_pose=True)
    _check_pose_form("grasp_offset", s.grasp_offset, fail, world_pose=False)
    for i, obstacle in enumerate(s.obstacles):
        _check_pose_form(f"obstacles[{i}].pose", obstacle.pose, fail, world_pose=True)
    for i, segment in enumerate(s.target.motion):
        check_table(segment, SEGMENT_RANGES[type(segment)], fail, f"target.motion[{i}].")
    check_table(dc.replace(s.perception, rendered=s.perception.rendered_config),
                PERCEPTION_RANGES, fail, "perception.")
    for i, fault in enumerate(s.perception.faults):
        check_table(fault, FAULT_RANGES, fail, f"perception.faults[{i}].")
    for i, occluder in enumerate(s.perception.rendered_config.occluders):
        _check_pose_form(f"perception.rendered.occluders[{i}].pose", occluder.pose, fail,
                         world_pose=False)
    names = set()
    for i, obstacle in enumerate(s.obstacles):
        if not obstacle.name:
            fail(f"obstacles[{i}].name", "must not be empty")
        check_table(obstacle, OBSTACLE_RANGES, fail, f"obstacles[{i}].")
        for j, segment in enumerate(obstacle.motion):
            check_table(segment, SEGMENT_RANGES[type(segment)], fail,
                        f"obstacles[{i}].motion[{j}].")
        problem = _check_obstacle_path(obstacle, s.duration_s, s.control_rate_hz)
        if problem:
            fail(f"obstacles[{i}].{problem[0]}", problem[1])
        if obstacle.name in names:
            fail(f"obstacles[{i}].name", f"{show(obstacle.name)} is used twice")
        names.add(obstacle.name)
    check_table(s, SCENARIO_RANGES, fail)
    if method_names is not None and ":" not in s.method:  # An import string is the caller's.
        _method_choice(method_names).check(s, fail)

    try:
        load_demonstration(s.demonstration)
    except DemonstrationError as e:
        fail("demonstration", str(e))


def input_ranges_markdown(method_names=None):
    """The "Input ranges" table of every scenario and demonstration field (markdown);
    ``method_names`` (the registry's) document ``method``."""

    segments = [(f"target.motion[].{cls.__name__}.", rows)
                for cls, rows in SEGMENT_RANGES.items()]
    return ranges_markdown(
        [("", SCENARIO_RANGES if method_names is None else
          [_method_choice(method_names) if row.field == "method" else row
           for row in SCENARIO_RANGES]),
         ("perception.", PERCEPTION_RANGES),
         ("perception.faults[].", FAULT_RANGES), ("obstacles[].", OBSTACLE_RANGES)]
        + segments + [("demonstration CSV: ", DEMO_RANGES)]
    )
