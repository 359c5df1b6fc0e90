"""Do the kinematic and the dynamic arm give the same trial outcomes?

Runs each scenario x method x attempt twice, with ``robot.plant: dynamic`` (the 1 ms PD-controlled
MultibodyPlant) and ``kinematic`` (the first-order velocity lag), same seed, and counts the trials
whose outcomes agree: the same success and, when both succeeded (Table I reports Dur and PE over the
successful trials), PE (``position_error_mm``) within ``--pe-mm`` (0.5 mm) and settling time
(``duration_s``, Dur) within ``--dur-s`` (0.2 s). The target is agreement in >= 95 % of trials over
the suite. Prints one line per trial, then the agreement, the largest differences and the wall time
per trial of each mode.

    python benchmarks/compare_plant_modes.py [--scenarios NAME ...] [--methods LIST]
        [--attempts 1] [--duration S] [--workers 1] [--csv FILE] [--split dev|test]
        [--commander legacy|drake] [--override KEY=VALUE ...]

Scenarios are names in ``scenarios/`` (default: the whole ``paper_suite.yaml``); attempt a
has the seed ``dct-drake bench`` gives it on ``--split`` (scenario seed + a on dev).
"""

import argparse
import concurrent.futures
import csv
import math
import multiprocessing
import statistics
import time

PE_TOLERANCE_MM = 0.5
DUR_TOLERANCE_S = 0.2


def outcomes_agree(dynamic, kinematic, *, pe_mm=PE_TOLERANCE_MM, dur_s=DUR_TOLERANCE_S):
    """Whether two ``TrialMetrics`` of the same trial agree; returns (agree, reason).

    Table I reports Dur and PE over the successful trials, so they are compared when both
    trials succeeded; otherwise agreeing means failing in both.
    """
    if dynamic.success != kinematic.success:
        return False, "success"
    if not dynamic.success:
        return True, ""
    if abs(dynamic.duration_s - kinematic.duration_s) > dur_s:
        return False, "Dur"
    if abs(dynamic.position_error_mm - kinematic.position_error_mm) > pe_mm:
        return False, "PE"
    return True, ""


def _run_pair(job):
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import (
        load_scenario, override_yaml, with_commander, with_overrides, with_plant)
    from dct_drake.trial import simulate_trial

    name, method, seed, duration, commander, assignments = job
    overrides = None if duration is None else f"duration_s: {float(duration)!r}"
    scenario = load_scenario(scenarios_dir() / f"{name}.yaml", overrides=overrides)
    scenario = with_commander(scenario, commander)
    if assignments:
        scenario = with_overrides(scenario, override_yaml(assignments), where="--override")
    out = {}
    for mode in ("dynamic", "kinematic"):
        start = time.perf_counter()
        metrics = simulate_trial(with_plant(scenario, mode), method, seed=seed).metrics
        out[mode] = (metrics, time.perf_counter() - start)
    return job, out


def _suite_names():
    from dct_drake.bench import DEFAULT_SUITE, load_suite
    from dct_drake.models import scenarios_dir

    suite = load_suite(scenarios_dir() / DEFAULT_SUITE)
    return [str(entry.file).removesuffix(".yaml").split("/")[-1] for entry in suite.scenarios]


def main():
    from dct_drake.bench import PAPER_METHODS
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario
    from dct_drake.sweep.split import add_split_argument, trial_seed

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME")
    parser.add_argument("--methods", default=",".join(PAPER_METHODS))
    parser.add_argument("--attempts", type=int, default=1)
    parser.add_argument("--duration", type=float, default=None, help="override duration_s (s)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--pe-mm", type=float, default=PE_TOLERANCE_MM)
    parser.add_argument("--dur-s", type=float, default=DUR_TOLERANCE_S)
    parser.add_argument("--csv", default=None, help="also write one row per trial here")
    parser.add_argument("--commander", default=None, choices=("legacy", "drake"),
                        help="robot.commander of every trial (default: each scenario's)")
    parser.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario field of every trial, as dct-drake bench's")
    add_split_argument(parser)
    args = parser.parse_args()

    names = args.scenarios or _suite_names()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    jobs = []
    for name in names:
        seed = load_scenario(scenarios_dir() / f"{name}.yaml").seed
        for method in methods:
            for a in range(args.attempts):
                jobs.append((name, method, trial_seed(seed, args.split, a), args.duration,
                             args.commander, tuple(args.override)))

    print(f"{len(jobs)} trials x 2 plant modes")
    print(f"  {'scenario':<32s} {'method':<14s} {'seed':>4s}  {'success d/k':>11s} "
          f"{'PE d/k (mm)':>13s} {'Dur d/k (s)':>13s}  agree")
    rows = []
    pool = None
    if args.workers > 1:
        context = multiprocessing.get_context("spawn")
        pool = concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=context)
        results = pool.map(_run_pair, jobs)  # yields in order, as the trials finish
    else:
        results = map(_run_pair, jobs)
    for (name, method, seed, *_), out in results:
        (d, wall_d), (k, wall_k) = out["dynamic"], out["kinematic"]
        agree, reason = outcomes_agree(d, k, pe_mm=args.pe_mm, dur_s=args.dur_s)
        dur = lambda m: f"{m.duration_s:.2f}" if m.settled else "-"  # noqa: E731
        print(f"  {name:<32s} {method:<14s} {seed:>4d}  {int(d.success):>5d}/{int(k.success):<5d} "
              f"{d.position_error_mm:6.2f}/{k.position_error_mm:<6.2f} "
              f"{dur(d):>6s}/{dur(k):<6s}  {'yes' if agree else 'NO (' + reason + ')'}",
              flush=True)
        rows.append(dict(
            scenario=name, method=method, seed=seed, agree=agree, reason=reason,
            success_dynamic=d.success, success_kinematic=k.success,
            pe_dynamic_mm=d.position_error_mm, pe_kinematic_mm=k.position_error_mm,
            dur_dynamic_s=d.duration_s if d.settled else math.nan,
            dur_kinematic_s=k.duration_s if k.settled else math.nan,
            wall_dynamic_s=wall_d, wall_kinematic_s=wall_k,
        ))

    if pool is not None:
        pool.shutdown()
    n = len(rows)
    agreed = sum(r["agree"] for r in rows)
    both = [r for r in rows if r["success_dynamic"] and r["success_kinematic"]]
    pe = [abs(r["pe_dynamic_mm"] - r["pe_kinematic_mm"]) for r in both]
    dur = [abs(r["dur_dynamic_s"] - r["dur_kinematic_s"]) for r in both]
    print(f"\nAgreement: {agreed}/{n} trials ({100 * agreed / max(n, 1):.0f} %; "
          f"target >= 95 %): same success, PE within {args.pe_mm} mm, Dur within {args.dur_s} s")
    if pe:
        print(f"  over the {len(both)} trials that succeeded in both modes:")
        print(f"  |PE_d - PE_k| (mm): median {statistics.median(pe):.3f}, max {max(pe):.3f}")
    if dur:
        print(f"  |Dur_d - Dur_k| (s): median {statistics.median(dur):.3f}, max {max(dur):.3f}")
    if n:
        wd = statistics.median(r["wall_dynamic_s"] for r in rows)
        wk = statistics.median(r["wall_kinematic_s"] for r in rows)
        print(f"  wall per trial, build included (median): dynamic {wd:.2f} s, "
              f"kinematic {wk:.2f} s ({wd / wk:.1f}x faster)")
    if args.csv and rows:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
