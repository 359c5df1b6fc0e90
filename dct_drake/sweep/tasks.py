"""One trial of the sweep as plain data, and the function that runs it on a worker.

Drake systems do not pickle, so a task carries no Diagram: it names the scenario file, the
method, the seed, the split (``split``) and the variant (``variants``: plant, profile, noise or
fault steps), and the
worker (a spawned process of the local pool or a Dask worker on another node) loads the
scenario, applies the variant and builds its own diagram. The record it returns is plain
JSON-ready data too. A method from outside the package travels as its import
string (``method_source``): the worker imports it again, since what the sweep's process
registered does not reach it.
"""

import dataclasses as dc
import time
import traceback

from dct_drake.sweep.plan import duration_override, plot_scenario, scenario_digest
from dct_drake.sweep.split import DEFAULT_SPLIT, DEV, check_split, trial_seed
from dct_drake.sweep.variants import apply_variant, as_variant, variant_json


class ScenarioMismatch(RuntimeError):
    """The worker's scenario file is not the one the sweep resolved (e.g. another checkout on
    a cluster node). Not recorded: the trial stays pending for a re-run."""


class MethodUnavailable(RuntimeError):
    """The worker cannot import the task's method (e.g. a node without the module, or the
    module names another method). Not recorded: the trial stays pending for a re-run."""


@dc.dataclass(frozen=True, kw_only=True)
class TrialTask:
    """What a worker needs to run one trial; plain data only (it crosses processes/nodes)."""

    scenario_path: str
    scenario: str
    category: str
    digest: str
    method: str
    attempt: int
    seed: int
    duration_s: float | None
    keep_series: bool = False
    """Return the gripper and goal paths too (for the figures)."""
    variant: tuple = ()
    """The steps applied to the loaded scenario (``variants``), e.g.
    ``(("plant", "kinematic"),)`` or ``(("fault", "dropout_rate", 0.5),)``; part of the
    stored trial's identity, so each variant has its own record."""
    method_source: str = ""
    """What the worker resolves to find ``method`` (``methods.method_source``): an import
    string ``package.module:attribute``; empty for a method found by its name."""
    split: str = DEFAULT_SPLIT
    """The seed split the trial belongs to (``split``: dev or test); part of its identity."""

    def __post_init__(self):
        object.__setattr__(self, "variant", as_variant(self.variant))
        check_split(self.split)

    @property
    def key(self):
        """The stored record's identity: (scenario, method, attempt, variant), then the split
        when it is not dev (a dev key is the key of every record stored before splits)."""
        key = (self.scenario, self.method, self.attempt, self.variant)
        return key if self.split == DEV else key + (self.split,)


def make_tasks(scenarios, methods, attempts, *, duration_s=None, variants=((),),
               keep_series=True, split=DEFAULT_SPLIT):
    """The sweep's trials, by variant, scenario, method and attempt: attempt ``a`` of scenario
    ``s`` has seed ``trial_seed(s.seed, split, a)`` (``s.seed + a`` on dev) for every method
    and variant. ``keep_series``: attempt 0 of the plot scenario keeps its paths for the
    figures."""
    from dct_drake.methods import method_source

    plot = plot_scenario(scenarios)
    sources = {method: method_source(method) for method in methods}
    return [
        TrialTask(
            scenario_path=str(s.path),
            scenario=s.name,
            category=s.category,
            digest=s.digest,
            method=method,
            attempt=a,
            seed=trial_seed(s.seed, split, a),
            duration_s=duration_s,
            keep_series=keep_series and s is plot and a == 0,
            variant=variant,
            method_source="" if sources[method] == method else sources[method],
            split=split,
        )
        for variant in variants
        for s in scenarios
        for method in methods
        for a in range(attempts)
    ]


def resolve_method(method, source):
    """Makes ``method`` known by name in this (worker) process, importing ``source`` when
    given; raises ``MethodUnavailable`` when that fails or finds another method."""
    from dct_drake.methods import MethodError, method_spec

    try:
        spec = method_spec(source or method)
    except MethodError as error:
        raise MethodUnavailable(f"method {method!r}: {error}") from None
    if spec.name != method:
        raise MethodUnavailable(f"method {method!r}: {source!r} here is the method "
                                f"{spec.name!r}")


def run_trial_task(task):
    """Runs one trial; returns a JSON-ready record (plus ``"series"`` arrays when asked).

    Besides the metrics, the record holds the trial's arm model (``plant``, after the
    variant) and commander (``commander``), its safety summary (``safety``), the non-finite
    samples of every logged series (``nan_logged``) and the perceived goal's error over the
    last second (``perceived_goal_error_mm``; None without a perceived goal). An exception in
    the trial (the variant included) is caught and returned as the record's ``error``, so that
    one bad trial does not stop the sweep. Raises ``ScenarioMismatch`` or ``MethodUnavailable``
    (nothing recorded) when the scenario file here differs from the one the sweep resolved, or
    the method cannot be imported here.
    """
    # Imported here: the sweep's main process never builds a Diagram.
    from dct_drake import trial
    from dct_drake.scenario import load_scenario

    record = {
        "scenario": task.scenario,
        "scenario_file": task.scenario_path,
        "scenario_digest": task.digest,
        "category": task.category,
        "method": task.method,
        "split": task.split,
        "attempt": task.attempt,
        "seed": task.seed,
        "duration_override_s": task.duration_s,
        "variant": variant_json(task.variant),
        "error": "",
        "metrics": None,
        "perception_counts": None,
    }
    start, cpu_start = time.perf_counter(), time.process_time()
    scenario, load_error = None, None
    try:
        scenario = load_scenario(task.scenario_path, overrides=duration_override(task.duration_s))
    except Exception as e:
        load_error = e
    if scenario is not None and scenario_digest(scenario) != task.digest:
        raise ScenarioMismatch(
            f"{task.scenario_path}: the scenario loaded here (digest {scenario_digest(scenario)})"
            f" is not the one the sweep resolved ({task.digest}); is this node's checkout the "
            "same?"
        )
    resolve_method(task.method, task.method_source)
    try:
        if load_error is not None:
            raise load_error
        scenario = apply_variant(scenario, task.variant)
        record["plant"] = scenario.robot.plant
        record["commander"] = scenario.robot.commander
        result = trial.simulate_trial(scenario, task.method, seed=task.seed)
        record["estimator"] = result.estimator
        record["metrics"] = result.metrics.to_dict()
        record["perception_counts"] = result.perception_counts
        record.update(trial_extras(result))
        if task.keep_series:
            record["series"] = {
                "t": result.log.t,
                "p_WG": result.log.p_WG,
                "p_WGoal": result.log.p_WGoal,
            }
    except Exception as e:
        record["error"] = f"{type(e).__name__}: {e}".replace("\n", " ")
        record["traceback"] = traceback.format_exc()
    record["wall_time_s"] = time.perf_counter() - start
    record["cpu_time_s"] = time.process_time() - cpu_start
    return record


def trial_extras(result):
    """The record's entries beyond the metrics (see ``run_trial_task``), JSON-ready."""
    import numpy as np

    from dct_drake.metrics import position_error_norm
    from dct_drake.systems.sensing import vector_to_poses

    series = result.series
    goal_error_mm = None
    if "X_WGoal_perceived" in series:
        t = series["t"]
        last = t >= t[-1] - 1.0 - 1e-9
        p_true, _ = vector_to_poses(series["X_WGoal"])
        p_seen, _ = vector_to_poses(series["X_WGoal_perceived"])
        goal_error_mm = 1e3 * float(position_error_norm(p_seen, p_true)[last].mean())
    return {
        "safety": _json_ready(result.safety),
        "nan_logged": int(sum(np.sum(~np.isfinite(values)) for values in series.values())),
        "perceived_goal_error_mm": goal_error_mm,
    }


def _json_ready(value):
    """``value`` with numpy scalars and arrays as Python numbers and lists."""
    import numpy as np

    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value
