"""When does the differential IK find no velocity? Every solver failure of one trial, with
how far the twist asked for turned from the twist the arm was making.

Drake's ``DoDifferentialInverseKinematics`` realizes the twist's direction exactly (it only
scales its length), and the commander bounds the step from the last command by the joint
acceleration bound: when no velocity within that window realizes the new direction, there is
no solution and the command drops to zero (``solver_failure``). Per failure this prints the
tick, the twist's angular and linear speeds, the angle between the asked twist and the one
the last command made (J v_prev; 6-D, linear and angular parts), the last command's largest
joint speed, and the window that would have been needed: the smallest per-joint change from
the last command (rad/s) for which a velocity within the joint bounds realizes the new
direction (a linear program), against the acceleration bound times the tick. Then the same
angle over the ticks that solved.

    python benchmarks/diff_ik_failures.py background_low_contrast dct [--plant kinematic]
        [--seed N] [--max-lines 30]
"""

import numpy as np

from one_trial import run_trial, trial_parser


def _angle_deg(a, b):
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0))))


def window_needed(J, V_WE, v_prev, v_lo, v_hi):
    """The smallest max_i |v_i - v_prev,i| (rad/s) over v in [v_lo, v_hi] with J v = alpha V_WE,
    alpha in [0, 1] (the longest such twist among the ties), or NaN if there is none."""
    from pydrake.solvers import MathematicalProgram, Solve

    nq = len(v_prev)
    prog = MathematicalProgram()
    v = prog.NewContinuousVariables(nq, "v")
    alpha, window = prog.NewContinuousVariables(2, "aw")
    prog.AddLinearEqualityConstraint(np.hstack([J, -np.reshape(V_WE, (6, 1))]), np.zeros(6),
                                     np.concatenate([v, [alpha]]))
    prog.AddBoundingBoxConstraint(0.0, 1.0, alpha)
    prog.AddBoundingBoxConstraint(v_lo, v_hi, v)
    for i in range(nq):
        prog.AddLinearConstraint(v[i] - v_prev[i] <= window)
        prog.AddLinearConstraint(v_prev[i] - v[i] <= window)
    prog.AddLinearCost(window - 1e-3 * alpha)
    result = Solve(prog)
    return float(result.GetSolution(window)) if result.is_success() else float("nan")


def main():
    from dct_drake import safety
    from dct_drake.systems import diff_ik

    parser = trial_parser(__doc__)
    parser.add_argument("--max-lines", type=int, default=30)
    args = parser.parse_args()

    calls, windows = [], []
    solve = diff_ik.DifferentialIkCommander._solve

    def recording_solve(self, q, v_prev, J, V_WE, flags):
        v = solve(self, q, v_prev, J, V_WE, flags)
        needed = float("nan")
        if v is None:
            v_lo, v_hi, _, _ = safety.joint_velocity_bounds(q, self._safety)
            needed = window_needed(J, V_WE, v_prev, v_lo, v_hi)
            windows.append(self._safety.max_joint_acceleration * self._period)
        calls.append((np.array(V_WE, dtype=float), J @ v_prev, v is None,
                      float(np.abs(v_prev).max()), needed))
        return v

    diff_ik.DifferentialIkCommander._solve = recording_solve
    _, result = run_trial(args)
    failures = [(i, call) for i, call in enumerate(calls) if call[2]]
    print(f"{args.scenario} {args.method} ({args.plant} arm): Dur. "
          f"{result.metrics.duration_s:.2f} s; {len(failures)} solver failures in "
          f"{len(calls)} solves")
    print(f"{'solve':>6}{'|w| rad/s':>11}{'|v| m/s':>9}{'angle 6-D':>11}{'linear':>8}"
          f"{'angular':>9}{'max|qdot_prev|':>16}{'window needed':>15}")
    for i, (V, V_prev, _, speed, needed) in failures[: args.max_lines]:
        print(f"{i:>6}{np.linalg.norm(V[:3]):>11.3f}{np.linalg.norm(V[3:]):>9.3f}"
              f"{_angle_deg(V, V_prev):>11.1f}{_angle_deg(V[3:], V_prev[3:]):>8.1f}"
              f"{_angle_deg(V[:3], V_prev[:3]):>9.1f}{speed:>16.2f}{needed:>15.3f}")
    if failures:
        needed = np.array([c[4] for _, c in failures])
        print(f"window available {windows[0]:.3f} rad/s per joint; needed: median "
              f"{np.nanmedian(needed):.3f}, 10th-90th percentile {np.nanpercentile(needed, 10):.3f}"
              f"-{np.nanpercentile(needed, 90):.3f} rad/s; no velocity at all: "
              f"{int(np.isnan(needed).sum())}")
    for label, selected in (("failed", [c for _, c in failures]),
                            ("solved", [c for c in calls if not c[2]])):
        angles = [a for a in (_angle_deg(c[0], c[1]) for c in selected) if np.isfinite(a)]
        if angles:
            print(f"{label}: 6-D angle median {np.median(angles):.1f} deg, 10th-90th percentile "
                  f"{np.percentile(angles, 10):.1f}-{np.percentile(angles, 90):.1f} deg "
                  f"({len(angles)} solves)")


if __name__ == "__main__":
    main()
