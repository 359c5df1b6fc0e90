"""Controller tick cost in the closed loop, and the simulation's real-time factor.

Prints medians (of many repeats) of each piece of one 10 ms control tick of the paper's
method, measured on a context taken from a running trial, next to the whole tick budget, and
the real-time factor of a 15 s trial against the plant alone (the same MultibodyPlant with a
constant command and no Python in the loop).

    python benchmarks/bench_tick.py [--repeats 300]
"""

import argparse
import statistics
import time

import numpy as np

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dct_drake.diagram import add_work_cell, build_tracking_diagram
from dct_drake.models import scenarios_dir
from dct_drake.scenario import load_scenario
from dct_drake.trial import simulate_trial


def _median_us(fn, repeats):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return 1e6 * statistics.median(samples)


def _plant_only_rate(scenario, duration_s):
    """Real-time factor of the trial's plant commanded by a constant (C++ only)."""
    builder = DiagramBuilder()
    plant, _, gen3 = add_work_cell(builder, scenario)
    q = np.asarray(scenario.robot.initial_q)
    source = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(7)])))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(gen3))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration_s)
    return duration_s / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    scenario = load_scenario(scenarios_dir() / "mixed_disturbance.yaml")

    tracking = build_tracking_diagram(scenario, "dct")
    simulator = Simulator(tracking.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)  # mid-approach, the target moving
    root = simulator.get_context()
    controller = tracking.controller
    generator = controller.GetSubsystemByName("dct_generator")
    selector = controller.GetSubsystemByName("constraint_point_selector")
    law = controller.GetSubsystemByName("pose_velocity_controller")
    diff_ik = controller.GetSubsystemByName("diff_ik")
    camera = tracking.diagram.GetSubsystemByName("camera")
    estimator = tracking.diagram.GetSubsystemByName("target_estimator")

    gen_context = generator.GetMyContextFromRoot(root)
    sel_context = selector.GetMyContextFromRoot(root)
    law_context = law.GetMyContextFromRoot(root)
    ik_context = diff_ik.GetMyContextFromRoot(root)
    X_WGoal = generator.GetInputPort("X_WGoal").Eval(gen_context)
    X_WStart = generator.start_pose(gen_context)
    trajectory = generator.get_output_port().Eval(gen_context)
    state = sel_context.get_discrete_state(0).get_value().copy()
    V = law.get_output_port().Eval(law_context)
    q = ik_context.get_discrete_state(0).get_value().copy()
    v = ik_context.get_discrete_state(1).get_value().copy()
    frame = camera.get_output_port().Eval(camera.GetMyContextFromRoot(root))
    X_WC = frame.X_WC
    p_WK = tracking.target.motion.keypoints_W(1.0)
    p_TK = tracking.target.motion.p_TK
    gate = estimator.gate(estimator.GetMyContextFromRoot(root))

    from dct_drake.selector import select_control_point
    from dct_drake.systems.control_laws import pose_differential_velocity
    from dct_drake.trajectory import roll_generalized_trajectory

    primitive = generator._primitive
    X_WNext = trajectory.pose(trajectory.coordinates[int(state[0])])
    X_WE = law.GetInputPort("X_WE").Eval(law_context)
    rows = [
        ("generalized trajectory (rollout + pose coordinates)",
         lambda: roll_generalized_trajectory(primitive, X_WStart, X_WGoal)),
        ("constraint-point selection",
         lambda: select_control_point(trajectory.coordinates, trajectory.goal, state[1:],
                                      int(state[0]))),
        ("control point to pose", lambda: trajectory.pose(trajectory.coordinates[5])),
        ("pose-differential law", lambda: pose_differential_velocity(X_WE, X_WNext, 0.01)),
        ("differential IK (QP)", lambda: diff_ik._solve(q, v, V)),
        ("camera frame (projection, noise, PnP), 30 Hz",
         lambda: camera.camera.capture(1.0, X_WC, p_WK, p_TK=p_TK, queue=False)),
        ("measurement gate, 30 Hz", lambda: _gate_copy(gate).update_frame(frame.t_delivery, frame)),
    ]
    print(f"Control tick of 'dct' (median of {args.repeats}, microseconds):")
    total = 0.0
    for name, fn in rows:
        us = _median_us(fn, args.repeats)
        total += us
        print(f"  {name:<50s} {us:8.1f}")
    print(f"  {'sum (upper bound: camera and gate run at 30 Hz)':<50s} {total:8.1f}"
          f"   = {100 * total / 10_000:.1f} % of the 10 ms tick")

    duration = 15.0
    plant_rate = _plant_only_rate(scenario, duration)
    full_rate = simulate_trial(scenario, "dct").metrics.realtime_factor
    print(f"\nReal-time factor, {duration:.0f} s simulated (1 ms plant step):")
    print(f"  plant alone, constant command (C++ only)        {plant_rate:6.1f}x")
    print(f"  full trial: camera, gate, DCT, diff IK, loggers {full_rate:6.1f}x")


def _gate_copy(gate):
    import copy

    return copy.deepcopy(gate)


if __name__ == "__main__":
    main()
