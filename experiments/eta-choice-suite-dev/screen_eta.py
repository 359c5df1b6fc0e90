"""Issue #24's screen of dct's per-tick eta (dev seed of each scenario, learned keypoints, the
kinematic arm): per trial the success, the controller-caused band exits and their times, how
often eta changes, which limit of ``time_scaling.choose_eta`` bound each choice (a spy on it:
the fastest eta of the window, the joint speed cap or the braking limit), and the goal
estimate's position error and the filter's own position sigma (the norm of its three axes) at
the exits and elsewhere. ``--variant``
patches one change into the choice for the screen:

- ``none``: the code as it is;
- ``hysteresis=D``: a faster eta only within the cap and the braking limit tightened by 1 + D
  (a slower one at once).

    python screen_eta.py --scenarios rotation_slow_yaw mixed_circle --commander drake \
        [--variant hysteresis=0.2]
"""

import argparse
import collections
import dataclasses
import math

import numpy as np

from pydrake.systems.primitives import LogVectorOutput

import dct_drake.systems.dct as dct_system
from dct_drake import time_scaling
from dct_drake.metrics import band_exit_causes
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_commander
from dct_drake.systems.sensing import vector_to_poses
from dct_drake.trial import simulate_trial

CHOOSE_ETA = time_scaling.choose_eta


def binding_limit(*, etas, eta_ref, J, V_path, V_goal, remaining_length, limits, progress,
                  eta, **_):
    """Which limit rejected the next faster eta than the chosen one ("fastest": none;
    "hysteresis": only the variant's tightened limits)."""
    faster = [e for e in etas if e < eta]
    if not faster:
        return "fastest"
    ratio = eta_ref / faster[-1]
    J_pinv = np.linalg.pinv(J)
    V_path = float(progress) * np.asarray(V_path)
    qd = J_pinv @ V_path * ratio + J_pinv @ np.asarray(V_goal)
    if np.max(np.abs(qd)) > limits.speed_margin * limits.max_joint_speed:
        return "cap"
    v_brake = math.sqrt(2.0 * limits.brake_acceleration * max(remaining_length, 0.0))
    if np.linalg.norm(V_path[3:]) * ratio > max(v_brake, 1e-3):
        return "brake"
    return "hysteresis"  # (the acceleration limit is off in the shipped scenarios)


def spy(variant, counts):
    def choose(**kwargs):
        eta = CHOOSE_ETA(**kwargs)
        if variant.startswith("hysteresis=") and eta < kwargs["eta_ref"]:
            d = float(variant.split("=")[1])
            limits = kwargs["limits"]
            tight = dataclasses.replace(
                limits, speed_margin=limits.speed_margin / (1 + d),
                brake_acceleration=limits.brake_acceleration / (1 + d) ** 2)
            eta = min(kwargs["eta_ref"], CHOOSE_ETA(**{**kwargs, "limits": tight}))
        counts[binding_limit(**kwargs, eta=eta)] += 1
        return eta
    return choose


def sigma_logger():
    """(extend, advance, logs) for simulate_trial: ``logs["sigma"]`` is the filter's sigma
    (rotation; position) at the control rate once the trial ran."""
    loggers, logs = {}, {}

    def extend(builder, station, controller):
        loggers["sigma"] = LogVectorOutput(station.outputs["goal.sigma_WGoal"], builder,
                                           publish_period=0.01)

    def advance(simulator, tracking, duration_s):
        simulator.Initialize()
        simulator.AdvanceTo(duration_s)
        logs["sigma"] = loggers["sigma"].FindLog(simulator.get_context()).data().T.copy()

    return extend, advance, logs


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenarios", nargs="+", required=True)
    parser.add_argument("--commander", default="drake")
    parser.add_argument("--variant", default="none")
    args = parser.parse_args()
    for name in args.scenarios:
        counts = collections.Counter()
        dct_system.choose_eta = spy(args.variant, counts)
        scenario = with_commander(load_scenario(scenarios_dir() / f"{name}.yaml"),
                                  args.commander)
        extend, advance, logs = sigma_logger()
        result = simulate_trial(scenario, "dct", plant="kinematic", profile="learned_keypoints",
                                extend=extend, advance=advance)
        log, metrics = result.log, result.metrics
        k, by_target = band_exit_causes(log.t, log.p_WG, log.p_WGoal, metrics.overshoot_band_m)
        eta = result.series["control_point"][:, 7]
        estimate = vector_to_poses(result.series["X_WGoal_estimated"])[0]
        goal_error = np.linalg.norm(estimate - log.p_WGoal, axis=1) * 1e3
        n = min(len(goal_error), len(logs["sigma"]))
        sigma = np.linalg.norm(logs["sigma"][:n, 3:], axis=1) * 1e3
        large = goal_error[:n] > 3.0
        exits = [i for i, c in zip(k, by_target) if not c and i < n]
        print(f"{name} {args.commander} {args.variant}: success {metrics.success}, "
              f"controller exits {metrics.band_exits_controller} at t = "
              f"{[round(float(log.t[i]), 2) for i, c in zip(k, by_target) if not c]} s, "
              f"eta changes at {int(np.sum(np.diff(eta) != 0))} of {len(eta)} ticks, "
              f"bound by {dict(counts)}; the goal estimate's position error at the exits "
              f"{[round(float(goal_error[i]), 1) for i, c in zip(k, by_target) if not c]} mm, "
              f"its median {np.median(goal_error):.1f} mm; the filter's sigma at the exits "
              f"{[round(float(sigma[i]), 1) for i in exits]} mm, its median where the error "
              f"is above 3 mm {np.nanmedian(sigma[large]):.1f} mm and elsewhere "
              f"{np.nanmedian(sigma[~large]):.1f} mm", flush=True)


if __name__ == "__main__":
    main()
