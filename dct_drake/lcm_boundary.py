"""The hardware boundary in plain Python: the LCM messages, their checks and the watchdog.

Two processes exchange three messages, four with moving obstacles (``docs/hardware.md``):

- ``GEN3_STATUS`` (``drake.lcmt_jaco_status``, driver -> control, every control tick): the
  arm's measured joint positions (rad) and velocities (rad/s) at ``utime``;
- ``DCT_DETECTION`` (``dct_drake.lcmtypes.lcmt_dct_detection``, ours, driver -> control,
  once per frame the measurement gate accepted): the measured target pose and inlier
  keypoints, the capture time and the frame index;
- ``DCT_OBSTACLES`` (``dct_drake.lcmtypes.lcmt_dct_obstacles``, ours, driver -> control,
  every control tick before the status, only with moving obstacles): each moving box's
  pose and twist at the tick;
- ``GEN3_COMMAND`` (``drake.lcmt_jaco_command``, control -> driver, every control tick): the
  commanded joint velocities (rad/s) and the controller's integrated setpoint q_d (rad);
  ``utime`` echoes the status the command was computed from, so the driver can tell its
  age on its own clock.

Every message is checked before it counts (``MessageReason``): it must decode exactly (its
type's fingerprint, and its length equal to its re-encoding: truncated or padded messages
are refused), have the sizes this arm and target have, be finite, and be newer than the last
accepted one by ``utime`` (a duplicate or an out-of-order message is ignored). A command must
also be within the speed cap and not older than ``max_age_s`` when it arrives. Messages on a
channel nobody listens to are counted by the ``MessageInbox``.

The ``CommandGate`` is the driver's watchdog: without a valid command for ``timeout_s`` it
halts the arm (zero joint velocity; the driver's joint interpolator then holds the position).
Times are the driver's (simulated) clock, in s; ``utime`` is in microseconds.
"""

from collections import deque
import dataclasses as dc
import enum
import math
import re
import struct
import time

import numpy as np

from drake import lcmt_jaco_command, lcmt_jaco_status

from dct_drake.lcmtypes import lcmt_dct_detection, lcmt_dct_obstacles

STATUS_CHANNEL = "GEN3_STATUS"
COMMAND_CHANNEL = "GEN3_COMMAND"
DETECTION_CHANNEL = "DCT_DETECTION"
OBSTACLE_CHANNEL = "DCT_OBSTACLES"
LCM_SELF_TEST = "LCM_SELF_TEST"
"""The channel of the udpm provider's own start-up test message (not a wrong channel)."""
WATCHDOG_S = 0.1
"""Without a valid command for this long (s) the driver halts the arm."""
SPEED_CAP_RTOL = 1e-9
"""A command speed up to the cap times (1 + this) is within the cap (round-off)."""
FUTURE_SLACK_S = 1e-6
"""A command may carry a ``utime`` up to this far (s) after the driver's time (rounding)."""


def to_utime(t_s):
    """Time (s) -> LCM ``utime`` (us), rounded."""
    return int(round(float(t_s) * 1e6))


def from_utime(utime):
    """LCM ``utime`` (us) -> time (s)."""
    return utime / 1e6


class MessageReason(enum.Enum):
    """What became of a message that reached a receiver."""

    ACCEPTED = "accepted"
    NOT_NEWER = "utime not newer than the last accepted (duplicate or out of order)"
    RESTARTED = "utime far behind the last accepted: the sender restarted (accepted)"
    LATE = "older than the allowed age on arrival"
    FROM_FUTURE = "utime after the receiver's time"
    WRONG_TYPE = "not the channel's message type (fingerprint)"
    WRONG_SIZE = "truncated, padded or of the wrong array sizes"
    NON_FINITE = "NaN or inf in the message"
    OVER_CAP = "a joint speed above the cap"
    WRONG_CHANNEL = "on a channel nobody listens to"


RESTART_GAP_S = 1.0
"""A status or detection this far (s) behind the last accepted one is a restarted sender's
(its clock began again), not a late message: the receivers take it as the new latest."""


def empty_counts():
    """``{MessageReason name: 0}``."""
    return {reason.name: 0 for reason in MessageReason}


class MessageError(ValueError):
    """A message that cannot be used; ``reason`` is its ``MessageReason``."""

    def __init__(self, reason, detail=""):
        super().__init__(f"{reason.value}{': ' + detail if detail else ''}")
        self.reason = reason


def _decode(lcm_type, data):
    """The ``lcm_type`` message of ``data``, which must be exactly its encoding."""
    data = bytes(data)
    if data[:8] != lcm_type._get_packed_fingerprint():
        raise MessageError(MessageReason.WRONG_TYPE)
    try:
        message = lcm_type.decode(data)
    except (ValueError, struct.error) as error:
        raise MessageError(MessageReason.WRONG_SIZE, str(error)) from None
    if len(message.encode()) != len(data):
        raise MessageError(MessageReason.WRONG_SIZE, f"{len(data)} bytes")
    return message


def _finite(*arrays):
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise MessageError(MessageReason.NON_FINITE)


@dc.dataclass(frozen=True, kw_only=True)
class ArmStatus:
    """The arm's measured state at ``utime`` (us): q (rad), v (rad/s)."""

    utime: int
    q: np.ndarray
    v: np.ndarray


@dc.dataclass(frozen=True, kw_only=True)
class JointCommand:
    """A joint command: v (rad/s) to follow, q (rad) the controller's setpoint, ``utime``
    (us) the status it answers."""

    utime: int
    q: np.ndarray
    v: np.ndarray


@dc.dataclass(frozen=True, kw_only=True)
class Detection:
    """An accepted detection: capture ``utime`` (us), ``frame_id``, the measured target pose
    ``p_WT`` (3,) m, ``R_WT`` (3, 3), and the inlier keypoints ``p_WK`` (n, 3) m in W (NaN
    rows elsewhere), in the model's labelling."""

    utime: int
    frame_id: int
    p_WT: np.ndarray
    R_WT: np.ndarray
    p_WK: np.ndarray


@dc.dataclass(frozen=True, kw_only=True)
class MovingObstacles:
    """The moving boxes at ``utime`` (us), in the scenario's order: poses ``p_WO`` (n, 3) m
    and ``R_WO`` (n, 3, 3), twists ``v_WO`` (n, 3) m/s of their origins and ``w_WO`` (n, 3)
    rad/s, in W."""

    utime: int
    p_WO: np.ndarray
    R_WO: np.ndarray
    v_WO: np.ndarray
    w_WO: np.ndarray


def encode_status(status):
    message = lcmt_jaco_status()
    message.utime = int(status.utime)
    message.num_joints = len(status.q)
    message.joint_position = [float(x) for x in status.q]
    message.joint_velocity = [float(x) for x in status.v]
    zeros = [0.0] * message.num_joints
    message.joint_torque = zeros
    message.joint_torque_external = zeros
    message.joint_current = zeros
    message.num_fingers = 0
    return message.encode()


def _decode_joints(message_type, data, *, nq):
    """``(utime, q, v)`` of a Jaco status or command in ``data``: ``nq`` joints, no fingers,
    finite values (raises ``MessageError``)."""
    message = _decode(message_type, data)
    if message.num_joints != nq or message.num_fingers != 0:
        raise MessageError(MessageReason.WRONG_SIZE, f"{message.num_joints} joints")
    q = np.array(message.joint_position, dtype=float)
    v = np.array(message.joint_velocity, dtype=float)
    _finite(q, v)
    return message.utime, q, v


def decode_status(data, *, nq):
    """The ``ArmStatus`` in ``data`` (raises ``MessageError``)."""
    utime, q, v = _decode_joints(lcmt_jaco_status, data, nq=nq)
    return ArmStatus(utime=utime, q=q, v=v)


def encode_command(command):
    message = lcmt_jaco_command()
    message.utime = int(command.utime)
    message.num_joints = len(command.v)
    message.joint_position = [float(x) for x in command.q]
    message.joint_velocity = [float(x) for x in command.v]
    message.num_fingers = 0
    return message.encode()


def decode_command(data, *, nq):
    """The ``JointCommand`` in ``data`` (raises ``MessageError``; the cap is the gate's)."""
    utime, q, v = _decode_joints(lcmt_jaco_command, data, nq=nq)
    return JointCommand(utime=utime, q=q, v=v)


def encode_detection(detection):
    message = lcmt_dct_detection()
    message.utime = int(detection.utime)
    message.frame_id = int(detection.frame_id)
    message.p_WT = [float(x) for x in detection.p_WT]
    message.R_WT = [[float(x) for x in row] for row in detection.R_WT]
    message.num_keypoints = len(detection.p_WK)
    message.p_WK = [[float(x) for x in row] for row in detection.p_WK]
    return message.encode()


def decode_detection(data, *, num_keypoints):
    """The ``Detection`` in ``data`` (raises ``MessageError``). Keypoint rows may be NaN
    (not inliers); the pose must be finite."""
    message = _decode(lcmt_dct_detection, data)
    if message.num_keypoints != num_keypoints:
        raise MessageError(MessageReason.WRONG_SIZE, f"{message.num_keypoints} keypoints")
    p_WT = np.array(message.p_WT, dtype=float)
    R_WT = np.array(message.R_WT, dtype=float).reshape(3, 3)
    p_WK = np.array(message.p_WK, dtype=float).reshape(num_keypoints, 3)
    _finite(p_WT, R_WT)
    if np.any(np.isinf(p_WK)):
        raise MessageError(MessageReason.NON_FINITE)
    return Detection(utime=message.utime, frame_id=message.frame_id, p_WT=p_WT, R_WT=R_WT,
                     p_WK=p_WK)


def encode_obstacles(obstacles):
    message = lcmt_dct_obstacles()
    message.utime = int(obstacles.utime)
    message.num_obstacles = len(obstacles.p_WO)
    message.p_WO = [[float(x) for x in row] for row in obstacles.p_WO]
    message.R_WO = [[[float(x) for x in row] for row in R] for R in obstacles.R_WO]
    message.v_WO = [[float(x) for x in row] for row in obstacles.v_WO]
    message.w_WO = [[float(x) for x in row] for row in obstacles.w_WO]
    return message.encode()


def decode_obstacles(data, *, num_obstacles):
    """The ``MovingObstacles`` in ``data``: ``num_obstacles`` boxes, finite values (raises
    ``MessageError``)."""
    message = _decode(lcmt_dct_obstacles, data)
    if message.num_obstacles != num_obstacles:
        raise MessageError(MessageReason.WRONG_SIZE, f"{message.num_obstacles} obstacles")
    n = num_obstacles
    fields = {
        "p_WO": np.array(message.p_WO, dtype=float).reshape(n, 3),
        "R_WO": np.array(message.R_WO, dtype=float).reshape(n, 3, 3),
        "v_WO": np.array(message.v_WO, dtype=float).reshape(n, 3),
        "w_WO": np.array(message.w_WO, dtype=float).reshape(n, 3),
    }
    _finite(*fields.values())
    return MovingObstacles(utime=message.utime, **fields)


def message_utime(data):
    """The ``utime`` of an encoded LCM message whose first field it is (None if too short):
    all four of ours."""
    if len(data) < 16:
        return None
    return struct.unpack(">q", bytes(data[8:16]))[0]


class NewestFilter:
    """Keeps the newest valid message of one channel.

    ``decode(data)`` returns the message (with a ``utime``) or raises ``MessageError``;
    ``offer`` counts what became of each message (``counts``, by ``MessageReason`` name) and
    keeps it as ``latest`` only when its ``utime`` is newer than the latest's, or, with
    ``restart_gap_s``, more than that far (s) behind it: the sender restarted and its clock
    began again (``RESTARTED``, kept as the new latest). Without it a restarted sender's
    messages are all ``NOT_NEWER`` until its clock passes the old one.
    """

    def __init__(self, decode, *, restart_gap_s=None):
        self._decode = decode
        self._restart_gap_us = None if restart_gap_s is None else to_utime(restart_gap_s)
        self.latest = None
        self.counts = empty_counts()

    def copy(self):
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.counts = dict(self.counts)
        return other

    def check(self, message):
        """Further checks of a decoded message (raise ``MessageError``); none here."""

    def offer(self, data):
        """Checks ``data``; returns its ``MessageReason``."""
        reason = MessageReason.ACCEPTED
        try:
            message = self._decode(data)
            self.check(message)
            if self.latest is not None and message.utime <= self.latest.utime:
                if (self._restart_gap_us is None
                        or message.utime >= self.latest.utime - self._restart_gap_us):
                    raise MessageError(MessageReason.NOT_NEWER)
                reason = MessageReason.RESTARTED
        except MessageError as error:
            self.counts[error.reason.name] += 1
            return error.reason
        self.latest = message
        self.counts[reason.name] += 1
        return reason


class CommandGate(NewestFilter):
    """The driver's side of the command channel: checks, ordering and the watchdog.

    ``step(t, messages)`` at driver time t (s) offers the messages received since the last
    step and returns the joint velocity (rad/s) to apply: the latest accepted command's, or
    zero (``halted``) when none was accepted within ``timeout_s`` (s) before t. A command
    must be within ``max_joint_speed`` (rad/s, every joint), arrive at most ``max_age_s``
    (s) after the status it answers, and not from after t. ``halts`` counts the watchdog's
    trips (a halt after a valid command; the start is halted too, and not counted).
    """

    def __init__(self, *, nq, max_joint_speed, timeout_s=WATCHDOG_S, max_age_s=WATCHDOG_S):
        super().__init__(lambda data: decode_command(data, nq=nq))
        self.nq = nq
        self.max_joint_speed = float(max_joint_speed)
        self.timeout_s = float(timeout_s)
        self.max_age_s = float(max_age_s)
        self.t_valid = None
        """Driver time (s) at which the latest command was accepted; None before one."""
        self.halted = True
        self.halts = 0
        self.velocity = np.zeros(nq)
        self._t = -math.inf

    def check(self, message):
        if np.max(np.abs(message.v)) > self.max_joint_speed * (1.0 + SPEED_CAP_RTOL):
            raise MessageError(MessageReason.OVER_CAP)
        t_command = from_utime(message.utime)
        if t_command > self._t + FUTURE_SLACK_S:
            raise MessageError(MessageReason.FROM_FUTURE)
        if self._t - t_command > self.max_age_s:
            raise MessageError(MessageReason.LATE)

    def step(self, t, messages=()):
        """Offers ``messages`` (encoded) at time t (s); returns the velocity to apply."""
        self._t = float(t)
        for data in messages:
            if self.offer(data) is MessageReason.ACCEPTED:
                self.t_valid = self._t
        halted = self.t_valid is None or self._t - self.t_valid >= self.timeout_s - 1e-9
        if halted and not self.halted:
            self.halts += 1
        self.halted = halted
        self.velocity = np.zeros(self.nq) if halted else self.latest.v
        return self.velocity


class MessageInbox:
    """What reaches one LCM instance, queued per channel for the receivers to take.

    A message on one of ``channels`` is queued (oldest first) until a receiver ``take``s it;
    one on any channel but those and ``ignore`` (this process's own outputs, heard back over
    multicast) is dropped and counted (``wrong_channel``). This is the socket's buffer,
    outside the Context as LCM's own is: the receivers keep what they decide in their
    Context state. ``pump`` and ``wait_for`` hand pending messages to the inbox
    (``LcmInterfaceSystem`` does the same at every simulator step).

    Each channel has a subscription of its own, and the unknown channels one regex
    subscription (``(?!known$|...).*``): DrakeLcm keeps one message per subscription between
    two pumps and drops the rest (measured: of 10 messages sent back to back, 1 arrives), so
    a catch-all subscription would drop a command that arrives with a message on another
    channel. Two messages on one channel between pumps still lose the second (the boundary
    sends one per channel and tick).
    """

    def __init__(self, lcm, *, channels, ignore=()):
        self._lcm = lcm
        self._queues = {channel: deque() for channel in channels}
        self.wrong_channel = 0
        for channel, queue in self._queues.items():
            lcm.Subscribe(channel, queue.append)
        known = "|".join(f"{re.escape(channel)}$" for channel in (*channels, *ignore))
        lcm.SubscribeMultichannel(f"(?!{known}).*", self._count_wrong_channel)

    def _count_wrong_channel(self, channel, data):
        # Called from LCM's C callback: must not raise.
        self.wrong_channel += 1

    def take(self, channel):
        """The messages of ``channel`` received and not yet taken, oldest first."""
        queue = self._queues[channel]
        messages = list(queue)
        queue.clear()
        return messages

    def requeue(self, channel, data):
        """Puts ``data`` back at the front of ``channel``'s queue (taken again next)."""
        self._queues[channel].appendleft(data)

    def pending(self, channel):
        """The messages of ``channel`` not yet taken (left in the queue)."""
        return list(self._queues[channel])

    def pump(self, timeout_s=0.0):
        """Handles pending LCM messages, waiting up to ``timeout_s`` (s) for the first."""
        return self._lcm.HandleSubscriptions(max(0, int(round(timeout_s * 1000))))

    def wait_for(self, channel, predicate, *, timeout_s):
        """Pumps until a queued message of ``channel`` satisfies ``predicate(data)``; False
        after ``timeout_s`` (s of wall time) without one."""
        deadline = time.monotonic() + timeout_s
        while True:
            if any(predicate(data) for data in self._queues[channel]):
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.pump(min(remaining, 0.05))
