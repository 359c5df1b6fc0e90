"""Runs every (scenario, method, estimator) case and dumps the metrics to a JSON file.

    python run_trials.py OUT.json SCENARIOS METHODS ESTIMATORS

Each argument after OUT.json is comma-separated; an estimator "none" leaves the scenario's
(each method's own). Seed 0, kinematic arm, learned-keypoint detector, 8 s of simulated time.
"""

import json
import sys

from dct_drake import models, trial
from dct_drake.scenario import load_scenario


def main(out_path, scenarios, methods, estimators):
    out = {}
    for s in scenarios.split(","):
        for m in methods.split(","):
            for est in estimators.split(","):
                overrides = "duration_s: 8.0\n" + ("" if est == "none" else f"estimator: {est}\n")
                scenario = load_scenario(models.resolve_scenario(s), overrides=overrides)
                result = trial.simulate_trial(scenario, m, seed=0, plant="kinematic",
                                              profile="learned_keypoints")
                d = result.metrics.to_dict()
                for wall_clock in ("realtime_factor", "sim_duration_s"):
                    d.pop(wall_clock, None)
                out[f"{s}/{m}/0/{est}"] = d
                print(s, m, est, d["success"], d["duration_s"], d["position_error_mm"],
                      flush=True)
    with open(out_path, "w") as f:
        json.dump(out, f, sort_keys=True, default=str)


if __name__ == "__main__":
    main(*sys.argv[1:5])
