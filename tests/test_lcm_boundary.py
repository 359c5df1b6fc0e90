"""The LCM boundary's plain-Python cores: messages, checks, ordering, the watchdog, the inbox
(no processes; ``test_lcm_processes.py`` runs the two commands)."""

import math

import numpy as np
import pytest

from dct_drake.lcm_boundary import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    WATCHDOG_S,
    ArmStatus,
    CommandGate,
    Detection,
    JointCommand,
    MovingObstacles,
    MessageError,
    MessageInbox,
    MessageReason,
    NewestFilter,
    decode_command,
    decode_detection,
    decode_obstacles,
    decode_status,
    encode_command,
    encode_detection,
    encode_obstacles,
    encode_status,
    message_utime,
    to_utime,
)

NQ = 7
CAP = 1.0472


def _command(t, v=0.1, q=0.0):
    return encode_command(JointCommand(utime=to_utime(t), q=np.full(NQ, q),
                                       v=np.full(NQ, v) if np.isscalar(v) else np.asarray(v)))


def test_messages_round_trip_bit_exactly():
    rng = np.random.default_rng(0)
    q, v = rng.normal(size=NQ), rng.normal(size=NQ)
    status = decode_status(encode_status(ArmStatus(utime=123, q=q, v=v)), nq=NQ)
    assert status.utime == 123 and np.array_equal(status.q, q) and np.array_equal(status.v, v)
    command = decode_command(encode_command(JointCommand(utime=7, q=q, v=v)), nq=NQ)
    assert command.utime == 7 and np.array_equal(command.q, q) and np.array_equal(command.v, v)
    p_WK = rng.normal(size=(8, 3))
    p_WK[3] = np.nan  # not an inlier
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    sent = Detection(utime=33333, frame_id=4, p_WT=rng.normal(size=3), R_WT=R, p_WK=p_WK)
    got = decode_detection(encode_detection(sent), num_keypoints=8)
    assert (got.utime, got.frame_id) == (33333, 4)
    assert np.array_equal(got.p_WT, sent.p_WT) and np.array_equal(got.R_WT, R)
    assert np.array_equal(got.p_WK, p_WK, equal_nan=True)
    assert message_utime(encode_detection(sent)) == 33333


def test_the_obstacle_message_round_trips_and_is_checked():
    rng = np.random.default_rng(1)
    R = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(2)])
    sent = MovingObstacles(utime=40000, p_WO=rng.normal(size=(2, 3)), R_WO=R,
                           v_WO=rng.normal(size=(2, 3)), w_WO=rng.normal(size=(2, 3)))
    data = encode_obstacles(sent)
    got = decode_obstacles(data, num_obstacles=2)
    assert got.utime == 40000 and message_utime(data) == 40000
    for name in ("p_WO", "R_WO", "v_WO", "w_WO"):
        assert np.array_equal(getattr(got, name), getattr(sent, name)), name
    with pytest.raises(MessageError) as error:
        decode_obstacles(data, num_obstacles=1)
    assert error.value.reason is MessageReason.WRONG_SIZE
    with pytest.raises(MessageError) as error:
        decode_obstacles(data[:-8], num_obstacles=2)
    assert error.value.reason is MessageReason.WRONG_SIZE
    bad = MovingObstacles(utime=1, p_WO=np.full((1, 3), np.nan), R_WO=np.eye(3)[None],
                          v_WO=np.zeros((1, 3)), w_WO=np.zeros((1, 3)))
    with pytest.raises(MessageError) as error:
        decode_obstacles(encode_obstacles(bad), num_obstacles=1)
    assert error.value.reason is MessageReason.NON_FINITE


@pytest.mark.parametrize("data, reason", [
    (encode_status(ArmStatus(utime=1, q=np.zeros(NQ), v=np.zeros(NQ))), "WRONG_TYPE"),
    (_command(0.0)[:-3], "WRONG_SIZE"),
    (_command(0.0) + b"\0\0\0\0", "WRONG_SIZE"),
    (encode_command(JointCommand(utime=1, q=np.zeros(6), v=np.zeros(6))), "WRONG_SIZE"),
    (_command(0.0, v=[0.1, math.nan, 0, 0, 0, 0, 0]), "NON_FINITE"),
    (b"", "WRONG_TYPE"),
])
def test_a_bad_command_is_refused_with_its_reason(data, reason):
    with pytest.raises(MessageError) as error:
        decode_command(data, nq=NQ)
    assert error.value.reason is MessageReason[reason]


def test_only_newer_messages_count():
    newest = NewestFilter(lambda data: decode_command(data, nq=NQ))
    order = [0.00, 0.01, 0.01, 0.03, 0.02, 0.04]  # a duplicate, then one out of order
    reasons = [newest.offer(_command(t)).name for t in order]
    assert reasons == ["ACCEPTED", "ACCEPTED", "NOT_NEWER", "ACCEPTED", "NOT_NEWER",
                       "ACCEPTED"]
    assert newest.latest.utime == to_utime(0.04)
    assert newest.counts["ACCEPTED"] == 4 and newest.counts["NOT_NEWER"] == 2


def _gate():
    return CommandGate(nq=NQ, max_joint_speed=CAP)


def test_nan_and_over_cap_commands_are_refused_and_counted():
    gate = _gate()
    gate.step(0.0, [_command(0.0, v=0.2)])
    v = gate.step(0.01, [_command(0.01, v=[math.nan] + [0] * 6),
                         _command(0.01, v=[CAP * 1.01] + [0] * 6)])
    assert gate.counts["NON_FINITE"] == 1 and gate.counts["OVER_CAP"] == 1
    assert np.all(v == 0.2)  # the last valid command holds
    # The cap itself (and round-off above it) is allowed.
    gate.step(0.02, [_command(0.02, v=[-CAP] + [0] * 6)])
    assert gate.counts["ACCEPTED"] == 2


def test_the_watchdog_halts_the_arm_within_its_timeout_and_resumes():
    gate = _gate()
    assert gate.halted and np.all(gate.step(0.0) == 0)  # halted until a first command
    gate.step(0.01, [_command(0.01, v=0.3)])
    h = 1.0 / 300.0
    times = 0.01 + h * np.arange(1, 40)
    halted = {round(t, 6): gate.step(t)[0] == 0 for t in times}  # no command: dropped
    assert all(not stop for t, stop in halted.items() if t < 0.01 + WATCHDOG_S - 1e-6)
    assert all(stop for t, stop in halted.items() if t >= 0.01 + WATCHDOG_S - 1e-9)
    assert gate.halts == 1
    v = gate.step(0.2, [_command(0.2, v=0.1)])
    assert not gate.halted and np.all(v == 0.1)


def test_late_and_future_commands_are_refused():
    gate = _gate()
    gate.step(0.5, [_command(0.5 - WATCHDOG_S - 0.01)])  # answers a status older than 0.1 s
    assert gate.counts["LATE"] == 1 and gate.halted
    gate.step(0.5, [_command(0.6)])  # a clock ahead of the driver's would block later ones
    assert gate.counts["FROM_FUTURE"] == 1
    gate.step(0.5, [_command(0.45)])  # late, but within the age: used
    assert gate.counts["ACCEPTED"] == 1 and not gate.halted


def test_the_gate_copy_keeps_its_own_counts():
    gate = _gate()
    gate.step(0.0, [_command(0.0)])
    copy = gate.copy()
    copy.step(0.01, [_command(0.01)])
    assert gate.counts["ACCEPTED"] == 1 and copy.counts["ACCEPTED"] == 2


def test_the_inbox_queues_its_channels_and_counts_the_others():
    from pydrake.lcm import DrakeLcm

    lcm = DrakeLcm("memq://")
    inbox = MessageInbox(lcm, channels=[COMMAND_CHANNEL], ignore=[STATUS_CHANNEL])
    for channel, data in [(COMMAND_CHANNEL, b"a"), ("GEN3_COMMANDS", b"x"),
                          (STATUS_CHANNEL, b"own"), ("OTHER", b"y"), (COMMAND_CHANNEL, b"b")]:
        lcm.Publish(channel, data)
        inbox.pump()
    assert inbox.pending(COMMAND_CHANNEL) == [b"a", b"b"]
    assert inbox.take(COMMAND_CHANNEL) == [b"a", b"b"] and inbox.take(COMMAND_CHANNEL) == []
    assert inbox.wrong_channel == 2
    assert not inbox.wait_for(COMMAND_CHANNEL, lambda data: True, timeout_s=0.01)


@pytest.mark.parametrize("url, ok", [
    ("memq://", True),
    ("udpm://239.255.76.67:7667?ttl=0", True),
    ("udpm://239.1.2.3:20000?ttl=0", True),
    ("udpm://239.255.76.67:7667?ttl=1", False),
    ("udpm://239.255.76.67:7667", False),
    ("udpm://224.0.0.251:7667?ttl=0", False),
    ("udpm://127.0.0.1:7667?ttl=0", False),
    ("udpm://10.0.0.1:7667?ttl=0", False),
    ("tcpq://127.0.0.1:7700", False),
    ("udpm://239.255.76.67?ttl=0", False),
])
def test_only_local_lcm_urls_are_accepted(url, ok):
    from dct_drake.hardware import check_lcm_url
    from dct_drake.validation import InputError

    if ok:
        assert check_lcm_url("--lcm", url) == url
    else:
        with pytest.raises(InputError, match="--lcm"):
            check_lcm_url("--lcm", url)


@pytest.mark.parametrize("argv, fragment", [
    (["driver", "mixed_disturbance", "--lcm", "udpm://239.0.0.1:7667?ttl=1", "--out", "x"],
     "--lcm"),
    (["control", "mixed_disturbance", "--lcm", "udpm://192.168.1.2:7667?ttl=0"], "--lcm"),
    (["driver", "mixed_disturbance", "--lcm", "memq://"], "--out"),
    (["control", "mixed_disturbance", "--lcm", "memq://", "--method", "nope"], "--method"),
    (["control", "mixed_disturbance", "--lcm", "memq://", "--lockstep-timeout", "-1"],
     "--lockstep-timeout"),
])
def test_bad_hardware_flags_exit_2_with_one_line(argv, fragment, capsys, tmp_path,
                                                 monkeypatch):
    from dct_drake.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and fragment in err


@pytest.mark.parametrize("overrides, fragment", [
    ("{perception: {mode: ground_truth}}", "ground_truth"),
])
def test_what_the_boundary_does_not_carry_is_refused(overrides, fragment):
    from dct_drake.hardware import check_boundary_scenario
    from dct_drake.models import resolve_scenario
    from dct_drake.scenario import load_scenario
    from dct_drake.validation import InputError

    scenario = load_scenario(resolve_scenario("mixed_disturbance"), overrides=overrides)
    with pytest.raises(InputError, match=fragment):
        check_boundary_scenario(scenario, "here")


@pytest.mark.parametrize("max_correction", [0.0, 0.01])
def test_the_driver_setpoint_integrates_and_moves_toward_the_commanded_q(max_correction):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from dct_drake.systems.lcm_bridge import JointSetpoint

    h, v, q_cmd = 0.01, 0.2, 0.5
    builder = DiagramBuilder()
    setpoint = builder.AddSystem(JointSetpoint(initial_q=np.zeros(2), time_step=h,
                                               max_correction_rad=max_correction))
    command = builder.AddSystem(ConstantVectorSource(np.array([v, v, q_cmd, q_cmd, 1.0])))
    builder.Connect(command.get_output_port(), setpoint.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(10 * h + h / 2)  # 11 samples: t = 0, h, ..., 10 h
    desired = diagram.GetSubsystemByName(setpoint.get_name()).get_output_port().Eval(
        setpoint.GetMyContextFromRoot(simulator.get_context()))
    # One correction, at the first sample that sees the new command, then integration.
    assert desired[:2] == pytest.approx(max_correction + 11 * h * v)
    assert np.all(desired[2:] == v)


def test_a_restarted_sender_is_taken_up_again_after_a_long_gap_back():
    """A driver restarted mid-run starts its clock again: its statuses are far behind the
    last accepted one. Without a restart gap they are refused for ever (the controller would
    hold the last state); with it the first is taken as the new session's and counted."""
    stubborn = NewestFilter(lambda data: decode_command(data, nq=NQ))
    restarting = NewestFilter(lambda data: decode_command(data, nq=NQ), restart_gap_s=1.0)
    order = [5.00, 5.01, 4.50, 0.00, 0.01, 0.01]  # late by 0.5 s, then a restart at 0
    assert [stubborn.offer(_command(t)).name for t in order] == [
        "ACCEPTED", "ACCEPTED", "NOT_NEWER", "NOT_NEWER", "NOT_NEWER", "NOT_NEWER"]
    assert [restarting.offer(_command(t)).name for t in order] == [
        "ACCEPTED", "ACCEPTED", "NOT_NEWER", "RESTARTED", "ACCEPTED", "NOT_NEWER"]
    assert restarting.latest.utime == to_utime(0.01)
    assert restarting.counts["RESTARTED"] == 1 and restarting.counts["NOT_NEWER"] == 2


def test_the_control_process_gives_dct_the_goal_estimates_sigma_when_it_asks():
    # With the eta-confidence hold on, dct's tracker reads sigma_WGoal: the control process
    # must connect it from its own goal stage, as the in-process station does.
    from pydrake.lcm import DrakeLcm

    from dct_drake.hardware import build_control_diagram
    from dct_drake.lcm_boundary import (
        COMMAND_CHANNEL, DETECTION_CHANNEL, LCM_SELF_TEST, STATUS_CHANNEL, MessageInbox)
    from dct_drake.models import resolve_scenario
    from dct_drake.scenario import load_scenario

    scenario = load_scenario(resolve_scenario("mixed_disturbance"),
                             overrides="{dct_tracker: {eta_confident_sigma_m: 0.002}}")
    lcm = DrakeLcm("memq://")
    inbox = MessageInbox(lcm, channels=[STATUS_CHANNEL, DETECTION_CHANNEL],
                         ignore=[COMMAND_CHANNEL, LCM_SELF_TEST])
    control = build_control_diagram(scenario, "dct", lcm=lcm, inbox=inbox)
    assert control.controller.HasInputPort("sigma_WGoal")
    # Connected (an unconnected port would raise on Eval), to the goal stage's output.
    tracker = control.controller.GetSubsystemByName("dct_tracker")
    context = control.diagram.CreateDefaultContext()
    control.diagram.ExecuteInitializationEvents(context)
    sigma = tracker.GetInputPort("sigma_WGoal").Eval(
        tracker.GetMyContextFromRoot(context))
    # Before the first detection the goal stage's sigma is NaN: unsure, as in process.
    assert sigma.shape == (6,) and np.all(np.isnan(sigma))
