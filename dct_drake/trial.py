"""One tracking trial: build, simulate, collect the logs, compute the metrics, write outputs."""

from dataclasses import dataclass
import json
from pathlib import Path
import time

import numpy as np

from pydrake.systems.analysis import Simulator

from dct_drake.diagram import build_tracking_diagram
from dct_drake.metrics import TrialLog, compute_metrics
from dct_drake.scenario import with_plant, with_profile
from dct_drake.systems.sensing import vector_to_poses


@dataclass
class TrialResult:
    """Metrics and time series of one trial."""

    metrics: object
    """``dct_drake.metrics.TrialMetrics``."""
    log: TrialLog
    series: dict
    """Every logged signal by name: ``t`` (n,) and the logger's data as (n, size) arrays."""
    perception_counts: dict = None
    """How many delivered frames the measurement gate accepted or rejected, by reason
    (``GateReason`` names); None with ground-truth perception."""
    safety: dict = None
    """The safety layer's ticks per reason and the joint speeds against their caps, the
    measured ones at the plant rate (``dct_drake.safety.safety_summary``)."""
    convergence: dict = None
    """The paper's ultimate bound on the executed loop
    (``analysis.bound_check.trial_executed_bound``: zeta of the perceived goal after the last
    disturbance, mu, the share of the tail within mu), as a dict; None if not computable."""
    camera_frames: list = None
    """[(name, image (H, W, 3) uint8)]: frames the rendered camera kept, detection drawn
    (``systems.rendered_camera``); None with the other perception modes."""
    estimator: str = ""
    """The goal estimate the controller read: ``filtered`` or ``raw``."""
    commander: str = None
    """The differential-IK commander the scenario selects (``robot.commander``: ``legacy``
    or ``drake``; a method that plans its own joint path, ``global-plan``, uses none)."""


def _series(tracking, context):
    series = {}
    for name, logger in tracking.loggers.items():
        log = logger.FindLog(context)
        series[name] = log.data().T.copy()
        series.setdefault("t", log.sample_times().copy())
    return series


def advance_trial(simulator, tracking, duration_s):
    """The default run of a built trial: initialize, then advance to ``duration_s`` (s)."""
    simulator.Initialize()
    simulator.AdvanceTo(duration_s)


def simulate_trial(scenario, method="dct", *, seed=None, meshcat=None, record_html=False,
                   plant=None, profile=None, controller=None, extend=None,
                   advance=advance_trial):
    """Runs ``method`` on ``scenario`` for ``scenario.duration_s`` of simulated time.

    ``plant`` ("dynamic" or "kinematic") and ``profile`` ("marker" or "learned_keypoints"),
    when given, override ``scenario.robot.plant`` and ``scenario.perception.profile``.

    ``seed`` defaults to the scenario's; every random stream of the trial derives from it, so
    the same seed replays the same target and noise for every method.

    ``controller`` and ``extend`` are ``build_tracking_diagram``'s (a stand-in controller
    and further systems, ``method`` then only labels the trial); ``advance(simulator,
    tracking, duration_s)`` runs the built trial (default ``advance_trial``; the LCM driver
    paces it by the messages it receives).
    """
    scenario = with_profile(with_plant(scenario, plant), profile)
    seed = scenario.seed if seed is None else int(seed)
    tracking = build_tracking_diagram(scenario, method, seed=seed, meshcat=meshcat,
                                      controller=controller, extend=extend)
    simulator = Simulator(tracking.diagram)
    context = simulator.get_mutable_context()
    if record_html and tracking.meshcat_visualizer is not None:
        tracking.meshcat_visualizer.StartRecording()
    start = time.perf_counter()
    advance(simulator, tracking, scenario.duration_s)
    wall_time_s = time.perf_counter() - start
    if record_html and tracking.meshcat_visualizer is not None:
        tracking.meshcat_visualizer.StopRecording()
        tracking.meshcat_visualizer.PublishRecording()

    series = _series(tracking, context)
    nq = tracking.plant.num_positions(tracking.model_instance)
    p_WG, R_WG = vector_to_poses(series["X_WE"])
    p_WGoal, R_WGoal = vector_to_poses(series["X_WGoal"])
    log = TrialLog(
        t=series["t"],
        p_WG=p_WG,
        R_WG=R_WG,
        p_WGoal=p_WGoal,
        R_WGoal=R_WGoal,
        v_commanded=series["commanded_velocity"],
        v_measured=series["robot_state"][:, nq:],
        collision=(series["penetration"][:, 0] > 0.0) | (
            series["obstacle_clearance"][:, 0] > 0.0 if "obstacle_clearance" in series else False
        ),
        target_lost=(
            series["perception_status"][:, 0] > 0.5 if "perception_status" in series else False
        ),
        wall_time_s=wall_time_s,
        gripper_target_distance=series["penetration"][:, 1],
        arm_target_distance=series["penetration"][:, 2],
        obstacle_distance=(
            series["obstacle_clearance"][:, 1] if "obstacle_clearance" in series else None
        ),
    )
    metrics = compute_metrics(
        log,
        position_tolerance_m=scenario.success.position_tolerance_m,
        orientation_tolerance=scenario.success.orientation_tolerance,
        disturbance_end_s=tracking.station.target_motion.last_disturbance_time,
        grasp_hold_s=scenario.success.grasp_hold_s,
        scenario=scenario.name,
        method=method,
        seed=seed,
    )
    return TrialResult(
        metrics=metrics,
        log=log,
        series=series,
        perception_counts=_perception_counts(tracking, context),
        safety=_safety_summary(tracking, context, scenario, series),
        convergence=_convergence(scenario, series,
                                 tracking.station.target_motion.last_disturbance_time),
        camera_frames=_camera_frames(tracking, context),
        estimator=tracking.station.estimator,
        commander=scenario.robot.commander,
    )


def _port_value(tracking, context, name):
    """The diagram's exported output ``name`` at the end of the trial; None without it."""
    if not tracking.diagram.HasOutputPort(name):
        return None
    return tracking.diagram.GetOutputPort(name).Eval(context)


def _camera_frames(tracking, context):
    return _port_value(tracking, context, "camera.saved_frames")


def _safety_summary(tracking, context, scenario, series):
    from dct_drake.safety import joint_speed_caps, safety_summary

    plant = tracking.plant
    nq = plant.num_positions(tracking.model_instance)
    # The commander, or a planner that bypasses it: whichever counts its safety ticks.
    counts = _port_value(tracking, context, "controller.safety_counts")
    if tracking.plant_rate_loggers:
        log = tracking.plant_rate_loggers["robot_state"].FindLog(context)
        v_measured, rate = log.data()[nq:].T, 1.0 / plant.time_step()
    else:
        v_measured, rate = series["robot_state"][:, nq:], scenario.control_rate_hz
    return safety_summary(
        counts=None if counts is None else dict(counts),
        v_measured=v_measured,
        v_commanded=series["commanded_velocity"],
        caps=joint_speed_caps(scenario.robot.max_joint_speed, plant.GetVelocityUpperLimits()),
        plant_rate_hz=rate,
    )


def _convergence(scenario, series, t0):
    from dct_drake.analysis.bound_check import trial_executed_bound

    try:
        return trial_executed_bound(series, t0=t0, params=scenario.dct).to_dict()
    except ValueError:
        return None


def _perception_counts(tracking, context):
    counts = _port_value(tracking, context, "goal.gate_counts")
    return None if counts is None else dict(counts)


def summary_line(metrics):
    """A one-line human summary of a trial."""
    m = metrics
    settle = "not settled" if not m.settled else f"settled {m.duration_s:.2f} s"
    rtf = "" if m.realtime_factor is None else f", {m.realtime_factor:.1f}x real time"
    return (
        f"{m.scenario} [{m.method}, seed {m.seed}]: "
        f"{'SUCCESS' if m.success else 'FAILURE'}, {settle}, "
        f"error {m.position_error_mm:.2f} mm, APE {m.ape:.4f}, "
        f"OS/OC {m.overshoot_oscillation}, collision {'yes' if m.collision else 'no'}, "
        f"max joint speed {m.max_joint_speed_rad_s:.3f} rad/s cmd / "
        f"{m.max_measured_joint_speed_rad_s:.3f} measured{rtf}"
    )


def write_trial_outputs(result, out_dir, *, plots=True):
    """Writes ``metrics.json``, ``log.npz`` and (optionally) the plots into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = result.metrics.to_dict()
    metrics["estimator"] = result.estimator
    if result.commander is not None:
        metrics["commander"] = result.commander
    if result.safety is not None:
        metrics["safety"] = result.safety
    if result.convergence is not None:
        metrics["convergence"] = result.convergence
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if result.perception_counts is not None:
        (out_dir / "perception.json").write_text(
            json.dumps(result.perception_counts, indent=2) + "\n"
        )
    np.savez_compressed(out_dir / "log.npz", **result.series)
    if result.camera_frames:
        import cv2

        for name, image in result.camera_frames:
            cv2.imwrite(str(out_dir / f"camera_{name}.png"),
                        cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if plots:
        from dct_drake.plots import plot_paths, plot_tracking_errors

        plot_tracking_errors(result, out_dir / "tracking_error.png")
        plot_paths(result, out_dir / "paths.png")
    return out_dir
