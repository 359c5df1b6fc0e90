"""A free-flying rendered camera and the marker box, without the arm: for validation.

``MarkerProbe`` renders the work cell's table, the marker box and the camera-only scene of a
``RenderedCameraConfig`` from any camera pose, with the same renderer, sensor and detector as
``perception.mode: rendered``; ``random_views`` draws camera poses that see the box. Used by
``scripts/rendered_pnp_error.py`` and the tests.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from pydrake.geometry import (
    Box,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakeRenderEngineVtk,
    PerceptionProperties,
    ProximityProperties,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from dct_drake.camera import CameraIntrinsics, CameraNoise
from dct_drake.marker_detection import MarkerDetector, RenderedCamera
from dct_drake.rendering import (
    RENDERER_NAME,
    TABLE_TOP,
    add_rendered_scene,
    make_rgbd_sensor,
    render_engine_params,
)


class MarkerProbe:
    """Renders the marker box (``size``, at ``X_WT``) from camera poses ``X_WC`` under the
    lights and scene of ``rendered`` (a ``scenario.RenderedCameraConfig``)."""

    def __init__(self, *, rendered, size=(0.06, 0.06, 0.06), X_WT0=None, intrinsics=None,
                 seed=0, depth_image=False):
        self.intrinsics = intrinsics if intrinsics is not None else CameraIntrinsics()
        size = np.asarray(size, dtype=float)
        X_WT0 = X_WT0 if X_WT0 is not None else RigidTransform([0.6, 0.0, 0.5 * size[2]])
        builder = DiagramBuilder()
        scene_graph = builder.AddSystem(SceneGraph())
        scene_graph.AddRenderer(RENDERER_NAME, MakeRenderEngineVtk(render_engine_params(rendered)))
        source = scene_graph.RegisterSource("probe")
        self._source = source
        self._frame_T = scene_graph.RegisterFrame(source, GeometryFrame("target"))
        self._frame_C = scene_graph.RegisterFrame(source, GeometryFrame("camera"))
        box = GeometryInstance(RigidTransform(), Box(*size), "target_box")
        box.set_proximity_properties(ProximityProperties())
        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", Rgba(0.9, 0.35, 0.1, 1.0))
        box.set_perception_properties(perception)
        box_id = scene_graph.RegisterGeometry(source, self._frame_T, box)
        (cx, cy), (sx, sy) = TABLE_TOP
        table = GeometryInstance(RigidTransform([cx, cy, -0.025]), Box(sx, sy, 0.05), "table")
        table_look = PerceptionProperties()
        table_look.AddProperty("phong", "diffuse", Rgba(0.55, 0.42, 0.30, 1.0))
        table.set_perception_properties(table_look)
        scene_graph.RegisterAnchoredGeometry(source, table)
        target = SimpleNamespace(geometry_id=box_id, source_id=source)
        self.model = add_rendered_scene(scene_graph, target=target, target_size=size,
                                        rendered=rendered, X_WT0=X_WT0)
        sensor = builder.AddSystem(make_rgbd_sensor(self._frame_C, RigidTransform(),
                                                    self.intrinsics))
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._scene_graph, self._sensor = scene_graph, sensor
        self._sensor_context = sensor.GetMyContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyMutableContextFromRoot(self._context)
        noise = CameraNoise()
        detector = MarkerDetector(
            model=self.model, intrinsics=self.intrinsics,
            depth_sigma=lambda Z: noise.depth_sigma_m(Z, self.intrinsics.fx))
        self.camera = RenderedCamera(detector=detector, seed=seed, frame_rate_hz=30.0,
                                     latency_s=0.0, exposure_gain=rendered.exposure_gain,
                                     image_noise_std=rendered.image_noise_std)
        self._depth = bool(depth_image)
        self._k = 0

    def render(self, X_WC, X_WT):
        """The rendered colour image (H, W, 4) uint8 from ``X_WC`` of the box at ``X_WT``."""
        poses = FramePoseVector()
        poses.set_value(self._frame_C, X_WC)
        poses.set_value(self._frame_T, X_WT)
        self._scene_graph.get_source_pose_port(self._source).FixValue(self._sg_context, poses)
        return self._sensor.color_image_output_port().Eval(self._sensor_context).data

    def depth(self):
        return self._sensor.depth_image_32F_output_port().Eval(self._sensor_context).data[..., 0]

    def capture(self, X_WC, X_WT):
        """(frame, exposed image, detection) of one view (``RenderedCamera.capture``); each
        call is a new frame index, so its noise is a new draw."""
        t = self._k / self.camera.scheduler.frame_rate_hz
        self._k += 1
        color = self.render(X_WC, X_WT)
        return self.camera.capture(t, X_WC, lambda: color,
                                   self.depth if self._depth else None)


def look_at(p_WC, p_WQ, roll=0.0) -> RigidTransform:
    """Camera pose at ``p_WC`` with +z toward ``p_WQ`` and ``roll`` [rad] about it."""
    z = np.asarray(p_WQ, float) - np.asarray(p_WC, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = RotationMatrix(np.column_stack([x, y, z])) @ RotationMatrix(RollPitchYaw(0, 0, roll))
    return RigidTransform(R, p_WC)


def random_views(n, *, seed=0, size=(0.06, 0.06, 0.06), distance_m=(0.2, 0.45),
                 max_tilt_deg=35.0):
    """``n`` (X_WC, X_WT) pairs with the box in view: the box on the table near (0.6, 0),
    yaw within +-45 deg; the camera 0.2-0.45 m from it, within ``max_tilt_deg`` of straight
    down (on the robot's side, -x), aimed within 3 cm of the box centre, any roll."""
    rng = np.random.default_rng(seed)
    half_h = 0.5 * float(size[2])
    views = []
    for _ in range(n):
        p_WT = np.array([0.6 + rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), half_h])
        X_WT = RigidTransform(RollPitchYaw(0, 0, np.radians(rng.uniform(-45, 45))), p_WT)
        tilt = np.radians(rng.uniform(0, max_tilt_deg))
        heading = np.pi + rng.uniform(-0.8, 0.8)  # from the robot's side
        d = rng.uniform(*distance_m)
        offset = d * np.array([np.sin(tilt) * np.cos(heading), np.sin(tilt) * np.sin(heading),
                               np.cos(tilt)])
        aim = p_WT + np.append(rng.uniform(-0.03, 0.03, 2), 0.0)
        views.append((look_at(p_WT + offset, aim, rng.uniform(-np.pi, np.pi)), X_WT))
    return views


def pose_error(X_est, X_true):
    """(position error [m], rotation angle error [rad]) between two poses."""
    dp = np.linalg.norm(X_est.translation() - X_true.translation())
    angle = (X_est.rotation().inverse() @ X_true.rotation()).ToAngleAxis().angle()
    return float(dp), float(angle)
