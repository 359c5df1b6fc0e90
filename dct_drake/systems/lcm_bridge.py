"""The LCM boundary as systems: the driver's senders and command receiver, the controller's
receivers and command sender (messages and checks: ``dct_drake.lcm_boundary``).

Each receiver takes its channel's messages from a ``lcm_boundary.MessageInbox`` (filled by
``LcmInterfaceSystem``, or by a lockstep loop) in periodic unrestricted updates, and keeps
what its checks decided in its Context state. Each sender publishes in periodic publish
events. At a tick t_k the Simulator applies the unrestricted updates first, then the
discrete ones, which see the former's results; in-process, the controller's unrestricted
parts thus read the arm state of t_k and the station's estimate of t_{k-1}, its discrete
parts (the differential IK) the estimate updated at t_k, and the joint interpolator reads
the new command from its first sample after t_k. The boundary keeps those timings, so that
a lockstep run is the in-process trial:

- the driver publishes at t_k, before the tick's updates, the detection its estimator
  accepts at t_k (if new), then the arm status that a discrete-update controller reads at
  t_k in process;
- the controller takes the status ``PUBLISH_DELAY_S`` before its tick, the detection in an
  unrestricted update at the tick itself (as the station's estimator updates), and
  publishes its command ``PUBLISH_DELAY_S`` after the tick, tagged with the status's
  ``utime``;
- the driver takes the command in an unrestricted update and latches it for the arm in a
  discrete one, so that the arm's samples after t_k see it, and one at t_k not.

Which arm state a discrete update reads at t_k depends on the arm (``status_timing``).
The kinematic arm is a discrete system: the state of t_k, before the tick's updates, so
the status goes out at the tick and the command is taken at the tick itself (an arm sample
a rounding error after the tick, as k (1/300) s is for a third of the ticks, sees the new
command in process too). Drake's discrete ``MultibodyPlant`` (the dynamic arm) with sampled
output ports advances its state in the unrestricted updates, so a discrete-update
controller reads the state one plant step on: the status is latched in a discrete update
at the tick and published ``PUBLISH_DELAY_S`` later, and the command taken half an arm
sample after the tick (the plant's samples lie on the ticks: the next one is a whole step
after).
"""

import numpy as np

from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from dct_drake.lcm_boundary import (
    COMMAND_CHANNEL,
    DETECTION_CHANNEL,
    OBSTACLE_CHANNEL,
    RESTART_GAP_S,
    STATUS_CHANNEL,
    WATCHDOG_S,
    ArmStatus,
    CommandGate,
    Detection,
    JointCommand,
    MovingObstacles,
    NewestFilter,
    decode_detection,
    decode_obstacles,
    decode_status,
    encode_command,
    encode_detection,
    encode_obstacles,
    encode_status,
    from_utime,
    to_utime,
)
from dct_drake.systems.goal import keypoint_permutation
from dct_drake.systems.perception import lost_velocity_scale, resolve_held_target
from dct_drake.systems.sensing import pose_to_vector
from dct_drake.systems.shared_state import Shared

PUBLISH_DELAY_S = 1e-4
"""The senders publish this long (s) after their tick (after the tick's updates)."""
POLLS_PER_TICK = 4
"""The controller's receivers take their messages this many times per control period."""
COMMAND_STATUS = ("halted", "t_valid_s", "accepted", "refused", "ignored", "wrong_channel",
                  "halts")
"""``CommandReceiver.command_status``'s entries: the watchdog holds the arm (0/1), the driver
time (s) of the latest accepted command (-1 before one), commands accepted, refused (NaN,
over the cap, malformed, late), ignored (not newer), messages on unknown channels, watchdog
trips."""


def status_timing(mode, plant):
    """``(latch_status, command_offset_s)`` for the driver's ``StationSender`` and
    ``CommandReceiver``: whether the arm (``robot.plant`` ``mode``, the work cell's
    ``plant``) advances in the tick's unrestricted updates (Drake's discrete
    ``MultibodyPlant`` with sampled output ports), and then the receiver's offset, half an
    arm sample (s)."""
    latch = mode == "dynamic" and plant.has_sampled_output_ports()
    return latch, 0.5 * plant.time_step() if latch else 0.0


def controller_poll_schedule(period_s):
    """(poll period, offset) (s) of the controller's status receiver: ``POLLS_PER_TICK``
    polls per control period, the last ``PUBLISH_DELAY_S`` before each tick, none between a
    tick and its command."""
    poll = period_s / POLLS_PER_TICK
    return poll, poll - PUBLISH_DELAY_S


def _take(inbox, channel, messages, t=None):
    """A copy of ``messages`` (a ``NewestFilter``) offered the pending messages of
    ``channel`` (a ``CommandGate`` stepped to time t); counts the inbox's wrong channels."""
    messages = messages.copy()
    if t is None:
        for data in inbox.take(channel):
            messages.offer(data)
    else:
        messages.step(t, inbox.take(channel))
    messages.counts["WRONG_CHANNEL"] = inbox.wrong_channel
    return Shared(messages)


class StationSender(LeafSystem):
    """Publishes the driver's side: the arm status every tick, and each accepted detection.

    .. pydrake_system::

        name: StationSender
        input_ports:
        - robot_state
        - detection
        output_ports: []

    Every ``period_s`` (s), at the tick, on ``DETECTION_CHANNEL`` the ``detection``
    (``systems.perception.AcceptedFrame``, or None) when it is not the one of the previous
    tick, then on ``STATUS_CHANNEL`` ``robot_state`` ([q, v], rad, rad/s) with the tick as
    ``utime``. With ``latch_status`` the status is instead latched in a discrete update at
    the tick (after the tick's unrestricted updates: what a discrete-update controller reads
    at the tick) and published ``PUBLISH_DELAY_S`` later. With ``obstacle_motions`` (the
    moving boxes' ``TargetMotion``, in the scenario's order), each status is preceded by the
    boxes' poses and twists at its tick on ``OBSTACLE_CHANNEL``, the poses the station's
    ``MovingObstacleSource`` holds after the tick's update. A forced publish sends the status
    (and the boxes) again (the driver repeats its first one until a controller answers).
    """

    def __init__(self, *, lcm, nq, period_s, latch_status=False, obstacle_motions=()):
        super().__init__()
        self._lcm = lcm
        self._nq = nq
        self._obstacle_motions = list(obstacle_motions)
        self._latch_status = bool(latch_status)
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * nq)
        self._detection_port = self.DeclareAbstractInputPort("detection", Value[object](None))
        # The frame id of the detection at the previous tick (-1: none).
        self._frame_index = self.DeclareDiscreteState(np.array([-1.0]))
        # With latch_status: [t_k (s; -1 before the first tick), q, v] latched at the tick.
        self._status_index = self.DeclareDiscreteState(np.concatenate([[-1.0],
                                                                       np.zeros(2 * nq)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._latch)
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish_detection)
        self.DeclarePeriodicPublishEvent(
            period_s, PUBLISH_DELAY_S if latch_status else 0.0, self._publish_status)
        self.DeclareForcedPublishEvent(self._publish_status)

    def _frame_id(self, context):
        detection = self._detection_port.Eval(context)
        return -1 if detection is None else int(detection.frame_id)

    def _latch(self, context, state):
        state.get_mutable_vector(self._frame_index).SetAtIndex(0, float(self._frame_id(context)))
        if self._latch_status:
            state.get_mutable_vector(self._status_index).SetFromVector(np.concatenate(
                [[context.get_time()], self._state_port.Eval(context)]))

    def _publish_detection(self, context):
        frame_id = self._frame_id(context)
        previous = context.get_discrete_state(self._frame_index).GetAtIndex(0)
        if frame_id >= 0 and frame_id != previous:
            frame = self._detection_port.Eval(context)
            self._lcm.Publish(DETECTION_CHANNEL, encode_detection(Detection(
                utime=to_utime(frame.t_capture_s), frame_id=frame.frame_id,
                p_WT=frame.X_WT.translation(), R_WT=frame.X_WT.rotation().matrix(),
                p_WK=frame.p_WK)))

    def _publish_status(self, context):
        if self._latch_status:
            status = context.get_discrete_state(self._status_index).get_value()
            t, x = status[0], status[1:]
            if t < 0:
                return
        else:
            t, x = context.get_time(), self._state_port.Eval(context)
        if self._obstacle_motions:
            poses = [motion.pose(t) for motion in self._obstacle_motions]
            self._lcm.Publish(OBSTACLE_CHANNEL, encode_obstacles(MovingObstacles(
                utime=to_utime(t), p_WO=[X.translation() for X in poses],
                R_WO=[X.rotation().matrix() for X in poses],
                v_WO=[motion.velocity(t) for motion in self._obstacle_motions],
                w_WO=[motion.angular_velocity(t) for motion in self._obstacle_motions])))
        self._lcm.Publish(STATUS_CHANNEL, encode_status(ArmStatus(
            utime=to_utime(t), q=x[: self._nq], v=x[self._nq:])))


class CommandReceiver(LeafSystem):
    """The driver's command input: checked commands and the watchdog (``CommandGate``).

    .. pydrake_system::

        name: CommandReceiver
        output_ports:
        - commanded_velocity
        - command
        - command_status
        - command_counts

    At every tick (``period_s``, s) and every arm sample (``sample_period_s``, s), both
    ``offset_s`` later (0, or half an arm sample when the status is published after the
    tick), it takes the ``COMMAND_CHANNEL`` messages from ``inbox`` and offers them to its
    ``CommandGate`` (``nq`` joints, ``max_joint_speed`` rad/s, watchdog ``timeout_s`` s) in
    an unrestricted update, then latches the gate's velocity in a discrete one:
    ``commanded_velocity`` (rad/s), the latest accepted command's, or zero once none was
    accepted for ``timeout_s``; an arm sample at the same time still reads the previous
    one.
    ``command`` is ``[commanded_velocity, q of the latest accepted command (rad, NaN before
    one), accepted commands]`` for the ``JointSetpoint``. ``command_status`` is
    ``COMMAND_STATUS``; ``command_counts`` is ``{MessageReason name: messages}``.
    """

    def __init__(self, *, inbox, nq, max_joint_speed, period_s, sample_period_s,
                 timeout_s=WATCHDOG_S, offset_s=0.0):
        super().__init__()
        self._inbox = inbox
        self._make_gate = lambda: CommandGate(nq=nq, max_joint_speed=max_joint_speed,
                                              timeout_s=timeout_s, max_age_s=timeout_s)
        self._gate_index = self.DeclareAbstractState(Value[object](Shared(self._make_gate())))
        self._nq = nq
        # [v (applied), q of the latest accepted command, accepted commands so far]
        self._command_index = self.DeclareDiscreteState(np.concatenate(
            [np.zeros(nq), np.full(nq, np.nan), [0.0]]))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._reset)
        if not 0.0 <= offset_s < sample_period_s:
            raise ValueError(f"CommandReceiver: offset_s ({offset_s:g} s) must be in "
                             f"[0, sample_period_s = {sample_period_s:g} s)")
        for period in dict.fromkeys((period_s, sample_period_s)):
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset_s, self._update)
            self.DeclarePeriodicDiscreteUpdateEvent(period, offset_s, self._latch)
        ticket = {self.abstract_state_ticket(self._gate_index)}
        self.DeclareVectorOutputPort(
            "commanded_velocity", nq, self._calc_velocity,
            prerequisites_of_calc={self.discrete_state_ticket(self._command_index)})
        self.DeclareStateOutputPort("command", self._command_index)
        self.DeclareVectorOutputPort("command_status", len(COMMAND_STATUS), self._calc_status,
                                     prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("command_counts", lambda: Value[object]({}),
                                       self._calc_counts, prerequisites_of_calc=ticket)

    def gate(self, context):
        """The ``CommandGate`` in ``context``."""
        return context.get_abstract_state(self._gate_index).get_value().value

    def _reset(self, context, state):
        state.get_mutable_abstract_state(self._gate_index).set_value(Shared(self._make_gate()))

    def _update(self, context, state):
        # From ``state``, not ``context``: when the tick and an arm sample coincide, both
        # events' handlers run on the one ``state``, the second after the first.
        gate_state = state.get_mutable_abstract_state(self._gate_index)
        gate_state.set_value(_take(self._inbox, COMMAND_CHANNEL, gate_state.get_value().value,
                                   context.get_time()))

    def _latch(self, context, state):
        gate = self.gate(context)
        q = np.full(self._nq, np.nan) if gate.latest is None else gate.latest.q
        state.get_mutable_vector(self._command_index).SetFromVector(
            np.concatenate([gate.velocity, q, [gate.counts["ACCEPTED"]]]))

    def _calc_velocity(self, context, output):
        output.SetFromVector(
            context.get_discrete_state(self._command_index).get_value()[: self._nq])

    def _calc_status(self, context, output):
        gate = self.gate(context)
        c = gate.counts
        refused = (c["NON_FINITE"] + c["OVER_CAP"] + c["WRONG_TYPE"] + c["WRONG_SIZE"]
                   + c["LATE"] + c["FROM_FUTURE"])
        output.SetFromVector([
            float(gate.halted), -1.0 if gate.t_valid is None else gate.t_valid,
            c["ACCEPTED"], refused, c["NOT_NEWER"], c["WRONG_CHANNEL"], gate.halts])

    def _calc_counts(self, context, output):
        output.set_value(dict(self.gate(context).counts))


class JointSetpoint(LeafSystem):
    """The driver's joint setpoint ``[q_d, v_d]`` for the arm from the received commands.

    .. pydrake_system::

        name: JointSetpoint
        input_ports:
        - command
        output_ports:
        - desired_state

    Every ``time_step`` (s, the arm's sample period) q_d advances by ``time_step`` times the
    commanded velocity v (rad/s), as the controllers' joint interpolator does; at the first
    sample after a newly accepted command it first moves toward that command's q (the
    controller's own setpoint, rad) by at most ``max_correction_rad`` per joint, so that
    commands missed, late or held longer than a tick do not leave the arm off the
    controller's path; 0 integrates the velocities alone, as in lockstep, where q_d is then
    the interpolator's to the bit. (The command's q is the controller's setpoint when it
    published, which may include one sample after its tick: good to one sample's motion,
    not to the bit.) ``v_d`` is v; ``command`` is ``CommandReceiver``'s. Starts at
    ``initial_q``.
    """

    def __init__(self, *, initial_q, time_step, max_correction_rad):
        super().__init__()
        q0 = np.asarray(initial_q, dtype=float)
        self._nq = nq = len(q0)
        self._h = float(time_step)
        self._max_correction = float(max_correction_rad)
        self._command_port = self.DeclareVectorInputPort("command", 2 * nq + 1)
        # [q_d, accepted commands seen]
        self._index = self.DeclareDiscreteState(np.concatenate([q0, [0.0]]))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareVectorOutputPort("desired_state", 2 * nq, self._calc_desired)

    def _update(self, context, state):
        x = context.get_discrete_state(self._index).get_value()
        command = self._command_port.Eval(context)
        nq = self._nq
        q_d, v, seen = x[:nq], command[:nq], command[-1]
        if (self._max_correction > 0 and seen != x[-1]
                and np.all(np.isfinite(command[nq: 2 * nq]))):
            q_d = q_d + np.clip(command[nq: 2 * nq] - q_d, -self._max_correction,
                                self._max_correction)
        state.get_mutable_vector(self._index).SetFromVector(
            np.concatenate([q_d + self._h * v, [seen]]))

    def _calc_desired(self, context, output):
        x = context.get_discrete_state(self._index).get_value()
        output.SetFromVector(np.concatenate(
            [x[: self._nq], self._command_port.Eval(context)[: self._nq]]))


class StatusReceiver(LeafSystem):
    """The controller's arm status: the newest valid ``lcmt_jaco_status``.

    .. pydrake_system::

        name: StatusReceiver
        output_ports:
        - robot_state
        - status_utime
        - status_counts

    Takes the ``STATUS_CHANNEL`` messages from ``inbox`` every ``poll_period_s`` (s, from
    ``poll_offset_s``); ``robot_state`` is the newest accepted status's [q, v] (rad, rad/s),
    ``[initial_q, 0]`` before one, ``status_utime`` its ``utime`` (us; -1 before one).
    ``take_pending`` does the same from outside a simulation (the first status, before the
    Simulator initializes the controller from it).
    """

    def __init__(self, *, inbox, initial_q, poll_period_s, poll_offset_s):
        super().__init__()
        self._inbox = inbox
        self._q0 = np.asarray(initial_q, dtype=float)
        nq = len(self._q0)
        self._make_filter = lambda: NewestFilter(lambda data: decode_status(data, nq=nq),
                                                 restart_gap_s=RESTART_GAP_S)
        self._index = self.DeclareAbstractState(Value[object](Shared(self._make_filter())))
        self.DeclarePeriodicUnrestrictedUpdateEvent(poll_period_s, poll_offset_s, self._update)
        ticket = {self.abstract_state_ticket(self._index)}
        self.DeclareVectorOutputPort("robot_state", 2 * nq, self._calc_state,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("status_utime", 1, self._calc_utime,
                                     prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("status_counts", lambda: Value[object]({}),
                                       self._calc_counts, prerequisites_of_calc=ticket)

    def filter(self, context):
        """The ``NewestFilter`` in ``context``."""
        return context.get_abstract_state(self._index).get_value().value

    def _update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(
            _take(self._inbox, STATUS_CHANNEL, self.filter(context)))

    def take_pending(self, context):
        """Takes the pending statuses into ``context`` (this system's) at once."""
        context.get_mutable_abstract_state(self._index).set_value(
            _take(self._inbox, STATUS_CHANNEL, self.filter(context)))

    def _calc_state(self, context, output):
        latest = self.filter(context).latest
        if latest is None:
            output.SetFromVector(np.concatenate([self._q0, np.zeros_like(self._q0)]))
        else:
            output.SetFromVector(np.concatenate([latest.q, latest.v]))

    def _calc_utime(self, context, output):
        latest = self.filter(context).latest
        output.SetAtIndex(0, -1.0 if latest is None else float(latest.utime))

    def _calc_counts(self, context, output):
        output.set_value(dict(self.filter(context).counts))


class DetectionReceiver(LeafSystem):
    """The controller's view of the target from the received detections, as the station's
    estimator gives it in-process (``systems.perception.TargetEstimator``).

    .. pydrake_system::

        name: DetectionReceiver
        input_ports:
        - X_WE
        output_ports:
        - X_WGoal
        - X_WGoal_vector
        - keypoints_W
        - velocity_scale
        - detection_counts

    Takes the ``DETECTION_CHANNEL`` messages from ``inbox`` at every tick (``period_s``, s)
    in an unrestricted update, as the station's estimator takes its frames, and holds the
    newest valid one (by capture time). The held target pose
    is turned by the box symmetry nearest the gripper pose ``X_WE`` and composed with the
    grasp offset ``X_TG``: ``X_WGoal``; its inlier keypoints (``p_TK``'s labelling, resolved
    the same way) are ``keypoints_W`` (3n, m, NaN where not measured). Before the first
    detection the goal is the gripper's own pose, the keypoints NaN and ``velocity_scale``
    0; then it is 1 until ``lost_timeout_s`` (s) after the held frame's capture, and ramps
    to 0 in ``ramp_s`` (s).
    """

    def __init__(self, *, inbox, X_TG, p_TK, symmetries, lost_timeout_s, ramp_s, period_s):
        super().__init__()
        self._inbox = inbox
        self._X_TG = X_TG
        self._X_GT = X_TG.inverse()
        p_TK = np.asarray(p_TK, dtype=float).reshape(-1, 3)
        self._n = len(p_TK)
        self._symmetries = list(symmetries)
        self._permutations = [keypoint_permutation(p_TK, S) for S in self._symmetries]
        self._lost_timeout_s = float(lost_timeout_s)
        self._ramp_s = float(ramp_s)
        n = self._n
        self._make_filter = lambda: NewestFilter(
            lambda data: decode_detection(data, num_keypoints=n), restart_gap_s=RESTART_GAP_S)
        self._gripper_port = self.DeclareAbstractInputPort("X_WE", Value(RigidTransform()))
        self._index = self.DeclareAbstractState(Value[object](Shared(self._make_filter())))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        self._goal_port = self.DeclareAbstractOutputPort(
            "X_WGoal", lambda: Value(RigidTransform()), self._calc_goal)
        self.DeclareVectorOutputPort("X_WGoal_vector", 12, self._calc_goal_vector)
        self.DeclareVectorOutputPort("keypoints_W", 3 * n, self._calc_keypoints)
        self.DeclareVectorOutputPort("velocity_scale", 1, self._calc_scale)
        self.DeclareAbstractOutputPort(
            "detection_counts", lambda: Value[object]({}), self._calc_counts,
            prerequisites_of_calc={self.abstract_state_ticket(self._index)})

    def filter(self, context):
        """The ``NewestFilter`` in ``context``."""
        return context.get_abstract_state(self._index).get_value().value

    def _update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(
            _take(self._inbox, DETECTION_CHANNEL, self.filter(context)))

    def _held(self, context, latest):
        X_WT = RigidTransform(RotationMatrix(latest.R_WT), latest.p_WT)
        return resolve_held_target(X_WT, latest.p_WK,
                                   self._gripper_port.Eval(context).rotation(),
                                   X_TG=self._X_TG, symmetries=self._symmetries,
                                   permutations=self._permutations)

    def _calc_goal(self, context, output):
        latest = self.filter(context).latest
        if latest is None:
            X_WT = self._gripper_port.Eval(context).multiply(self._X_GT)
        else:
            X_WT = self._held(context, latest)[0]
        output.set_value(X_WT.multiply(self._X_TG))

    def _calc_goal_vector(self, context, output):
        output.SetFromVector(pose_to_vector(self._goal_port.Eval(context)))

    def _calc_keypoints(self, context, output):
        latest = self.filter(context).latest
        if latest is None:
            output.SetFromVector(np.full(3 * self._n, np.nan))
        else:
            output.SetFromVector(self._held(context, latest)[1].ravel())

    def _calc_scale(self, context, output):
        latest = self.filter(context).latest
        if latest is None:
            output.SetAtIndex(0, 0.0)
            return
        since = context.get_time() - from_utime(latest.utime)
        output.SetAtIndex(0, lost_velocity_scale(since, lost_timeout_s=self._lost_timeout_s,
                                                 ramp_s=self._ramp_s))

    def _calc_counts(self, context, output):
        output.set_value(dict(self.filter(context).counts))


class ObstacleReceiver(LeafSystem):
    """The controller's moving obstacles from the received ``lcmt_dct_obstacles``: what the
    station's ``MovingObstacleSource`` gives an in-process controller, and the boxes'
    twists.

    .. pydrake_system::

        name: ObstacleReceiver
        output_ports:
        - geometry_pose
        - X_WO
        - moving_twists
        - obstacle_counts

    Registers one geometry frame per box of ``sizes`` (m; the scenario's moving obstacles,
    named ``names``) with ``scene_graph``, a box with the proximity role, and takes the
    ``OBSTACLE_CHANNEL`` messages from ``inbox`` at every tick (``period_s``, s) in an
    unrestricted update, as the station's source samples its boxes, holding the newest valid
    one. ``geometry_pose`` places the boxes in ``scene_graph``; ``X_WO`` is their poses, 12
    numbers each (``sensing.pose_to_vector``); ``moving_twists`` is ``[v_WO, w_WO, p_WO]``
    of each box (m/s, rad/s, m; the ``ObstacleClearanceMonitor``'s input). Before the first
    message the boxes are at ``initial_poses`` (``RigidTransform``, as written in the
    scenario) at rest. ``take_pending`` takes the pending messages from outside a simulation
    (the first one, with the first status).
    """

    def __init__(self, *, inbox, scene_graph, names, sizes, initial_poses, period_s):
        super().__init__()
        self._inbox = inbox
        self._source_id = scene_graph.RegisterSource("received_obstacles")
        self._frames = []
        self._geometry_ids = []
        for name, size in zip(names, sizes):
            frame_id = scene_graph.RegisterFrame(self._source_id, GeometryFrame(name))
            geometry = GeometryInstance(RigidTransform(), Box(*size), name)
            geometry.set_proximity_properties(ProximityProperties())
            self._geometry_ids.append(
                scene_graph.RegisterGeometry(self._source_id, frame_id, geometry))
            self._frames.append(frame_id)
        n = len(self._frames)
        self._initial = MovingObstacles(
            utime=-1, p_WO=np.array([X.translation() for X in initial_poses]).reshape(n, 3),
            R_WO=np.array([X.rotation().matrix() for X in initial_poses]).reshape(n, 3, 3),
            v_WO=np.zeros((n, 3)), w_WO=np.zeros((n, 3)))
        self._make_filter = lambda: NewestFilter(
            lambda data: decode_obstacles(data, num_obstacles=n), restart_gap_s=RESTART_GAP_S)
        self._index = self.DeclareAbstractState(Value[object](Shared(self._make_filter())))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        ticket = {self.abstract_state_ticket(self._index)}
        self.DeclareAbstractOutputPort("geometry_pose", lambda: Value(FramePoseVector()),
                                       self._calc_geometry_pose, prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("X_WO", 12 * n, self._calc_poses,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("moving_twists", 9 * n, self._calc_twists,
                                     prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("obstacle_counts", lambda: Value[object]({}),
                                       self._calc_counts, prerequisites_of_calc=ticket)

    @property
    def source_id(self):
        return self._source_id

    @property
    def geometry_ids(self):
        """The boxes' geometries, in the order of ``sizes``."""
        return list(self._geometry_ids)

    def filter(self, context):
        """The ``NewestFilter`` in ``context``."""
        return context.get_abstract_state(self._index).get_value().value

    def _update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(
            _take(self._inbox, OBSTACLE_CHANNEL, self.filter(context)))

    def take_pending(self, context):
        """Takes the pending messages into ``context`` (this system's) at once."""
        context.get_mutable_abstract_state(self._index).set_value(
            _take(self._inbox, OBSTACLE_CHANNEL, self.filter(context)))

    def _latest(self, context):
        latest = self.filter(context).latest
        return self._initial if latest is None else latest

    def _poses(self, context):
        latest = self._latest(context)
        return [RigidTransform(RotationMatrix(R), p) for p, R in zip(latest.p_WO, latest.R_WO)]

    def _calc_geometry_pose(self, context, output):
        poses = FramePoseVector()
        for frame_id, X_WO in zip(self._frames, self._poses(context)):
            poses.set_value(frame_id, X_WO)
        output.set_value(poses)

    def _calc_poses(self, context, output):
        output.SetFromVector(np.concatenate(
            [pose_to_vector(X_WO) for X_WO in self._poses(context)]))

    def _calc_twists(self, context, output):
        latest = self._latest(context)
        output.SetFromVector(np.concatenate([latest.v_WO, latest.w_WO, latest.p_WO],
                                            axis=1).ravel())

    def _calc_counts(self, context, output):
        output.set_value(dict(self.filter(context).counts))


class CommandSender(LeafSystem):
    """Publishes the controller's command ``PUBLISH_DELAY_S`` after each of its ticks.

    .. pydrake_system::

        name: CommandSender
        input_ports:
        - commanded_velocity
        - desired_state
        - status_utime
        output_ports: []

    Every ``period_s`` (s) it publishes on ``COMMAND_CHANNEL`` the ``commanded_velocity``
    (rad/s) and the setpoint q_d of ``desired_state`` ([q_d, v_d], rad, rad/s), tagged with
    ``status_utime`` (us): the status the tick's command was computed from. Nothing before
    the first status.
    """

    def __init__(self, *, lcm, nq, period_s):
        super().__init__()
        self._lcm = lcm
        self._nq = nq
        self._velocity_port = self.DeclareVectorInputPort("commanded_velocity", nq)
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * nq)
        self._utime_port = self.DeclareVectorInputPort("status_utime", 1)
        self.DeclarePeriodicPublishEvent(period_s, PUBLISH_DELAY_S, self._publish)

    def _publish(self, context):
        utime = self._utime_port.Eval(context)[0]
        if utime < 0:
            return
        command = JointCommand(utime=int(utime), q=self._desired_port.Eval(context)[: self._nq],
                               v=self._velocity_port.Eval(context))
        self._lcm.Publish(COMMAND_CHANNEL, encode_command(command))
