"""What ``safety.joint_cap_scale`` costs in the drake commander's tick: the tick (``_update``)
on ``benchmarks/bench_tick.py``'s five contexts of a running ``dct`` trial, with the scale and
with it replaced by 1, the two alternated (medians of ``--repeats`` per context, us); and the
scale called alone.

    python experiments/commander-direction-dev/time_joint_cap_scale.py [--repeats 100]
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dct_drake import safety
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_plant

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_tick import _commander_snapshots  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=100)
    args = parser.parse_args()
    scenario = with_plant(load_scenario(scenarios_dir() / "mixed_disturbance.yaml"), "kinematic")
    _, commander, snapshots = _commander_snapshots(scenario, "drake")
    state = commander.AllocateDiscreteVariables()
    scale = safety.joint_cap_scale
    variants = {"with joint_cap_scale": scale, "with it replaced by 1": lambda *a, **k: 1.0}
    samples = {name: [] for name in variants}
    try:
        for _ in range(args.repeats):
            for _, context in snapshots:
                for name, variant in variants.items():
                    safety.joint_cap_scale = variant
                    start = time.perf_counter()
                    commander._update(context, state)
                    samples[name].append(time.perf_counter() - start)
    finally:
        safety.joint_cap_scale = scale
    for name, values in samples.items():
        print(f"drake tick, {name}: {1e6 * statistics.median(values):.1f} us")
    context = snapshots[0][1]
    J = commander._jacobian(commander._plant_scratch.Eval(context),
                            context.get_discrete_state(0).get_value())
    alone = []
    for _ in range(20 * args.repeats):
        start = time.perf_counter()
        scale(J, np.ones(6), commander._cap)
        alone.append(time.perf_counter() - start)
    print(f"joint_cap_scale alone: {1e6 * statistics.median(alone):.1f} us")


if __name__ == "__main__":
    main()
