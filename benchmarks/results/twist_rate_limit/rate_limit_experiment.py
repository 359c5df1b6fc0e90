"""An experiment: `dct`'s commanded twist rate-limited, on the Table I suite, attempt 0,
kinematic arm, one line per scenario and a summary line (SR, mean Dur. and PE of the
successes, mean OS/OC).

    python rate_limit_experiment.py A_LIN A_ANG PROFILE [--part whole|feedforward]

A_LIN (m/s^2) and A_ANG (rad/s^2) bound the change of the twist per second (0 0: no limit).
``--part feedforward`` limits the law's feed-forward only, through the scenario's
``dct_tracker.feedforward_max_*_acceleration`` (what the variant ``dct-ff-rate-limit`` sets);
``--part whole`` (not kept) limits the law's whole output twist, by patching
``PoseFeedforwardController`` in this process (its state lives on the system object, good
enough for one trial at a time). The outputs beside this file came from this script.
"""

import argparse
import dataclasses

import numpy as np


def limit_whole_twist(max_linear, max_angular):
    """Patches ``PoseFeedforwardController`` to rate-limit its output twist."""
    from dct_drake.saturation import rate_limit_twist
    from dct_drake.systems import control_laws as cl

    original_init = cl.PoseFeedforwardController.__init__

    def init(self, *, dt, gain):
        original_init(self, dt=dt, gain=gain)
        self._last = (None, np.full(6, np.nan))

    def calc(self, context, output):
        V = cl.saturate_twist(cl.feedforward_feedback_velocity(
            self._measured.Eval(context), self._desired.Eval(context),
            self._feedforward.Eval(context), gain=self._gain, dt=self._dt))
        t, V_last = self._last
        if t is not None and context.get_time() > t:
            V = rate_limit_twist(V, V_last, dt=context.get_time() - t,
                                 max_linear_acceleration=max_linear,
                                 max_angular_acceleration=max_angular)
        if t is None or context.get_time() > t:
            self._last = (context.get_time(), V.copy())
        output.SetFromVector(V)

    cl.PoseFeedforwardController.__init__ = init
    cl.PoseFeedforwardController._calc_velocity = calc


def main():
    from dct_drake.scenario import load_scenario
    from dct_drake.suite import default_suite_path, load_suite
    from dct_drake.trial import simulate_trial

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("max_linear", type=float)
    parser.add_argument("max_angular", type=float)
    parser.add_argument("profile", choices=("marker", "learned_keypoints"))
    parser.add_argument("--part", choices=("whole", "feedforward"), default="whole")
    args = parser.parse_args()
    if args.part == "whole" and (args.max_linear or args.max_angular):
        limit_whole_twist(args.max_linear, args.max_angular)

    results = []
    for entry in load_suite(default_suite_path()).scenarios:
        scenario = load_scenario(entry.file)
        if args.part == "feedforward":
            scenario = dataclasses.replace(scenario, dct_tracker=dataclasses.replace(
                scenario.dct_tracker, feedforward_max_linear_acceleration=args.max_linear,
                feedforward_max_angular_acceleration=args.max_angular))
        m = simulate_trial(scenario, "dct", seed=scenario.seed, plant="kinematic",
                           profile=args.profile).metrics
        results.append((m.success, m.duration_s if m.success else np.nan,
                        m.position_error_mm if m.success else np.nan, m.overshoot_oscillation))
        print(scenario.name, m.success, round(m.duration_s or -1, 2),
              round(m.position_error_mm, 2), m.overshoot_oscillation, flush=True)
    r = np.array(results, dtype=float)
    print(f"A {args.max_linear}/{args.max_angular} {args.profile} ({args.part}): "
          f"SR {100 * r[:, 0].mean():.0f} Dur {np.nanmean(r[:, 1]):.2f} "
          f"PE {np.nanmean(r[:, 2]):.3f} OS {r[:, 3].mean():.2f}")


if __name__ == "__main__":
    main()
