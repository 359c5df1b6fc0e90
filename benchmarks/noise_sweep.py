"""Noise sweep: success and final position error of each method against keypoint noise.

For each noise level, scenario, attempt and method one trial is run (attempt a has the seed
``dct-drake bench`` gives it on ``--split``, scenario seed + a on dev: every method meets the
same target motion and camera noise). The noise level is the profile's own keypoint error, per
image axis:

- ``--profile marker``: ``perception.noise.pixel_sigma_px`` (white noise on every keypoint);
- ``--profile learned_keypoints``: ``perception.learned_keypoints.sigma_px`` (the stationary
  std of the time-correlated detector error; misses, swaps and confidence as shipped, the
  RANSAC inlier threshold fixed at the shipped 9 px as a deployed detector's would be).

Per method and level the script prints, over scenarios and attempts: SR (%), the mean final
PE over all trials and over the successful ones (mm), the perceived goal's own error over the
same last second (mm; the camera measures from the arm, so it differs a little per method),
the mean settling time of the successful trials (s) and whole-trial band exits
(``overshoot_oscillation``). ``--figure`` draws SR and PE against the noise level.

    python benchmarks/noise_sweep.py --profile marker --out out/noise_marker \\
        --figure out/noise_marker/noise_sweep.png [--noise 0.5 1 2 3 4] [--attempts 1]
        [--scenarios NAME ...] [--methods dct pbvs ...] [--workers 2] [--plant kinematic]
        [--executor local|dask] [--address tcp://HOST:PORT] [--split dev|test]

Scenarios default to the whole Table I suite (``scenarios/paper_suite.yaml``). The sweep runs
on the bench's engine (``dct_drake.sweep``): the noise level is a variant of every trial
(``("plant", ...), ("profile", ...), ("noise", px)``), each trial is stored under
``<out>/trials/`` as it finishes, and a re-run with the same ``--out`` runs only the trials not
stored yet; ``<out>/trials.csv`` (one row per trial of this sweep) is written from the records.
"""

import argparse
from pathlib import Path
import sys

import numpy as np

FIELDS = ["profile", "plant", "scenario", "method", "seed", "noise_px", "success", "settled",
          "duration_s", "pe_mm", "goal_mm", "exits"]
METHODS = ["dct", "dct-keypoint", "dct-paper", "ibvs", "pbvs", "pbvs-ff", "predictive",
           "global-plan"]


def noise_variant(profile, noise_px, plant=None):
    """The sweep variant of one level: the arm model (None: the scenario's), ``profile`` and
    its keypoint noise at ``noise_px`` (px)."""
    steps = () if plant is None else (("plant", plant),)
    return steps + (("profile", profile), ("noise", float(noise_px)))


def with_noise(scenario, profile, noise_px):
    """``scenario`` with ``profile`` and its keypoint noise set to ``noise_px`` (px)."""
    from dct_drake.sweep import apply_variant

    return apply_variant(scenario, noise_variant(profile, noise_px))


def trial_row(task, record, profile, plant, noise_px):
    """One trial's row of trials.csv (see ``FIELDS``) from its stored record; a trial that
    raised has ``success`` False and no metrics."""
    row = {"profile": profile, "plant": plant, "scenario": task.scenario,
           "method": task.method, "seed": task.seed, "noise_px": noise_px, "success": False}
    m = record["metrics"]
    if m is not None and not record["error"]:
        row.update(success=m["success"], settled=m["settled"],
                   duration_s=m["duration_s"] if m["settled"] else "",
                   pe_mm=m["position_error_mm"], goal_mm=record["perceived_goal_error_mm"],
                   exits=m["overshoot_oscillation"])
    return row


def summarize(rows, methods, noises):
    """Per method and level: SR, PE (all / successful), goal error, Dur, exits."""
    lines = [f"{'method':<14}{'px':>5}{'n':>5}{'SR %':>7}{'PE all':>9}{'PE ok':>8}"
             f"{'goal':>7}{'Dur ok':>8}{'exits':>7}"]
    for method in methods:
        for noise in noises:
            sel = [r for r in rows if r["method"] == method and float(r["noise_px"]) == noise]
            if not sel:
                continue
            ok = [r for r in sel if r["success"] == "True"]

            def mean(key, among):
                values = [float(r[key]) for r in among if r[key] != ""]
                return float(np.mean(values)) if values else float("nan")

            lines.append(f"{method:<14}{noise:>5g}{len(sel):>5}{100 * len(ok) / len(sel):>7.1f}"
                         f"{mean('pe_mm', sel):>9.2f}{mean('pe_mm', ok):>8.2f}"
                         f"{mean('goal_mm', sel):>7.2f}{mean('duration_s', ok):>8.2f}"
                         f"{mean('exits', sel):>7.2f}")
    return "\n".join(lines)


def plot(rows, methods, noises, filename, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_sr, ax_pe) = plt.subplots(1, 2, figsize=(10, 4))
    for i, method in enumerate(methods):
        sr, pe = [], []
        for noise in noises:
            sel = [r for r in rows if r["method"] == method and float(r["noise_px"]) == noise]
            pe_values = [float(r["pe_mm"]) for r in sel if r["pe_mm"] != ""]
            sr.append(100 * np.mean([r["success"] == "True" for r in sel]) if sel else np.nan)
            pe.append(np.mean(pe_values) if pe_values else np.nan)
        style = "-" if method.startswith("dct") else "--"
        ax_sr.plot(noises, sr, style, marker="o", color=f"C{i}", label=method)
        ax_pe.plot(noises, pe, style, marker="o", color=f"C{i}", label=method)
    goal = [np.mean([float(r["goal_mm"]) for r in rows
                     if float(r["noise_px"]) == n and r["goal_mm"] != ""]) for n in noises]
    ax_pe.plot(noises, goal, ":", color="k", label="perceived goal's error")
    ax_sr.set_xlabel("keypoint noise (px, per axis)")
    ax_sr.set_ylabel("SR (%)")
    ax_sr.set_ylim(-5, 105)
    ax_pe.set_xlabel("keypoint noise (px, per axis)")
    ax_pe.set_ylabel("final PE, all trials (mm)")
    ax_pe.set_yscale("log")
    ax_pe.legend(fontsize="small", ncol=2)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(filename, dpi=110)
    plt.close(fig)


def main(argv=None):
    from dct_drake.suite import default_suite_path, load_suite
    from dct_drake.models import scenarios_dir
    from dct_drake.sweep import (
        make_executor, make_tasks, resolve_scenarios, run_tasks, write_table)
    from dct_drake.sweep.split import add_split_argument

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=("marker", "learned_keypoints"), default="marker")
    parser.add_argument("--plant", choices=("kinematic", "dynamic"), default="kinematic")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.5, 1.0, 2.0, 3.0, 4.0])
    parser.add_argument("--attempts", type=int, default=1)
    parser.add_argument("--scenarios", nargs="+", default=None,
                        help="scenario names (default: the Table I suite)")
    parser.add_argument("--methods", nargs="+", default=METHODS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--executor", choices=("local", "dask"), default="local")
    parser.add_argument("--address", default=None, help="the Dask scheduler of --executor dask")
    parser.add_argument("--out", type=Path, default=Path("out/noise_sweep"))
    parser.add_argument("--figure", type=Path, default=None)
    add_split_argument(parser)
    args = parser.parse_args(argv)

    if args.scenarios:
        entries = [(scenarios_dir() / f"{name}.yaml", None) for name in args.scenarios]
    else:
        entries = [(entry.file, None) for entry in load_suite(default_suite_path()).scenarios]
    scenarios = resolve_scenarios(entries)
    levels = {noise_variant(args.profile, noise, args.plant): noise for noise in args.noise}
    tasks = make_tasks(scenarios, args.methods, args.attempts, variants=list(levels),
                       keep_series=False, split=args.split)
    # trials.csv by level, scenario, attempt and method.
    order = {(v, s.name, a, m): i for i, (v, s, a, m) in enumerate(
        (v, s, a, m) for v in levels for s in scenarios for a in range(args.attempts)
        for m in args.methods)}
    tasks.sort(key=lambda t: order[(t.variant, t.scenario, t.attempt, t.method)])
    executor = make_executor(args.executor, workers=args.workers, address=args.address)
    run = run_tasks(tasks, out_dir=args.out, executor=executor, name="noise sweep")
    if run.lost:
        print(f"{len(run.lost)} trial(s) lost (a re-run retries them)", file=sys.stderr)
    rows = [trial_row(task, run.records[task.key], args.profile, args.plant,
                      levels[task.variant]) for task in tasks if task.key in run.records]
    write_table(args.out / "trials.csv", rows, columns=FIELDS)
    rows = [{k: "" if row.get(k) is None else str(row.get(k, "")) for k in FIELDS}
            for row in rows]
    print(f"{args.profile} profile, {args.plant} arm, {len(scenarios)} scenario(s) x "
          f"{args.attempts} attempt(s), {args.split} split")
    print(summarize(rows, args.methods, args.noise))
    if args.figure is not None:
        plot(rows, args.methods, args.noise, args.figure,
             f"Noise sweep, {args.profile} profile ({len(scenarios)} scenarios x "
             f"{args.attempts})")


if __name__ == "__main__":
    main()
