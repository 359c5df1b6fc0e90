"""Why do the two arm models settle at different times? The trials behind the disagreements
of ``compare_plant_modes.py``, looked at side by side.

For each SCENARIO:METHOD (attempt 0) the trial runs with the dynamic and the kinematic arm;
printed per mode: the settling time, when the gripper first comes within 30 mm of the goal,
the largest PE and APE (as a fraction of the grasp tolerance) between the two settling times
(above 1 in one mode only: a graze of the tolerance decided it), the differential IK's
solver-failure ticks (each drops the command to zero), and the first time the two modes'
commanded joint velocities differ by more than 0.1 rad/s.

    python benchmarks/explain_plant_modes.py mixed_drift_spin:dct illumination_dim:pbvs ...
"""

import argparse
import concurrent.futures
import multiprocessing

import numpy as np

APPROACH_M = 0.03
COMMAND_DIFFERENCE = 0.1


def _run(job):
    from dct_drake.metrics import ape
    from dct_drake.models import scenarios_dir
    from dct_drake.scenario import load_scenario
    from dct_drake.trial import simulate_trial

    name, method = job
    scenario = load_scenario(scenarios_dir() / f"{name}.yaml")
    out = {}
    for mode in ("dynamic", "kinematic"):
        result = simulate_trial(scenario, method, plant=mode)
        log = result.log
        out[mode] = dict(
            t=log.t,
            pe=np.linalg.norm(log.p_WGoal - log.p_WG, axis=1),
            ape=np.array([ape(a, b) for a, b in zip(log.R_WGoal, log.R_WG)]),
            command=result.series["commanded_velocity"],
            dur=result.metrics.duration_s,
            tolerances=(result.metrics.position_tolerance_m, result.metrics.orientation_tolerance),
            failures=result.safety["ticks"]["solver_failure"],
        )
    return job, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trials", nargs="+", metavar="SCENARIO:METHOD")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [tuple(trial.split(":")) for trial in args.trials]
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=context) as pool:
        for (name, method), out in pool.map(_run, jobs):
            d, k = out["dynamic"], out["kinematic"]
            lo, hi = sorted((d["dur"], k["dur"]))
            n = min(len(d["t"]), len(k["t"]))
            differ = np.abs(d["command"][:n] - k["command"][:n]).max(axis=1) > COMMAND_DIFFERENCE
            t_differ = d["t"][np.argmax(differ)] if differ.any() else float("nan")
            print(f"{name} {method}: Dur dynamic {d['dur']:.2f} s, kinematic {k['dur']:.2f} s; "
                  f"commands first differ by > {COMMAND_DIFFERENCE} rad/s at {t_differ:.2f} s")
            for mode, m in out.items():
                pe_tol, ape_tol = m["tolerances"]
                window = (m["t"] > lo + 1e-3) & (m["t"] <= hi + 0.02)
                near = m["pe"] < APPROACH_M
                t_near = m["t"][np.argmax(near)] if near.any() else float("nan")
                print(f"  {mode:9s} within {APPROACH_M * 1000:.0f} mm at {t_near:.2f} s; "
                      f"in ({lo:.2f}, {hi:.2f}] s max PE/tol {m['pe'][window].max() / pe_tol:.3f}, "
                      f"max APE/tol {m['ape'][window].max() / ape_tol:.3f}; "
                      f"solver-failure ticks {m['failures']}", flush=True)


if __name__ == "__main__":
    main()
