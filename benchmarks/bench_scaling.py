"""Trials per minute of a fixed small batch at 1 and 2 workers, local pool against Dask.

Run: python benchmarks/bench_scaling.py [--trials 4] [--duration 3] [--repeats 3]
         [--workers 1 2] [--executors local dask] [--methods dct] [--plant MODE]
         [--png out/bench_scaling.png]

The batch is ``--trials`` attempts (seeds 0, 1, ...) of the mixed-disturbance scenario for each
of ``--methods``, ``--duration`` simulated seconds each, the plot series not kept. Each
configuration (executor x workers) runs the whole batch ``--repeats`` times, the
configurations taking turns; a repeat is timed
from starting the executor (spawning the pool, or the LocalCluster's scheduler and workers)
to the last record, since a sweep pays that too; the Dask startup (scheduler and workers up)
is printed beside it ("-" for the local pool, which spawns its processes at the first
submissions, inside the batch).
Printed per configuration: the median trials per minute, the median startup (s) and the
speed-up over the same executor at the first worker count; then the steady rate, which leaves
out what a long sweep pays once (the startup and each worker process's first trial, which
imports Drake and parses the models): workers x 60 / the median wall time (s) of the other
trials, each timed inside its worker. The PNG shows the medians with the min-max range of the
repeats.

Scaling can only be read on cores no other work uses: on a shared machine the numbers are the
machine's load as much as the executors'. ``--plant`` sets every trial's arm model (a variant
step, ``dct_drake.sweep.variants``).
"""

import argparse
import os
from pathlib import Path
import statistics
import time

from dct_drake.models import scenarios_dir
from dct_drake.sweep import make_executor, make_tasks, resolve_scenarios, run_trial_task


def _timed_trial(task):
    """``run_trial_task`` with the worker's process id and the trial's start and end
    (``time.time``, comparable across the processes of one machine)."""
    start = time.time()
    record = run_trial_task(task)
    return record, os.getpid(), start, time.time()


def _time_batch(kind, workers, tasks):
    """(wall s of startup + batch, startup s, trials that raised or were lost, wall s of
    every trial but each worker process's first)."""
    start = time.perf_counter()
    executor = make_executor(kind, workers=workers)
    bad, timed = 0, []
    with executor:
        started = time.perf_counter()
        for done in executor.run(tasks, function=_timed_trial):
            if done.record is None or done.record[0]["error"]:
                bad += 1
            else:
                timed.append(done.record[1:])
    end = time.perf_counter()
    first = {}
    for pid, t0, _ in timed:
        first[pid] = min(first.get(pid, t0), t0)
    warm = [t1 - t0 for pid, t0, t1 in timed if t0 != first[pid]]
    return end - start, started - start, bad, warm


def _plot(path, results, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6, 4))
    width = 0.8 / len(args.executors)
    x = np.arange(len(args.workers))
    for j, kind in enumerate(args.executors):
        rates = [results[(kind, w)] for w in args.workers]
        med = np.array([statistics.median(r) for r in rates])
        lo = med - np.array([min(r) for r in rates])
        hi = np.array([max(r) for r in rates]) - med
        ax.bar(x + (j - (len(args.executors) - 1) / 2) * width, med, width, yerr=[lo, hi],
               capsize=4, label=kind)
    ax.set_xticks(x, [f"{w} worker(s)" for w in args.workers])
    ax.set_ylabel("trials per minute (startup included)")
    ax.set_title(f"{args.trials * len(args.methods)} trials of {args.duration:g} s, "
                 f"median of {args.repeats}")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=4, help="attempts per method (default 4)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated s (default 3)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per configuration")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--executors", nargs="+", default=["local", "dask"],
                        choices=["local", "dask"])
    parser.add_argument("--methods", default="dct")
    parser.add_argument("--plant", default=None, help="arm model of every trial (a variant)")
    parser.add_argument("--png", type=Path, default=Path("out") / "bench_scaling.png")
    args = parser.parse_args()
    args.methods = [m.strip() for m in args.methods.split(",") if m.strip()]

    scenarios = resolve_scenarios([(scenarios_dir() / "mixed_disturbance.yaml", "mixed")],
                                  duration_s=args.duration)
    variant = () if args.plant is None else (("plant", args.plant),)
    tasks = make_tasks(scenarios, args.methods, args.trials, duration_s=args.duration,
                       variants=[variant], keep_series=False)
    print(f"{len(tasks)} trials of {scenarios[0].name} ({', '.join(args.methods)}), "
          f"{args.duration:g} s simulated each; median of {args.repeats} repeats, startup "
          "included")
    print(f"  {'executor':<8s} {'workers':>7s} {'trials/min':>11s} {'startup s':>10s} "
          f"{'speed-up':>9s} {'steady/min':>11s} {'warm trial s':>13s}")
    # Repeats outermost: every configuration sees the same drift of the machine's speed.
    configs = [(kind, workers) for kind in args.executors for workers in args.workers]
    results = {c: [] for c in configs}
    startups = {c: [] for c in configs}
    warm = {c: [] for c in configs}
    for _ in range(args.repeats):
        for kind, workers in configs:
            wall, startup, bad, warm_walls = _time_batch(kind, workers, tasks)
            if bad:
                raise SystemExit(f"{kind} x {workers}: {bad} trial(s) raised or were lost")
            results[(kind, workers)].append(60.0 * len(tasks) / wall)
            startups[(kind, workers)].append(startup)
            warm[(kind, workers)].extend(warm_walls)
    for kind in args.executors:
        base = statistics.median(results[(kind, args.workers[0])])
        for workers in args.workers:
            rate = statistics.median(results[(kind, workers)])
            startup = ("-" if kind == "local" else
                       f"{statistics.median(startups[(kind, workers)]):.2f}")
            trial_s = statistics.median(warm[(kind, workers)] or [float("nan")])
            print(f"  {kind:<8s} {workers:7d} {rate:11.1f} {startup:>10s} {rate / base:8.2f}x "
                  f"{60.0 * workers / trial_s:11.1f} {trial_s:13.2f}")
    _plot(args.png, results, args)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
