"""The ``dct-drake bench`` command line (also ``python -m dct_drake.sweep``)."""

import argparse
import contextlib
from pathlib import Path
import signal
import sys

from dct_drake.estimators import ESTIMATORS
from dct_drake.methods import PAPER_METHODS
from dct_drake.suite import SuiteError, default_suite_path, load_suite
from dct_drake.sweep.executors import EXECUTORS, make_executor
from dct_drake.models import resolve_scenario
from dct_drake.scenario import ScenarioError
from dct_drake.scenario import COMMANDERS
from dct_drake.sweep.store import OutputBusy, StoreError
from dct_drake.sweep.plan import BenchError, check_variant, parse_methods, resolve_scenarios
from dct_drake.sweep.runner import DEFAULT_ATTEMPTS, DEFAULT_OUT, run_bench
from dct_drake.sweep.split import DEFAULT_SPLIT, add_split_argument
from dct_drake.sweep.variants import override_step
from dct_drake.validation import check_output_dir

INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, the shell's convention)."""

TERMINATED = 143
"""Exit code after SIGTERM (128 + SIGTERM)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill PID``, a batch system's stop), taken as Ctrl-C is: the sweep stops its
    workers and keeps what finished. A script's background job ignores SIGINT, so this is
    how one stops it."""


@contextlib.contextmanager
def sigterm_interrupts():
    """Within: SIGTERM raises ``Terminated`` in the main thread (the previous handler back
    after)."""
    def terminate(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def report_interrupted(command, out_dir, interrupt=None):
    """Says that ``command``'s sweep was interrupted (by ``interrupt``, a KeyboardInterrupt
    or ``Terminated``) and what of it is kept in ``out_dir``; returns the exit code,
    ``INTERRUPTED`` or ``TERMINATED``."""
    how = "terminated" if isinstance(interrupt, Terminated) else "interrupted"
    print(f"dct-drake {command}: {how}; the trials finished are stored in {out_dir} "
          "(a re-run resumes from them)", file=sys.stderr)
    return TERMINATED if isinstance(interrupt, Terminated) else INTERRUPTED


def report_store_error(command, out_dir, error):
    """Says in one line that ``command`` could not read or write under ``out_dir``
    (``StoreError``, e.g. a full disk) and that the trials stored before stay valid; returns
    1, the exit code."""
    print(f"dct-drake {command}: --out {out_dir}: {error}; the trials stored before stay "
          "valid (a re-run resumes from them)", file=sys.stderr)
    return 1


MAX_ATTEMPTS = 1000
"""Most attempts per scenario and method of one bench (20 x 7 x 1000 trials is days)."""
MAX_WORKERS = 64

SCENARIO_PLANT = "scenario"
"""``--plant`` value that keeps each scenario's own ``robot.plant``."""


def add_bench_arguments(parser):
    """Adds the ``dct-drake bench`` options to ``parser``."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--suite", type=Path, default=None,
        help="suite index YAML (default: the shipped scenarios/paper_suite.yaml)",
    )
    source.add_argument(
        "--scenarios", type=Path, nargs="+", default=None, metavar="FILE",
        help="scenario YAML files (or shipped scenarios' names) instead of a suite (category "
             "from each file)",
    )
    parser.add_argument(
        "--methods", default=",".join(PAPER_METHODS),
        help="comma-separated methods (names, or import strings package.module:factory of "
        "controllers from outside the package), or 'all' (default: %(default)s)",
    )
    parser.add_argument(
        "--attempts", type=int, default=DEFAULT_ATTEMPTS,
        help="attempts per scenario and method; attempt a uses seed = scenario seed + a on "
        "the dev split (see --split) (default: %(default)s)",
    )
    add_split_argument(parser)
    parser.add_argument(
        "--workers", type=int, default=None,
        help="worker processes (default: the number of CPUs; 0: run in this process); with "
        "--executor dask and no --address, the processes of the local Dask cluster",
    )
    parser.add_argument(
        "--executor", choices=EXECUTORS, default="local",
        help="where trials run: 'local' (a process pool on this machine) or 'dask' (a Dask "
        "cluster at --address, else a local one; needs the 'cluster' extra) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--address", default=None, metavar="tcp://HOST:PORT",
        help="the Dask scheduler of --executor dask (from `dask scheduler`)",
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT,
        help="output folder; a re-run resumes from the trials stored there, and runs again "
        "(keeping the old file aside) a trial whose record is corrupt or whose scenario file "
        "changed (default: %(default)s)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S",
        help="override every scenario's duration_s (s), for quick runs",
    )
    parser.add_argument(
        "--plant", choices=("kinematic", "dynamic", SCENARIO_PLANT), default="kinematic",
        help="arm model of every trial (see dct_drake.work_cell): the fast kinematic one by "
        f"default, or the dynamic one, or '{SCENARIO_PLANT}': each scenario's robot.plant",
    )
    parser.add_argument(
        "--profile", choices=("marker", "learned_keypoints"), default=None,
        help="override every scenario's perception.profile (detector error model)",
    )
    parser.add_argument(
        "--estimator", choices=ESTIMATORS, default=None,
        help="the goal estimate every method reads: the shared filter or the raw perceived "
        "goal (default: each method's own, filtered for all but dct-paper and dct-no-filter)",
    )
    parser.add_argument(
        "--override", action="append", default=[], metavar="KEY=VALUE",
        help="set a scenario field of every trial, KEY a dotted path, VALUE YAML, e.g. "
        "perception.noise.extrinsic_bias_position_m=0.003 (repeatable; the trials are stored "
        "apart from those without it)",
    )
    parser.add_argument(
        "--commander", default=None, metavar="NAMES",
        help="the commander of every trial (robot.commander: legacy or drake), or a "
        "comma-separated list to run every trial with each (e.g. legacy,drake; one table "
        "per commander); default: each scenario's",
    )
    parser.add_argument(
        "--reference", default=None, metavar="METHOD",
        help="also write an ablation table: every other method against METHOD, paired by trial",
    )
    return parser


def trial_variant(args):
    """The variant (``variants``) the command line applies to every trial: the arm model of
    ``--plant``, the perception profile of ``--profile``, the goal estimate of
    ``--estimator``, then each ``--override``."""
    variant = []
    # ``--plant`` (the arm model) is defined by the run/bench front end when present.
    plant = getattr(args, "plant", None)
    if plant not in (None, SCENARIO_PLANT):
        variant.append(("plant", plant))
    profile = getattr(args, "profile", None)
    if profile is not None:
        variant.append(("profile", profile))
    estimator = getattr(args, "estimator", None)
    if estimator is not None:
        variant.append(("set", "estimator", estimator))
    variant += [override_step(text) for text in getattr(args, "override", None) or ()]
    return tuple(variant)


def trial_variants(args, variant=None):
    """The variants of the trials: ``variant`` (default ``trial_variant``'s), then one per
    ``--commander`` name ([variant] without ``--commander``)."""
    variant = trial_variant(args) if variant is None else variant
    names = getattr(args, "commander", None)
    if names is None:
        return [variant]
    names = [name.strip() for name in names.split(",") if name.strip()]
    unknown = [name for name in names if name not in COMMANDERS]
    if unknown or not names or len(set(names)) != len(names):
        raise BenchError(f"--commander: ({args.commander!r}) must be distinct names of "
                         f"{', '.join(COMMANDERS)}, comma-separated")
    return [variant + (("commander", name),) for name in names]


def bench_main(args):
    """Runs ``dct-drake bench``; returns 0, 1 when a trial raised or was lost or ``--out``
    cannot be written, 2 on bad input."""
    try:
        if args.attempts < 1:
            raise BenchError(f"--attempts: ({args.attempts}) must be at least 1")
        if args.workers is not None and args.workers < 0:
            raise BenchError(f"--workers: ({args.workers}) must not be negative")
        if args.duration is not None and not args.duration > 0:
            raise BenchError(f"--duration: ({args.duration}) must be positive")
        if args.attempts > MAX_ATTEMPTS:
            raise BenchError(f"--attempts: ({args.attempts}) is out of range; allowed "
                             f"[1, {MAX_ATTEMPTS}]")
        if args.workers is not None and args.workers > MAX_WORKERS:
            raise BenchError(f"--workers: ({args.workers}) is out of range; allowed "
                             f"[0, {MAX_WORKERS}]")
        check_output_dir("--out", args.out, error=BenchError)
        methods = parse_methods(args.methods)
        reference = getattr(args, "reference", None)
        if reference is not None and ":" in reference and reference not in methods:
            # An import string of --methods stands for its spec's name there.
            reference = parse_methods(reference)[0]
        if reference is not None and reference not in methods:
            raise BenchError(f"--reference: ({reference!r}) must be one of --methods")
        executor = make_executor(getattr(args, "executor", "local"), workers=args.workers,
                                 address=getattr(args, "address", None))
        if args.scenarios:
            entries = [(resolve_scenario(path), None) for path in args.scenarios]
        else:
            suite = load_suite(args.suite if args.suite is not None else default_suite_path())
            entries = [(entry.file, entry.category) for entry in suite.scenarios]
        scenarios = resolve_scenarios(entries, duration_s=args.duration)
        try:
            variant = trial_variant(args)
        except ScenarioError as error:  # A malformed --override.
            raise BenchError(str(error)) from None
        check_variant(scenarios, variant)
        with sigterm_interrupts():
            summary = run_bench(
                scenarios,
                methods,
                attempts=args.attempts,
                workers=args.workers,
                out_dir=args.out,
                duration_s=args.duration,
                executor=executor,
                variants=trial_variants(args, variant),
                reference=reference,
                split=getattr(args, "split", DEFAULT_SPLIT),
            )
    except (SuiteError, OutputBusy) as error:  # BenchError included.
        print(f"dct-drake bench: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:  # Terminated too.
        return report_interrupted("bench", args.out, interrupt)
    except StoreError as error:  # E.g. a full disk.
        return report_store_error("bench", args.out, error)
    print(summary.table_md)
    print(
        f"{summary.ran} trial(s) run, {summary.skipped} resumed, {summary.errors} raised"
        + (f", {summary.not_run} lost (a worker died or saw another scenario file; a re-run "
           "retries them)" if summary.not_run else "")
        + (f", {summary.corrupt} corrupt record(s) set aside and run again"
           if summary.corrupt else "")
        + (f", {summary.changed} record(s) of a changed scenario set aside and run again"
           if summary.changed else "")
        + f"; wrote {summary.out_dir}/results.csv, table.md and figures "
        f"({getattr(args, 'split', DEFAULT_SPLIT)} split)"
    )
    return 1 if summary.errors or summary.not_run else 0


def main(argv=None):
    """``python -m dct_drake.sweep``: the same as ``dct-drake bench``."""
    parser = argparse.ArgumentParser(prog="dct-drake bench",
                                     description="Every method on every scenario of a suite.")
    add_bench_arguments(parser)
    return bench_main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
