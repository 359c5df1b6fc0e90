"""What a sweep covers: the scenarios, resolved and checked, and the methods by name."""

import dataclasses as dc
from pathlib import Path

from dct_drake.suite import SuiteError

UNCATEGORISED = "uncategorised"
"""Category of a ``--scenarios`` file whose YAML names none."""

PLOT_SCENARIO = "mixed_disturbance"
"""The scenario whose attempt 0 the tracking-error and path figures show (the paper's mixed
disturbance); when the sweep lacks it, the first scenario of category "mixed", else the first."""


class BenchError(SuiteError):
    """Bad bench input (suite file, scenario, method list, option). The message names file
    and entry, or the option."""


@dc.dataclass(frozen=True, kw_only=True)
class BenchScenario:
    """A scenario of the sweep, resolved: its file, name, category and base seed."""

    path: Path
    name: str
    category: str
    seed: int
    digest: str
    """Digest of the effective scenario (as loaded, with overrides): a changed scenario file
    or ``--duration`` invalidates the stored trials."""


def duration_override(duration_s):
    """The ``load_scenario`` override of ``--duration`` (None: none)."""
    return None if duration_s is None else f"duration_s: {float(duration_s)!r}"


def scenario_digest(scenario):
    """A short digest of a loaded scenario (``scenario.scenario_digest``: its typed YAML
    dump): the identity of its stored trials."""
    from dct_drake.scenario import scenario_digest as digest

    return digest(scenario)


def resolve_scenarios(entries, *, duration_s=None):
    """Loads ``(path, category)`` pairs into ``BenchScenario``s (checks each file loads).

    A category of None takes the scenario's own ``category`` field (or ``UNCATEGORISED``).
    """
    from dct_drake.scenario import ScenarioError, load_scenario

    resolved = []
    names = {}
    for path, category in entries:
        path = Path(path)
        try:
            scenario = load_scenario(path, overrides=duration_override(duration_s))
        except (ScenarioError, FileNotFoundError) as e:
            raise BenchError(str(e)) from e
        if scenario.name in names:
            raise BenchError(
                f"{path}: scenario name {scenario.name!r} is also the name of "
                f"{names[scenario.name]}; the bench files results by name"
            )
        names[scenario.name] = path
        if category is None:
            category = getattr(scenario, "category", "") or UNCATEGORISED
        resolved.append(
            BenchScenario(
                path=path.resolve(),
                name=scenario.name,
                category=category,
                seed=int(scenario.seed),
                digest=scenario_digest(scenario),
            )
        )
    return resolved


def check_variant(scenarios, variant):
    """Applies the ``--override`` steps of ``variant`` to every scenario of the sweep (loaded
    as the workers load them), so a bad field or value is refused before any trial runs;
    raises BenchError naming the override, the field and the allowed range."""
    from dct_drake.scenario import ScenarioError, load_scenario
    from dct_drake.sweep.variants import apply_step

    overrides = [step for step in variant if step[0] == "set"]
    for s in scenarios if overrides else ():
        scenario = load_scenario(s.path)
        try:
            for step in overrides:
                scenario = apply_step(scenario, step)
        except ScenarioError as e:
            raise BenchError(str(e)) from e


def parse_methods(text):
    """The method list of ``--methods``: comma-separated names or import strings
    (``package.module:factory``), or ``all``. An import string is resolved (and registered)
    here, so that a bad one is refused before any trial; its trials carry it to the workers
    (``TrialTask.method_source``)."""
    from dct_drake.methods import METHODS, MethodError, method_spec

    names = [name.strip() for name in text.split(",") if name.strip()]
    if names == ["all"]:
        return list(METHODS)
    unknown = [name for name in names if ":" not in name and name not in METHODS]
    if unknown:
        raise BenchError(
            f"--methods: unknown method(s) {', '.join(map(repr, unknown))}; choose from "
            f"{', '.join(METHODS)} or 'all', or give package.module:factory"
        )
    if not names:
        raise BenchError("--methods: the list is empty")
    try:
        names = [method_spec(name).name for name in names]
    except MethodError as error:
        raise BenchError(f"--methods: {error}") from None
    return list(dict.fromkeys(names))


def plot_scenario(scenarios):
    """The scenario of the tracking-error figure (see ``PLOT_SCENARIO``)."""
    for s in scenarios:
        if s.name == PLOT_SCENARIO:
            return s
    return next((s for s in scenarios if s.category == "mixed"), scenarios[0])
