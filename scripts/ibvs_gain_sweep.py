#!/usr/bin/env python
"""Sweeps the IBVS gain (lambda) on a few suite scenarios and seeds; prints SR and Dur.

    nice python scripts/ibvs_gain_sweep.py --gains 2 4 6 10 --seeds 0 1 \
        --scenarios rotation_slow_yaw translation_fast_sideways mixed_steps_sine translation

How ``dct_drake.methods.ibvs.GAIN`` was chosen (the table is in its docstring). Each trial is
the scenario's full run through the simulated camera, with the attempt's seed (``--seeds``
are attempts, seeded as ``dct-drake bench`` seeds them on ``--split``: dev, the default, for
tuning); SR is the share of successful trials, Dur. the mean settling time of the successful
ones.
"""

import argparse
import json
import sys

import numpy as np

import dct_drake.methods.ibvs as ibvs
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.sweep.split import add_split_argument, trial_seed
from dct_drake.trial import simulate_trial


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gains", type=float, nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                        help="attempts, seeded as on --split")
    add_split_argument(parser)
    parser.add_argument("--scenarios", nargs="+", required=True)
    parser.add_argument("--profile", default="marker")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time per trial (s); default the scenario's 12 s")
    args = parser.parse_args(argv)
    rows = []
    for gain in args.gains:
        ibvs.GAIN = gain
        for name in args.scenarios:
            overrides = f"perception: {{profile: {args.profile}}}"
            if args.duration is not None:
                overrides = f"{{duration_s: {args.duration}, {overrides}}}"
            scenario = load_scenario(scenarios_dir() / f"{name}.yaml", overrides=overrides)
            for attempt in args.seeds:
                seed = trial_seed(scenario.seed, args.split, attempt)
                m = simulate_trial(scenario, "ibvs", seed=seed).metrics
                row = dict(gain=gain, scenario=name, seed=seed, success=bool(m.success),
                           duration_s=m.duration_s, pe_mm=m.position_error_mm,
                           os_oc=m.overshoot_oscillation, lost=bool(m.target_lost))
                rows.append(row)
                print(json.dumps(row), flush=True)
    print("| gain (1/s) | SR (%) | Dur. (s) | PE (mm) |")
    print("|---:|---:|---:|---:|")
    for gain in args.gains:
        mine = [r for r in rows if r["gain"] == gain]
        ok = [r for r in mine if r["success"]]
        dur = f"{np.mean([r['duration_s'] for r in ok]):.2f}" if ok else "-"
        pe = f"{np.mean([r['pe_mm'] for r in ok]):.2f}" if ok else "-"
        print(f"| {gain:g} | {100 * len(ok) / len(mine):.0f} | {dur} | {pe} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
