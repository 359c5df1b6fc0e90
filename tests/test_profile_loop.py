"""benchmarks/profile_loop.py: every profiled second is charged once, to the module whose
code spent it, and AdvanceTo's own time stays apart as Drake's C++."""

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "profile_loop.py"
_spec = importlib.util.spec_from_file_location("profile_loop", _PATH)
profile_loop = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(profile_loop)

SITE = "/venv/lib/python3.11/site-packages"
TRACKER = ("/repo/dct_drake/systems/dct.py", 10, "_tick")
FILTER = ("/repo/dct_drake/goal_filter.py", 20, "update")
NORM = (f"{SITE}/numpy/linalg/_linalg.py", 2599, "norm")
DOT = ("~", 0, "<method 'dot' of 'numpy.ndarray' objects>")
ADVANCE = ("~", 0, "<built-in method pydrake.systems.analysis.AdvanceTo>")


class Stats:
    """pstats.Stats's table: {function: (cc, nc, tottime, cumtime, {caller: (cc, nc, tt, ct)})}."""

    stats = {
        ADVANCE: (1, 1, 0.5, 3.0, {}),
        TRACKER: (10, 10, 1.0, 2.0, {("~", 0, "<cpp>"): (10, 10, 1.0, 2.0)}),
        FILTER: (3, 3, 0.25, 1.0, {("~", 0, "<cpp>"): (3, 3, 0.25, 1.0)}),
        NORM: (20, 20, 0.5, 1.25, {TRACKER: (15, 15, 0.375, 0.9),
                                  FILTER: (5, 5, 0.125, 0.35)}),
        # dot: 0.75 s of its own, 0.5 s called by the tracker, 0.25 s by numpy's norm.
        DOT: (40, 40, 0.75, 0.75, {TRACKER: (20, 20, 0.5, 0.5), NORM: (20, 20, 0.25, 0.25)}),
    }


def test_modules_are_named_by_package_path():
    assert profile_loop.module_of(TRACKER[0]) == "dct_drake.systems.dct"
    assert profile_loop.module_of(NORM[0]) == "numpy"
    assert profile_loop.module_of("<string>") == "<string>"


def test_every_second_is_charged_once_to_the_code_that_spent_it():
    charged, advance_self, advance_total, callbacks = profile_loop.charge_by_module(Stats())
    assert (advance_self, advance_total, callbacks) == (0.5, 3.0, 13)
    assert dict(charged) == {
        "dct_drake.systems.dct": pytest.approx(1.0 + 0.5),  # its own time, and dot's share
        "dct_drake.goal_filter": pytest.approx(0.25),
        "numpy": pytest.approx(0.5 + 0.25),  # norm's own time, and the dot it calls
    }
    # Nothing lost or counted twice: the charges and AdvanceTo's own time are its total.
    assert sum(charged.values()) + advance_self == pytest.approx(advance_total)


def test_a_modules_detail_splits_its_time_by_function_and_built_in():
    detail = profile_loop.functions_of(Stats(), "dct_drake.systems.dct")
    assert dict(detail) == {("_tick:10", ""): 1.0,
                            ("_tick:10", "<method 'dot' of 'numpy.ndarray' objects>"): 0.5}
