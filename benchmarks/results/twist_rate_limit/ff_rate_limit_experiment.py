"""An experiment, not (yet) kept: the *feed-forward* of `dct`'s law rate-limited (the
control point's twist, before the finite-gain feedback is added; the feedback and the shared
differential IK unchanged), on the Table I suite, attempt 0, kinematic arm.

    python ff_rate_limit_experiment.py A_LIN A_ANG PROFILE

As ``rate_limit_experiment.py``, which limits the whole twist; outputs beside this file
(``feedforward_*``; the unlimited runs are ``marker_none.txt`` and ``learned_none.txt``).
"""
import numpy as np, sys
from dct_drake.systems import control_laws as cl
A_LIN = float(sys.argv[1]); A_ANG = float(sys.argv[2]); profile = sys.argv[3]
if A_LIN > 0:
    orig_init = cl.PoseFeedforwardController.__init__
    def init(self, *, dt, gain):
        orig_init(self, dt=dt, gain=gain); self._prev = None; self._prev_t = None
    def calc(self, context, output):
        V = np.array(self._feedforward.Eval(context), dtype=float)
        t = context.get_time()
        if self._prev is not None and np.all(np.isfinite(V)) and t > self._prev_t:
            dt = t - self._prev_t; d = V - self._prev
            for sl, a in ((slice(0,3), A_ANG), (slice(3,6), A_LIN)):
                n = np.linalg.norm(d[sl]); lim = a*dt
                if n > lim: d[sl] *= lim/n
            V = self._prev + d
        if self._prev_t is None or t > self._prev_t: self._prev, self._prev_t = V.copy(), t
        output.SetFromVector(cl.saturate_twist(cl.feedforward_feedback_velocity(
            self._measured.Eval(context), self._desired.Eval(context),
            V, gain=self._gain, dt=self._dt)))
    cl.PoseFeedforwardController.__init__ = init
    cl.PoseFeedforwardController._calc_velocity = calc
from dct_drake.suite import default_suite_path, load_suite
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial
suite = load_suite(default_suite_path())
res=[]
for e in suite.scenarios:
    sc = load_scenario(e.file)
    r = simulate_trial(sc, "dct", seed=sc.seed, plant="kinematic", profile=profile)
    m = r.metrics
    res.append((m.success, m.duration_s if m.success else np.nan, m.position_error_mm, m.overshoot_oscillation))
    print(sc.name, m.success, round(m.duration_s or -1, 2), round(m.position_error_mm, 2), m.overshoot_oscillation, flush=True)
r=np.array(res, dtype=float)
print(f"A {A_LIN}/{A_ANG} {profile}: SR {r[:,0].mean()*100:.0f} Dur {np.nanmean(r[:,1]):.2f} PE {np.nanmean(np.where(r[:,0]>0, r[:,2], np.nan)):.3f} OS {r[:,3].mean():.2f}")
