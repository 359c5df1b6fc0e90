"""The breaking-point search (``dct_drake.sweep.breaking``) on made-up success functions."""

import pytest

from dct_drake.sweep import breaking
from dct_drake.sweep.breaking import Axis, find_breaking_point, ladder, next_level

N = 10


def step_function(threshold, calls=None):
    """N of N below ``threshold``, 0 of N from it on; records the levels asked."""
    def success_rate(level):
        if calls is not None:
            calls.append(level)
        return (N, N) if level < threshold else (0, N)
    return success_rate


DROPOUT = Axis(name="dropout_rate", zero=0.0, start=0.25, maximum=0.95, growth="toward_max")
LATENCY = Axis(name="latency_s", zero=0.03, start=0.05, maximum=0.5)


def test_ladders_climb_geometrically_or_toward_the_maximum():
    assert ladder(LATENCY) == (0.05, 0.1, 0.2, 0.4, 0.5)
    assert ladder(Axis(name="speed", start=0.5, maximum=4.0)) == (0.5, 1.0, 2.0, 4.0)
    # Each rung halves the gap to 0.95: 0.7, 0.35, 0.175, 0.0875.
    assert ladder(DROPOUT) == (0.25, 0.6, 0.775, 0.8625, 0.95)


@pytest.mark.parametrize("axis, threshold", [
    (LATENCY, 0.3), (LATENCY, 0.1), (LATENCY, 0.04), (DROPOUT, 0.7), (DROPOUT, 0.9),
    (Axis(name="pixel_sigma_px", zero=0.5, start=1.0, maximum=10.0), 5.5),
])
def test_a_step_function_is_bracketed_within_the_bisection_tolerance(axis, threshold):
    calls = []
    point = find_breaking_point(axis, step_function(threshold, calls))
    assert point.broken
    assert point.passing.level < threshold <= point.breaking.level
    # The ladder's bracket (its last two levels tested) divided by 2 ** bisections.
    rungs = (axis.zero,) + ladder(axis)
    k = next(i for i, level in enumerate(rungs) if level >= threshold)
    tolerance = (rungs[k] - rungs[k - 1]) / 2**axis.bisections
    # Plus the rounding of both ends to 4 significant digits.
    assert point.breaking.level - point.passing.level <= tolerance + 1e-4 * point.breaking.level
    assert len(calls) == len(set(calls)) == k + 1 + axis.bisections
    assert [t.level for t in point.tested] == calls


def test_latency_breaking_at_0_3_s_is_found_between_0_275_and_0_3():
    point = find_breaking_point(LATENCY, step_function(0.3))
    # Ladder 0.03 .. 0.2 pass, 0.4 fails; bisection 0.3 (fails), 0.25, 0.275 (pass).
    assert [t.level for t in point.tested] == [0.03, 0.05, 0.1, 0.2, 0.4, 0.3, 0.25, 0.275]
    assert (point.passing.level, point.breaking.level) == (0.275, 0.3)


def test_an_axis_that_never_fails_is_not_broken_up_to_its_maximum():
    point = find_breaking_point(LATENCY, step_function(threshold=1.0))
    assert not point.broken and point.breaking is None
    assert point.passing.level == point.maximum == 0.5
    assert [t.level for t in point.tested] == [0.03, *ladder(LATENCY)]


def test_an_axis_that_fails_at_its_first_level_stops_there():
    point = find_breaking_point(LATENCY, lambda level: (3, N))
    assert point.broken and point.passing is None
    assert [t.level for t in point.tested] == [0.03]  # the zero level: the base scenario
    assert (point.breaking.successes, point.breaking.trials) == (3, 10)
    without_zero = Axis(name="sigma", start=1.5, maximum=20.0)
    point = find_breaking_point(without_zero, lambda level: (0, N))
    assert [t.level for t in point.tested] == [1.5] and point.passing is None


def test_nine_of_ten_passes_and_eight_fails_with_their_wilson_intervals():
    def success_rate(level):
        return (9, N) if level < 0.2 else (8, N)

    point = find_breaking_point(LATENCY, success_rate)
    assert point.passing.passed and not point.breaking.passed
    assert (point.passing.rate, point.breaking.rate) == (0.9, 0.8)
    # Wilson, z = 1.96: 9/10 is [0.5958, 0.9821], 8/10 is [0.4902, 0.9433].
    assert (point.passing.low, point.passing.high) == pytest.approx((0.59585, 0.98212), abs=1e-5)
    assert (point.breaking.low, point.breaking.high) == pytest.approx((0.49016, 0.94332),
                                                                      abs=1e-5)
    zero = breaking.level_outcome(0.0, 0, 10)
    assert (zero.low, zero.high) == pytest.approx((0.0, 0.27754), abs=1e-5)


def test_the_search_is_a_function_of_the_outcomes_so_far():
    """A search resumed from stored outcomes asks for the level it would have asked next."""
    outcomes = {}
    asked = []
    while (level := next_level(LATENCY, outcomes)) is not None:
        asked.append(level)
        outcomes[level] = step_function(0.3)(level)
        # Replaying from scratch over what is stored gives the same next level.
        assert next_level(LATENCY, dict(outcomes)) == next_level(LATENCY, outcomes)
    assert asked == [t.level for t in breaking.breaking_point(LATENCY, outcomes).tested]
    with pytest.raises(ValueError, match="still needs level 0.4"):
        breaking.breaking_point(LATENCY, {k: outcomes[k] for k in asked[:4]})


def test_bad_axes_are_refused():
    with pytest.raises(ValueError, match="below the maximum"):
        Axis(name="a", start=1.0, maximum=1.0)
    with pytest.raises(ValueError, match="start > 0"):
        Axis(name="a", start=0.0, maximum=1.0)
    with pytest.raises(ValueError, match="zero"):
        Axis(name="a", zero=2.0, start=1.0, maximum=3.0)
