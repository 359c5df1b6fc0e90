"""``dct-drake driver`` and ``dct-drake control`` as processes over udpm on this machine.

Each test uses a free port (ttl=0: the traffic stays here), bounds every wait, and kills the
processes it started in a ``finally``. The faults are played by a stand-in controller in the
test process, against a real driver in lockstep (``_faulty_session``).
"""

import json
import os
from pathlib import Path
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from dct_drake.lcm_boundary import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    JointCommand,
    decode_status,
    encode_command,
    from_utime,
    to_utime,
)
from dct_drake.models import scenarios_dir

pytestmark = pytest.mark.closed_loop

REPO = Path(__file__).resolve().parents[1]
PERIOD = 0.01


def _free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _url():
    return f"udpm://239.255.76.67:{_free_udp_port()}?ttl=0"


def _scenario(tmp_path, duration_s, name="mixed_disturbance"):
    """The shipped scenario ``name`` cut to ``duration_s`` (s), written into ``tmp_path``."""
    source = (scenarios_dir() / f"{name}.yaml").read_text()
    demo = scenarios_dir() / "demos" / "approach.csv"
    source = source.replace("demonstration: demos/approach.csv", f"demonstration: {demo}")
    source, count = re.subn(r"^duration_s: [0-9.]+", f"duration_s: {duration_s}", source,
                            flags=re.MULTILINE)
    assert count == 1
    path = tmp_path / "short.yaml"
    path.write_text(source)
    return path


def _spawn(args, log):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "dct_drake.cli", *map(str, args)],
                            stdout=log, stderr=subprocess.STDOUT, env=env, cwd=REPO)


def _finish(processes, timeout_s):
    """Waits for every process (all within ``timeout_s``); returns their exit codes."""
    deadline = time.monotonic() + timeout_s
    codes = []
    for process in processes:
        codes.append(process.wait(timeout=max(1.0, deadline - time.monotonic())))
    return codes


def _kill(processes):
    for process in processes:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)


def _lockstep_run(tmp_path, scenario_path, *, plant, seed, method, duration_s=None):
    """``dct-drake driver`` and ``control`` in lockstep over udpm beside the in-process trial
    of the same scenario, method, seed and plant; returns (the driver's folder, the
    in-process ``TrialResult``)."""
    from dct_drake.scenario import load_scenario
    from dct_drake.trial import simulate_trial

    url, out = _url(), tmp_path / "driver"
    logs = [open(tmp_path / f"{name}.log", "w") for name in ("driver", "control")]
    common = ["--lcm", url, "--plant", plant, "--lockstep", "--startup-timeout", "120"]
    processes = []
    try:
        processes.append(_spawn(["driver", scenario_path, *common, "--seed", seed, "--no-plots",
                                 "--out", out], logs[0]))
        processes.append(_spawn(["control", scenario_path, *common, "--method", method],
                                logs[1]))
        reference = simulate_trial(load_scenario(scenario_path), method, seed=seed,
                                   plant=plant)
        codes = _finish(processes, 400)
    finally:
        _kill(processes)
        for log in logs:
            log.close()
    assert codes == [0, 0], (tmp_path / "driver.log").read_text()[-2000:] + (
        tmp_path / "control.log").read_text()[-2000:]
    return out, reference


def _assert_lockstep_equal(out, reference):
    """The issue's tolerances (success equal, PE within 0.01 mm, Dur within a tick), and
    every signal the driver logs equal to the bit."""
    metrics = json.loads((out / "metrics.json").read_text())
    m = reference.metrics
    assert metrics["success"] == m.success
    assert abs(metrics["position_error_mm"] - m.position_error_mm) <= 0.01
    assert metrics["settled"] == m.settled
    if m.settled:
        assert abs(metrics["duration_s"] - m.duration_s) <= PERIOD
    assert metrics["position_error_mm"] == m.position_error_mm
    log = np.load(out / "log.npz")
    for name, series in reference.series.items():
        if name in log.files:
            np.testing.assert_array_equal(log[name], series, err_msg=name)
    boundary = json.loads((out / "lcm.json").read_text())
    assert boundary["lockstep_timeouts"] == 0 and boundary["watchdog_trips"] == 0


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_lockstep_equals_the_in_process_trial(tmp_path, plant):
    """Lockstep over udpm reproduces ``dct-drake run`` (2.5 s of the default scenario, seed
    3): the dynamic arm's status is the state after the plant's step at the tick
    (``lcm_bridge.status_timing``; before, the error differed by 0.008 mm)."""
    out, reference = _lockstep_run(tmp_path, _scenario(tmp_path, 2.5), plant=plant, seed=3,
                                   method="dct")
    _assert_lockstep_equal(out, reference)
    expected_delay = {"kinematic": 0.0, "dynamic": 1e-4}[plant]
    assert json.loads((out / "lcm.json").read_text())["status_delay_s"] == expected_delay


def test_lockstep_equals_the_in_process_trial_with_a_moving_obstacle(tmp_path):
    """The driver sends the moving box's pose and twist every tick (``DCT_OBSTACLES``); the
    controller's own clearance monitor gives dct's coupling and the safety layer what the
    station's gives them in process (2 s of obstacle_moving_stop, dynamic plant: the box
    slides in and stops on the approach, the coupling offset reaches its 150 mm bound)."""
    out, reference = _lockstep_run(tmp_path, _scenario(tmp_path, 2.0, "obstacle_moving_stop"),
                                   plant="dynamic", seed=0, method="dct")
    _assert_lockstep_equal(out, reference)
    coupling = reference.series["obstacle_coupling"]
    assert np.linalg.norm(coupling[:, :3], axis=1).max() > 0.1  # m: the coupling acted
    log = np.load(out / "log.npz")
    np.testing.assert_array_equal(log["obstacle_clearance"],
                                  reference.series["obstacle_clearance"])
    done = [line for line in (tmp_path / "control.log").read_text().splitlines()
            if line.startswith("control: done")]
    assert done and "obstacles {'ACCEPTED': 200," in done[0], done


def test_a_planner_runs_over_lcm_and_equals_the_in_process_trial_until_it_moves(tmp_path):
    """``global-plan`` (a planned min-jerk trajectory, not the integral of a held velocity)
    over LCM in lockstep (1 s, kinematic plant): every tick answered, the run to the bit the
    in-process one while the planner holds the arm, and its first command equal to
    round-off; then the driver integrates each tick's velocity where the plan's setpoint
    curves within the tick, and the error stays within 2 mm of the in-process one (1.17 mm
    measured; ``docs/hardware.md``, Left out).

    Round-off, not the bit, for the first command: one CI run (2026-12-24, the machine
    loaded) found it 8e-15 rad/s from the in-process one, the states before it equal to the
    bit; 23 runs here, 15 of them three at a time beside a sweep, did not repeat it, and
    the cause is not found (the plan is SNOPT's IK, the only solver on this path)."""
    out, reference = _lockstep_run(tmp_path, _scenario(tmp_path, 1.0), plant="kinematic",
                                   seed=3, method="global-plan")
    boundary = json.loads((out / "lcm.json").read_text())
    assert boundary["commands"]["ACCEPTED"] == 100 and boundary["lockstep_timeouts"] == 0
    log = np.load(out / "log.npz")
    t, v = reference.series["t"], reference.series["commanded_velocity"]
    moving = np.flatnonzero(np.any(v != 0.0, axis=1))
    assert len(moving) and 0.05 < t[moving[0]] < 0.5  # the plan's charged time, then motion
    # The log's command at t_k is tick t_{k-1}'s: the arm moves from the tick before.
    first = moving[0]
    for name, end in (("robot_state", first), ("X_WE", first), ("commanded_velocity", first)):
        np.testing.assert_array_equal(log[name][:end], reference.series[name][:end],
                                      err_msg=name)
    assert np.any(log["commanded_velocity"][first] != 0.0)
    np.testing.assert_allclose(log["commanded_velocity"][first], v[first], rtol=0, atol=1e-12)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] == reference.metrics.success
    assert abs(metrics["position_error_mm"] - reference.metrics.position_error_mm) <= 2.0


def _send(lcm, command_utime, v, *, nq=7):
    lcm.Publish(COMMAND_CHANNEL, encode_command(JointCommand(
        utime=command_utime, q=np.zeros(nq), v=np.full(nq, v) if np.isscalar(v) else v)))
    time.sleep(0.02)  # DrakeLcm keeps one message per channel between two pumps


V = 0.05
"""The stand-in controller's joint velocity (rad/s, every joint)."""
FAULTS = {
    10: "duplicate",      # the command of tick 9 again, before tick 10's
    20: "out_of_order",   # the command of tick 15, before tick 20's
    30: "nan",
    31: "over_cap",
    32: "wrong_size",
    33: "wrong_channel",
    50: "drop",           # ticks 50 .. 61 unanswered: the watchdog halts the arm
    62: "late",           # then tick 50's command (0.12 s old), before tick 62's
}
DROPPED = range(50, 62)


@pytest.fixture(scope="module")
def faulty_session(tmp_path_factory):
    """A driver in lockstep (1 s, kinematic) against a stand-in controller that answers
    every status with ``V`` on every joint, and plays ``FAULTS``."""
    from pydrake.lcm import DrakeLcm

    tmp_path = tmp_path_factory.mktemp("faults")
    url, out = _url(), tmp_path / "driver"
    lcm = DrakeLcm(url)
    statuses = []
    lcm.Subscribe(STATUS_CHANNEL, lambda data: statuses.append(decode_status(data, nq=7)))
    log = open(tmp_path / "driver.log", "w")
    processes = []
    answered = set()
    try:
        processes.append(_spawn(["driver", _scenario(tmp_path, 1.0), "--lcm", url, "--plant",
                                 "kinematic", "--lockstep", "--lockstep-timeout", "0.5",
                                 "--no-plots", "--out", out], log))
        deadline = time.monotonic() + 300
        while processes[0].poll() is None and time.monotonic() < deadline:
            lcm.HandleSubscriptions(20)
            for status in statuses:
                k = int(round(from_utime(status.utime) / PERIOD))
                if k in answered or k in DROPPED:
                    continue
                answered.add(k)
                fault = FAULTS.get(k)
                if fault == "duplicate":
                    _send(lcm, to_utime((k - 1) * PERIOD), V)
                elif fault == "out_of_order":
                    _send(lcm, to_utime((k - 5) * PERIOD), V)
                elif fault == "nan":
                    _send(lcm, status.utime, [np.nan] + [V] * 6)
                elif fault == "over_cap":
                    _send(lcm, status.utime, 2.0)
                elif fault == "wrong_size":
                    lcm.Publish(COMMAND_CHANNEL, encode_command(JointCommand(
                        utime=status.utime, q=np.zeros(7), v=np.full(7, V)))[:-8])
                    time.sleep(0.02)
                elif fault == "wrong_channel":
                    lcm.Publish("GEN3_COMMANDS", b"\0" * 136)
                    time.sleep(0.02)
                elif fault == "late":
                    _send(lcm, to_utime(50 * PERIOD), V)
                _send(lcm, status.utime, V)
            statuses.clear()
        code = processes[0].wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        _kill(processes)
        log.close()
    assert code == 0, (tmp_path / "driver.log").read_text()[-2000:]
    return {
        "boundary": json.loads((out / "lcm.json").read_text()),
        "log": dict(np.load(out / "log.npz")),
    }


def test_a_duplicated_or_out_of_order_command_is_ignored(faulty_session):
    assert faulty_session["boundary"]["commands"]["NOT_NEWER"] == 2


def test_nan_over_cap_and_wrong_size_commands_are_refused(faulty_session):
    counts = faulty_session["boundary"]["commands"]
    assert (counts["NON_FINITE"], counts["OVER_CAP"], counts["WRONG_SIZE"]) == (1, 1, 1)


def test_a_message_on_a_wrong_channel_is_ignored_and_counted(faulty_session):
    assert faulty_session["boundary"]["commands"]["WRONG_CHANNEL"] == 1


def test_a_late_command_is_refused(faulty_session):
    assert faulty_session["boundary"]["commands"]["LATE"] == 1


def test_dropped_commands_halt_the_arm_within_the_watchdog_timeout(faulty_session):
    log, boundary = faulty_session["log"], faulty_session["boundary"]
    assert boundary["watchdog_trips"] == 1
    # At least the dropped ticks (a slow answer elsewhere adds one; it is taken a tick late).
    assert boundary["lockstep_timeouts"] >= len(DROPPED)
    t, v = log["t"], log["commanded_velocity"]
    # The last command before the drop (tick 49's) was accepted at t_valid: halted from the
    # watchdog's update at t_valid + 0.1 s on, until tick 62's command.
    t_valid = log["command_status"][np.argmin(np.abs(t - 0.6)), 1]
    assert 0.49 - 1e-9 <= t_valid <= 0.5 + 1e-9
    before = (t > 0.05) & (t <= t_valid + 1e-9)
    halted = (t > t_valid + 0.1 + 1e-9) & (t <= 0.62 + 1e-9)
    assert np.all(v[before] == V)
    assert halted.sum() >= 2 and np.all(v[halted] == 0.0)
    assert np.all(v[t >= 0.65] == V)
    # Every other tick answered, the arm moved with the command in between.
    accepted = boundary["commands"]["ACCEPTED"]
    assert accepted == int(round(1.0 / PERIOD)) - len(DROPPED)


def test_killing_the_controller_halts_the_arm_within_the_watchdog_timeout(tmp_path):
    """SIGKILL on ``dct-drake control`` mid-run: the driver's watchdog zeroes the command
    within 0.1 s of simulated time after the last one it accepted."""
    from pydrake.lcm import DrakeLcm

    scenario_path = _scenario(tmp_path, 1.0)
    url, out = _url(), tmp_path / "driver"
    lcm = DrakeLcm(url)
    latest = []
    lcm.Subscribe(STATUS_CHANNEL, lambda data: latest.append(decode_status(data, nq=7).utime))
    logs = [open(tmp_path / f"{name}.log", "w") for name in ("driver", "control")]
    common = ["--lcm", url, "--plant", "kinematic", "--lockstep"]
    processes = []
    killed_at = None
    try:
        processes.append(_spawn(["driver", scenario_path, *common, "--lockstep-timeout", "0.1",
                                 "--no-plots", "--out", out], logs[0]))
        processes.append(_spawn(["control", scenario_path, *common, "--method", "dct"],
                                logs[1]))
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and processes[0].poll() is None:
            lcm.HandleSubscriptions(20)
            if latest and from_utime(latest[-1]) >= 0.5:
                processes[1].send_signal(signal.SIGKILL)
                killed_at = from_utime(latest[-1])
                break
        code = processes[0].wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        _kill(processes)
        for log in logs:
            log.close()
    assert killed_at is not None and code == 0, (tmp_path / "driver.log").read_text()[-2000:]
    log = np.load(out / "log.npz")
    t, v, status = log["t"], log["commanded_velocity"], log["command_status"]
    t_valid = status[:, 1].max()  # the driver's time of the last command it accepted
    assert 0.4 < t_valid <= killed_at + 0.05
    assert np.any(v[(t > 0.2) & (t <= t_valid)] != 0.0)  # the arm was moving
    # Zero from the watchdog's update at t_valid + 0.1 s on: the arm samples (and the log's)
    # after it.
    after = t > t_valid + 0.1 + 1e-9
    assert after.sum() > 10 and np.all(v[after] == 0.0)
    boundary = json.loads((out / "lcm.json").read_text())
    assert boundary["watchdog_trips"] == 1


def test_a_restarted_driver_is_followed_by_a_controller_that_starts_again(tmp_path):
    """SIGKILL on the driver past 1.1 s of a 2 s lockstep run, then a new driver on the same
    bus: its statuses start again at 0 (more than ``RESTART_GAP_S`` behind), the controller
    re-initializes from the first (a fresh Context) and the new driver's trial is the
    in-process one to the bit."""
    from pydrake.lcm import DrakeLcm

    from dct_drake.scenario import load_scenario
    from dct_drake.trial import simulate_trial

    scenario_path = _scenario(tmp_path, 2.0)
    url = _url()
    lcm = DrakeLcm(url)
    latest = []
    lcm.Subscribe(STATUS_CHANNEL, lambda data: latest.append(decode_status(data, nq=7).utime))
    logs = [open(tmp_path / f"{name}.log", "w") for name in ("driver1", "control", "driver2")]
    common = ["--lcm", url, "--plant", "kinematic", "--lockstep"]
    processes = []
    killed_at = None
    try:
        processes.append(_spawn(["driver", scenario_path, *common, "--seed", "3",
                                 "--no-plots", "--out", tmp_path / "first"], logs[0]))
        processes.append(_spawn(["control", scenario_path, *common, "--method", "dct"],
                                logs[1]))
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and processes[0].poll() is None:
            lcm.HandleSubscriptions(20)
            if latest and from_utime(latest[-1]) >= 1.1:
                processes[0].send_signal(signal.SIGKILL)
                killed_at = from_utime(latest[-1])
                break
        processes[0].wait(timeout=10)
        processes.append(_spawn(["driver", scenario_path, *common, "--seed", "3",
                                 "--no-plots", "--out", tmp_path / "second"], logs[2]))
        reference = simulate_trial(load_scenario(scenario_path), "dct", seed=3,
                                   plant="kinematic")
        codes = _finish(processes[1:], 400)
    finally:
        _kill(processes)
        for log in logs:
            log.close()
    control_log = (tmp_path / "control.log").read_text()
    assert killed_at is not None and codes == [0, 0], control_log[-2000:]
    assert "control: the driver restarted; took its status of t = 0 s" in control_log
    assert "restarts 1" in control_log
    _assert_lockstep_equal(tmp_path / "second", reference)
