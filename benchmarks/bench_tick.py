"""Controller tick cost in the closed loop, and the real-time factor of both arm modes.

Prints, for the paper's method on the mixed-disturbance scenario:

1. each piece of one 10 ms control tick of the default ``dct`` (goal filter, tracker, law,
   differential IK with its safety layer; medians of ``--repeats``), measured on a context
   taken from a running trial; the camera, the gate and the goal filter's update run at the
   frame rate, so their share of a control tick (amortized) is their cost times frame rate /
   control rate;
1b. the commander's tick (``_update``: the solve with every safety extra) of both
   commanders (``robot.commander``: legacy and drake), on contexts taken from a running
   ``dct`` trial of each at several times, the two timed alternately (medians of
   ``--repeats`` per context); for the drake one also Drake's solve alone (the
   ``DifferentialInverseKinematicsSystem`` evaluation with its stdout silenced);
2. the read-outs around the controller (gripper pose sensor, collision monitor);
3. the whole loop per control tick (CPU time of ``Simulator.AdvanceTo`` divided by the
   ticks, kinematic arm: everything but the plant);
4. Python callbacks from the Simulator per simulated second in each arm mode, and per plant
   step (cProfile, one trial each);
5. real-time factors (simulated s per s, medians of ``--trials`` interleaved repeats, build
   included for the trials) of the bare plant (the dynamic mode's MultibodyPlant with a constant
   command: no Python in the loop), of the bare kinematic arm (the same), of a dynamic-mode trial
   and of a kinematic-mode trial, as CPU time and as wall time (on a shared machine the CPU figure
   is the steadier).

    python benchmarks/bench_tick.py [--repeats 300] [--trials 3] [--duration 15]
        [--ticks-only | --no-rtf]
"""

import argparse
import copy
import cProfile
import pstats
import statistics
import time

import numpy as np

from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dct_drake.diagram import build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario, with_commander, with_plant
from dct_drake.systems.sensing import pose_to_vector
from dct_drake.trial import simulate_trial
from dct_drake.work_cell import add_work_cell

TICK_TARGET_US = 1000.0
"""Issue 25's goal for the controller tick with perception, amortized (us; moonshot 300)."""
COMMANDER_TARGET_US = 400.0
"""Issue 24's goal for the commander's tick with its safety extras (us)."""
SNAPSHOT_TIMES_S = (0.5, 1.0, 1.5, 2.0, 3.0)
"""Where the commander's tick is timed in a running trial (s)."""
KINEMATIC_TARGET_VS_PLANT = 2.5
"""Issue 25: a kinematic trial's real-time factor over the bare dynamic plant's."""
DYNAMIC_TARGET_VS_PLANT = 0.7
"""Issue 25: a dynamic trial's over the bare plant's (the plant alone sets that ceiling)."""


def _median_us(fn, repeats):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return 1e6 * statistics.median(samples)


def _timed(fn):
    """(CPU s, wall s) of fn()."""
    cpu, wall = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - cpu, time.perf_counter() - wall


def _bare_plant(scenario, duration_s, mode="dynamic"):
    """The arm of ``mode`` commanded by a constant (C++ only), built and simulated."""
    builder = DiagramBuilder()
    cell = add_work_cell(builder, scenario, plant_mode=mode)
    q = np.asarray(scenario.robot.initial_q)
    source = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(7)])))
    builder.Connect(source.get_output_port(), cell.desired_state_input)
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    simulator.AdvanceTo(duration_s)


def _callbacks(scenario, method):
    """Python functions of dct_drake called from C++ (the Simulator) in one trial."""
    profiler = cProfile.Profile()
    profiler.enable()
    simulate_trial(scenario, method)
    profiler.disable()
    total = 0
    for func, (_, _, _, _, callers) in pstats.Stats(profiler).stats.items():
        if "dct_drake" not in func[0]:
            continue
        for caller, counts in callers.items():
            if caller[0] == "~":  # a built-in: pydrake calling back into Python
                total += counts[1] if isinstance(counts, tuple) else counts
    return total


def _tick_pieces(scenario, repeats):
    """Median cost of each piece of the default ``dct`` tick, on a context from a running
    trial: each piece's own computation, its inputs already evaluated."""
    tracking = build_tracking_diagram(scenario, "dct")
    simulator = Simulator(tracking.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)  # mid-approach, the target moving
    root = simulator.get_context()
    diagram = tracking.diagram
    controller = tracking.controller
    tracker = controller.GetSubsystemByName("dct_tracker")
    goal_filter = diagram.GetSubsystemByName("goal_filter")  # the station's shared stage
    law = controller.GetSubsystemByName("pose_velocity_controller")
    diff_ik = controller.GetSubsystemByName("diff_ik")
    camera = diagram.GetSubsystemByName("camera")
    estimator = diagram.GetSubsystemByName("target_estimator")
    gripper = diagram.GetSubsystemByName("gripper_pose")
    monitor = diagram.GetSubsystemByName("collision_monitor")

    tracker_context = tracker.GetMyContextFromRoot(root)
    filter_context = goal_filter.GetMyContextFromRoot(root)
    law_context = law.GetMyContextFromRoot(root)
    ik_context = diff_ik.GetMyContextFromRoot(root)
    # Evaluate every input once, so that each piece below pays for itself only.
    law.get_output_port().Eval(law_context)
    diff_ik.GetInputPort("V_WE_desired").Eval(ik_context)
    ik_state = diff_ik.AllocateDiscreteVariables()
    frame = camera.get_output_port().Eval(camera.GetMyContextFromRoot(root))
    X_WC = frame.X_WC
    p_WK = tracking.station.target_motion.keypoints_W(1.0)
    p_TK = tracking.station.target_motion.p_TK
    gate = estimator.gate(estimator.GetMyContextFromRoot(root))
    gripper_context = gripper.GetMyContextFromRoot(root)
    monitor_context = monitor.GetMyContextFromRoot(root)
    penetration = BasicVector(monitor.GetOutputPort("penetration").size())
    velocity = BasicVector(6)
    kalman = goal_filter.filter(filter_context)
    t = root.get_time()
    X_WGoal = goal_filter.GetInputPort("X_WGoal").Eval(filter_context)

    # The tick is a cache entry: its Eval would return the cached value after the first
    # call, so the calc itself is timed.
    tick_value = Value[object](None)

    def tracker_tick():
        tracker._calc_tick(tracker_context, tick_value)

    share = scenario.perception.frame_rate_hz / scenario.control_rate_hz
    controller_rows = [
        ("goal filter: estimate at the present", 1.0, lambda: kalman.predict(t)),
        ("goal filter: measurement update (copy on write)", share,
         lambda: kalman.copy().update(t + 0.01, X_WGoal)),
        ("tracker tick (eta, rollouts, rule, twist)", 1.0, tracker_tick),
        ("feed-forward pose law", 1.0, lambda: law._calc_velocity(law_context, velocity)),
        ("differential IK + safety layer (update)", 1.0,
         lambda: diff_ik._update(ik_context, ik_state)),
        ("camera frame (projection, noise, PnP)", share,
         lambda: camera.camera.capture(1.0, X_WC, p_WK, p_TK=p_TK, queue=False)),
        ("measurement gate", share,
         lambda: copy.deepcopy(gate).update_frame(frame.t_delivery, frame)),
    ]
    readout_rows = [
        ("gripper pose sensor (FK + 12-vector)", 1.0,
         lambda: pose_to_vector(gripper._pose(gripper_context))),
        ("collision monitor (penetration + target distance)", 1.0,
         lambda: monitor._calc_penetration(monitor_context, penetration)),
    ]
    measured = {}
    for title, rows in (("controller", controller_rows), ("read-outs", readout_rows)):
        measured[title] = [(name, k, _median_us(fn, repeats)) for name, k, fn in rows]
    return measured


def _commander_snapshots(scenario, commander):
    """The commander of a ``dct`` trial with ``commander`` and its contexts (clones of the
    running trial's) at ``SNAPSHOT_TIMES_S``, every input evaluated once."""
    tracking = build_tracking_diagram(with_commander(scenario, commander), "dct")
    simulator = Simulator(tracking.diagram)
    simulator.Initialize()
    diff_ik = tracking.controller.GetSubsystemByName("diff_ik")
    snapshots = []
    for t in SNAPSHOT_TIMES_S:
        simulator.AdvanceTo(t)
        root = simulator.get_context().Clone()
        context = diff_ik.GetMyContextFromRoot(root)
        for name in ("V_WE_desired", "robot_state"):
            diff_ik.GetInputPort(name).Eval(context)
        snapshots.append((root, context))
    return tracking, diff_ik, snapshots


def _commander_ticks(scenario, repeats):
    """Median us of one commander tick (``_update``) for each commander, timed alternately on
    the same snapshot times; and of the drake one's solve alone."""
    legacy = _commander_snapshots(scenario, "legacy")
    drake = _commander_snapshots(scenario, "drake")
    samples = {"legacy": [], "drake": [], "drake: Drake's solve alone": []}
    systems = {"legacy": legacy[1], "drake": drake[1]}
    states = {name: system.AllocateDiscreteVariables() for name, system in systems.items()}
    solves = []
    for (_, context), _ in zip(drake[2], legacy[2]):
        scratch = drake[1]._solver_scratch.Eval(context)
        q = context.get_discrete_state(0).get_value().copy()
        solves.append((scratch, drake[1]._model_positions(context, q),
                       drake[1].GetInputPort("V_WE_desired").Eval(context).copy()))
    for _ in range(repeats):
        for (_, c_old), (_, c_new), (scratch, q_full, V) in zip(legacy[2], drake[2], solves):
            for name, context in (("legacy", c_old), ("drake", c_new)):
                start = time.perf_counter()
                systems[name]._update(context, states[name])
                samples[name].append(time.perf_counter() - start)
            start = time.perf_counter()
            scratch.solve(q_full, V)
            samples["drake: Drake's solve alone"].append(time.perf_counter() - start)
    return {name: 1e6 * statistics.median(values) for name, values in samples.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--trials", type=int, default=3, help="repeats of each RTF figure")
    parser.add_argument("--duration", type=float, default=15.0, help="simulated s (default 15)")
    parser.add_argument("--ticks-only", action="store_true",
                        help="only the commanders' tick (section 1b)")
    parser.add_argument("--no-rtf", action="store_true",
                        help="sections 1-3 only (no callback counts, no real-time factors)")
    args = parser.parse_args()
    base = load_scenario(
        scenarios_dir() / "mixed_disturbance.yaml", overrides=f"duration_s: {args.duration}"
    )
    dynamic = with_plant(base, "dynamic")
    kinematic = with_plant(base, "kinematic")

    commanders = _commander_ticks(kinematic, args.repeats)
    print(f"Commander tick (differential IK + every safety extra, 'dct' on "
          f"{base.name}, kinematic arm; median of {args.repeats} x {len(SNAPSHOT_TIMES_S)} "
          f"contexts at t = {', '.join(f'{t:g}' for t in SNAPSHOT_TIMES_S)} s, the two "
          "commanders timed alternately, microseconds):")
    for name, us in commanders.items():
        print(f"  {name:<50s} {us:9.1f}")
    print(f"  {'drake / legacy':<50s} {commanders['drake'] / commanders['legacy']:9.2f}   "
          f"(target for drake <= {COMMANDER_TARGET_US:.0f})\n")
    if args.ticks_only:
        return

    measured = _tick_pieces(kinematic, args.repeats)
    print(f"Control tick of 'dct' (median of {args.repeats}, microseconds; camera and gate at "
          f"{base.perception.frame_rate_hz:g} Hz, amortized over the {base.control_rate_hz:g} Hz "
          "tick):")
    print(f"  {'':<52s} {'each':>8s} {'per tick':>9s}")
    sums = {}
    for title, rows in measured.items():
        print(f"  {title}:")
        for name, share, us in rows:
            print(f"    {name:<50s} {us:8.1f} {share * us:9.1f}")
        sums[title] = sum(share * us for _, share, us in rows)
    print(f"  {'controller tick incl. perception, amortized':<52s} {'':8s} "
          f"{sums['controller']:9.1f}   (target <= {TICK_TARGET_US:.0f})")
    print(f"  {'+ read-outs':<52s} {'':8s} {sums['controller'] + sums['read-outs']:9.1f}")

    # The whole loop: AdvanceTo of a built kinematic trial, per control tick.
    tracking = build_tracking_diagram(kinematic, "dct")
    simulator = Simulator(tracking.diagram)
    simulator.Initialize()
    cpu, _ = _timed(lambda: simulator.AdvanceTo(args.duration))
    ticks = args.duration * base.control_rate_hz
    print(f"  {'whole loop per tick (kinematic AdvanceTo, CPU)':<52s} {'':8s} "
          f"{1e6 * cpu / ticks:9.1f}   (loggers, collision, Drake's event dispatch included)")
    if args.no_rtf:
        return

    print(f"\nPython callbacks from the Simulator ({args.duration:g} s simulated, 'dct'):")
    counts = {}
    for name, scenario in (("dynamic", dynamic), ("kinematic", kinematic)):
        counts[name] = _callbacks(scenario, "dct")
        print(f"  {name:<10s} {counts[name] / args.duration:7.0f} per simulated s "
              f"({counts[name] / ticks:.1f} per control tick)")
    extra = (counts["dynamic"] - counts["kinematic"]) / (args.duration / 1e-3)
    print(f"  dynamic - kinematic: {extra:.3f} per 1 ms plant step (a Python system evaluated "
          "at every plant step would add >= 1)")

    runs = {"bare plant (constant command, C++ only)": lambda: _bare_plant(base, args.duration),
            "bare kinematic arm (constant command)":
                lambda: _bare_plant(base, args.duration, "kinematic"),
            "dynamic trial (build included)": lambda: simulate_trial(dynamic, "dct"),
            "kinematic trial (build included)": lambda: simulate_trial(kinematic, "dct")}
    samples = {name: [] for name in runs}
    for _ in range(args.trials):  # interleaved, so that a change in machine load hits all
        for name, fn in runs.items():
            samples[name].append(_timed(fn))
    print(f"\nReal-time factor, {args.duration:g} s simulated (median of {args.trials}):")
    print(f"  {'':<42s} {'CPU':>7s} {'wall':>7s}")
    rtf = {}
    for name, values in samples.items():
        cpu = statistics.median(c for c, _ in values)
        wall = statistics.median(w for _, w in values)
        rtf[name] = (args.duration / cpu, args.duration / wall)
        print(f"  {name:<42s} {rtf[name][0]:6.1f}x {rtf[name][1]:6.1f}x")
    plant, _, dyn, kin = (rtf[name] for name in runs)
    print(f"  kinematic / bare plant: {kin[0] / plant[0]:.2f} (CPU), {kin[1] / plant[1]:.2f} "
          f"(wall); target >= {KINEMATIC_TARGET_VS_PLANT}")
    print(f"  dynamic / bare plant: {dyn[0] / plant[0]:.2f} (CPU), {dyn[1] / plant[1]:.2f} "
          f"(wall); target >= {DYNAMIC_TARGET_VS_PLANT}")


if __name__ == "__main__":
    main()
