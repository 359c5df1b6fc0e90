"""Where the whole closed loop's time goes, by module: a cProfile of one kinematic trial.

``bench_tick.py`` times the controller's pieces one by one (about 1 ms a tick on an idle
machine) and the whole loop (about 2.7 ms); this says where the difference is. It profiles
``Simulator.AdvanceTo`` of one built trial (``dct`` on mixed_disturbance, kinematic arm) and
charges every profiled second to a module:

- a Python function's own time to its file's module (``dct_drake.systems.diff_ik``,
  ``numpy``, ...);
- a built-in's (a numpy or pydrake function written in C or C++, called from Python) to the
  module of the Python function that called it, split as cProfile splits it between callers;
- what is left of ``AdvanceTo`` itself: Drake's C++ (the event dispatch, the caches, the
  plant or the kinematic arm, SceneGraph, the C++ loggers), outside every Python callback.

cProfile adds its own cost to every Python call, so the Python rows are inflated; the
unprofiled loop of the same trial is printed beside them, and each row is also given scaled
to it (a share of the profiled loop times the unprofiled loop: a rough, labelled estimate).

    python benchmarks/profile_loop.py [--duration 15] [--method dct] [--top 12]
"""

import argparse
import collections
import cProfile
from pathlib import Path
import pstats
import time

from pydrake.systems.analysis import Simulator

from dct_drake.diagram import build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_plant

ADVANCE = "AdvanceTo"
"""The pybind11 name of ``Simulator.AdvanceTo`` in cProfile's table."""


def module_of(filename):
    """The module a profiled file belongs to: ``dct_drake.x.y`` for the package's files, the
    top-level package of a site-packages file, the file name otherwise."""
    path = Path(filename)
    parts = path.with_suffix("").parts
    if "dct_drake" in parts:
        return ".".join(parts[parts.index("dct_drake"):])
    if "site-packages" in parts:
        return parts[parts.index("site-packages") + 1]
    return path.name


def charge_by_module(stats):
    """``({module: seconds}, advance_self_s, advance_total_s, callbacks)`` of a pstats table:
    the own time of every Python function and every built-in called from Python, charged to
    a module as the module docstring says; ``AdvanceTo``'s own time apart."""
    charged = collections.Counter()
    advance_self = advance_total = 0.0
    callbacks = 0
    for (filename, _, name), (_, _, tottime, cumtime, callers) in stats.stats.items():
        if filename == "~" and ADVANCE in name:
            advance_self, advance_total = advance_self + tottime, advance_total + cumtime
            continue
        if filename != "~":
            charged[module_of(filename)] += tottime
            callbacks += sum(counts[1] for caller, counts in callers.items()
                             if caller[0] == "~")
            continue
        for (caller_file, _, _), (_, _, caller_tt, _) in callers.items():
            charged[module_of(caller_file) if caller_file != "~" else "(built-in from C++)"] += (
                caller_tt)
    return charged, advance_self, advance_total, callbacks


def functions_of(stats, module):
    """``{(caller function, callee): seconds}`` of ``module``: each of its Python functions'
    own time (callee ``""``) and the built-ins each calls (as ``charge_by_module`` charges
    them)."""
    charged = collections.Counter()
    for (filename, line, name), (_, _, tottime, _, callers) in stats.stats.items():
        if filename != "~":
            if module_of(filename) == module:
                charged[(f"{name}:{line}", "")] += tottime
            continue
        for (caller_file, caller_line, caller_name), (_, _, caller_tt, _) in callers.items():
            if caller_file != "~" and module_of(caller_file) == module:
                charged[(f"{caller_name}:{caller_line}", name)] += caller_tt
    return charged


def build(duration_s, method):
    scenario = with_plant(load_scenario(scenarios_dir() / "mixed_disturbance.yaml",
                                        overrides=f"duration_s: {duration_s}"), "kinematic")
    simulator = Simulator(build_tracking_diagram(scenario, method).diagram)
    simulator.Initialize()
    return scenario, simulator


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=15.0, help="simulated s")
    parser.add_argument("--method", default="dct")
    parser.add_argument("--top", type=int, default=12, help="modules listed by name")
    parser.add_argument("--detail", action="append", default=[], metavar="MODULE",
                        help="also list MODULE's costliest functions (repeatable)")
    args = parser.parse_args()

    scenario, simulator = build(args.duration, args.method)
    start = time.process_time()
    simulator.AdvanceTo(args.duration)
    plain_s = time.process_time() - start

    scenario, simulator = build(args.duration, args.method)
    profiler = cProfile.Profile()
    profiler.enable()
    simulator.AdvanceTo(args.duration)
    profiler.disable()
    stats = pstats.Stats(profiler)
    charged, advance_self, advance_total, callbacks = charge_by_module(stats)

    ticks = args.duration * scenario.control_rate_hz
    scale = plain_s / advance_total

    def row(name, seconds):
        share = seconds / advance_total
        return (f"  {name:<44s} {1e6 * seconds / ticks:9.1f} {100 * share:7.1f} "
                f"{1e6 * share * plain_s / ticks:10.1f}")

    print(f"The whole loop of one {args.duration:g} s kinematic trial ('{args.method}' on "
          f"{scenario.name}), {ticks:.0f} control ticks; CPU time per tick (us):")
    print(f"  unprofiled AdvanceTo: {1e6 * plain_s / ticks:.1f} per tick; profiled: "
          f"{1e6 * advance_total / ticks:.1f} (cProfile's overhead: {1 / scale:.2f}x)")
    print(f"  Python callbacks from C++: {callbacks / ticks:.1f} per tick\n")
    print(f"  {'module (own time + built-ins it calls)':<44s} {'profiled':>9s} {'share %':>7s} "
          f"{'scaled est.':>10s}")
    print(row("Drake C++ outside Python (AdvanceTo itself)", advance_self))
    ranked = charged.most_common()
    for name, seconds in ranked[:args.top]:
        print(row(name, seconds))
    rest = sum(seconds for _, seconds in ranked[args.top:])
    print(row(f"the other {len(ranked) - args.top} modules", rest))
    package = sum(s for name, s in ranked if name.startswith("dct_drake"))
    print(row("all of dct_drake's modules", package))
    for module in args.detail:
        print(f"\n  {module}: function (and the built-in it calls)")
        for (function, callee), seconds in functions_of(stats, module).most_common(args.top):
            print(row(f"{function}" + (f" -> {callee}" if callee else " (own)"), seconds))
    print("\nscaled est.: the share of the profiled loop times the unprofiled loop per tick; "
          "the Python rows carry cProfile's overhead more than the C++ row does, so they are "
          "upper estimates and the C++ row a lower one.")


if __name__ == "__main__":
    main()
