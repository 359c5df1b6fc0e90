"""A short rendered-camera trial runs headless end to end (``perception.mode: rendered``)."""

import json

import numpy as np

from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial, write_trial_outputs


def test_a_short_rendered_trial_runs_headless_and_measures_the_target(tmp_path):
    scenario = load_scenario(scenarios_dir() / "rendered_mixed_disturbance.yaml",
                             overrides="duration_s: 1.5\nrobot: {plant: kinematic}")
    result = simulate_trial(scenario, "dct")
    m = result.metrics
    assert np.isfinite(m.position_error_mm) and np.isfinite(m.ape)
    assert m.max_joint_speed_rad_s <= scenario.robot.max_joint_speed + 1e-6
    counts = result.perception_counts
    # 45 frames in 1.5 s, delivered 30 ms late; the box is in view from the start.
    assert counts["ACCEPTED"] >= 35, counts
    # The perceived goal follows the true one within a few millimetres once tracked.
    p_true = result.series["X_WGoal"][:, :3]
    p_seen = result.series["X_WGoal_perceived"][:, :3]
    tracked = result.series["perception_status"][:, 2] > 0
    late = tracked & (result.series["t"] > 0.5)
    lag = np.linalg.norm(p_seen[late] - p_true[late], axis=1)
    assert np.median(lag) < 0.006, np.median(lag)
    names = [name for name, _ in result.camera_frames]
    assert names[0].startswith("first") and names[-1].startswith("last")
    out = write_trial_outputs(result, tmp_path / "out", plots=False)
    pngs = sorted(p.name for p in out.glob("camera_*.png"))
    assert len(pngs) == len(names) >= 2
    assert json.loads((out / "perception.json").read_text())["ACCEPTED"] == counts["ACCEPTED"]
