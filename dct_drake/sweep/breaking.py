"""The breaking point of a fault axis: the lowest level at which a method's success rate falls
below 90 %, found by escalating the level up a ladder, then bisecting.

An axis is monotone "harder" from its ``zero`` (the fault absent) to its ``maximum``. The search
tests the zero level first (it is the base scenario, which every axis shares), then the rungs
of a ladder (``ladder``: geometric, or for a bounded rate each rung halving the gap to the
maximum) until a level fails or the maximum passes, then bisects between the last passing and
the first failing level a fixed number of times. A level passes when its success rate over its
N attempts is at least ``SUCCESS_THRESHOLD``; its rate is reported with a Wilson interval.

The search is a pure function of the outcomes measured so far (``next_level``): a run that
stops and resumes from stored outcomes takes the same decisions, and several searches can run
in lockstep, one round of levels at a time (``dct-drake faults --to-break``). Nothing here
builds a Diagram; ``find_breaking_point`` drives one search from a ``success_rate`` function.
"""

import dataclasses as dc
import math

from dct_drake.sweep.statistics import wilson_interval

SUCCESS_THRESHOLD = 0.9
"""A level passes when its success rate is at least this."""

GROWTHS = ("geometric", "toward_max")
"""How an axis's ladder climbs: ``start * ratio**k``, or the gap to the maximum divided by
``ratio`` at each rung."""

LEVEL_DIGITS = 4
"""Significant digits a level is rounded to, so that its name (a stored trial's folder) is
short and the same on every replay."""


def round_level(level):
    """``level`` rounded to ``LEVEL_DIGITS`` significant digits."""
    return float(f"{float(level):.{LEVEL_DIGITS}g}")


@dc.dataclass(frozen=True, kw_only=True)
class Axis:
    """A fault axis to search: levels harder as they grow, from ``start`` to ``maximum``."""

    name: str
    start: float
    """The ladder's first rung (the axis's unit)."""
    maximum: float
    """The hardest level searched: an axis that passes it is "not broken up to" it."""
    zero: float | None = None
    """The level with the fault absent, tested before the ladder (e.g. no dropouts: the base
    scenario, shared by every axis); None: the ladder's first rung is the first level."""
    growth: str = "geometric"
    """One of ``GROWTHS``."""
    ratio: float = 2.0
    """The ladder's factor (> 1): on the level (``geometric``) or on the gap to the
    maximum (``toward_max``)."""
    rungs: int = 5
    """Rungs of a ``toward_max`` ladder, the maximum included (a geometric one ends where its
    factor reaches the maximum)."""
    bisections: int = 3
    """Bisection steps after the ladder: the breaking level is bracketed within the last
    ladder step divided by ``2**bisections``."""
    unit: str = ""

    def __post_init__(self):
        if self.growth not in GROWTHS:
            raise ValueError(f"axis {self.name}: growth {self.growth!r}; choose from "
                             f"{', '.join(GROWTHS)}")
        if not self.start < self.maximum:
            raise ValueError(f"axis {self.name}: start {self.start} must be below the "
                             f"maximum {self.maximum}")
        if self.growth == "geometric" and not self.start > 0:
            raise ValueError(f"axis {self.name}: a geometric ladder needs start > 0")
        if not self.ratio > 1:
            raise ValueError(f"axis {self.name}: ratio {self.ratio} must be above 1")
        if self.zero is not None and not self.zero < self.start:
            raise ValueError(f"axis {self.name}: zero {self.zero} must be below the start "
                             f"{self.start}")
        if self.rungs < 2 or self.bisections < 0:
            raise ValueError(f"axis {self.name}: rungs >= 2 and bisections >= 0")


def ladder(axis):
    """The rungs of ``axis``'s ladder (rounded, increasing), from its start to its maximum."""
    if axis.growth == "geometric":
        count = math.ceil(math.log(axis.maximum / axis.start, axis.ratio) - 1e-9)
        rungs = [axis.start * axis.ratio**k for k in range(count)]
    else:
        gap = axis.maximum - axis.start
        rungs = [axis.maximum - gap / axis.ratio**k for k in range(axis.rungs - 1)]
    levels = [round_level(level) for level in rungs if level < axis.maximum]
    return tuple(dict.fromkeys(levels + [round_level(axis.maximum)]))


@dc.dataclass(frozen=True, kw_only=True)
class LevelOutcome:
    """The attempts at one level: successes of ``trials``, with the rate's interval."""

    level: float
    successes: int
    trials: int
    low: float
    """Wilson 95 % interval of the success rate, in [0, 1]."""
    high: float

    @property
    def rate(self):
        return self.successes / self.trials

    @property
    def passed(self):
        return passes(self.successes, self.trials)


def passes(successes, trials):
    """Whether ``successes`` of ``trials`` is a success rate of at least
    ``SUCCESS_THRESHOLD`` (integers, so 9 of 10 passes exactly)."""
    if trials <= 0:
        raise ValueError(f"a level needs at least one trial, got {trials}")
    return successes >= SUCCESS_THRESHOLD * trials - 1e-9


def level_outcome(level, successes, trials):
    low, high = wilson_interval(successes, trials)
    return LevelOutcome(level=level, successes=int(successes), trials=int(trials), low=low,
                        high=high)


@dc.dataclass(frozen=True, kw_only=True)
class BreakingPoint:
    """Where an axis broke: the first failing level and the last passing one."""

    axis: str
    maximum: float
    breaking: LevelOutcome | None
    """The lowest level found to fail; None: not broken up to ``maximum``."""
    passing: LevelOutcome | None
    """The highest level found to pass below ``breaking``; None: the first level tested
    failed."""
    tested: tuple
    """Every level tested (``LevelOutcome``), in the order tested."""

    @property
    def broken(self):
        return self.breaking is not None


@dc.dataclass(frozen=True, kw_only=True)
class SearchState:
    """Where a search stands given the outcomes so far."""

    next_level: float | None
    """The level to test next; None when the search is over."""
    tested: tuple
    """The levels tested, in order (``LevelOutcome``)."""
    passing: LevelOutcome | None
    failing: LevelOutcome | None


def search_state(axis, outcomes):
    """The search on ``axis`` replayed over ``outcomes`` (``{level: (successes, trials)}``,
    the levels as ``ladder`` and the bisection name them): the levels it tested, in order, and
    the next one to test. Outcomes of levels the search does not reach are ignored."""
    tested, passing, failing = [], None, None

    def measure(level):
        if level not in outcomes:
            return None
        outcome = level_outcome(level, *outcomes[level])
        tested.append(outcome)
        return outcome

    def state(next_level=None):
        return SearchState(next_level=next_level, tested=tuple(tested), passing=passing,
                           failing=failing)

    first = () if axis.zero is None else (round_level(axis.zero),)
    for level in first + ladder(axis):
        outcome = measure(level)
        if outcome is None:
            return state(level)
        if not outcome.passed:
            failing = outcome
            break
        passing = outcome
    if failing is None or passing is None:
        return state()
    for _ in range(axis.bisections):
        level = round_level((passing.level + failing.level) / 2)
        if level in (passing.level, failing.level):
            break  # The bracket is at the levels' resolution.
        outcome = measure(level)
        if outcome is None:
            return state(level)
        if outcome.passed:
            passing = outcome
        else:
            failing = outcome
    return state()


def next_level(axis, outcomes):
    """The level the search on ``axis`` tests next given ``outcomes`` (see ``search_state``),
    or None when it is over."""
    return search_state(axis, outcomes).next_level


def breaking_point(axis, outcomes):
    """The finished search's BreakingPoint; raises ValueError when ``outcomes`` lack a level
    the search needs."""
    state = search_state(axis, outcomes)
    if state.next_level is not None:
        raise ValueError(f"axis {axis.name}: the search still needs level {state.next_level}")
    return BreakingPoint(axis=axis.name, maximum=round_level(axis.maximum),
                         breaking=state.failing, passing=state.passing, tested=state.tested)


def find_breaking_point(axis, success_rate):
    """Searches ``axis`` with ``success_rate(level) -> (successes, trials)`` (N attempts at
    ``level``, on seeds shared by every method); returns the BreakingPoint."""
    outcomes = {}
    while (level := next_level(axis, outcomes)) is not None:
        successes, trials = success_rate(level)
        outcomes[level] = (int(successes), int(trials))
    return breaking_point(axis, outcomes)
