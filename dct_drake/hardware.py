"""``dct-drake driver`` and ``dct-drake control``: the station and the controller in two
processes that talk LCM, in the pattern of Drake's ``examples/hardware_sim``
(``docs/hardware.md``).

- ``driver`` simulates the station as a trial does (arm, target, obstacles, camera and
  perception), publishes the arm status every control tick (with moving obstacles, the
  boxes' poses and twists before it) and each accepted detection, and applies the
  joint-velocity commands it receives through the ``CommandGate`` (checks, ordering, the
  0.1 s watchdog). At the end it writes the trial's outputs.
- ``control`` runs the method's controller (the sub-diagram ``make_controller`` builds) in
  one Diagram on ``LcmInterfaceSystem``, fed from the received status and detections (and
  its own clearance monitor on the received boxes), and publishes its commands.

The driver runs paced in real time (realtime rate 1) from the first exchange on, and the
controller's clock follows the driver's statuses (``run_control``); with ``--lockstep`` the
driver advances one control period per command (the command echoing the status of the tick
it answers), so the trial is the in-process one (``systems.lcm_bridge``). Only ``memq://``
and multicast on this machine (``udpm://239.x.y.z:PORT?ttl=0``) are accepted as URLs.
"""

import dataclasses as dc
import ipaddress
import json
from pathlib import Path
import sys
import urllib.parse

from dct_drake.lcm_boundary import (
    COMMAND_CHANNEL,
    DETECTION_CHANNEL,
    LCM_SELF_TEST,
    OBSTACLE_CHANNEL,
    STATUS_CHANNEL,
    RESTART_GAP_S,
    WATCHDOG_S,
    MessageError,
    decode_command,
    decode_status,
    encode_status,
    from_utime,
    to_utime,
)
from dct_drake.validation import InputError, check_output_dir, check_seed

LOCKSTEP_TIMEOUT_S = 10.0
"""In lockstep, the longest wait (s of wall time) for the other side's message of a tick;
then the driver advances without a command (the watchdog counts simulated time) and the
controller stops."""
STARTUP_TIMEOUT_S = 120.0
"""The longest wait (s of wall time) for the other side to answer at the start."""
STATUS_REPEAT_S = 0.2
"""Until a controller answers, the driver repeats its first status this often (s)."""
DRIVER_FILES = ("metrics.json", "perception.json", "log.npz", "lcm.json",
                "tracking_error.png", "paths.png")
"""What ``driver`` writes into its ``--out`` folder."""
ANCHOR_FRACTION = 0.2
"""In real time, the driver's setpoint moves toward each command's own q by at most this
fraction of a tick's motion at the speed cap (the arm's PD turns a setpoint step into
velocity: a whole tick's worth let the measured speed exceed the cap by 4 %)."""
DRIVER_METHOD_LABEL = "lcm"
"""The method name in the driver's metrics (the controller is another process's)."""


class HardwareError(RuntimeError):
    """The other side did not answer in time; the message is one line."""


def check_lcm_url(flag, url):
    """``url`` if it is ``memq://`` or ``udpm://239.x.y.z:PORT?ttl=0`` (multicast that stays
    on this machine); raises InputError naming ``flag`` otherwise."""
    if url == "memq://":
        return url
    allowed = "allowed: memq:// or udpm://239.x.y.z:PORT?ttl=0"
    parsed = urllib.parse.urlsplit(url)
    try:
        address = ipaddress.ip_address(parsed.hostname or "")
        port = parsed.port
    except ValueError:
        address = port = None
    query = urllib.parse.parse_qs(parsed.query)
    if (parsed.scheme != "udpm" or address is None or port is None
            or address not in ipaddress.ip_network("239.0.0.0/8") or query != {"ttl": ["0"]}
            or parsed.path or parsed.fragment):
        raise InputError(f"{flag}: {url!r} is not a local LCM URL; {allowed} (ttl=0 keeps "
                         "the traffic on this machine)")
    return url


# --- the driver ------------------------------------------------------------------------------


def driver_controller(inbox, *, anchor=True):
    """A factory ``MethodInputs -> Diagram``: the driver's stand-in for the controller.

    ``CommandReceiver`` (the received commands, checked, and the watchdog) feeding a
    ``JointSetpoint`` that integrates them as the joint interpolator every method ends in
    does (with ``anchor``, moved toward the commands' own setpoints by up to
    ``ANCHOR_FRACTION`` of a tick at the speed cap), so the arm gets ``[q_d, v_d]`` as from
    an in-process controller. The receiver takes the commands at each tick and arm sample,
    or half a sample later (``lcm_bridge.status_timing``). Outputs ``desired_state``,
    ``commanded_velocity`` (the applied command), ``command_status`` and ``command_counts``.
    """
    from pydrake.systems.framework import DiagramBuilder

    from dct_drake.systems.lcm_bridge import CommandReceiver, JointSetpoint, status_timing

    def factory(inputs):
        scenario, plant = inputs.scenario, inputs.plant
        nq = plant.num_positions(inputs.model_instance)
        command_offset_s = status_timing(scenario.robot.plant, plant)[1]
        builder = DiagramBuilder()
        receiver = builder.AddNamedSystem("command_receiver", CommandReceiver(
            inbox=inbox, nq=nq, max_joint_speed=scenario.robot.max_joint_speed,
            period_s=1.0 / scenario.control_rate_hz, sample_period_s=plant.time_step(),
            offset_s=command_offset_s))
        period = 1.0 / scenario.control_rate_hz
        setpoint = builder.AddNamedSystem("joint_setpoint", JointSetpoint(
            initial_q=scenario.robot.initial_q, time_step=plant.time_step(),
            max_correction_rad=ANCHOR_FRACTION * scenario.robot.max_joint_speed * period
            if anchor else 0.0))
        builder.Connect(receiver.GetOutputPort("command"), setpoint.get_input_port())
        builder.ExportOutput(setpoint.get_output_port(), "desired_state")
        for name in ("commanded_velocity", "command_status", "command_counts"):
            builder.ExportOutput(receiver.GetOutputPort(name), name)
        diagram = builder.Build()
        diagram.set_name("lcm_command_input")
        return diagram

    return factory


def _valid_command(utime, nq):
    def check(data):
        try:
            return decode_command(data, nq=nq).utime == utime
        except MessageError:
            return False
    return check


def run_driver(scenario, *, url, seed=None, lockstep=False,
               lockstep_timeout_s=LOCKSTEP_TIMEOUT_S, startup_timeout_s=STARTUP_TIMEOUT_S,
               log=print):
    """Simulates the station of ``scenario`` against a controller over LCM at ``url``;
    returns (the ``trial.TrialResult``, a summary dict of the boundary: command counts,
    watchdog trips, lockstep timeouts)."""
    from pydrake.lcm import DrakeLcm
    from pydrake.systems.lcm import LcmInterfaceSystem

    from dct_drake.lcm_boundary import MessageInbox
    from dct_drake.systems.lcm_bridge import PUBLISH_DELAY_S, StationSender, status_timing
    from dct_drake.trial import simulate_trial

    from dct_drake.obstacles import moving_obstacle_motions

    lcm = DrakeLcm(url)
    inbox = MessageInbox(lcm, channels=[COMMAND_CHANNEL],
                         ignore=[STATUS_CHANNEL, DETECTION_CHANNEL, OBSTACLE_CHANNEL,
                                 LCM_SELF_TEST])
    period = 1.0 / scenario.control_rate_hz
    obstacle_motions = [motion for _, motion in moving_obstacle_motions(
        scenario.obstacles, scenario.seed if seed is None else seed)]
    nq = len(scenario.robot.initial_q)
    senders = []
    summary = {"url": url, "lockstep": lockstep, "lockstep_timeouts": 0}

    def extend(builder, station, controller):
        latch_status = status_timing(station.work_cell.mode, station.plant)[0]
        summary["status_delay_s"] = PUBLISH_DELAY_S if latch_status else 0.0
        builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
        sender = builder.AddNamedSystem("station_sender", StationSender(
            lcm=lcm, nq=nq, period_s=period, latch_status=latch_status,
            obstacle_motions=obstacle_motions))
        builder.Connect(station.outputs["arm.state"], sender.GetInputPort("robot_state"))
        builder.Connect(station.outputs["goal.detection"], sender.GetInputPort("detection"))
        senders.append(sender)

    def advance(simulator, tracking, duration_s):
        sender = senders[0]
        root = simulator.get_mutable_context()
        simulator.Initialize()
        status_delay_s = summary["status_delay_s"]
        simulator.AdvanceTo(status_delay_s)  # the status of t = 0 is out
        waited = 0.0
        while not inbox.wait_for(COMMAND_CHANNEL, _valid_command(0, nq),
                                 timeout_s=STATUS_REPEAT_S):
            waited += STATUS_REPEAT_S
            if waited >= startup_timeout_s:
                raise HardwareError(f"no controller answered on {url} within "
                                    f"{startup_timeout_s:g} s")
            sender.ForcedPublish(sender.GetMyContextFromRoot(root))
        log(f"driver: a controller answered on {url}; running "
            f"{'in lockstep' if lockstep else 'in real time'}", flush=True)
        ticks = int(round(duration_s / period))
        if lockstep:
            # Tick k - 1's command is in (the first one already): advance until tick k's
            # status is out, then wait for its answer, which the command receiver takes at
            # the tick's updates (or half an arm sample after them).
            for k in range(1, ticks):
                simulator.AdvanceTo(k * period + status_delay_s)
                if not inbox.wait_for(COMMAND_CHANNEL, _valid_command(to_utime(k * period), nq),
                                      timeout_s=lockstep_timeout_s):
                    summary["lockstep_timeouts"] += 1
        else:
            simulator.set_target_realtime_rate(1.0)
        simulator.AdvanceTo(duration_s)
        counts = tracking.diagram.GetOutputPort("controller.command_counts").Eval(root)
        summary["commands"] = dict(counts)
        status = tracking.diagram.GetOutputPort("controller.command_status").Eval(root)
        summary["watchdog_trips"] = int(status[-1])

    result = simulate_trial(scenario, DRIVER_METHOD_LABEL, seed=seed,
                            controller=driver_controller(inbox, anchor=not lockstep),
                            extend=extend,
                            advance=advance)
    return result, summary


# --- the controller --------------------------------------------------------------------------


@dc.dataclass
class ControlDiagram:
    """The controller process's Diagram and the systems its loop talks to."""

    diagram: object
    status: object
    """The ``StatusReceiver``."""
    controller: object
    period_s: float
    obstacles: object = None
    """The ``ObstacleReceiver`` (None without moving obstacles)."""


CONTROL_INPUTS = ("X_WGoal", "V_WGoal", "sigma_WGoal", "X_WE", "robot_state", "keypoints_W",
                  "velocity_scale", "obstacle_distance", "moving_obstacle_poses",
                  "obstacle_report")
"""The controller inputs the LCM boundary carries, those of ``station.CONTROLLER_INPUTS``
(the obstacle ones only with moving obstacles, as in process)."""


def check_boundary_scenario(scenario, where):
    """Raises InputError for a scenario whose controller needs what the boundary does not
    carry: ground-truth perception (no detections)."""
    if scenario.perception.mode == "ground_truth":
        raise InputError(f"{where}: perception.mode ground_truth has no detections to send "
                         "over LCM; use camera or rendered")


def add_obstacle_world(builder, scenario, *, plant, gen3, scene_graph, robot_state, inbox):
    """The controller's own view of the moving obstacles, as the station's monitor gives it
    in process: ``plant`` (the arm model, registered with ``scene_graph``) placed by
    ``robot_state`` (the received status), the boxes placed by the received
    ``lcmt_dct_obstacles`` (``ObstacleReceiver``), and an ``ObstacleClearanceMonitor`` of
    the same pairs as the station's; returns (the receiver, {controller input name: output
    port}) for ``obstacle_distance``, ``obstacle_report`` and ``moving_obstacle_poses``."""
    from pydrake.systems.rendering import MultibodyPositionToGeometryPose

    from dct_drake.obstacles import is_moving
    from dct_drake.station import collision_ids
    from dct_drake.systems.lcm_bridge import ObstacleReceiver
    from dct_drake.systems.obstacles import COUPLED_BODIES, ObstacleClearanceMonitor

    moving = [obstacle for obstacle in scenario.obstacles if is_moving(obstacle)]
    to_pose = builder.AddNamedSystem(
        "arm_geometry_pose", MultibodyPositionToGeometryPose(plant, input_multibody_state=True))
    builder.Connect(robot_state, to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    receiver = builder.AddNamedSystem("obstacle_receiver", ObstacleReceiver(
        inbox=inbox, scene_graph=scene_graph, names=[o.name for o in moving],
        sizes=[o.size for o in moving],
        initial_poses=[o.pose.GetDeterministicValue() for o in moving],
        period_s=1.0 / scenario.control_rate_hz))
    builder.Connect(receiver.GetOutputPort("geometry_pose"),
                    scene_graph.get_source_pose_port(receiver.source_id))
    robot_ids, _ = collision_ids(plant, scene_graph, gen3)
    monitor = builder.AddNamedSystem("obstacle_clearance_monitor", ObstacleClearanceMonitor(
        robot_ids=robot_ids,
        static_ids=plant.GetCollisionGeometriesForBody(plant.world_body()),
        moving_sizes=dict(zip(receiver.geometry_ids, (o.size for o in moving))),
        coupled_ids=[geometry_id for name in COUPLED_BODIES
                     for geometry_id in plant.GetCollisionGeometriesForBody(
                         plant.GetBodyByName(name, gen3))]))
    builder.Connect(scene_graph.get_query_output_port(), monitor.GetInputPort("query_object"))
    builder.Connect(receiver.GetOutputPort("moving_twists"),
                    monitor.GetInputPort("moving_twists"))
    return receiver, {
        "obstacle_distance": monitor.GetOutputPort("closest_moving"),
        "obstacle_report": monitor.GetOutputPort("report"),
        "moving_obstacle_poses": receiver.GetOutputPort("X_WO"),
    }


def build_control_diagram(scenario, method, *, lcm, inbox):
    """The controller of ``method`` for ``scenario`` on LCM: ``LcmInterfaceSystem``, the
    status and detection receivers, the gripper pose from the status, the controller, and
    the command sender."""
    from pydrake.geometry import SceneGraph
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.lcm import LcmInterfaceSystem

    from dct_drake import models
    from dct_drake.methods import MethodInputs, method_spec
    from dct_drake.obstacles import is_moving
    from dct_drake.systems.goal import box_symmetries
    from dct_drake.systems.goal_estimation import add_goal_estimation
    from dct_drake.systems.lcm_bridge import (
        CommandSender,
        DetectionReceiver,
        StatusReceiver,
        controller_poll_schedule,
    )
    from dct_drake.systems.perception import make_gate_params
    from dct_drake.systems.sensing import FramePoseSensor
    from dct_drake.target_motion import box_corners
    from dct_drake.work_cell import make_arm_model

    period = 1.0 / scenario.control_rate_hz
    poll_period, poll_offset = controller_poll_schedule(period)
    builder = DiagramBuilder()
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    # With moving obstacles the arm model's geometry goes into a SceneGraph of the
    # controller's own, for the clearance to the received boxes.
    scene_graph = (builder.AddNamedSystem("scene_graph", SceneGraph())
                   if any(is_moving(obstacle) for obstacle in scenario.obstacles) else None)
    plant, gen3 = make_arm_model(scenario, scene_graph=scene_graph)
    frame_E = plant.GetFrameByName(models.GRASP_FRAME, gen3)
    nq = plant.num_positions(gen3)
    gate = make_gate_params(scenario.perception)
    status = builder.AddNamedSystem("status_receiver", StatusReceiver(
        inbox=inbox, initial_q=scenario.robot.initial_q, poll_period_s=poll_period,
        poll_offset_s=poll_offset))
    gripper = builder.AddNamedSystem(
        "gripper_pose", FramePoseSensor(plant=plant, frame=frame_E, model_instance=gen3))
    builder.Connect(status.GetOutputPort("robot_state"), gripper.get_input_port())
    detections = builder.AddNamedSystem("detection_receiver", DetectionReceiver(
        inbox=inbox, X_TG=scenario.grasp_offset.GetDeterministicValue(),
        p_TK=box_corners(scenario.target.size), symmetries=box_symmetries(scenario.target.size),
        lost_timeout_s=gate.lost_timeout_s, ramp_s=gate.ramp_s, period_s=period))
    builder.Connect(gripper.GetOutputPort("X_WF"), detections.GetInputPort("X_WE"))
    # The goal-estimation stage of the station, here on the received detections.
    spec = method_spec(method)
    estimator = spec.estimator_for(scenario)
    estimation = add_goal_estimation(
        builder, estimator=estimator,
        goal_filter_config=spec.scenario_for(scenario).goal_filter,
        perception=scenario.perception, control_rate_hz=scenario.control_rate_hz,
        X_WGoal=detections.GetOutputPort("X_WGoal"),
        X_WGoal_vector=detections.GetOutputPort("X_WGoal_vector"),
        keypoints_W=detections.GetOutputPort("keypoints_W"),
        X_TG=scenario.grasp_offset.GetDeterministicValue(),
        p_TK=box_corners(scenario.target.size))
    controller = builder.AddNamedSystem("controller", spec.build(
        MethodInputs(scenario=scenario, plant=plant, model_instance=gen3, frame_E=frame_E,
                     estimator=estimator)))
    sources = {
        "X_WGoal": estimation.X_WGoal,
        "V_WGoal": estimation.V_WGoal,
        "sigma_WGoal": estimation.sigma_WGoal,
        "X_WE": gripper.GetOutputPort("X_WF"),
        "robot_state": status.GetOutputPort("robot_state"),
        "keypoints_W": estimation.keypoints_W,
        "velocity_scale": detections.GetOutputPort("velocity_scale"),
    }
    obstacles = None
    if scene_graph is not None:
        obstacles, obstacle_sources = add_obstacle_world(
            builder, scenario, plant=plant, gen3=gen3, scene_graph=scene_graph,
            robot_state=status.GetOutputPort("robot_state"), inbox=inbox)
        sources.update(obstacle_sources)
        builder.ExportOutput(obstacles.GetOutputPort("obstacle_counts"), "obstacle_counts")
    for name in CONTROL_INPUTS:
        if controller.HasInputPort(name) and sources.get(name) is not None:
            builder.Connect(sources[name], controller.GetInputPort(name))
    sender = builder.AddNamedSystem("command_sender",
                                    CommandSender(lcm=lcm, nq=nq, period_s=period))
    builder.Connect(controller.GetOutputPort("commanded_velocity"),
                    sender.GetInputPort("commanded_velocity"))
    builder.Connect(controller.GetOutputPort("desired_state"),
                    sender.GetInputPort("desired_state"))
    builder.Connect(status.GetOutputPort("status_utime"), sender.GetInputPort("status_utime"))
    for name in ("status_counts",):
        builder.ExportOutput(status.GetOutputPort(name), name)
    builder.ExportOutput(detections.GetOutputPort("detection_counts"), "detection_counts")
    diagram = builder.Build()
    diagram.set_name(f"lcm_control[{method}]")
    return ControlDiagram(diagram=diagram, status=status, controller=controller,
                          period_s=period, obstacles=obstacles)


def _next_status(utime, nq):
    """A check of encoded statuses: newer than ``utime`` (us), or a restarted driver's (more
    than ``RESTART_GAP_S`` behind it)."""
    gap = to_utime(RESTART_GAP_S)

    def check(data):
        try:
            other = decode_status(data, nq=nq).utime
        except MessageError:
            return False
        return other > utime or other < utime - gap
    return check


def _add_counts(total, counts):
    for name, values in counts.items():
        kept = total.setdefault(name, {})
        for reason, count in values.items():
            kept[reason] = kept.get(reason, 0) + count
    return total


def run_control(scenario, method, *, url, lockstep=False,
                lockstep_timeout_s=LOCKSTEP_TIMEOUT_S, startup_timeout_s=STARTUP_TIMEOUT_S,
                log=print):
    """Runs the controller of ``method`` against a driver over LCM at ``url`` until the
    driver's last tick of ``scenario.duration_s``; returns the receivers' counts (and
    ``restarts``: how often a restarted driver was taken up).

    The controller's clock is the driver's, as in Drake's ``LcmDrivenLoop``: it starts at
    the tick of the first status and advances to the tick of each newer one (the driver
    paces itself in real time, or in lockstep on the commands), so a driver slower than
    real time is followed, not outrun. A status more than ``RESTART_GAP_S`` behind the last
    one is a restarted driver's: the controller re-initializes from it (a fresh Context, as
    at the start). Without a newer status for ``lockstep_timeout_s`` (s of wall time) it
    stops: normally when that is within the watchdog's 0.1 s of the end in real time,
    else with a ``HardwareError``.
    """
    from pydrake.lcm import DrakeLcm
    from pydrake.systems.analysis import Simulator

    from dct_drake.lcm_boundary import MessageInbox
    from dct_drake.systems.lcm_bridge import PUBLISH_DELAY_S

    lcm = DrakeLcm(url)
    inbox = MessageInbox(lcm, channels=[STATUS_CHANNEL, DETECTION_CHANNEL, OBSTACLE_CHANNEL],
                         ignore=[COMMAND_CHANNEL, LCM_SELF_TEST])
    control = build_control_diagram(scenario, method, lcm=lcm, inbox=inbox)
    nq = len(scenario.robot.initial_q)
    period = control.period_s
    ticks = int(round(scenario.duration_s / period))
    mode = "in lockstep" if lockstep else "in real time"

    def counts_of(root):
        counts = {
            "status": dict(control.diagram.GetOutputPort("status_counts").Eval(root)),
            "detections": dict(control.diagram.GetOutputPort("detection_counts").Eval(root)),
        }
        if control.obstacles is not None:
            counts["obstacles"] = dict(
                control.diagram.GetOutputPort("obstacle_counts").Eval(root))
        return counts

    def start():
        """A Simulator initialized from the pending statuses; (it, the tick)."""
        simulator = Simulator(control.diagram)
        root = simulator.get_mutable_context()
        control.status.take_pending(control.status.GetMyMutableContextFromRoot(root))
        if control.obstacles is not None:  # the boxes of that status's tick, sent before it
            control.obstacles.take_pending(control.obstacles.GetMyMutableContextFromRoot(root))
        latest = control.status.filter(control.status.GetMyContextFromRoot(root)).latest
        # The controller's clock starts at the driver's tick of the status it took.
        tick = int(round(from_utime(latest.utime) / period))
        root.SetTime(tick * period)
        simulator.Initialize()
        simulator.AdvanceTo(tick * period + PUBLISH_DELAY_S)  # its command is out
        return simulator, tick

    if not inbox.wait_for(STATUS_CHANNEL, _next_status(-1, nq), timeout_s=startup_timeout_s):
        raise HardwareError(f"no driver status on {url} within {startup_timeout_s:g} s")
    simulator, tick = start()
    log(f"control: {method} took the driver's status of t = {tick * period:g} s on {url}; "
        f"running {mode}", flush=True)
    total, restarts = {}, 0
    # The driver publishes the statuses of ticks 0 .. ticks - 1 (none at its end).
    while tick < ticks - 1:
        root = simulator.get_context()
        latest = control.status.filter(control.status.GetMyContextFromRoot(root)).latest
        if latest.utime < to_utime(tick * period - RESTART_GAP_S):
            # A poll took a restarted driver's status: start again from it.
            inbox.requeue(STATUS_CHANNEL, encode_status(latest))
            _add_counts(total, counts_of(root))
            restarts += 1
            simulator, tick = start()
            log(f"control: the driver restarted; took its status of t = {tick * period:g} s",
                flush=True)
            continue
        newest = latest.utime
        if int(round(from_utime(newest) / period)) <= tick:
            # Nothing taken beyond the clock yet (in real time a poll may have): wait.
            check = _next_status(newest, nq)
            if not inbox.wait_for(STATUS_CHANNEL, check, timeout_s=lockstep_timeout_s):
                if not lockstep and (ticks - 1 - tick) * period <= WATCHDOG_S:
                    break  # the last statuses were lost
                raise HardwareError(f"no driver status on {url} for {lockstep_timeout_s:g} "
                                    f"s after t = {tick * period:g} s")
            utimes = [decode_status(data, nq=nq).utime
                      for data in inbox.pending(STATUS_CHANNEL) if check(data)]
            if max(utimes) < newest:  # only a restarted driver's: start again from them
                _add_counts(total, counts_of(root))
                restarts += 1
                simulator, tick = start()
                log(f"control: the driver restarted; took its status of t = "
                    f"{tick * period:g} s", flush=True)
                continue
            newest = max(utimes)
        tick = int(round(from_utime(newest) / period))
        simulator.AdvanceTo(tick * period + PUBLISH_DELAY_S)
    _add_counts(total, counts_of(simulator.get_context()))
    total["restarts"] = restarts
    return total


# --- the command line ------------------------------------------------------------------------


def _add_common_arguments(parser):
    parser.add_argument("scenario", type=Path,
                        help="scenario YAML file, or a shipped scenario's name")
    parser.add_argument("--lcm", required=True, metavar="URL",
                        help="LCM URL: memq:// or udpm://239.x.y.z:PORT?ttl=0")
    parser.add_argument("--plant", choices=("dynamic", "kinematic"), default=None,
                        help="arm model, overriding the scenario's robot.plant")
    parser.add_argument("--lockstep", action="store_true",
                        help="deterministic: the driver advances one control period per "
                        "command (the controller always advances per status; with it, a "
                        "silent driver is an error even at the end)")
    parser.add_argument("--lockstep-timeout", type=float, default=LOCKSTEP_TIMEOUT_S,
                        metavar="S", help="in lockstep, the longest wait for a tick's "
                        f"message (s of wall time, default {LOCKSTEP_TIMEOUT_S:g})")
    parser.add_argument("--startup-timeout", type=float, default=STARTUP_TIMEOUT_S,
                        metavar="S", help="the longest wait for the other side at the start "
                        f"(s, default {STARTUP_TIMEOUT_S:g})")


def add_driver_arguments(parser):
    _add_common_arguments(parser)
    parser.add_argument("--seed", type=int, default=None, help="trial seed (default: scenario's)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")


def add_control_arguments(parser):
    _add_common_arguments(parser)
    parser.add_argument("--method", default=None,
                        help="controller: a method name or package.module:factory "
                        "(default: the scenario's method)")


def _check_timeout(flag, value):
    import math

    if not (math.isfinite(value) and 0.0 < value <= 3600.0):
        raise InputError(f"{flag}: {value:g} s is out of range; allowed (0, 3600] s")


def _load(args):
    from dct_drake.methods import METHODS
    from dct_drake.models import resolve_scenario
    from dct_drake.scenario import load_scenario, with_plant

    check_lcm_url("--lcm", args.lcm)
    _check_timeout("--lockstep-timeout", args.lockstep_timeout)
    _check_timeout("--startup-timeout", args.startup_timeout)
    path = resolve_scenario(args.scenario)
    try:
        scenario = with_plant(load_scenario(path, method_names=METHODS), args.plant)
    except InputError:
        raise
    except ValueError as error:
        raise InputError(f"{path}: {error}") from None
    check_boundary_scenario(scenario, str(path))
    return scenario


def driver_main(args):
    """``dct-drake driver``: 0 at the scenario's end, 1 if no controller answered."""
    check_seed("--seed", args.seed)
    scenario = _load(args)
    check_output_dir("--out", args.out, files=DRIVER_FILES)
    from dct_drake.trial import summary_line, write_trial_outputs

    try:
        result, summary = run_driver(
            scenario, url=args.lcm, seed=args.seed, lockstep=args.lockstep,
            lockstep_timeout_s=args.lockstep_timeout, startup_timeout_s=args.startup_timeout)
    except HardwareError as error:
        print(f"dct-drake driver: {error}", file=sys.stderr)
        return 1
    print(summary_line(result.metrics))
    write_trial_outputs(result, args.out, plots=not args.no_plots)
    (Path(args.out) / "lcm.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {args.out}/metrics.json, log.npz, lcm.json"
          + ("" if args.no_plots else " and plots"))
    return 0


def control_main(args):
    """``dct-drake control``: 0 at the scenario's end, 1 if the driver fell silent."""
    scenario = _load(args)
    from dct_drake.methods import MethodError, method_spec

    method = scenario.method if args.method is None else args.method
    try:
        method = method_spec(method).name
    except MethodError as error:
        raise InputError(f"{'--method' if args.method else 'scenario: method'}: {error}") \
            from None
    try:
        counts = run_control(scenario, method, url=args.lcm, lockstep=args.lockstep,
                             lockstep_timeout_s=args.lockstep_timeout,
                             startup_timeout_s=args.startup_timeout)
    except HardwareError as error:
        print(f"dct-drake control: {error}", file=sys.stderr)
        return 1
    print("control: done; " + ", ".join(f"{name} {value}" for name, value in counts.items()))
    return 0

