"""The goal filter replayed offline on a trial's perceived goals, for several settings of its
at-rest restart (``GoalFilter.disagreement_frames``): per seed, how often the at-rest model
was restarted, the share of the tail in which it was in use, and the filtered goal's mean
error against the true goal over the tail (PE in mm, APE), beside the raw perceived goal's.

    python benchmarks/replay_goal_filter.py background_distractors --seeds 0 1 2 3 4 5 9
        [--method dct-restart-each-frame] [--profile learned_keypoints] [--frames 1 5]
        [--after 4.0] [--split dev|test]

``--seeds`` are attempts, seeded as ``dct-drake bench`` seeds them on ``--split`` (scenario seed
+ attempt on dev, the split of every tuning run; the shipped scenarios' seed is 0, so the dev
seeds are the attempts themselves).

The frames are recorded once per seed from a closed-loop trial of ``--method`` (the filter
being replayed does not steer that arm: an open-loop comparison of the estimates). A new
frame is one where the logged perceived goal changes; its capture time is the camera's
schedule, as ``GoalFilterSystem`` infers it (``goal_estimation.goal_capture_time``), and the
filter is the shared stage's (``goal_estimation.goal_filter_factory``) with each ``--frames``.
"""

import argparse

import numpy as np


def record(scenario, method, seed, profile):
    """The logged series of one trial (kinematic arm) with ``seed``."""
    from dct_drake.trial import simulate_trial

    return simulate_trial(scenario, method, seed=seed, plant="kinematic",
                          profile=profile).series


def replay(series, scenario, make_filter):
    """The filter's estimate at every logged tick (n, 12), its share of ticks using the
    at-rest model (n,) and the filter at the end."""
    from dct_drake.systems.goal_estimation import goal_capture_time
    from dct_drake.systems.sensing import pose_to_vector, vector_to_pose

    # As GoalFilterSystem: without a camera schedule a goal is stamped with its own tick.
    capture_time = (goal_capture_time(scenario.perception, scenario.control_rate_hz)
                    or (lambda t: t))
    goal_filter, last = make_filter(), None
    estimates = np.full((len(series["t"]), 12), np.nan)
    steady = np.zeros(len(series["t"]), dtype=bool)
    for i, t in enumerate(series["t"]):
        row = series["X_WGoal_perceived"][i]
        if last is None or not np.array_equal(row, last):
            last = row
            t_capture = capture_time(t)
            if goal_filter.last_time is not None:
                t_capture = max(t_capture, goal_filter.last_time)
            goal_filter.update(t_capture, vector_to_pose(row))
        estimate = goal_filter.predict(t)
        if estimate is not None:
            estimates[i] = pose_to_vector(estimate.X)
        steady[i] = goal_filter.using_steady
    return estimates, steady, goal_filter


def errors(series, rows, mask):
    """Mean PE (mm) and APE of ``rows`` against the true goal over ``mask``."""
    from dct_drake.metrics import ape
    from dct_drake.systems.sensing import vector_to_poses

    p_true, R_true = vector_to_poses(series["X_WGoal"][mask])
    p, R = vector_to_poses(rows[mask])
    return (1e3 * float(np.mean(np.linalg.norm(p_true - p, axis=1))),
            float(np.mean(ape(R_true, R))))


def main():
    import dataclasses

    from dct_drake.systems.goal_estimation import goal_filter_factory
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario, with_profile
    from dct_drake.sweep.split import add_split_argument, trial_seed

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                        help="attempts, seeded as on --split")
    add_split_argument(parser)
    parser.add_argument("--method", default="dct-restart-each-frame")
    parser.add_argument("--profile", default="learned_keypoints",
                        choices=("marker", "learned_keypoints"))
    parser.add_argument("--frames", type=int, nargs="+", default=[1, 5])
    parser.add_argument("--after", type=float, default=4.0, help="start of the tail (s)")
    args = parser.parse_args()

    scenario = with_profile(load_scenario(scenarios_dir() / f"{args.scenario}.yaml"),
                            args.profile)
    print(f"{args.scenario}, {args.profile}, {args.split} split, frames recorded from "
          f"{args.method}; errors over t > {args.after:g} s")
    print(f"{'seed':>4} {'frames':>6} {'restarts':>8} {'at rest':>8} {'PE mm':>7} "
          f"{'APE':>7}   raw: {'PE mm':>6} {'APE':>7}")
    totals = {n: [] for n in args.frames}
    for attempt in args.seeds:
        seed = trial_seed(scenario.seed, args.split, attempt)
        series = record(scenario, args.method, seed, args.profile)
        mask = series["t"] > args.after
        raw = errors(series, series["X_WGoal_perceived"], mask)
        for n in args.frames:
            make = goal_filter_factory(
                dataclasses.replace(scenario.goal_filter, disagreement_frames=n))
            estimates, steady, goal_filter = replay(series, scenario, make)
            pe, a = errors(series, estimates, mask)
            totals[n].append((pe, a))
            print(f"{seed:>4} {n:>6} {goal_filter.num_restarts:>8} "
                  f"{100 * steady[mask].mean():>7.0f}% {pe:>7.2f} {a:>7.4f}   "
                  f"     {raw[0]:>6.2f} {raw[1]:>7.4f}")
    for n, values in totals.items():
        pe, a = np.mean(values, axis=0)
        print(f"mean over {len(values)} seeds, {n} frame(s): PE {pe:.2f} mm, APE {a:.4f}")


if __name__ == "__main__":
    main()
