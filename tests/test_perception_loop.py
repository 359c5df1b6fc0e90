"""Perception in the closed loop: the goal from the wrist camera, and every measurement fault
kept away from the robot's commands."""

import numpy as np
import pytest

from dct_drake.models import scenarios_dir
from dct_drake.scenario import ScenarioError, load_scenario
from dct_drake.trial import simulate_trial

MIXED = scenarios_dir() / "mixed_disturbance.yaml"
CAP = 1.0472


def _mixed(overrides=None):
    return load_scenario(MIXED, overrides=overrides)


@pytest.mark.parametrize("method", ["dct", "dct-keypoint"])
def test_mixed_disturbance_succeeds_through_the_noisy_camera(method):
    result = simulate_trial(_mixed(), method)
    m = result.metrics
    assert m.success
    assert m.position_error_mm < 4.0
    assert m.overshoot_oscillation == 0
    assert not m.target_lost
    assert m.max_joint_speed_rad_s <= CAP + 1e-6
    counts = result.perception_counts
    # 30 Hz for 12 s, every frame seen and accepted.
    assert counts["ACCEPTED"] >= 355
    # The goal the controller saw is the measured one, not the truth: they differ by the
    # PnP noise and the 30 ms latency, and agree within a few mm once the target rests.
    t = result.series["t"]
    seen = result.series["X_WGoal_perceived"][:, :3]
    truth = result.series["X_WGoal"][:, :3]
    gap = np.linalg.norm(seen - truth, axis=1)
    rest = t > 6.0
    assert 1e-5 < np.median(gap[rest]) < 3e-3
    assert gap[~rest].max() > 0.01  # the 3 cm step at 3 s is seen late


def test_same_seed_replays_the_same_noise_different_seed_does_not():
    a = simulate_trial(_mixed("duration_s: 1.0"), "dct", seed=7)
    b = simulate_trial(_mixed("duration_s: 1.0"), "dct-keypoint", seed=7)
    c = simulate_trial(_mixed("duration_s: 1.0"), "dct", seed=8)
    # What the camera reported at the start is bit-identical across methods for one seed
    # (before the two arms move apart), and the true target motion always is.
    early = a.series["t"] <= 0.05
    np.testing.assert_array_equal(
        a.series["X_WGoal_perceived"][early], b.series["X_WGoal_perceived"][early]
    )
    np.testing.assert_array_equal(a.series["X_WGoal"], b.series["X_WGoal"])
    assert np.any(a.series["X_WGoal_perceived"][early] != c.series["X_WGoal_perceived"][early])


FAULT_WINDOW = (1.0, 1.4)
"""Shorter than the 0.5 s lost timeout: the held estimate bridges it."""


@pytest.mark.parametrize(
    "kind, reason",
    [
        ("nan", "NON_FINITE"),
        ("too_few", "TOO_FEW_KEYPOINTS"),
        ("collinear", "DEGENERATE_KEYPOINTS"),
        ("jump", "POSE_JUMP"),
        ("stale", "STALE_NOT_NEWER"),
    ],
)
def test_bad_measurements_are_rejected_and_the_arm_recovers(kind, reason):
    t0, t1 = FAULT_WINDOW
    scenario = _mixed(
        f"perception: {{faults: [{{kind: {kind}, t_start: {t0}, t_end: {t1}}}]}}"
    )
    result = simulate_trial(scenario, "dct")
    counts = result.perception_counts
    # Every frame of the 0.4 s window (12 of them) is rejected for the right reason.
    assert counts[reason] >= 11
    v = result.series["commanded_velocity"]
    assert np.all(np.isfinite(v))
    assert np.abs(v).max() <= CAP + 1e-6
    # The held goal stays the last valid one: no jump of the perceived goal in the window.
    t = result.series["t"]
    seen = result.series["X_WGoal_perceived"][:, :3]
    window = (t >= t0) & (t < t1)
    assert np.linalg.norm(np.diff(seen[window], axis=0), axis=1).max() < 1e-12
    # After the fault, tracking resumes and the grasp is reached as without it.
    m = result.metrics
    assert m.success, m
    assert m.position_error_mm < 4.0
    assert not m.target_lost


def test_target_unseen_beyond_the_timeout_brings_the_arm_to_rest_then_resumes():
    t0, t1 = 1.0, 2.5
    scenario = _mixed(f"perception: {{faults: [{{kind: blackout, t_start: {t0}, t_end: {t1}}}]}}")
    result = simulate_trial(scenario, "dct")
    t = result.series["t"]
    v = np.abs(result.series["commanded_velocity"]).max(axis=1)
    lost = result.series["perception_status"][:, 0] > 0.5
    # Lost 0.5 s after the last frame, until frames come back.
    assert result.metrics.target_lost
    assert lost[(t > t0 + 0.6) & (t < t1)].all()
    assert not lost[t > t1 + 0.2].any()
    # The velocity ramps to zero within 0.2 s of the timeout and stays there while lost.
    resting = (t > t0 + 0.5 + 0.2 + 0.07) & (t < t1)
    assert v[resting].max() == 0.0
    assert v[(t > t0) & (t < t0 + 0.4)].max() > 0.1  # it was moving before
    assert np.all(np.isfinite(result.series["commanded_velocity"]))
    # It resumes and reaches the goal anyway (a trial with a lost target is no success).
    assert not result.metrics.success
    assert result.metrics.settled
    assert result.metrics.position_error_mm < 4.0


def test_perception_fields_are_validated(tmp_path):
    with pytest.raises(ScenarioError, match=r"perception\.dropout_rate"):
        _mixed("perception: {dropout_rate: 1.5}")
    with pytest.raises(ScenarioError, match=r"perception\.mode"):
        _mixed("perception: {mode: telepathy}")
    with pytest.raises(ScenarioError, match=r"perception\.faults\[0\]\.kind"):
        _mixed("perception: {faults: [{kind: gremlin, t_start: 0, t_end: 1}]}")
    with pytest.raises(ScenarioError, match=r"perception\.fx"):
        _mixed("perception: {fx: -1.0}")
