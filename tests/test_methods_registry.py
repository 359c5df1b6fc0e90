"""Methods as data (``dct_drake.methods.registry``): every spec resolves, the ablations are
overlays equal to the old one-line overrides, and a controller from outside the package
(``tests/my_controller.py``) runs and benches by its import string, in spawned workers and on
a local Dask cluster."""

import csv
import dataclasses as dc
import importlib.metadata
import json
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest

from dct_drake import sweep
from dct_drake.cli import main
from dct_drake.methods import (
    METHOD_CATEGORIES,
    METHODS,
    PAPER_METHODS,
    MethodError,
    MethodSpec,
    is_baseline,
    make_controller,
    method_source,
    method_spec,
    register,
    registry,
)
from dct_drake.methods.dct import (
    make_dct_controller,
    make_dct_paper_controller,
)
from dct_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
FACTORY = "tests.my_controller:make_controller"
SPEC = "tests.my_controller:SPEC"

OLD_ORDER = [
    "dct", "dct-keypoint", "dct-classic-forcing", "dct-no-timescale", "dmp-goal-switch",
    "dct-paper", "dct-keypoint-paper", "dct-no-filter", "dct-white-noise-filter",
    "dct-any-maneuver", "dct-restart-each-frame", "dct-no-feedforward", "dct-fixed-eta",
    "dct-se3-rule", "dct-ff-rate-limit", "dct-no-coupling", "dct-no-detour", "pbvs", "pbvs-ff",
    "ibvs", "predictive", "global-plan", "global-plan-opt", "predictive-obstacle",
]
"""The old ``METHODS`` dict's order (``--methods all`` runs in it)."""

OLD_CATEGORIES = {
    "dct": "ours", "dct-keypoint": "ours", "dct-classic-forcing": "ablation",
    "dct-no-timescale": "ablation", "dmp-goal-switch": "ablation",
    "dct-paper": "ours (paper's version)", "dct-keypoint-paper": "ours (paper's version)",
    "dct-no-filter": "ablation", "dct-no-feedforward": "ablation", "dct-fixed-eta": "ablation",
    "dct-se3-rule": "ablation", "dct-ff-rate-limit": "ablation",
    "dct-white-noise-filter": "ablation", "dct-any-maneuver": "ablation",
    "dct-restart-each-frame": "ablation", "dct-no-coupling": "ablation",
    "dct-no-detour": "ablation", "ibvs": "feature-guided servoing", "pbvs": "pose servoing",
    "pbvs-ff": "pose servoing", "predictive": "predictive", "global-plan": "global planning",
    "predictive-obstacle": "predictive", "global-plan-opt": "global planning",
}
"""``sweep.plan.METHOD_CATEGORIES`` before the registry."""

FILTER_OVERRIDES = {
    "dct-white-noise-filter": dict(correlated_noise=False),
    "dct-any-maneuver": dict(maneuver_agreement=False),
    "dct-restart-each-frame": dict(disagreement_frames=1),
}
"""The filter ablations: the shared goal filter's ``goal_filter`` section."""

RAW_GOAL_METHODS = ("dct-paper", "dct-keypoint-paper", "dct-classic-forcing",
                    "dct-no-timescale", "dmp-goal-switch", "dct-no-filter")
"""The methods whose spec reads the raw goal (the paper's version and dct-no-filter)."""

OLD_TRACKER_OVERRIDES = {
    "dct-no-feedforward": dict(feedforward=False),
    "dct-fixed-eta": dict(time_optimal=False),
    "dct-no-coupling": dict(obstacle_coupling=False),
    "dct-no-detour": dict(resting_detour=False),
    "dct-ff-rate-limit": dict(feedforward_max_linear_acceleration=3.0,
                              feedforward_max_angular_acceleration=6.0),
    "dct-se3-rule": dict(rotation_weight=0.1),
}
"""The old factories' ``_make_tracker(inputs, **overrides)`` of the ``dct_tracker`` section."""

OLD_PRIMITIVE_OVERRIDES = {
    "dct-classic-forcing": dict(forcing="classic"),
    "dct-no-timescale": dict(eta=1.0),
}
"""The old factories' ``fit_scenario_primitive(scenario, **overrides)`` on the paper's
version (which also ran with eta = ``overrides.get("eta", scenario.dct.eta)``)."""


@pytest.fixture
def clean_registry(monkeypatch):
    """Whatever a test registers is gone after it (other tests list ``METHODS``)."""
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))
    monkeypatch.setattr(registry, "_sources", dict(registry._sources))


def _read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_every_spec_resolves_and_has_a_category():
    assert list(METHODS) == OLD_ORDER
    assert dict(METHOD_CATEGORIES) == OLD_CATEGORIES
    assert set(PAPER_METHODS) <= set(METHODS)
    for name, spec in METHODS.items():
        assert isinstance(spec, MethodSpec) and spec.name == name
        assert callable(spec.resolve_factory()), name
        assert spec.category and spec.description, name
        assert method_spec(name) is spec and method_source(name) == name
    assert sweep.METHOD_CATEGORIES is METHOD_CATEGORIES
    assert sweep.PAPER_METHODS is PAPER_METHODS


def test_is_baseline_excludes_ours_and_its_ablations_only():
    baselines = [name for name in METHODS if is_baseline(name)]
    assert {"ibvs", "pbvs", "pbvs-ff", "predictive", "global-plan"} <= set(baselines)
    for name in baselines:
        assert not METHOD_CATEGORIES[name].startswith("ours"), name
        assert METHOD_CATEGORIES[name] != "ablation", name
    for name in ("dct", "dct-keypoint", "dct-paper", "dct-no-filter", "dct-fixed-eta"):
        assert not is_baseline(name), name
    # A controller from outside the package (category "other") is compared against ours.
    assert is_baseline("some_package.module:factory")


@pytest.mark.parametrize("file", ["mixed_disturbance.yaml", "obstacle_moving_stop.yaml"])
def test_overlay_ablations_are_the_old_overrides(file):
    scenario = load_scenario(SCENARIOS / file)
    before = dc.replace(scenario)
    for name, overrides in OLD_TRACKER_OVERRIDES.items():
        spec = METHODS[name]
        assert spec.resolve_factory() is make_dct_controller, name
        expected = dc.replace(
            scenario, dct_tracker=dc.replace(scenario.dct_tracker, **overrides))
        changed = spec.scenario_for(scenario)
        assert changed == expected and changed != scenario, name
        assert changed.dct_tracker == dc.replace(scenario.dct_tracker, **overrides), name
    for name, overrides in FILTER_OVERRIDES.items():
        spec = METHODS[name]
        assert spec.resolve_factory() is make_dct_controller, name
        changed = spec.scenario_for(scenario)
        assert changed == dc.replace(
            scenario, goal_filter=dc.replace(scenario.goal_filter, **overrides)), name
    for name, overrides in OLD_PRIMITIVE_OVERRIDES.items():
        spec = METHODS[name]
        assert spec.resolve_factory() is make_dct_paper_controller, name
        changed = spec.scenario_for(scenario)
        assert changed == dc.replace(scenario, dct=dc.replace(scenario.dct, **overrides)), name
        assert changed.dct == dc.replace(scenario.dct, **overrides), name
        assert changed.dct.eta == overrides.get("eta", scenario.dct.eta), name
    assert scenario == before, "an overlay changed the scenario it was applied to"
    for name in ("dct", "dct-keypoint", "dct-paper", "pbvs"):
        assert METHODS[name].scenario_for(scenario) is scenario


def test_bad_overlays_and_names_are_refused():
    scenario = load_scenario(SCENARIOS / "translation.yaml")
    spec = MethodSpec(name="typo", factory=make_dct_controller,
                      overlay={"dct_tracker": {"feed_forward": False}})
    with pytest.raises(MethodError, match="'feed_forward' is not a field of DctTrackerConfig"):
        spec.scenario_for(scenario)
    with pytest.raises(MethodError, match="overlay must be a mapping"):
        MethodSpec(name="x", factory=make_dct_controller, overlay=[("dct", {})])
    for name in ("", "a,b", "a b", "a/b", ".hidden"):
        with pytest.raises(MethodError, match="must be a non-empty string"):
            MethodSpec(name=name, factory=make_dct_controller)
    with pytest.raises(MethodError, match="neither a callable nor an import string"):
        MethodSpec(name="x", factory=3)
    # The spec keeps its own copy of the overlay.
    overlay = {"dct_tracker": {"feedforward": False}}
    spec = MethodSpec(name="x", factory=make_dct_controller, overlay=overlay)
    overlay["dct_tracker"]["feedforward"] = True
    assert spec.overlay == {"dct_tracker": {"feedforward": False}}


def test_import_strings_resolve_and_register(clean_registry):
    import tests.my_controller as mine

    bare = method_spec(FACTORY)
    assert (bare.name, bare.factory, bare.category) == (FACTORY, mine.make_controller, "other")
    assert bare.description == "Proportional pose-residual servoing at ``GAIN``."
    assert METHODS[FACTORY] is bare and method_source(FACTORY) == FACTORY
    assert method_spec(SPEC) is mine.SPEC
    assert METHODS["my-pose-servo"] is mine.SPEC and method_source("my-pose-servo") == SPEC
    assert METHOD_CATEGORIES["my-pose-servo"] == "pose servoing"
    assert register(mine.SPEC) is mine.SPEC  # again: nothing changes
    with pytest.raises(MethodError, match="'dct' is already taken"):
        register(MethodSpec(name="dct", factory=mine.make_controller))
    # The sweep sends the import string along with the trials of a spec found through it.
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "translation.yaml", None)])
    tasks = sweep.make_tasks(scenarios, ["dct", FACTORY, "my-pose-servo"], 1)
    assert [(t.method, t.method_source) for t in tasks] == [
        ("dct", ""), (FACTORY, ""), ("my-pose-servo", SPEC)]


def test_entry_points_register_specs_and_factories(clean_registry, monkeypatch):
    group = registry.ENTRY_POINT_GROUP
    points = [
        importlib.metadata.EntryPoint(name="ep-servo", value=FACTORY, group=group),
        importlib.metadata.EntryPoint(name="ignored", value="tests.my_controller:FIXED_ETA",
                                      group=group),
        importlib.metadata.EntryPoint(name="broken", value="tests.nowhere:make", group=group),
        importlib.metadata.EntryPoint(name="dct", value=FACTORY, group=group),
    ]

    def entry_points(*, group):
        assert group == registry.ENTRY_POINT_GROUP
        return points

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    with pytest.warns(UserWarning) as warned:
        names = list(METHODS)
    assert len(warned) == 2
    assert "'broken'" in str(warned[0].message) and "'dct'" in str(warned[1].message)
    assert names[-2:] == ["ep-servo", "my-dct-fixed-eta"]
    assert METHODS["ep-servo"].factory.__module__ == "tests.my_controller"
    assert METHOD_CATEGORIES["ep-servo"] == "other"
    assert method_source("ep-servo") == "ep-servo"  # a worker finds it by name, as here
    spec = METHODS["my-dct-fixed-eta"]
    scenario = load_scenario(SCENARIOS / "translation.yaml")
    assert spec.scenario_for(scenario) == METHODS["dct-fixed-eta"].scenario_for(scenario)
    assert METHODS["dct"].resolve_factory() is make_dct_controller


@pytest.mark.parametrize("method, problem", [
    ("nope", "--method: unknown method 'nope'; choose one of"),
    ("tests.nowhere:make", "--method: 'tests.nowhere:make': cannot import module "
                           "'tests.nowhere' (ModuleNotFoundError"),
    ("tests.my_controller:missing", "--method: 'tests.my_controller:missing': module "
                                    "'tests.my_controller' has no attribute 'missing'"),
    ("tests.my_controller:GAIN", "--method: 'tests.my_controller:GAIN' is a float, neither a "
                                 "MethodSpec nor a callable"),
    ("tests.my_controller:", "--method: 'tests.my_controller:' is not an import string"),
])
def test_bad_method_exits_2_with_one_line(method, problem, tmp_path, capsys, clean_registry):
    out = tmp_path / "out"
    assert main(["run", "translation", "--method", method, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and problem in err, err
    assert not out.exists()
    # The bench refuses the same with the flag's name, before any trial.
    bench_problem = problem.replace("--method:", "--methods:")
    if method == "nope":
        bench_problem = "--methods: unknown method(s) 'nope'; choose from"
    assert main(["bench", "--scenarios", str(SCENARIOS / "translation.yaml"),
                 "--methods", f"pbvs,{method}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and bench_problem in err, err
    assert not (out / "results.csv").exists()


def test_run_takes_an_outside_controller(tmp_path, capsys, clean_registry):
    out = tmp_path / "run"
    assert main(["run", "translation", "--method", SPEC, "--out", str(out), "--no-plots",
                 "--plant", "kinematic"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == "my-pose-servo"
    assert "my-pose-servo" in capsys.readouterr().out


def _bench_outside(tmp_path, *extra):
    out = tmp_path / "bench"
    argv = ["bench", "--scenarios", str(SCENARIOS / "translation.yaml"), "--methods",
            f"{FACTORY},{SPEC},dct-fixed-eta", "--attempts", "1", "--duration", "0.5",
            "--out", str(out), *extra]
    assert main(argv) == 0
    rows = _read_rows(out / "results.csv")
    assert [(r["method"], r["error"]) for r in rows] == [
        (FACTORY, ""), ("my-pose-servo", ""), ("dct-fixed-eta", "")]
    assert all(float(r["sim_duration_s"]) == pytest.approx(0.5, abs=0.02) for r in rows)
    return rows


def test_bench_runs_an_outside_controller_in_spawned_workers(tmp_path, capsys,
                                                              clean_registry):
    """The workers are spawned processes: only the import string reaches them."""
    rows = _bench_outside(tmp_path, "--workers", "2", "--reference", SPEC)
    table = capsys.readouterr().out
    assert "| my-pose-servo | pose servoing |" in table
    assert "Each method against my-pose-servo" in table
    # Method FACTORY is SPEC's controller: the same trial.
    ignore = ("method", "wall_time_s", "realtime_factor")
    assert ({k: v for k, v in rows[0].items() if k not in ignore}
            == {k: v for k, v in rows[1].items() if k not in ignore})


def test_bench_runs_an_outside_controller_on_a_dask_cluster(tmp_path, clean_registry):
    pytest.importorskip("distributed")
    _bench_outside(tmp_path, "--executor", "dask", "--workers", "1")


@pytest.mark.skipif(sys.version_info < (3, 11), reason="python -P is new in 3.11")
def test_a_module_of_the_current_folder_reaches_the_workers(tmp_path):
    """As from the ``dct-drake`` console script, whose path lacks the current folder (``-P``):
    the module is still found there, and the spawned worker finds it too."""
    (tmp_path / "my_servo.py").write_text(textwrap.dedent('''
        from dct_drake.methods.pbvs import make_pbvs_controller


        def make(inputs):
            """pbvs under another name."""
            return make_pbvs_controller(inputs)
        '''))
    command = [sys.executable, "-P", "-c", "import sys; from dct_drake.cli import main; "
               "sys.exit(main())", "bench", "--methods", "my_servo:make", "--scenarios",
               str(SCENARIOS / "translation.yaml"), "--duration", "0.5", "--attempts", "1",
               "--workers", "1", "--out", "out"]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    [row] = _read_rows(tmp_path / "out" / "results.csv")
    assert (row["method"], row["error"]) == ("my_servo:make", "")


def test_worker_without_the_module_loses_the_trial(tmp_path, clean_registry):
    """A node that cannot import the method does not record an error: a re-run retries."""
    scenarios = sweep.resolve_scenarios([(SCENARIOS / "translation.yaml", None)],
                                        duration_s=0.5)
    method_spec(SPEC)
    [task] = sweep.make_tasks(scenarios, ["my-pose-servo"], 1, duration_s=0.5)
    moved = dc.replace(task, method_source="tests.nowhere:SPEC")
    from dct_drake.sweep.tasks import MethodUnavailable

    with pytest.raises(MethodUnavailable, match="cannot import module 'tests.nowhere'"):
        sweep.run_trial_task(moved)
    with pytest.raises(MethodUnavailable, match="is the method 'my-dct-fixed-eta'"):
        sweep.run_trial_task(dc.replace(task, method_source="tests.my_controller:FIXED_ETA"))


def test_make_controller_keeps_its_signature(clean_registry):
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        make_controller("nope", None)
