"""The methods as data: one ``MethodSpec`` per controller, and the registry that finds them.

A spec names its factory (a callable, or its import string ``"package.module:attribute"``, so
that this table imports no controller, nor Drake, until one is built), its category for the
tables, and an ``overlay``: scenario fields changed for the factory alone. An ablation is a
base factory plus an overlay: ``dct-no-feedforward`` is ``dct``'s factory with
``{"dct_tracker": {"feedforward": False}}``.

Methods are found, in this order, among

- the built-in specs (``BUILTIN_METHODS``);
- the entry points of group ``dct_drake.methods`` (``ENTRY_POINT_GROUP``) of the installed
  packages, each a MethodSpec or a factory named by the entry point, loaded on first use;
- those registered in this process (``register``), which includes every import string
  resolved here.

An import string ``"package.module:attribute"`` (``--method``, ``--methods``) resolves to the
MethodSpec it names, or to a spec of the factory it names, whose method name is then the
import string itself. A worker process sees neither what another process registered nor a
module of the current folder unless told, so the sweep passes a method's import string with
its trials (``method_source``) and the worker resolves it again.
"""

import collections.abc
import dataclasses as dc
import importlib
import os
import sys
import warnings

from dct_drake.estimators import DEFAULT_ESTIMATOR, ESTIMATORS

ENTRY_POINT_GROUP = "dct_drake.methods"
"""The importlib.metadata entry-point group through which other packages add methods."""

OTHER = "other"
"""Category of a method that names none (e.g. a bare factory)."""

_FORBIDDEN_NAME_CHARS = set(" \t\r\n,/\\")
"""A name is a results.csv cell, a ``--methods`` list item and a folder of the sweep's store."""


class MethodError(ValueError):
    """A method that cannot be found or built from its spec; the message is one line."""


@dc.dataclass(frozen=True, kw_only=True)
class MethodSpec:
    """A controller by name: its factory, category and the scenario overlay it runs with.

    ``factory`` takes a ``MethodInputs`` and returns the controller Diagram with the ports of
    ``dct_drake.methods`` (a callable, or its import string). ``overlay`` maps scenario fields
    to the values the factory sees instead: a nested mapping for a section, e.g.
    ``{"dct_tracker": {"feedforward": False}}``; the rest of the trial keeps the scenario.
    """

    name: str
    factory: object
    category: str = OTHER
    overlay: collections.abc.Mapping = dc.field(default_factory=dict, hash=False)
    description: str = ""
    estimator: str = DEFAULT_ESTIMATOR
    """The goal estimate the method reads unless the trial sets one for every method
    (scenario field ``estimator``, ``--estimator``): one of ``estimators.ESTIMATORS``."""

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not name or name.startswith(".") or (
                set(name) & _FORBIDDEN_NAME_CHARS):
            raise MethodError(
                f"method name {_show(name)}: must be a non-empty string without spaces, "
                "commas or slashes, not starting with '.'")
        if not (callable(self.factory) or (isinstance(self.factory, str)
                                           and ":" in self.factory)):
            raise MethodError(f"method {name!r}: factory {self.factory!r} is neither a "
                              "callable nor an import string 'package.module:attribute'")
        if not isinstance(self.category, str) or not self.category:
            raise MethodError(f"method {name!r}: category must be a non-empty string")
        if self.estimator not in ESTIMATORS:
            raise MethodError(f"method {name!r}: estimator {self.estimator!r} is not one of "
                              f"{', '.join(ESTIMATORS)}")
        # A plain copy: the spec must not change with the caller's dict.
        object.__setattr__(self, "overlay", _check_overlay(name, self.overlay))

    def resolve_factory(self):
        """The factory as a callable (imports it when given as an import string)."""
        if callable(self.factory):
            return self.factory
        factory = _import_attribute(self.factory)
        if not callable(factory):
            raise MethodError(f"method {self.name!r}: factory {self.factory!r} is a "
                              f"{type(factory).__name__}, not callable")
        return factory

    def estimator_for(self, scenario):
        """The goal estimate this method reads in ``scenario``: the scenario's ``estimator``
        when set (the same for every method of the trial), else the spec's."""
        return scenario.estimator or self.estimator

    def scenario_for(self, scenario):
        """``scenario`` with the overlay applied (the same object when there is none)."""
        return apply_overlay(scenario, self.overlay, where=f"method {self.name!r}")

    def build(self, inputs):
        """The controller Diagram for ``inputs`` (a ``MethodInputs``), overlay applied."""
        factory = self.resolve_factory()
        if self.overlay:
            inputs = dc.replace(inputs, scenario=self.scenario_for(inputs.scenario))
        return factory(inputs)

    __call__ = build


def _check_overlay(name, overlay, path=""):
    if not isinstance(overlay, collections.abc.Mapping):
        raise MethodError(f"method {name!r}: overlay{path} must be a mapping of scenario "
                          f"fields, not a {type(overlay).__name__}")
    checked = {}
    for key, value in overlay.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise MethodError(f"method {name!r}: overlay{path} key {key!r} is not a field name")
        if isinstance(value, collections.abc.Mapping):
            value = _check_overlay(name, value, f"{path}.{key}")
        checked[key] = value
    return checked


def apply_overlay(obj, overlay, *, where="overlay"):
    """A copy of the dataclass ``obj`` with the ``overlay`` fields replaced; a mapping value on
    a dataclass-valued field replaces fields of it in turn."""
    if not overlay:
        return obj
    names = {field.name for field in dc.fields(obj)}
    changes = {}
    for key, value in overlay.items():
        if key not in names:
            raise MethodError(f"{where}: overlay field {key!r} is not a field of "
                              f"{type(obj).__name__}")
        current = getattr(obj, key)
        if isinstance(value, collections.abc.Mapping) and dc.is_dataclass(current):
            value = apply_overlay(current, value, where=f"{where}: {key}")
        changes[key] = value
    return dc.replace(obj, **changes)


def _show(text, limit=80):
    """``repr(text)``, cut to ``limit`` characters (a message stays one short line)."""
    text = repr(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _first_line(text):
    return (text or "").strip().split("\n", 1)[0].strip()


def _import_module(module_name):
    """``importlib.import_module``, also from the current folder (as ``python -m`` would) when
    the module is not found on the path: a console script's path lacks the current folder."""
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        top = module_name.partition(".")[0]
        here = os.getcwd()
        if error.name not in (top, module_name) or "" in sys.path or here in sys.path:
            raise
        sys.path.append(here)
        importlib.invalidate_caches()
        try:
            return importlib.import_module(module_name)
        except ModuleNotFoundError:
            sys.path.remove(here)
            raise


def _import_attribute(text):
    """The object an import string ``"package.module:attribute"`` names."""
    module_name, _, attribute = text.partition(":")
    if not module_name or not attribute:
        raise MethodError(f"{_show(text)} is not an import string 'package.module:attribute'")
    try:
        module = _import_module(module_name)
    except Exception as error:
        raise MethodError(f"{_show(text)}: cannot import module {_show(module_name)} "
                          f"({type(error).__name__}: {error})") from None
    obj = module
    for part in attribute.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise MethodError(f"{_show(text)}: module {_show(module_name)} has no attribute "
                              f"{_show(attribute)}") from None
    return obj


def spec_of(obj, *, name):
    """``obj`` as a MethodSpec: itself, or a spec named ``name`` of the factory ``obj``."""
    if isinstance(obj, MethodSpec):
        return obj
    if callable(obj):
        return MethodSpec(name=name, factory=obj, description=_first_line(obj.__doc__))
    raise MethodError(f"{_show(name)} is a {type(obj).__name__}, neither a MethodSpec nor a "
                      "callable taking MethodInputs")


def _dct(factory):
    return f"dct_drake.methods.dct:{factory}"


_DCT_TRACKER = _dct("make_dct_controller")
_DCT_PAPER = _dct("make_dct_paper_controller")

FF_RATE_LIMIT = (3.0, 6.0)
"""``dct-ff-rate-limit``'s bounds on the feed-forward's change (m/s^2, rad/s^2)."""

SE3_RULE_WEIGHT = 0.1
"""Length scale (m/rad) of ``dct-se3-rule``'s orientation term."""


def _ablation(name, overlay, description, *, factory=_DCT_TRACKER, category="ablation",
              estimator=DEFAULT_ESTIMATOR):
    return MethodSpec(name=name, factory=factory, category=category, overlay=overlay,
                      description=description, estimator=estimator)


BUILTIN_METHODS = (
    MethodSpec(name="dct", factory=_DCT_TRACKER, category="ours", description=(
        "Ours: the paper's DCT with the scenario's dct_tracker: improvements.")),
    MethodSpec(name="dct-keypoint", factory=_dct("make_dct_keypoint_controller"),
               category="ours", description="Ours with the keypoint law, the same improvements."),
    _ablation("dct-classic-forcing", {"dct": {"forcing": "classic"}},
              "dct-paper with the classic multiplicative forcing f = shape * s * (d - x0).",
              factory=_DCT_PAPER, estimator="raw"),
    _ablation("dct-no-timescale", {"dct": {"eta": 1.0}},
              "dct-paper with the demonstration's own timing (eta = 1).", factory=_DCT_PAPER,
              estimator="raw"),
    MethodSpec(name="dmp-goal-switch", factory=_dct("make_dmp_goal_switch_controller"),
               category="ablation", estimator="raw", description=(
                   "The classic DMP integrated online with the goal switched every tick.")),
    MethodSpec(name="dct-paper", factory=_DCT_PAPER, category="ours (paper's version)",
               estimator="raw",
               description="The paper's method with the scenario's parameters, on the raw goal."),
    MethodSpec(name="dct-keypoint-paper", factory=_dct("make_dct_keypoint_paper_controller"),
               category="ours (paper's version)", estimator="raw",
               description="The paper's method with its keypoint law, on the raw goal."),
    _ablation("dct-no-filter", {}, "dct driven by the raw perceived goal.", estimator="raw"),
    _ablation("dct-white-noise-filter", {"goal_filter": {"correlated_noise": False}},
              "dct with the goal filter treating the measurement noise as white."),
    _ablation("dct-any-maneuver", {"goal_filter": {"maneuver_agreement": False}},
              "dct with the goal filter taking any two gated frames in a row for a maneuver."),
    _ablation("dct-restart-each-frame", {"goal_filter": {"disagreement_frames": 1}},
              "dct with the goal filter restarting its at-rest model on every disagreeing "
              "frame."),
    _ablation("dct-no-feedforward", {"dct_tracker": {"feedforward": False}},
              "dct with the paper's law (the step to the control point in one tick)."),
    _ablation("dct-fixed-eta", {"dct_tracker": {"time_optimal": False}},
              "dct with the scenario's fixed eta."),
    _ablation("dct-se3-rule", {"dct_tracker": {"rotation_weight": SE3_RULE_WEIGHT}},
              "dct with the weighted SE(3) rule (SE3_RULE_WEIGHT)."),
    _ablation("dct-ff-rate-limit", {"dct_tracker": {
        "feedforward_max_linear_acceleration": FF_RATE_LIMIT[0],
        "feedforward_max_angular_acceleration": FF_RATE_LIMIT[1]}},
        "dct with its feed-forward rate-limited (FF_RATE_LIMIT)."),
    _ablation("dct-no-coupling", {"dct_tracker": {"obstacle_coupling": False}},
              "dct without the obstacle coupling term."),
    _ablation("dct-no-detour", {"dct_tracker": {"resting_detour": False}},
              "dct without the detour over a moving obstacle come to rest."),
    MethodSpec(name="pbvs", factory="dct_drake.methods.pbvs:make_pbvs_controller",
               category="pose servoing", description="Proportional pose-residual servoing."),
    MethodSpec(name="pbvs-ff", factory="dct_drake.methods.pbvs:make_pbvs_ff_controller",
               category="pose servoing",
               description="pbvs plus the estimated goal twist as feed-forward."),
    MethodSpec(name="ibvs", factory="dct_drake.methods.ibvs:make_ibvs_controller",
               category="feature-guided servoing",
               description="Feature-residual servoing on the target box corners."),
    MethodSpec(name="predictive", factory="dct_drake.methods.predictive:make_predictive_controller",
               category="predictive", description=(
                   "Goal-velocity estimate, constant-velocity prediction, short-horizon QP.")),
    MethodSpec(name="global-plan",
               factory="dct_drake.methods.global_plan:make_global_plan_controller",
               category="global planning", description=(
                   "Plan-execute-replan with IK, collision-checked joint paths and min-jerk "
                   "timing.")),
    MethodSpec(name="global-plan-opt",
               factory="dct_drake.methods.global_plan_opt:make_global_plan_opt_controller",
               category="global planning", description=(
                   "Plan-execute-replan with a trajectory-optimized, collision-constrained "
                   "joint path.")),
    MethodSpec(name="predictive-obstacle",
               factory="dct_drake.methods.predictive_obstacle:"
                       "make_predictive_obstacle_controller",
               category="predictive",
               description="predictive with signed-distance velocity-damper constraints."),
)
"""The package's own methods, in the order of ``METHODS``."""

PAPER_METHODS = ("dct", "dct-keypoint", "ibvs", "pbvs", "pbvs-ff", "predictive", "global-plan")
"""The default comparison: ours and the baselines of the paper's Table I."""

_registry = {spec.name: spec for spec in BUILTIN_METHODS}
_sources = {}
"""name -> the import string a method was resolved from (only those not found by name)."""
_entry_points_loaded = False


def _load_entry_points():
    """Adds the methods of the ``dct_drake.methods`` entry points, once; a broken or clashing
    one is skipped with a warning (another package's fault must not stop this one)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points

    for entry_point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            spec = spec_of(entry_point.load(), name=entry_point.name)
            _add(spec)
        except Exception as error:
            warnings.warn(f"entry point {entry_point.name!r} = {entry_point.value!r} of group "
                          f"{ENTRY_POINT_GROUP!r} skipped: {type(error).__name__}: {error}",
                          stacklevel=2)


def _add(spec, source=None):
    existing = _registry.get(spec.name)
    if existing is not None and existing != spec:
        raise MethodError(f"method name {spec.name!r} is already taken by another method")
    _registry[spec.name] = spec
    if source is not None and source != spec.name:
        _sources[spec.name] = source


def register(spec):
    """Adds ``spec`` (a MethodSpec) to this process's registry; returns it. Registering the
    same spec again does nothing; another spec of a taken name is refused. Reaches neither
    spawned workers nor a cluster: for those, name the spec by its import string."""
    if not isinstance(spec, MethodSpec):
        raise MethodError(f"register: {spec!r} is not a MethodSpec")
    _load_entry_points()
    _add(spec)
    return spec


def method_spec(method):
    """The MethodSpec of ``method``: a registered name or an import string (registered here
    on the way, so that its spec's name finds it too). Raises MethodError."""
    _load_entry_points()
    if not isinstance(method, str):
        raise MethodError(f"method {method!r} is not a name")
    spec = _registry.get(method)
    if spec is not None:
        return spec
    if ":" not in method:
        raise MethodError(
            f"unknown method {_show(method)}; choose one of {', '.join(sorted(_registry))}, or "
            "give a factory as package.module:attribute")
    spec = spec_of(_import_attribute(method), name=method)
    _add(spec, source=method)
    return spec


def method_source(name):
    """What a worker process resolves to find method ``name``: the import string it was
    resolved from here, or ``name`` itself (built-in, entry point, or import string)."""
    return _sources.get(name, name)


def make_controller(method, inputs):
    """Builds the controller sub-diagram of ``method`` (a name in ``METHODS``, or an import
    string) for ``inputs`` (a ``MethodInputs``)."""
    return method_spec(method).build(inputs)


class _RegistryView(collections.abc.Mapping):
    """A live, read-only view of the registry: name -> ``value(spec)``."""

    def __init__(self, value, doc):
        self._value = value
        self.__doc__ = doc

    def __getitem__(self, name):
        _load_entry_points()
        return self._value(_registry[name])

    def __iter__(self):
        _load_entry_points()
        return iter(list(_registry))

    def __len__(self):
        _load_entry_points()
        return len(_registry)

    def __repr__(self):
        return f"{{{', '.join(f'{k!r}: {self[k]!r}' for k in self)}}}"


METHODS = _RegistryView(lambda spec: spec, "name -> MethodSpec of every method found by name.")
METHOD_CATEGORIES = _RegistryView(
    lambda spec: spec.category, "Table I's \"Cat.\" column: name -> category, per method.")


def is_baseline(method):
    """True for a method ours is compared against: any method (registered, or from outside
    the package) whose category is neither ours (``ours``, ``ours (paper's version)``) nor an
    ablation of ours."""
    category = METHOD_CATEGORIES.get(method, OTHER)
    return not category.startswith("ours") and category != "ablation"
