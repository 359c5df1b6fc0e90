"""Speed of a rendered-camera trial against the analytic camera's, in the same run.

Run: python benchmarks/bench_rendered.py [--repeats 3] [--duration 4] [--frame-rate 30]
         [--method dct]

The mixed-disturbance scenario with the kinematic arm (``robot.plant: kinematic``) runs
``--repeats`` times with the analytic camera (``perception.mode: camera``) and as many times
rendered (``scenarios/rendered_mixed_disturbance.yaml``, ``mode: rendered``), frames at
``--frame-rate``. Printed per camera: the median real-time factor (simulated seconds per wall
second of ``Simulator.AdvanceTo``, from the trial's metrics) and wall seconds. For the
rendered runs, the time inside the camera's frame captures is split into rendering (Drake's
``RgbdSensor``, VTK; what ``capture`` spends outside the next two), the sensor post-process
(``rendering.expose``) and marker detection + PnP (``MarkerDetector.detect``), per frame
(median over the repeats of each run's mean), beside the rest of the trial's step. Wall time
depends on what else the machine runs; the CPU seconds (``time.process_time``, all of this
process's threads) are printed beside it.
"""

import argparse
import statistics
import time

import dct_drake.marker_detection as marker_detection
import dct_drake.rendering as rendering
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial

TARGET_REALTIME = 1.0


class _Timer:
    """Accumulates the wall time of wrapped functions by name."""

    def __init__(self):
        self.seconds, self.cpu, self.calls = {}, {}, {}

    def wrap(self, owner, name, key):
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            start, start_cpu = time.perf_counter(), time.process_time()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[key] = self.seconds.get(key, 0.0) + time.perf_counter() - start
                self.cpu[key] = self.cpu.get(key, 0.0) + time.process_time() - start_cpu
                self.calls[key] = self.calls.get(key, 0) + 1

        setattr(owner, name, timed)
        return inner


def _overrides(args, mode):
    return (f"duration_s: {args.duration!r}\nrobot: {{plant: kinematic}}\n"
            f"perception: {{mode: {mode}, frame_rate_hz: {args.frame_rate!r}}}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=4.0, help="simulated s (default 4)")
    parser.add_argument("--frame-rate", type=float, default=30.0, help="Hz (default 30)")
    parser.add_argument("--method", default="dct")
    args = parser.parse_args()

    analytic = load_scenario(scenarios_dir() / "mixed_disturbance.yaml",
                             overrides=_overrides(args, "camera"))
    rendered = load_scenario(scenarios_dir() / "rendered_mixed_disturbance.yaml",
                             overrides=_overrides(args, "rendered"))
    timer = _Timer()
    timer.wrap(marker_detection.RenderedCamera, "capture", "capture")
    timer.wrap(marker_detection.MarkerDetector, "detect", "detect")
    timer.wrap(rendering, "expose", "expose")
    results = {"analytic": [], "rendered": []}
    splits = []
    for repeat in range(args.repeats):
        for name, scenario in (("analytic", analytic), ("rendered", rendered)):
            timer.seconds, timer.cpu, timer.calls = {}, {}, {}
            start, start_cpu = time.perf_counter(), time.process_time()
            m = simulate_trial(scenario, args.method, seed=repeat).metrics
            wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
            results[name].append((m.realtime_factor, wall, args.duration / cpu))
            if name == "rendered":
                frames = max(timer.calls.get("capture", 0), 1)
                capture = timer.seconds.get("capture", 0.0)
                detect = timer.seconds.get("detect", 0.0)
                expose = timer.seconds.get("expose", 0.0)
                sim = args.duration / m.realtime_factor
                cpu_capture = timer.cpu.get("capture", 0.0)
                splits.append(dict(render=(capture - detect - expose) / frames,
                                   expose=expose / frames, detect=detect / frames,
                                   rest=(sim - capture) / frames, frames=frames, sim=sim,
                                   render_cpu=(cpu_capture - timer.cpu.get("detect", 0.0)
                                               - timer.cpu.get("expose", 0.0)) / frames))
            print(f"  repeat {repeat} {name}: {m.realtime_factor:.2f}x real time, wall "
                  f"{wall:.1f} s, {'success' if m.success else 'no success'}", flush=True)

    print(f"\n{args.method}, mixed disturbance, kinematic arm, {args.duration:g} s simulated, "
          f"frames at {args.frame_rate:g} Hz, median of {args.repeats}:")
    print("| camera | real-time factor | wall s | simulated s per CPU s (whole trial) |")
    print("|---|---:|---:|---:|")
    for name, rows in results.items():
        print(f"| {name} | {statistics.median(r[0] for r in rows):.2f}x | "
              f"{statistics.median(r[1] for r in rows):.1f} | "
              f"{statistics.median(r[2] for r in rows):.2f} |")
    rtf = statistics.median(r[0] for r in results["rendered"])
    verdict = "meets" if rtf >= TARGET_REALTIME else "misses"
    print(f"\nrendered {verdict} the {TARGET_REALTIME:g}x real-time target ({rtf:.2f}x).")
    med = {k: statistics.median(s[k] for s in splits) for k in ("render", "expose", "detect",
                                                               "rest")}
    per_frame = sum(med.values())
    print("Where a rendered frame period goes (ms per frame, median of the repeats):")
    print("| part | ms | share |")
    print("|---|---:|---:|")
    for key, label in (("render", "rendering (RgbdSensor colour image, VTK)"),
                       ("expose", "exposure post-process"),
                       ("detect", "ArUco detection + PnP + keypoints"),
                       ("rest", "everything else (arm, control, estimator)")):
        print(f"| {label} | {med[key] * 1e3:.1f} | {med[key] / per_frame:.0%} |")
    print(f"rendering, CPU time of this process (VTK's llvmpipe threads included): "
          f"{statistics.median(s['render_cpu'] for s in splits) * 1e3:.1f} ms per frame")


if __name__ == "__main__":
    main()
