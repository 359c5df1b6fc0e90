"""benchmarks/noise_sweep.py: the noise level goes to the profile's own keypoint error, and the
summary's SR and means are over the rows of each method and level."""

import importlib.util
from pathlib import Path

import pytest

from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "noise_sweep.py"
_spec = importlib.util.spec_from_file_location("noise_sweep", _PATH)
noise_sweep = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(noise_sweep)


def test_the_level_sets_the_profiles_own_noise():
    scenario = load_scenario(scenarios_dir() / "translation.yaml")
    marker = noise_sweep.with_noise(scenario, "marker", 2.5)
    assert marker.perception.profile == "marker"
    assert marker.perception.noise.pixel_sigma_px == 2.5
    assert (marker.perception.learned_keypoints.sigma_px
            == scenario.perception.learned_keypoints.sigma_px)
    learned = noise_sweep.with_noise(scenario, "learned_keypoints", 1.5)
    assert learned.perception.profile == "learned_keypoints"
    assert learned.perception.learned_keypoints.sigma_px == 1.5
    assert learned.perception.noise.pixel_sigma_px == scenario.perception.noise.pixel_sigma_px
    assert scenario.perception.profile == "marker"  # the original is unchanged


def _row(method, noise, success, pe, dur=""):
    return {"method": method, "noise_px": str(noise), "success": str(success), "pe_mm": str(pe),
            "goal_mm": "1.0", "duration_s": str(dur), "exits": "1"}


def test_summary_counts_success_and_averages_per_level():
    rows = [_row("dct", 1.0, True, 0.2, 3.0), _row("dct", 1.0, False, 9.8),
            _row("dct", 2.0, True, 0.4, 4.0), _row("pbvs", 1.0, True, 1.0, 5.0)]
    lines = noise_sweep.summarize(rows, ["dct", "pbvs"], [1.0, 2.0]).splitlines()
    fields = {(l.split()[0], float(l.split()[1])): l.split()[2:] for l in lines[1:]}
    n, sr, pe_all, pe_ok, goal, dur, exits = map(float, fields[("dct", 1.0)])
    assert (n, sr) == (2, 50.0)
    assert pe_all == pytest.approx(5.0) and pe_ok == pytest.approx(0.2)
    assert dur == pytest.approx(3.0)  # over the successful trials only
    assert fields[("pbvs", 1.0)][:2] == ["1", "100.0"]
    assert ("pbvs", 2.0) not in fields  # no rows, no line


def test_a_level_is_a_variant_of_the_sweep_and_a_row_comes_from_its_record():
    from dct_drake.sweep import TrialTask

    variant = noise_sweep.noise_variant("learned_keypoints", 2, "kinematic")
    assert variant == (("plant", "kinematic"), ("profile", "learned_keypoints"), ("noise", 2.0))
    task = TrialTask(scenario_path="s.yaml", scenario="s", category="c", digest="d",
                     method="dct", attempt=1, seed=4, duration_s=None, variant=variant)
    metrics = {"success": True, "settled": False, "duration_s": None,
               "position_error_mm": 12.5, "overshoot_oscillation": 3}
    row = noise_sweep.trial_row(
        task, {"metrics": metrics, "error": "", "perceived_goal_error_mm": 2.25},
        "learned_keypoints", "kinematic", 2.0)
    assert row == {"profile": "learned_keypoints", "plant": "kinematic", "scenario": "s",
                   "method": "dct", "seed": 4, "noise_px": 2.0, "success": True,
                   "settled": False, "duration_s": "", "pe_mm": 12.5, "goal_mm": 2.25,
                   "exits": 3}
    failed = noise_sweep.trial_row(task, {"metrics": None, "error": "RuntimeError: x"},
                                   "learned_keypoints", "kinematic", 2.0)
    assert failed["success"] is False and "pe_mm" not in failed
