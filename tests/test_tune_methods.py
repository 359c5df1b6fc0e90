"""benchmarks/tune_methods.py: a re-tuning for one commander sweeps every method with the same
effort around its shipped default, and the first tuning's trials keep their keys."""

import importlib.util
from pathlib import Path

import pytest

from dct_drake.scenario import BaselineGains, DctTrackerConfig

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "tune_methods.py"
_spec = importlib.util.spec_from_file_location("tune_methods", _PATH)
tune_methods = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tune_methods)

pytestmark = pytest.mark.unit


def test_the_centred_grid_is_half_one_and_twice_each_default():
    grid = tune_methods.centred_grid()
    assert set(grid) == set(tune_methods.GRID)
    assert grid["dct"] == ("dct_tracker.feedback_gain",
                           tuple(DctTrackerConfig().feedback_gain * f for f in (0.5, 1, 2)))
    assert grid["pbvs"] == ("baselines.pbvs_gain",
                            tuple(BaselineGains().pbvs_gain * f for f in (0.5, 1, 2)))
    smooth = BaselineGains().predictive_smoothness
    assert grid["predictive"][1] == pytest.approx((smooth / 5, smooth, smooth * 5), rel=1e-9)
    for method, (key, values) in grid.items():
        assert key == tune_methods.GRID[method][0]
        assert len(values) == 3 and values[0] < values[1] < values[2]


def test_a_commander_is_a_variant_step_before_the_swept_value():
    first = tune_methods.tasks(["pbvs"], 1, "dev")
    drake = tune_methods.tasks(["pbvs"], 1, "dev", grid=tune_methods.centred_grid(),
                               commander="drake")
    assert len(first) == len(drake) == 8 * 2 * 3
    # The first tuning's variants, hence its stored trials' keys, are as they were.
    assert first[0].variant == (("plant", "kinematic"), ("profile", "marker"),
                                ("set", "baselines.pbvs_gain", "2.0"))
    assert {t.variant[2] for t in drake} == {("commander", "drake")}
    # Centred on the shipped default (4 1/s, the drake round's pick): half, it, twice.
    assert sorted({tune_methods._value(t) for t in drake}) == [2.0, 4.0, 8.0]
