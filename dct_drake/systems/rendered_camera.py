"""The rendered wrist camera in the loop (``perception.mode: rendered``).

A thin adapter: Drake's ``RgbdSensor`` renders the work cell (``dct_drake.rendering``), and
``RenderedCameraPerception`` turns its images into the camera ``Frame``s the analytic camera
delivers (``dct_drake.marker_detection.RenderedCamera``), so the same ``TargetEstimator``
(measurement gate, hold, lost ramp), fault injector and controllers follow unchanged.
"""

import typing

from pydrake.common.value import Value
from pydrake.geometry import MakeRenderEngineVtk
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from dct_drake import models
from dct_drake.camera import extrinsic_bias
from dct_drake.marker_detection import MarkerDetector, RenderedCamera, draw_detection
from dct_drake.measurement import MeasurementGateParams
from dct_drake.rendering import (
    RENDERER_NAME,
    add_rendered_scene,
    make_rgbd_sensor,
    render_engine_params,
)
from dct_drake.systems.perception import WristCameraSystem
from dct_drake.systems.shared_state import Shared

MIN_KEYPOINTS = MeasurementGateParams().min_keypoints
MAX_SAVED_LOSSES = 8
"""Frames kept at detection losses, at most (the first and the last are kept besides)."""


class _SavedFrames(typing.NamedTuple):
    """What ``RenderedCameraPerception`` keeps of the images, in its Context."""

    saved: tuple = ()
    """(name, image, detection, t) of the first frame and of the detection losses."""
    last: tuple = None
    """(None, image, detection, t) of the newest frame, or None."""
    had_pose: bool = False
    """Whether the newest frame was usable (a pose and enough keypoints)."""


_NO_SAVED_FRAMES = _SavedFrames()


class RenderedCameraPerception(WristCameraSystem):
    """The wrist camera from rendered images: detects the box's markers, delivers frames late.

    .. pydrake_system::

        name: RenderedCameraPerception
        input_ports:
        - robot_state
        - color_image
        - depth_image
        output_ports:
        - frame
        - saved_frames

    At every frame period it reads ``color_image`` and, with ``use_depth``,
    ``depth_image`` (the ``RgbdSensor`` renders them then, from the current scene) and makes
    a ``dct_drake.camera.Frame`` with ``RenderedCamera.capture``: the 8 box corners as
    keypoints, the PnP pose ``X_CT``, and the camera pose ``X_WC`` of ``robot_state``.
    ``frame`` is the newest frame delivered by now (None before the first delivery), as
    ``CameraPerception`` has it. With ``save_frames`` the first frame, the first one of each
    detection loss (no pose, or fewer keypoints than the gate accepts, after a usable frame)
    and the last are kept in the Context's state; ``saved_frames(context)``, and the output
    port of that name, give them with the detection drawn.
    """

    def __init__(self, *, plant, camera_frame, model_instance, camera, save_frames=True,
                 use_depth=False):
        super().__init__(plant=plant, camera_frame=camera_frame, model_instance=model_instance,
                         camera=camera)
        self._use_depth = bool(use_depth)
        self._save = bool(save_frames)
        # _SavedFrames: kept frames, the last one, whether the previous one was usable.
        self._saved_index = self.DeclareAbstractState(Value[object](Shared(_NO_SAVED_FRAMES)))
        self._color_port = self.DeclareAbstractInputPort("color_image", Value(ImageRgba8U()))
        self._depth_port = self.DeclareAbstractInputPort("depth_image", Value(ImageDepth32F()))
        self.DeclareAbstractOutputPort(
            "saved_frames", lambda: Value[object]([]),
            lambda context, output: output.set_value(self.saved_frames(context)),
            prerequisites_of_calc={self.abstract_state_ticket(self._saved_index)})

    def saved_frames(self, context):
        """[(name, image (H, W, 3) uint8)] of the frames kept in ``context``, the detection
        drawn."""
        kept = context.get_abstract_state(self._saved_index).get_value().value
        frames = list(kept.saved)
        last = kept.last
        if last is not None and (not frames or frames[-1][1] is not last[1]):
            frames.append(("last",) + last[1:])
        intrinsics = self._camera.detector.intrinsics
        return [(f"{name}_t{t:06.3f}s".replace(".", "_"),
                 draw_detection(image, detection, intrinsics,
                                label=f"{name} t = {t:.3f} s, {detection.num_markers} markers"))
                for name, image, detection, t in frames]

    def _capture(self, context, state):
        t = context.get_time()
        frames = self._frames(context)
        kept = context.get_abstract_state(self._saved_index).get_value().value
        if not frames:  # A new simulation.
            kept = _NO_SAVED_FRAMES
        frame, image, detection = self._camera.capture(
            t, self._X_WC(context),
            lambda: self._color_port.Eval(context).data,
            (lambda: self._depth_port.Eval(context).data[..., 0]) if self._use_depth else None)
        if self._save and image is not None:
            entry = (None, image, detection, t)
            saved = kept.saved
            if not saved:
                saved += (("first",) + entry[1:],)
            # Usable: a pose and the gate's fewest keypoints (what the gate would accept).
            usable = detection.X_CT is not None and frame.num_valid >= MIN_KEYPOINTS
            if kept.had_pose and not usable and len(saved) <= MAX_SAVED_LOSSES:
                saved += (("loss",) + entry[1:],)
            kept = _SavedFrames(saved=saved, last=entry, had_pose=usable)
        # A new payload each time (never changed in place): Shared.
        state.get_mutable_abstract_state(self._saved_index).set_value(Shared(kept))
        self._store(state, frames, frame, t)


def make_rendered_camera(perception, *, model, seed):
    """The ``RenderedCamera`` of a scenario's ``perception:`` section (``mode: rendered``):
    the section's ``intrinsics``, and of its ``noise`` the depth model, the dropouts and the
    calibration error (``camera.extrinsic_bias``, drawn from ``seed``)."""
    intrinsics, noise = perception.intrinsics, perception.noise
    detector = MarkerDetector(model=model, intrinsics=intrinsics,
                              min_depth_m=perception.min_depth_m,
                              depth_sigma=lambda Z: noise.depth_sigma_m(Z, intrinsics.fx))
    rendered = perception.rendered_config
    return RenderedCamera(detector=detector, seed=seed, frame_rate_hz=perception.frame_rate_hz,
                          latency_s=perception.latency_s, dropout_rate=noise.dropout_rate,
                          exposure_gain=rendered.exposure_gain,
                          image_noise_std=rendered.image_noise_std,
                          X_CCb=extrinsic_bias(noise, seed))


def add_rendered_camera(builder, scenario, *, plant, model_instance, robot_state, target,
                        seed):
    """Adds the renderer, the camera-only scene, the ``RgbdSensor`` ("rgbd_sensor") and the
    ``RenderedCameraPerception`` ("camera") to ``builder``; returns the latter."""
    scene_graph = builder.GetSubsystemByName("scene_graph")
    perception = scenario.perception
    rendered = perception.rendered_config
    scene_graph.AddRenderer(RENDERER_NAME, MakeRenderEngineVtk(render_engine_params(rendered)))
    model = add_rendered_scene(scene_graph, target=target, target_size=scenario.target.size,
                               rendered=rendered, X_WT0=target.motion.pose(0.0))
    camera = make_rendered_camera(perception, model=model, seed=seed)
    camera_frame = plant.GetFrameByName(models.CAMERA_COLOR_FRAME, model_instance)
    sensor = builder.AddNamedSystem("rgbd_sensor", make_rgbd_sensor(
        plant.GetBodyFrameIdOrThrow(camera_frame.body().index()),
        camera_frame.GetFixedPoseInBodyFrame(), camera.detector.intrinsics))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    system = builder.AddNamedSystem(
        "camera",
        RenderedCameraPerception(plant=plant, camera_frame=camera_frame,
                                 model_instance=model_instance, camera=camera,
                                 save_frames=rendered.save_frames,
                                 use_depth=rendered.depth_image))
    builder.Connect(robot_state, system.GetInputPort("robot_state"))
    builder.Connect(sensor.color_image_output_port(), system.GetInputPort("color_image"))
    builder.Connect(sensor.depth_image_32F_output_port(), system.GetInputPort("depth_image"))
    return system
