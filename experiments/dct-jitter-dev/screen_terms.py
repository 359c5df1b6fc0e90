"""Issue #24's screen of the terms of ``dct``'s feed-forward on single trials (dev seed of
each scenario, learned keypoints, the kinematic arm): per trial and variant the success, the
controller-caused band exits, the settling time, and at each controller exit how far the
gripper was from the goal estimate and the estimate from the true goal.

The control point's velocity ``V_WNext`` is ``progress * V_path + S * goal_rate``
(``TimeScaledDctTracker``). ``--variant`` patches one term:

- ``none``: the code as it is;
- ``progress=1``: the path's velocity ungated (``progress`` 1 at every tick);
- ``progress=0``: no path velocity in the feed-forward (the goal-rate term and the feedback
  alone);
- ``no-goal-rate``: the tracker reads a zero goal twist (in its choice of eta too).

Variants joined by "+" are applied together; ``--method dct-fixed-eta`` fixes eta.

    python screen_terms.py --scenarios translation rotation --commander drake \
        --variant progress=1
    python screen_terms.py --table screen_terms.txt   # the lines above, summed per variant
"""

import argparse
import re
import statistics

import numpy as np

from dct_drake.metrics import band_exit_causes
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_commander
from dct_drake.systems.dct import TimeScaledDctTracker
from dct_drake.systems.sensing import vector_to_poses
from dct_drake.trial import simulate_trial


class _ZeroTwist:
    def Eval(self, context):
        return np.zeros(6)


def patch(variants):
    """Patches ``TimeScaledDctTracker`` for each of ``variants`` (joined by "+", see the
    module docstring)."""
    for variant in variants.split("+"):
        _patch(variant)


def _patch(variant):
    progress = TimeScaledDctTracker._progress
    init = TimeScaledDctTracker.__init__
    if variant.startswith("progress="):
        value = float(variant.split("=")[1])

        def patched(self, X, k, previous, *, lower):
            # lower=0 is the feed-forward's call; the choice of eta calls with 0.1.
            return value if lower == 0.0 else progress(self, X, k, previous, lower=lower)

        TimeScaledDctTracker._progress = patched
    elif variant == "no-goal-rate":
        def patched_init(self, **kwargs):
            init(self, **kwargs)
            self._goal_velocity_port = _ZeroTwist()

        TimeScaledDctTracker.__init__ = patched_init
    elif variant != "none":
        raise SystemExit(f"unknown variant {variant!r}")


def table(path):
    """Markdown: per commander, method and variant of the screen's lines in ``path``, the
    successes, the controller exits and the median settling time of the successes."""
    cells = {}
    pattern = r"(\S+) (\S+) (\S+) (\S+): success (\w+), Dur (\S+) s, ctrl exits (\d+)"
    for line in open(path):
        match = re.match(pattern, line)
        if match:
            _, method, commander, variant, success, duration, exits = match.groups()
            cell = cells.setdefault((commander, method, variant), [0, 0, 0, []])
            cell[0] += success == "True"
            cell[1] += 1
            cell[2] += int(exits)
            if success == "True":
                cell[3].append(float(duration))
    print("| commander | method | variant | SR | ctrl. exits | Dur. (s) |")
    print("|---|---|---|---:|---:|---:|")
    for (commander, method, variant), (ok, n, exits, durations) in sorted(cells.items()):
        print(f"| {commander} | `{method}` | {variant} | {ok}/{n} | {exits} | "
              f"{statistics.median(durations):.2f} |")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--table", help="summarize a file of this script's lines instead")
    parser.add_argument("--scenarios", nargs="+")
    parser.add_argument("--commander", default="drake")
    parser.add_argument("--variant", default="none")
    parser.add_argument("--method", default="dct")
    args = parser.parse_args()
    if args.table:
        return table(args.table)
    if not args.scenarios:
        parser.error("--scenarios (or --table) is needed")
    patch(args.variant)
    for name in args.scenarios:
        scenario = with_commander(load_scenario(scenarios_dir() / f"{name}.yaml"),
                                  args.commander)
        result = simulate_trial(scenario, args.method, plant="kinematic",
                                profile="learned_keypoints")
        log, metrics = result.log, result.metrics
        k, by_target = band_exit_causes(log.t, log.p_WG, log.p_WGoal, metrics.overshoot_band_m)
        estimate = vector_to_poses(result.series["X_WGoal_estimated"])[0]
        n = min(len(estimate), len(log.t))
        exits = [i for i, c in zip(k, by_target) if not c and i < n]
        to_estimate = np.linalg.norm(log.p_WG[:n] - estimate[:n], axis=1) * 1e3
        estimate_error = np.linalg.norm(estimate[:n] - log.p_WGoal[:n], axis=1) * 1e3
        print(f"{name} {args.method} {args.commander} {args.variant}: "
              f"success {metrics.success}, Dur {metrics.duration_s:.2f} s, "
              f"ctrl exits {metrics.band_exits_controller} at t = "
              f"{[round(float(log.t[i]), 2) for i in exits]}; gripper-estimate "
              f"{[round(float(to_estimate[i]), 1) for i in exits]} mm, estimate-goal "
              f"{[round(float(estimate_error[i]), 1) for i in exits]} mm", flush=True)


if __name__ == "__main__":
    main()
