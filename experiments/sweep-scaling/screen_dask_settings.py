"""Which Dask worker settings slow a trial: the median wall time of a trial inside one worker
process, the local pool's against a one-worker LocalCluster with settings switched off.

    python experiments/sweep-scaling/screen_dask_settings.py [--rounds 2] [--trials 7]

Each (round, variant) runs in a fresh Python process, the variants taking turns in every
round (the machine's speed drifts more than the differences measured); a process runs
``--trials`` 3 s trials of mixed_disturbance (`dct`, kinematic arm) and the first, which
imports Drake and parses the models, is left out. Printed: per variant the median over the
rounds' trials (s).
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

SETTINGS = {
    "profiler": {"distributed.worker.profile.enabled": False},
    "trim": {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None},
    "monitors": {"distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "2s",
                 "distributed.worker.memory.monitor-interval": "1s"},
}
VARIANTS = {
    "local pool": None,
    "dask, defaults": [],
    "dask, no profiler": ["profiler"],
    "dask, no profiler, no trim": ["profiler", "trim"],
    "dask, no profiler, slow monitors": ["profiler", "monitors"],
}


def timed_trial(task):
    """A trial's wall time (s), timed in the worker."""
    from dct_drake.sweep import run_trial_task

    start = time.perf_counter()
    run_trial_task(task)
    return time.perf_counter() - start


def one_process(variant, trials):
    import dask

    from dct_drake.models import scenarios_dir
    from dct_drake.sweep import executors, make_executor, make_tasks, resolve_scenarios

    executors.DASK_WORKER_CONFIG = {}  # the variant's settings alone, not the executor's

    scenarios = resolve_scenarios([(scenarios_dir() / "mixed_disturbance.yaml", "mixed")],
                                  duration_s=3.0)
    tasks = make_tasks(scenarios, ["dct"], trials, duration_s=3.0,
                       variants=[(("plant", "kinematic"),)], keep_series=False)
    names = VARIANTS[variant]
    config = {}
    for name in names or []:
        config.update(SETTINGS[name])
    with dask.config.set(config):
        executor = make_executor("local" if names is None else "dask", workers=1)
        with executor:
            walls = [done.record for done in executor.run(tasks, function=timed_trial)]
    print(" ".join(f"{w:.4f}" for w in walls[1:]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--trials", type=int, default=7)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        one_process(args.one, args.trials)
        return
    walls = {variant: [] for variant in VARIANTS}
    for _ in range(args.rounds):
        for variant in VARIANTS:
            out = subprocess.run([sys.executable, __file__, "--one", variant, "--trials",
                                  str(args.trials)], capture_output=True, text=True,
                                 check=True, env=os.environ)
            walls[variant] += [float(w) for w in out.stdout.split()]
    for variant, values in walls.items():
        print(f"  {variant:<34s} {statistics.median(values):6.3f} s  ({len(values)} trials)")


if __name__ == "__main__":
    main()
