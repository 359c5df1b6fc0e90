"""Issue #24's screen of the goal filter at dct's controller-caused band exits (dev seed of
each scenario, learned keypoints, the kinematic arm): when the filter restarted its at-rest
model, which of its two models gave the estimate at each exit, and the share of ticks after
the first second on the agile one (the at-rest model's estimate is the output only once it has
seen ``min_steady_frames`` frames since its last restart; ``dct_drake.goal_filter.GoalFilter``).

    python screen_restarts.py --scenarios rotation_slow_yaw mixed_circle --commander drake
"""

import argparse

import numpy as np

from dct_drake.metrics import band_exit_causes
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_commander
from dct_drake.trial import simulate_trial

TICK_S = 0.01


def filter_recorder(rows):
    """An ``advance`` for simulate_trial that steps tick by tick and appends (t, restarts so
    far, at-rest model in use) to ``rows``."""
    def advance(simulator, tracking, duration_s):
        simulator.Initialize()
        system = tracking.diagram.GetSubsystemByName("goal_filter")  # the shared stage
        context = system.GetMyContextFromRoot(simulator.get_context())
        for k in range(1, int(round(duration_s / TICK_S)) + 1):
            simulator.AdvanceTo(k * TICK_S)
            goal_filter = system.filter(context)
            rows.append((k * TICK_S, goal_filter.num_restarts,
                         bool(goal_filter.initialized and goal_filter.using_steady)))
    return advance


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenarios", nargs="+", required=True)
    parser.add_argument("--commander", default="drake")
    args = parser.parse_args()
    for name in args.scenarios:
        rows = []
        scenario = with_commander(load_scenario(scenarios_dir() / f"{name}.yaml"),
                                  args.commander)
        result = simulate_trial(scenario, "dct", plant="kinematic", profile="learned_keypoints",
                                advance=filter_recorder(rows))
        log, metrics = result.log, result.metrics
        k, by_target = band_exit_causes(log.t, log.p_WG, log.p_WGoal, metrics.overshoot_band_m)
        exits = [float(log.t[i]) for i, by in zip(k, by_target) if not by]
        t, restarts, steady = (np.array(column) for column in zip(*rows))
        restarted = t[1:][np.diff(restarts) > 0]
        at_exit = []
        for t_exit in exits:
            i = max(0, int(np.searchsorted(t, t_exit)) - 1)
            before = restarted[restarted <= t_exit]
            since = f"{t_exit - before[-1]:.2f} s" if len(before) else "none"
            at_exit.append(f"{t_exit:.2f} s ({'at-rest' if steady[i] else 'agile'}, "
                           f"{since} after a restart)")
        print(f"{name} {args.commander}: success {metrics.success}, controller exits "
              f"{metrics.band_exits_controller} at {at_exit}; {int(restarts[-1])} restarts, "
              f"the agile model's estimate at {np.mean(~steady[t > 1.0]):.0%} of the ticks "
              "after 1 s", flush=True)


if __name__ == "__main__":
    main()
