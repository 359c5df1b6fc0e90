"""Recording a demonstration: drive the gripper in Meshcat, or convert a trial's log.

``dct-drake record-demo SCENARIO --out demo.csv`` builds the scenario's work cell (table,
arm at its start, obstacles, the target at its start pose) on the kinematic arm model and
shows it in Meshcat. Drake's ``MeshcatPoseSliders`` (six sliders: roll, pitch, yaw, x, y, z,
starting at the grasp frame's start pose) set the desired grasp-frame pose, and Drake's
``DifferentialInverseKinematicsIntegrator`` moves the arm toward it within the joint position
limits and the scenario's joint speed cap. The grasp-frame pose is logged at the control
rate. Recording stops when the Meshcat "Stop" button is pressed or after ``--duration``
simulated seconds (run at real time). Idle time at both ends (the pose within
``IDLE_POSITION_M`` and ``IDLE_ROTATION_RAD`` of the first / last pose) is trimmed and the
rest is written in the format ``dct_drake.demos`` loads: times from 0, positions relative to
the first kept sample, rotation vectors of ``R_0^T R``.

``--from-log LOG.npz`` converts the logged gripper path of a trial (``log.npz``, what
``dct-drake run`` writes; its ``t`` and ``X_WE`` arrays) in the same way.
"""

from pathlib import Path

import numpy as np

from dct_drake.validation import InputError

IDLE_POSITION_M = 1e-3
"""A sample moved less than this from the end pose counts as idle (m)."""
IDLE_ROTATION_RAD = 5e-3
"""... and turned less than this (rad)."""
STOP_BUTTON = "Stop"
MAX_LOG_BYTES = 256 * 1024 * 1024


class RecordingError(InputError):
    """A recording that cannot become a demonstration (one line, exit 2)."""


def _moved(p, R, p_ref, R_ref):
    """Per sample: moved beyond the idle thresholds from (p_ref, R_ref)."""
    from dct_drake.poses import rotation_vector

    dp = np.linalg.norm(p - p_ref, axis=1)
    angle = np.linalg.norm(rotation_vector(np.einsum("ji,njk->nik", R_ref, R)), axis=1)
    return (dp > IDLE_POSITION_M) | (angle > IDLE_ROTATION_RAD)


def trim_idle(t, p_WE, R_WE):
    """The indices ``(first, last)`` (inclusive) of the samples that are not idle at either
    end: ``first`` the last sample before the pose leaves the start, ``last`` the first one
    after which it stays at the end pose. None when the pose never moves."""
    p, R = np.asarray(p_WE, dtype=float), np.asarray(R_WE, dtype=float)
    away_from_start = _moved(p, R, p[0], R[0])
    away_from_end = _moved(p, R, p[-1], R[-1])
    if not np.any(away_from_start):
        return None
    first = max(int(np.argmax(away_from_start)) - 1, 0)
    last = min(len(p) - 1 - int(np.argmax(away_from_end[::-1])) + 1, len(p) - 1)
    return first, last


def demonstration_from_path(t, p_WE, R_WE):
    """``(t, positions, rotation vectors)`` of the demonstration of a gripper path: idle ends
    trimmed, times from 0, positions from the first kept sample, orientation relative to it.
    Raises RecordingError when nothing moved."""
    from dct_drake.poses import rotation_vector

    t = np.asarray(t, dtype=float)
    p, R = np.asarray(p_WE, dtype=float), np.asarray(R_WE, dtype=float)
    span = trim_idle(t, p, R)
    if span is None:
        raise RecordingError("the recording holds no motion: the gripper never moved more "
                             f"than {IDLE_POSITION_M * 1e3:g} mm or {IDLE_ROTATION_RAD:g} rad")
    first, last = span
    t, p, R = t[first:last + 1], p[first:last + 1], R[first:last + 1]
    r = rotation_vector(np.einsum("ji,njk->nik", R[0], R))
    return t - t[0], p - p[0], r


def write_path_demonstration(out, t, p_WE, R_WE, *, comment):
    """Writes the demonstration of a gripper path to ``out`` and checks that it loads
    (``dct_drake.demos.load_demonstration``); returns the loaded ``Demonstration``."""
    from dct_drake.demos import DemonstrationError, load_demonstration, write_demonstration

    t_d, positions, rotations = demonstration_from_path(t, p_WE, R_WE)
    write_demonstration(out, t=t_d, positions=positions, rotations=rotations, comment=comment)
    try:
        return load_demonstration(out)
    except DemonstrationError as error:
        Path(out).unlink(missing_ok=True)
        raise RecordingError(f"the recorded motion is not a valid demonstration: {error}") \
            from None


def load_trial_log(path):
    """``(t, p_WE, R_WE)`` from a trial's ``log.npz``; RecordingError naming the file when it
    is not one."""
    from dct_drake.systems.sensing import vector_to_poses

    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise RecordingError(f"--from-log: {path}: a trial log must be a .npz file")
    if not path.is_file():
        raise RecordingError(f"--from-log: {path}: not found (or not a regular file)")
    if path.stat().st_size > MAX_LOG_BYTES:
        raise RecordingError(f"--from-log: {path}: more than {MAX_LOG_BYTES >> 20} MiB")
    try:
        with np.load(path, allow_pickle=False) as data:
            if "t" not in data or "X_WE" not in data:
                raise RecordingError(f"--from-log: {path}: holds no 't' and 'X_WE' arrays "
                                     "(a log.npz of dct-drake run)")
            t = np.asarray(data["t"], dtype=float)
            X = np.asarray(data["X_WE"], dtype=float)
    except RecordingError:
        raise
    except (ValueError, OSError, EOFError) as error:
        raise RecordingError(f"--from-log: {path}: not a readable .npz file "
                             f"({type(error).__name__})") from None
    if t.ndim != 1 or X.shape != (len(t), 12):
        raise RecordingError(f"--from-log: {path}: X_WE must be (n, 12) for n samples of t, "
                             f"got {X.shape} for {t.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(X))):
        raise RecordingError(f"--from-log: {path}: holds non-finite values")
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise RecordingError(f"--from-log: {path}: t must increase strictly over >= 2 samples")
    p, R = vector_to_poses(X)
    return t, p, R


class DemoRecorder:
    """The recording diagram: the scenario's work cell on the kinematic arm, the target and
    obstacles at their start poses, Drake's pose sliders into Drake's differential IK (joint
    position limits, the scenario's speed cap, the start as nominal posture), its positions
    through ``StateInterpolatorWithDiscreteDerivative`` into the arm, and a logger of the
    grasp-frame pose at the control rate. ``meshcat``: a ``pydrake.geometry.Meshcat``.
    """

    def __init__(self, scenario, meshcat):
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
        from pydrake.multibody.inverse_kinematics import (
            DifferentialInverseKinematicsIntegrator,
            DifferentialInverseKinematicsParameters,
        )
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import (
            LogVectorOutput,
            StateInterpolatorWithDiscreteDerivative,
        )
        from pydrake.visualization import MeshcatPoseSliders

        from dct_drake import models
        from dct_drake.safety import joint_speed_caps
        from dct_drake.scenario import with_plant
        from dct_drake.systems.obstacles import MovingObstacleSource
        from dct_drake.systems.sensing import FramePoseSensor
        from dct_drake.systems.target import TargetMotionSource
        from dct_drake.target_motion import TargetMotion
        from dct_drake.work_cell import add_work_cell

        scenario = with_plant(scenario, "kinematic")
        self.period_s = 1.0 / scenario.control_rate_hz
        self.meshcat = meshcat
        builder = DiagramBuilder()
        cell = add_work_cell(builder, scenario)
        plant, scene_graph = cell.plant, cell.scene_graph
        gen3 = cell.model_instance
        frame_E = plant.GetFrameByName(models.GRASP_FRAME, gen3)
        target = builder.AddNamedSystem("target", TargetMotionSource(
            motion=TargetMotion(scenario.target.initial_pose.GetDeterministicValue(),
                                size=scenario.target.size),
            size=scenario.target.size, scene_graph=scene_graph))
        builder.Connect(target.GetOutputPort("geometry_pose"),
                        scene_graph.get_source_pose_port(target.source_id))
        # The moving obstacles are shown at their start poses (nothing moves but the arm).
        still = [(o, TargetMotion(o.pose.GetDeterministicValue(), size=o.size))
                 for o in scenario.obstacles if o.motion]
        if still:
            source = builder.AddNamedSystem(
                "moving_obstacles", MovingObstacleSource(motions=still, scene_graph=scene_graph))
            builder.Connect(source.GetOutputPort("geometry_pose"),
                            scene_graph.get_source_pose_port(source.source_id))
        self.q0 = np.asarray(scenario.robot.initial_q, dtype=float)
        nq = len(self.q0)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, self.q0)
        self.X_WStart = frame_E.CalcPoseInWorld(context)
        params = DifferentialInverseKinematicsParameters(nq, nq)
        params.set_time_step(self.period_s)
        params.set_joint_position_limits(
            (plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()))
        cap = joint_speed_caps(scenario.robot.max_joint_speed, plant.GetVelocityUpperLimits())
        params.set_joint_velocity_limits((-cap, cap))
        params.set_nominal_joint_position(self.q0)
        self._ik = builder.AddNamedSystem("diff_ik", DifferentialInverseKinematicsIntegrator(
            plant, frame_E, self.period_s, params, context))
        self.sliders = builder.AddNamedSystem("pose_sliders", MeshcatPoseSliders(
            meshcat, initial_pose=self.X_WStart))
        builder.Connect(self.sliders.get_output_port(), self._ik.GetInputPort("X_AE_desired"))
        to_state = builder.AddNamedSystem("joint_state", StateInterpolatorWithDiscreteDerivative(
            nq, self.period_s, suppress_initial_transient=True))
        builder.Connect(self._ik.get_output_port(), to_state.get_input_port())
        builder.Connect(to_state.get_output_port(), cell.desired_state_input)
        gripper = builder.AddNamedSystem(
            "gripper_pose", FramePoseSensor(plant=plant, frame=frame_E, model_instance=gen3))
        builder.Connect(cell.state_output, gripper.get_input_port())
        self._logger = LogVectorOutput(gripper.GetOutputPort("X_WF_vector"), builder,
                                       publish_period=self.period_s)
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 32))
        self.diagram = builder.Build()
        self._to_state = to_state

    def run(self, *, duration_s, realtime=True, step_s=0.05, on_step=None):
        """Simulates until the Stop button is pressed or ``duration_s`` (s) passed;
        ``on_step(t)`` (tests: it moves the sliders) is called before each ``step_s``.
        Returns ``(t, p_WE, R_WE)`` of the logged grasp frame."""
        from pydrake.systems.analysis import Simulator

        from dct_drake.systems.sensing import vector_to_poses

        simulator = Simulator(self.diagram)
        context = simulator.get_mutable_context()
        self._ik.SetPositions(self._ik.GetMyMutableContextFromRoot(context), self.q0)
        self._to_state.set_initial_position(
            self._to_state.GetMyMutableContextFromRoot(context), self.q0)
        simulator.set_target_realtime_rate(1.0 if realtime else 0.0)
        self.meshcat.AddButton(STOP_BUTTON)
        try:
            simulator.Initialize()
            while context.get_time() < duration_s - 1e-9:
                if self.meshcat.GetButtonClicks(STOP_BUTTON) > 0:
                    break
                if on_step is not None:
                    on_step(context.get_time())
                simulator.AdvanceTo(min(context.get_time() + step_s, duration_s))
        finally:
            self.meshcat.DeleteButton(STOP_BUTTON)
        log = self._logger.FindLog(context)
        p, R = vector_to_poses(log.data().T)
        return log.sample_times().copy(), p, R
