"""The scripted moving target as a Drake system."""

import numpy as np

from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    ProximityProperties,
    Rgba,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class TargetMotionSource(LeafSystem):
    """Plays back a scripted target motion and moves its box in SceneGraph.

    .. pydrake_system::

        name: TargetMotionSource
        output_ports:
        - X_WT
        - keypoints_W
        - geometry_pose

    ``X_WT`` is the target pose (abstract RigidTransform), ``keypoints_W`` its keypoints in
    world stacked as a 3n vector (m), both exact at any time. ``geometry_pose`` drives the
    target's own geometry frame, which has illustration, proximity and perception roles so
    that the target is seen in Meshcat, can be queried for collisions and can be rendered.
    SceneGraph pulls that pose at every plant step, so it is sampled every
    ``geometry_period_s`` (default 10 ms) and held in between.
    """

    def __init__(
        self, *, motion, size, scene_graph, geometry_period_s=0.01, rgba=(0.9, 0.35, 0.1, 1.0)
    ):
        """Registers the target box (``size``: x, y, z extents, m) with ``scene_graph``.

        ``motion`` is a ``dct_drake.target_motion.TargetMotion``.
        """
        super().__init__()
        self._motion = motion
        self._num_keypoints = len(motion.keypoints_W(0.0))
        self._source_id = scene_graph.RegisterSource("target")
        self._frame_id = scene_graph.RegisterFrame(
            self._source_id, GeometryFrame("target")
        )
        geometry = GeometryInstance(RigidTransform(), Box(*size), "target_box")
        geometry.set_illustration_properties(
            MakePhongIllustrationProperties(np.asarray(rgba))
        )
        geometry.set_proximity_properties(ProximityProperties())
        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", Rgba(*rgba))
        geometry.set_perception_properties(perception)
        self._geometry_id = scene_graph.RegisterGeometry(
            self._source_id, self._frame_id, geometry
        )
        self.DeclareAbstractOutputPort(
            "X_WT", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareVectorOutputPort(
            "keypoints_W", 3 * self._num_keypoints, self._calc_keypoints
        )
        # SceneGraph pulls the geometry pose at every plant step: serve it from state (no
        # Python call) and refresh that state every geometry period.
        self._geometry_index = self.DeclareAbstractState(
            Value(self._geometry_poses(0.0))
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            geometry_period_s, 0.0, self._update_geometry_pose
        )
        self.DeclareStateOutputPort("geometry_pose", self._geometry_index)

    @property
    def source_id(self):
        return self._source_id

    @property
    def geometry_id(self):
        return self._geometry_id

    @property
    def motion(self):
        return self._motion

    def _calc_pose(self, context, output):
        output.set_value(self._motion.pose(context.get_time()))

    def _calc_keypoints(self, context, output):
        output.SetFromVector(np.ravel(self._motion.keypoints_W(context.get_time())))

    def _geometry_poses(self, t):
        poses = FramePoseVector()
        poses.set_value(self._frame_id, self._motion.pose(t))
        return poses

    def _update_geometry_pose(self, context, state):
        state.get_mutable_abstract_state(self._geometry_index).set_value(
            self._geometry_poses(context.get_time())
        )
