"""Recording a demonstration: the slider-driven recorder on a headless Meshcat, the CSV it
writes, a trial that uses it, and ``record-demo --from-log``."""

import json

import numpy as np
import pytest

from dct_drake.cli import main
from dct_drake.demos import load_demonstration
from dct_drake.models import scenarios_dir
from dct_drake.primitive import DctParams, DctPrimitive
from dct_drake.recorder import (
    DemoRecorder,
    RecordingError,
    demonstration_from_path,
    write_path_demonstration,
)
from dct_drake.scenario import load_scenario

MOVE = np.array([0.15, 0.0, -0.20])  # m, the slider motion
IDLE_START_S, MOVE_S = 0.5, 2.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Sliders moved programmatically (0.5 s idle, a 2 s smooth move, 1.5 s idle)."""
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(port=None))
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    recorder = DemoRecorder(scenario, meshcat)
    p0 = recorder.X_WStart.translation()
    assert {"x", "y", "z", "roll", "pitch", "yaw"} <= set(meshcat.GetSliderNames())

    def move_sliders(t):
        s = np.clip((t - IDLE_START_S) / MOVE_S, 0.0, 1.0)
        s = s * s * (3 - 2 * s)
        for axis, value in zip("xyz", p0 + s * MOVE):
            meshcat.SetSliderValue(axis, value)

    t, p, R = recorder.run(duration_s=4.0, realtime=False, step_s=0.02, on_step=move_sliders)
    out = tmp_path_factory.mktemp("rec") / "demo.csv"
    demo = write_path_demonstration(out, t, p, R, comment="test recording")
    return dict(t=t, p=p, R=R, out=out, demo=demo, p0=p0, scenario=scenario)


def test_recorder_logs_the_gripper_at_the_control_rate_and_follows_the_sliders(recorded):
    t, p = recorded["t"], recorded["p"]
    assert np.diff(t) == pytest.approx(np.full(len(t) - 1, 0.01))
    assert p[0] == pytest.approx(recorded["p0"], abs=1e-6)
    # Differential IK reached the sliders' end pose (within 2 mm).
    assert np.linalg.norm(p[-1] - (recorded["p0"] + MOVE)) < 2e-3


def test_the_recorded_csv_trims_idle_time_loads_and_fits(recorded):
    demo = load_demonstration(recorded["out"])
    assert demo is not None and len(demo.coordinates) >= 10
    assert demo.t[0] == 0.0 and demo.coordinates[0] == pytest.approx(np.zeros(6))
    # The 0.5 s idle start and most of the 1.5 s idle end are gone: the motion lasts the
    # move (2 s) plus the IK's settling, not the 4 s recorded.
    assert MOVE_S - 0.1 <= demo.duration <= MOVE_S + 0.8
    assert demo.coordinates[-1, :3] == pytest.approx(MOVE, abs=3e-3)
    primitive = DctPrimitive.fit(demo.coordinates, demo.dt, DctParams())
    rollout = primitive.rollout(demo.coordinates[0], demo.coordinates[-1], 1.0)
    # Reproduced within 2 cm of the 25 cm motion (measured 14 mm; the shipped, analytic
    # approach.csv: 1.8 mm).
    assert np.max(np.linalg.norm(rollout[:, :3] - demo.coordinates[:, :3], axis=1)) < 0.02


def test_a_trial_runs_with_the_recorded_demonstration(recorded, tmp_path, capsys):
    source = (scenarios_dir() / "translation.yaml").read_text()
    text = source.replace("demonstration: demos/approach.csv",
                          f"demonstration: {recorded['out']}").replace(
        "duration_s: 12.0", "duration_s: 3.0")
    assert text != source
    scenario_file = tmp_path / "recorded.yaml"
    scenario_file.write_text(text)
    out = tmp_path / "trial"
    assert main(["run", str(scenario_file), "--plant", "kinematic", "--no-plots",
                 "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    log = np.load(out / "log.npz")
    error = np.linalg.norm(log["X_WE"][:, :3] - log["X_WGoal"][:, :3], axis=1)
    # The recorded approach brings the gripper to the goal: 31 cm away at the start.
    assert error[0] > 0.25 and error[-1] < 0.02, (error[0], error[-1])
    assert metrics["environment_collision"] is False

    # --from-log turns that trial's gripper path into a demonstration of its approach.
    converted = tmp_path / "from_log.csv"
    assert main(["record-demo", "--from-log", str(out / "log.npz"), "--out",
                 str(converted)]) == 0
    demo = load_demonstration(converted)
    p = log["X_WE"][:, :3]
    assert demo.coordinates[-1, :3] == pytest.approx(p[-1] - p[0], abs=2e-3)
    assert demo.duration < 3.0  # the hold at the goal is trimmed
    assert "wrote" in capsys.readouterr().out


def test_a_path_without_motion_is_refused_and_idle_ends_are_trimmed():
    t = np.arange(100) * 0.01
    R = np.repeat(np.eye(3)[None], 100, axis=0)
    with pytest.raises(RecordingError, match="no motion"):
        demonstration_from_path(t, np.zeros((100, 3)), R)
    p = np.zeros((100, 3))
    p[30:60, 0] = np.linspace(0.0, 0.1, 30)
    p[60:, 0] = 0.1
    t_d, positions, rotations = demonstration_from_path(t, p, R)
    # Kept: the last sample at the start pose (30) to the first at the end pose (59).
    assert len(t_d) == 30 and t_d[0] == 0.0 and t_d[-1] == pytest.approx(0.29)
    assert positions[-1] == pytest.approx([0.1, 0, 0]) and np.all(rotations == 0)
