"""Test tiers: every test is marked ``unit`` (numpy cores), ``systems`` (Drake systems and
contexts, no whole trial) or ``closed_loop`` (a simulated trial, a sweep or a command run), by
what its own source calls (its fixtures' and its module's helpers' included), so ``pytest -m
unit`` runs the fast tier alone; ``.ci/run`` runs every tier. The tests run slowest tier
first, with xdist groups for the tests that share a module fixture or a ``shared_trial``."""

import inspect
import re

import pytest

_CLOSED_LOOP = re.compile(
    r"simulate_trial|AdvanceTo|Simulator\(|run_bench|run_tasks|run_faults|faults_main"
    r"|bench_main|_run_installed|nbclient|ExecutePreprocessor|\"(run|demo|bench|faults)\""
    r"|subprocess\.(run|Popen)|run_verification|measure_scenario_tail|verify_main")
_SYSTEMS = re.compile(
    r"LeafSystem|DiagramBuilder|CreateDefaultContext|build_tracking_diagram"
    r"|make_tracking_station|System\(|[Cc]ontext\b|MultibodyPlant|add_work_cell|Parser\(")

TIERS = ("unit", "systems", "closed_loop")


_CALLED = re.compile(r"\b([A-Za-z_]\w*)\(")


def _sources(item):
    """The test function's source, its fixtures' (a fixture may run the trial) and those of
    the test module's own functions they call, and so on (a helper may run it)."""
    functions = [item.function]
    info = getattr(item, "_fixtureinfo", None)
    for definitions in (info.name2fixturedefs.values() if info else ()):
        functions += [d.func for d in definitions]
    module = getattr(item, "module", None)
    sources, seen = [], set()
    while functions:
        function = functions.pop()
        if function in seen:
            continue
        seen.add(function)
        try:
            source = inspect.getsource(function)
        except (OSError, TypeError):
            continue
        sources.append(source)
        for name in _CALLED.findall(source):
            helper = getattr(module, name, None)
            if (inspect.isfunction(helper) and module is not None
                    and helper.__module__ == module.__name__):
                functions.append(helper)
    return "\n".join(sources)


def _tier(item):
    if item.get_closest_marker("closed_loop"):
        return "closed_loop"
    source = _sources(item)
    if _CLOSED_LOOP.search(source):
        return "closed_loop"
    if _SYSTEMS.search(source):
        return "systems"
    return "unit"


def _group_by_module_fixture(item):
    """The tests of one module-scoped fixture (a trial, a wheel, a pair of processes) in one
    xdist_group: ``--dist loadgroup`` hands every other test to the next free worker alone,
    and the fixture would run again on each worker that gets one of its tests. A test in an
    xdist_group already (``SHARED_TRIALS``) is left in it."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None or item.get_closest_marker("xdist_group"):
        return
    for name in info.names_closure:
        definitions = info.name2fixturedefs.get(name)
        if definitions and definitions[-1].scope in ("module", "class"):
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}.{name}"))


def pytest_collection_modifyitems(config, items):
    tiers = {}
    for item in items:
        tier = tiers[item.nodeid] = _tier(item)
        if not item.get_closest_marker(tier):
            item.add_marker(getattr(pytest.mark, tier))
        _group_by_module_fixture(item)
    # The slowest tier first, each in collection order: the workers take the long tests while
    # there is plenty left to balance them with and end on short ones, not on a trial started
    # last (a tail with one worker idle).
    order = {tier: i for i, tier in enumerate(reversed(TIERS))}
    items.sort(key=lambda item: order[tiers[item.nodeid]])


SHARED_TRIALS = "shared_trials"
"""The ``xdist_group`` of the tests that read one of ``shared_trial``'s trials: run on one
worker (``--dist loadgroup``, pyproject's addopts), each trial is simulated once per run."""


@pytest.fixture(scope="session")
def shared_trial():
    """``shared_trial(scenario_file, method, overrides=None)``: ``simulate_trial`` of the
    shipped scenario ``scenario_file`` (with ``load_scenario``'s ``overrides``; its seed and
    arm), run once per worker and shared by every test that asks for the same one (mark those
    tests ``pytest.mark.xdist_group(SHARED_TRIALS)`` so they share one worker). The result is
    read-only: a test must not change it."""
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario
    from dct_drake.trial import simulate_trial

    results = {}

    def trial(scenario_file, method, overrides=None):
        key = (scenario_file, method, overrides)
        if key not in results:
            scenario = load_scenario(scenarios_dir() / scenario_file, overrides=overrides)
            results[key] = simulate_trial(scenario, method)
        return results[key]

    return trial
