"""Command-line front end: ``dct-drake run | demo | record-demo | bench | faults | verify |
results | driver | control``.

Every input (flags, scenario, demonstration, output places) is checked before a trial is
built; a bad one exits 2 with one line on stderr naming the file or flag, the field and the
allowed range (``dct_drake.validation``).
"""

import argparse
import dataclasses
import os
from pathlib import Path
import sys

from dct_drake import __version__
from dct_drake.estimators import ESTIMATORS
from dct_drake.sweep.split import DEFAULT_SPLIT, add_split_argument, trial_seed
from dct_drake.validation import (
    InputError,
    check_output_dir,
    check_output_file,
    check_seed,
    one_line,
)

DEFAULT_SCENARIO = "mixed_disturbance.yaml"
TRIAL_FILES = ("metrics.json", "perception.json", "log.npz", "tracking_error.png", "paths.png")
"""What a trial writes into its ``--out`` folder."""


class UsageError(InputError):
    """A command-line flag argparse rejected (unknown, missing, not a number, ...)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad flag raises UsageError (one line, exit 2 from ``main``) instead of
    printing the usage text and exiting the interpreter."""

    def error(self, message):
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def _add_trial_arguments(parser):
    parser.add_argument(
        "--method", default=None,
        help="controller to run: a name of dct_drake.methods.METHODS, or a factory's import "
        "string package.module:factory (default: the scenario's method)",
    )
    parser.add_argument(
        "--seed", type=int, default=None,
        help="trial seed (default: the scenario's, which is dev attempt 0; or see --attempt)")
    parser.add_argument(
        "--attempt", type=int, default=None,
        help="run attempt N of the scenario on --split, with the seed dct-drake bench gives it "
        "(instead of --seed; default 0 when --split is given)")
    add_split_argument(parser, default=None)
    parser.add_argument("--out", type=Path, default=None, help="output folder")
    parser.add_argument(
        "--meshcat", action="store_true", help="serve a live Meshcat view on localhost"
    )
    parser.add_argument("--html", type=Path, default=None, help="write a Meshcat replay here")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument(
        "--plant", choices=("dynamic", "kinematic"), default=None,
        help="arm model, overriding the scenario's robot.plant (see dct_drake.work_cell)",
    )
    parser.add_argument(
        "--estimator", choices=ESTIMATORS, default=None,
        help="the goal estimate the method reads: the shared filter or the raw perceived goal "
        "(default: the scenario's, else the method's own)",
    )
    parser.add_argument(
        "--override", action="append", default=[], metavar="KEY=VALUE",
        help="set a scenario field, KEY a dotted path, VALUE YAML, e.g. "
        "perception.noise.extrinsic_bias_position_m=0.003 (repeatable)",
    )


def _check_split_flags(args):
    """Refuses ``--seed`` beside ``--split``/``--attempt``, and an attempt out of range."""
    if getattr(args, "split", None) is None and getattr(args, "attempt", None) is None:
        return
    if args.seed is not None:
        raise InputError("--seed: give a seed or --split/--attempt, not both")
    try:
        trial_seed(0, args.split or DEFAULT_SPLIT, args.attempt or 0)
    except ValueError as error:
        raise InputError(f"--attempt: {error}") from None


def _trial_seed(args, scenario_seed):
    """The seed of ``--split`` and ``--attempt`` (``trial_seed``: as ``dct-drake bench``
    seeds that attempt), else ``--seed`` (None: the scenario's)."""
    if getattr(args, "split", None) is None and getattr(args, "attempt", None) is None:
        return args.seed
    try:
        return trial_seed(scenario_seed, args.split or DEFAULT_SPLIT, args.attempt or 0)
    except ValueError as error:
        raise InputError(f"--attempt: {error}") from None


def _run_trial(scenario_path, args):
    # Cheapest checks first: a bad flag or file is refused before the controllers load.
    check_seed("--seed", args.seed)
    _check_split_flags(args)
    from dct_drake.methods import METHODS
    from dct_drake.scenario import load_scenario, override_yaml, with_plant

    try:
        overrides = getattr(args, "override", None)
        scenario = with_plant(
            load_scenario(scenario_path, method_names=METHODS,
                          overrides=override_yaml(overrides) if overrides else None),
            getattr(args, "plant", None))
        if getattr(args, "estimator", None) is not None:
            scenario = dataclasses.replace(scenario, estimator=args.estimator)
    except InputError:
        raise
    except ValueError as error:
        # Whatever else the loaders raise on a bad file is still the file's fault.
        raise InputError(f"{scenario_path}: {error}") from None
    from dct_drake.methods import MethodError, method_spec

    # A name, or an outside controller's import string (imported and registered here).
    if args.method is None:
        method, where = scenario.method, f"{scenario_path}: method"
    else:
        method, where = args.method, "--method"
    try:
        args.method = method_spec(method).name
    except MethodError as error:
        raise InputError(f"{where}: {error}") from None
    args.seed = _trial_seed(args, scenario.seed)
    # The output places are checked (and the folder created) before the trial runs, so a
    # trial's results are never lost to a bad --out.
    out = args.out or Path("out") / f"{scenario.name or Path(scenario_path).stem}-{args.method}"
    check_output_dir("--out", out, files=TRIAL_FILES)
    if args.html:
        check_output_file("--html", args.html)

    from dct_drake.trial import simulate_trial, summary_line, write_trial_outputs

    meshcat = None
    if args.meshcat or args.html:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    result = simulate_trial(
        scenario, args.method, seed=args.seed, meshcat=meshcat, record_html=bool(args.html)
    )
    print(summary_line(result.metrics))
    write_trial_outputs(result, out, plots=not args.no_plots)
    print(f"wrote {out}/metrics.json, log.npz" + ("" if args.no_plots else " and plots"))
    if args.html:
        args.html.parent.mkdir(parents=True, exist_ok=True)
        args.html.write_text(meshcat.StaticHtml())
        print(f"wrote {args.html}")
    if args.meshcat and sys.stdin.isatty():
        # The live view lives as long as this process: keep it up until the user is done.
        input(f"Meshcat is serving {meshcat.web_url()}; press Enter to exit. ")
    return 0


def _cmd_run(args):
    from dct_drake.models import resolve_scenario

    return _run_trial(resolve_scenario(args.scenario), args)


def _cmd_demo(args):
    from dct_drake.models import scenarios_dir

    args.method = "dct"
    args.seed = None
    return _run_trial(scenarios_dir() / DEFAULT_SCENARIO, args)


RECORD_MAX_DURATION_S = 600.0
"""Longest ``record-demo --duration`` (s of real time at the real-time rate)."""


def _cmd_record_demo(args):
    """``record-demo``: drive the gripper from Meshcat sliders (or convert ``--from-log``)
    into a demonstration CSV (``dct_drake.recorder``)."""
    import math

    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise InputError(f"--out: {out}: a demonstration must be a .csv file")
    check_output_file("--out", out)
    if not (math.isfinite(args.duration) and 0.0 < args.duration <= RECORD_MAX_DURATION_S):
        raise InputError(f"--duration: {args.duration:g} s is out of range; allowed "
                         f"(0, {RECORD_MAX_DURATION_S:g}] s")
    from dct_drake import recorder

    if args.from_log is not None:
        if args.scenario is not None:
            raise InputError("record-demo: give a SCENARIO to record or --from-log, not both")
        t, p, R = recorder.load_trial_log(args.from_log)
        comment = f"Converted from the trial log {Path(args.from_log).name} by dct-drake."
    else:
        if args.scenario is None:
            raise InputError("record-demo: name a SCENARIO to record in (or --from-log LOG.npz)")
        from dct_drake.scenario import load_scenario

        scenario = load_scenario(args.scenario)
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        session = recorder.DemoRecorder(scenario, meshcat)
        print(f"Meshcat is serving {meshcat.web_url()}: move the pose sliders; press "
              f"'{recorder.STOP_BUTTON}' (or wait {args.duration:g} s) to finish.", flush=True)
        t, p, R = session.run(duration_s=args.duration)
        comment = (f"Recorded by dct-drake record-demo in {Path(args.scenario).name} at "
                   f"{scenario.control_rate_hz:g} Hz.")
    demo = recorder.write_path_demonstration(out, t, p, R, comment=comment)
    print(f"wrote {out}: {len(demo.coordinates)} samples, {demo.duration:.2f} s")
    return 0


def _cmd_verify(args):
    from dct_drake.verify_arguments import verify_main

    return verify_main(args)


def _make_parser():
    parser = _Parser(
        prog="dct-drake",
        description="Constrained servo tracking of moving targets on Drake.",
    )
    parser.add_argument("--version", action="version", version=f"dct-drake {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = commands.add_parser("run", help="run one tracking trial of a scenario")
    run.add_argument(
        "scenario", type=Path,
        help="scenario YAML file, or a shipped scenario's name (e.g. rotation)",
    )
    _add_trial_arguments(run)
    run.set_defaults(func=_cmd_run)

    demo = commands.add_parser(
        "demo", help="the default scenario (mixed disturbance) with the paper's method"
    )
    demo.add_argument("--out", type=Path, default=None, help="output folder")
    demo.add_argument("--meshcat", action="store_true", help="serve a live Meshcat view")
    demo.add_argument("--html", type=Path, default=None, help="write a Meshcat replay here")
    demo.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    demo.set_defaults(func=_cmd_demo)

    record = commands.add_parser(
        "record-demo", help="record a demonstration CSV from Meshcat pose sliders (or a log)"
    )
    record.add_argument("scenario", type=Path, nargs="?", default=None,
                        help="scenario YAML whose work cell to record in")
    record.add_argument("--out", type=Path, required=True, help="demonstration CSV to write")
    record.add_argument("--duration", type=float, default=60.0,
                        help="stop after this many seconds (default 60; or press Stop)")
    record.add_argument("--from-log", type=Path, default=None,
                        help="convert a trial's log.npz (dct-drake run) instead of recording")
    record.set_defaults(func=_cmd_record_demo)

    from dct_drake.bench import add_bench_arguments, bench_main

    bench = commands.add_parser(
        "bench", help="methods x scenarios x attempts: results.csv, table.md, figures"
    )
    add_bench_arguments(bench)
    bench.set_defaults(func=bench_main)

    from dct_drake.faults import add_faults_arguments, faults_main

    faults = commands.add_parser(
        "faults", help="every method against a fault matrix: faults.csv, safety totals, plots"
    )
    add_faults_arguments(faults)
    faults.set_defaults(func=faults_main)

    from dct_drake.verify_arguments import add_verify_arguments

    verify = commands.add_parser(
        "verify", help="check the convergence claims (Lyapunov, linearization, SOS)"
    )
    add_verify_arguments(verify)
    verify.set_defaults(func=_cmd_verify)
    from dct_drake.hardware import (
        add_control_arguments,
        add_driver_arguments,
        control_main,
        driver_main,
    )

    driver = commands.add_parser(
        "driver", help="simulate the station for a controller over LCM (status and "
        "detections out, joint commands in); write the trial's outputs")
    add_driver_arguments(driver)
    driver.set_defaults(func=driver_main)
    control = commands.add_parser(
        "control", help="run a method's controller against a driver over LCM")
    add_control_arguments(control)
    control.set_defaults(func=control_main)
    from dct_drake.results.cli import add_results_commands

    add_results_commands(commands)
    return parser


def main(argv=None):
    """Runs the command; returns its exit code (2 on bad input, with one line on stderr)."""
    parser = _make_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        return args.func(args)
    except InputError as error:
        # ScenarioError, DemonstrationError, BenchError, UsageError, bad flags: one line.
        print(f"dct-drake: {one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dct-drake: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): stop quietly, as a Unix tool does;
        # stdout goes to devnull so that the interpreter's last flush cannot fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
