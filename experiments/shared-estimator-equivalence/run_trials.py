import json, sys
from dct_drake.scenario import load_scenario
from dct_drake import trial, models
out = {}
cases = [(s, m, seed, est) for s in sys.argv[2].split(",") for m in sys.argv[3].split(",")
         for seed in (0,) for est in sys.argv[4].split(",")]
for s, m, seed, est in cases:
    ov = "duration_s: 8.0\n" + ("" if est == "none" else f"estimator: {est}\n")
    sc = load_scenario(models.resolve_scenario(s), overrides=ov)
    r = trial.simulate_trial(sc, m, seed=seed, plant="kinematic", profile="learned_keypoints")
    d = r.metrics.to_dict()
    d.pop("realtime_factor", None); d.pop("sim_duration_s", None)
    out[f"{s}/{m}/{seed}/{est}"] = d
    print(s, m, est, d["success"], d["duration_s"], d["position_error_mm"], flush=True)
json.dump(out, open(sys.argv[1], "w"), sort_keys=True, default=str)
