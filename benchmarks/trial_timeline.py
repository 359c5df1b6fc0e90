"""What one trial did over time: once per ``--step`` seconds the gripper's PE (mm) and APE,
the gripper's and the control point's height (m), the rule's index and eta; then the
trial's outcome and the safety layer's ticks per reason.

    python benchmarks/trial_timeline.py obstacle_tall_wall dct [--plant kinematic]
        [--seed N] [--step 1.0]
"""

import numpy as np

from one_trial import run_trial, trial_parser


def main():
    from dct_drake.metrics import ape

    parser = trial_parser(__doc__)
    parser.add_argument("--step", type=float, default=1.0)
    args = parser.parse_args()

    scenario, result = run_trial(args)
    log, m = result.log, result.metrics
    pe_mm = 1e3 * np.linalg.norm(log.p_WGoal - log.p_WG, axis=1)
    control = result.series.get("control_point")
    print(f"{args.scenario} {args.method} ({args.plant} arm, seed {args.seed or scenario.seed})")
    print(f"{'t (s)':>6}{'PE (mm)':>9}{'APE':>7}{'z (m)':>7}{'goal z':>8}"
          + (f"{'cp z':>7}{'k':>6}{'eta':>6}" if control is not None else ""))
    for t in np.arange(0.0, scenario.duration_s, args.step):
        i = min(int(np.searchsorted(log.t, t)), len(log.t) - 1)
        line = (f"{log.t[i]:>6.1f}{pe_mm[i]:>9.1f}{ape(log.R_WGoal[i], log.R_WG[i]):>7.3f}"
                f"{log.p_WG[i, 2]:>7.3f}{log.p_WGoal[i, 2]:>8.3f}")
        if control is not None:
            line += f"{control[i, 3]:>7.3f}{control[i, 0]:>6.0f}{control[i, 7]:>6.2f}"
        print(line)
    print(f"success {m.success}, settled {m.settled}, PE {m.position_error_mm:.1f} mm, "
          f"APE {m.ape:.4f}, target lost {m.target_lost}, collision {m.collision}")
    ticks = (result.safety or {}).get("ticks") or {}
    print("safety ticks: " + ", ".join(f"{k} {v}" for k, v in ticks.items() if v))


if __name__ == "__main__":
    main()
