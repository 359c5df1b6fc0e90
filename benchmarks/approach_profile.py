"""How fast each method closes the first approach: per trial the gripper's distance to the
goal (mm) at fixed times, the settling time, our tracker's eta at those times, and the
safety layer's ticks per reason.

    python benchmarks/approach_profile.py translation --methods dct predictive
        [--seeds 0 1 2] [--split dev|test] [--times 0.25 0.5 0.75 1.0 1.5]
        [--overrides "{dct_tracker: ...}"]

``--seeds`` are attempts, seeded as ``dct-drake bench`` seeds them on ``--split`` (scenario seed
+ attempt on dev, the split of every tuning run).

``--overrides`` is a YAML mapping merged into the scenario (``load_scenario``'s overrides),
e.g. ``"{dct_tracker: {max_lag_m: 1.0}}"`` to switch the lag guard off.
"""

import argparse

import numpy as np


def main():
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario
    from dct_drake.sweep.split import add_split_argument, trial_seed
    from dct_drake.trial import simulate_trial

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--methods", nargs="+", default=["dct", "predictive"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                        help="attempts, seeded as on --split")
    add_split_argument(parser)
    parser.add_argument("--times", type=float, nargs="+", default=[0.25, 0.5, 0.75, 1.0, 1.5])
    parser.add_argument("--overrides", default=None)
    args = parser.parse_args()

    scenario = load_scenario(scenarios_dir() / f"{args.scenario}.yaml",
                             overrides=args.overrides)
    times = " ".join(f"{t:>6g}" for t in args.times)
    print(f"{args.scenario}, kinematic arm, {args.split} split"
          + (f", overrides {args.overrides}" if args.overrides else ""))
    print(f"{'method':<12}{'att.':>5}{'Dur. s':>8}   distance (mm) at t = {times} s")
    for attempt in args.seeds:
        for method in args.methods:
            result = simulate_trial(scenario, method,
                                    seed=trial_seed(scenario.seed, args.split, attempt),
                                    plant="kinematic")
            series = result.series
            rows = [int(np.searchsorted(series["t"], t)) for t in args.times]
            distance = 1e3 * np.linalg.norm(
                series["X_WE"][rows, :3] - series["X_WGoal"][rows, :3], axis=1)
            duration = result.metrics.duration_s
            settled = duration is not None and np.isfinite(duration)
            line = (f"{method:<12}{attempt:>5}{f'{duration:.2f}' if settled else '-':>8}   "
                    + " ".join(f"{d:>6.0f}" for d in distance))
            if "control_point" in series:
                line += "   eta " + " ".join(f"{e:.2f}" for e in series["control_point"][rows, 7])
            ticks = (result.safety or {}).get("ticks") or {}
            print(line + "   " + ", ".join(f"{k} {v}" for k, v in ticks.items() if v))


if __name__ == "__main__":
    main()
