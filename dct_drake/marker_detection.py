"""ArUco markers on the target box: their geometry, detection in an image, and the pose.

The numpy/OpenCV core of the rendered camera (``perception.mode: rendered``), usable without a
Diagram: ``BoxMarkerModel`` says where each face's marker lies in the target frame T,
``MarkerDetector.detect`` finds the markers in a colour image (``cv2.aruco.ArucoDetector``,
sub-pixel corner refinement), solves the target pose ``X_CT`` from every visible marker
corner at once, and measures the box corners as keypoints.

Keypoints. The methods consume the 8 box corners (``target_motion.box_corners``) in the
camera frame, labelled as that function orders them. A box corner is not a marker feature
(each marker sits inside its grid cell with a white margin), so the detected marker corners
are mapped to box corners face by face, from the image:

- pixel: the homography from the face's plane to the image, fixed by its detected markers'
  corners (``cv2.findHomography``), applied to the face's 4 corners;
- depth: with a depth image, the face's marker corners back-projected with it (plus the
  stereo depth noise ``camera.CameraNoise`` models) fix an affine map from the face's plane
  to the camera frame, and the box corner's depth is that map's z there; without one, the
  face's own pose from its markers (IPPE, monocular) gives it;
- a face measures only its corners within 1.25 grid cells of a detected marker's corner
  (short extrapolation); a box corner on several such faces takes the face whose markers
  look largest in the image; markers the pose left out as inconsistent (seen nearly
  edge-on) are not used;
- a box corner no detected face measures, in the image and not hidden by the box itself, is
  placed by the pose of the best-seen face alone and the box's edge lengths (the corners
  "across" that face: at the grasp, the far side's bottom corners, on a side face seen
  edge-on whose markers cannot be read);
- each corner is back-projected from its pixel and depth, as ``camera.SimulatedCamera`` does
  with its keypoints.

A box corner is valid when measured so and inside the image (at ``min_depth_m`` or more); it
is a PnP inlier when the joint pose reprojects it within ``consistency_px``.

Frames follow OpenCV and Drake's ``RgbdSensor``: camera +z forward, +x right, +y down.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import cv2
import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.camera import CameraIntrinsics, Frame, back_project, believed_camera_pose
from dct_drake.target_motion import box_corners

ARUCO_DICTIONARY = cv2.aruco.DICT_4X4_100
"""Dictionary of the target's markers: 4x4 bits, 100 ids (6 faces x up to 4 x 4 markers);
4 data cells plus a 1-cell black border on each side make a marker 6 cells wide."""

# Faces of the box: outward normal n and in-face axes (a, b) with a x b = n, so a marker
# image drawn with +x along a and -y (image up) along b reads correctly from outside.
_FACES = (
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    ((-1, 0, 0), (0, -1, 0), (0, 0, 1)),
    ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (1, 0, 0), (0, -1, 0)),
)
FACE_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
MARKER_CONSISTENCY_PX = 1.5
"""RMS reprojection error [px] of one marker under the joint pose beyond which (and beyond 3
times the median marker's) that marker is left out of the pose (``_solve_pose``)."""
# ArUco's corner order in the marker image: top-left, top-right, bottom-right, bottom-left,
# as signs along the face axes (a right, b up).
_CORNER_SIGNS = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]], dtype=float)


@dataclass(frozen=True, kw_only=True, eq=False)
class BoxMarkerModel:
    """A grid of ArUco markers on each of the 6 faces of the target box.

    ``size`` (3,) are the box's edge lengths [m]. Each face is split into ``grid`` x
    ``grid`` cells, each holding one square marker of side ``marker_fraction`` times the
    cell's shorter edge, centred in it. Marker ids run from ``first_id`` face by face in
    ``FACE_NAMES`` order, row by row from the face's top-left (a left, b up). Several markers
    per face keep the target measurable when the wrist camera, close at the grasp, sees only
    part of the top face (with one marker per face, or 2 x 2, the mixed-disturbance trial lost
    the target in the last centimetres).
    """

    size: np.ndarray
    marker_fraction: float = 0.8
    grid: int = 3
    first_id: int = 0

    def __post_init__(self):
        size = np.asarray(self.size, dtype=float).reshape(3)
        if not (np.all(np.isfinite(size)) and np.all(size > 0)):
            raise ValueError(f"BoxMarkerModel.size: must be 3 positive lengths, got {size}")
        if not 0.1 <= self.marker_fraction <= 0.95:
            raise ValueError("BoxMarkerModel.marker_fraction: must be in [0.1, 0.95], got "
                             f"{self.marker_fraction!r}")
        if self.grid not in (1, 2, 3, 4):
            raise ValueError(f"BoxMarkerModel.grid: must be 1..4, got {self.grid!r}")
        object.__setattr__(self, "size", size)

    @property
    def num_markers(self) -> int:
        return 6 * self.grid * self.grid

    @property
    def ids(self) -> np.ndarray:
        """(N,) the marker ids; marker i is on face ``i // grid**2``."""
        return self.first_id + np.arange(self.num_markers)

    def face_of(self, i) -> int:
        return int(i) // (self.grid * self.grid)

    def face_frame(self, f):
        """(centre (3,), n, a, b) of face f in T [m]."""
        n, a, b = (np.asarray(v, dtype=float) for v in _FACES[f])
        return 0.5 * self.size * n, n, a, b

    def face_extent(self, f):
        """(width along a, height along b) of face f [m]."""
        _, _, a, b = self.face_frame(f)
        return float(np.abs(a) @ self.size), float(np.abs(b) @ self.size)

    def marker_side_m(self, i) -> float:
        w, h = self.face_extent(self.face_of(i))
        return self.marker_fraction * min(w, h) / self.grid

    def marker_centre_face(self, i) -> np.ndarray:
        """(2,) centre of marker i in its face's coordinates (a, b) [m]."""
        g = self.grid
        row, col = divmod(int(i) % (g * g), g)
        w, h = self.face_extent(self.face_of(i))
        return np.array([(col + 0.5) / g * w - 0.5 * w, 0.5 * h - (row + 0.5) / g * h])

    def marker_corners_face(self, i) -> np.ndarray:
        """(4, 2) corners of marker i in its face's coordinates (a, b) [m], ArUco order."""
        return self.marker_centre_face(i) + 0.5 * self.marker_side_m(i) * _CORNER_SIGNS

    def box_corners_face(self, f) -> np.ndarray:
        """(4, 2) face coordinates [m] of face f's corners (the box corners on it)."""
        w, h = self.face_extent(f)
        return 0.5 * np.array([w, h]) * _CORNER_SIGNS

    def to_target(self, f, ab) -> np.ndarray:
        """Face-f coordinates (k, 2) to target-frame points (k, 3) [m]."""
        c, _, a, b = self.face_frame(f)
        ab = np.asarray(ab, dtype=float).reshape(-1, 2)
        return c + ab[:, :1] * a + ab[:, 1:] * b

    @property
    def p_TM(self) -> np.ndarray:
        """(N, 4, 3) every marker's corners in T [m], ArUco order."""
        return np.stack([self.to_target(self.face_of(i), self.marker_corners_face(i))
                         for i in range(self.num_markers)])

    @property
    def p_TK(self) -> np.ndarray:
        """(8, 3) the box corners, the methods' keypoints (``box_corners`` order)."""
        return box_corners(self.size)

    def box_corner_index(self, f) -> np.ndarray:
        """(4,) index into ``p_TK`` of each of face f's corners (``box_corners_face``)."""
        p = self.to_target(f, self.box_corners_face(f))
        return np.array([int(np.argmin(np.linalg.norm(self.p_TK - q, axis=1))) for q in p])


@dataclass(frozen=True, kw_only=True, eq=False)
class MarkerDetection:
    """What one image gave: the markers found, the pose, and the box-corner keypoints."""

    markers: np.ndarray
    """(m,) index (into ``BoxMarkerModel.ids``) of each detected box marker."""
    corners_uv: np.ndarray
    """(m, 4, 2) its refined corners [px], ArUco order."""
    used: np.ndarray
    """(m,) True for the markers the pose and the keypoints use (see ``_solve_pose``)."""
    faces: np.ndarray
    """Faces with at least one used marker, sorted."""
    X_CT: RigidTransform | None
    """Target pose from PnP over the used markers' corners, or None."""
    reprojection_rms_px: float
    """RMS reprojection error of X_CT over the used corners [px] (NaN without a pose)."""
    uv: np.ndarray
    """(8, 2) box-corner pixels [px], NaN where unmeasured."""
    depth: np.ndarray
    """(8,) box-corner depths (camera z) [m], NaN where unmeasured."""
    p_CK: np.ndarray
    """(8, 3) box corners in the camera frame [m], NaN where unmeasured."""
    keypoint_valid: np.ndarray
    """(8,) True where the box corner was measured."""
    pnp_inliers: np.ndarray | None
    """(8,) valid keypoints the pose reprojects within ``consistency_px``; None without a
    pose."""
    rejected_uv: tuple = ()
    """Candidate quads the detector rejected (for drawing)."""

    @property
    def num_markers(self) -> int:
        return len(self.markers)


class MarkerDetector:
    """Detects the box's markers in a colour image and measures pose and keypoints.

    ``depth_sigma`` (Z [m] -> std [m]) adds stereo depth noise to the depth read at each
    marker corner (the rendered depth image is exact); None adds none.
    """

    def __init__(self, *, model: BoxMarkerModel, intrinsics: CameraIntrinsics,
                 min_depth_m: float = 0.07, consistency_px: float = 3.0, depth_sigma=None):
        self.model = model
        self.intrinsics = intrinsics
        self.min_depth_m = float(min_depth_m)
        self.consistency_px = float(consistency_px)
        self.depth_sigma = depth_sigma
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY), parameters)
        self._index_of_id = {int(i): k for k, i in enumerate(model.ids)}
        self._p_TM = model.p_TM
        self._face = np.array([model.face_of(k) for k in range(model.num_markers)], dtype=int)
        self._ab = np.stack([model.marker_corners_face(k) for k in range(model.num_markers)])
        self._box_index = [model.box_corner_index(f) for f in range(6)]

    def detect(self, rgb, depth=None, *, rng=None) -> MarkerDetection:
        """Measures the target in ``rgb`` (H, W, 3) uint8; ``depth`` (H, W) [m] (inf or NaN
        where nothing was seen) gives the keypoints' depth; ``rng`` draws the depth noise."""
        grey = cv2.cvtColor(np.ascontiguousarray(rgb[..., :3]), cv2.COLOR_RGB2GRAY)
        corners, ids, rejected = self._detector.detectMarkers(grey)
        markers, quads = [], []
        if ids is not None:
            for quad, marker_id in zip(corners, ids.reshape(-1)):
                k = self._index_of_id.get(int(marker_id))
                if k is not None and k not in markers:  # Other ids are clutter.
                    markers.append(k)
                    quads.append(quad.reshape(4, 2).astype(float))
        markers = np.array(markers, dtype=int)
        quads = np.array(quads, dtype=float).reshape(-1, 4, 2)
        X_CT, rms, used = self._solve_pose(markers, quads)
        # Keypoints from the markers the pose kept (an edge-on face's would be off too).
        uv, z, valid = self._keypoints(markers[used], quads[used], depth, rng)
        p_CK = np.full((8, 3), np.nan)
        if np.any(valid):
            p_CK[valid] = back_project(self.intrinsics, uv[valid], z[valid])
        inliers = None
        if X_CT is not None:
            p = X_CT.multiply(self.model.p_TK.T).T
            reproj, _ = cv2.projectPoints(p.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                          self.intrinsics.K, None)
            error = np.linalg.norm(reproj.reshape(-1, 2) - uv, axis=1)
            inliers = valid & (error <= self.consistency_px)
        return MarkerDetection(
            markers=markers, corners_uv=quads, used=used,
            faces=np.unique(self._face[markers[used]]), X_CT=X_CT, reprojection_rms_px=rms,
            uv=uv, depth=z, p_CK=p_CK, keypoint_valid=valid, pnp_inliers=inliers,
            rejected_uv=tuple(r.reshape(4, 2) for r in rejected))

    def _solve_pose(self, markers, quads):
        """PnP over every detected marker; the marker that the joint pose reprojects worst, if
        worse than ``MARKER_CONSISTENCY_PX`` (RMS) and 3x the median marker, is dropped and
        the pose solved again: a
        face seen edge-on has corners off by pixels (measured: 1.4-2.9 px at 70 deg against
        0.3 px on the face seen square-on), which would drag the joint pose by millimetres."""
        keep = np.ones(len(markers), dtype=bool)
        while True:
            X_CT, rms, per_marker = self._solve_pose_once(markers[keep], quads[keep])
            limit = max(MARKER_CONSISTENCY_PX, 3.0 * float(np.median(per_marker))
                        if per_marker is not None else 0.0)
            if X_CT is None or keep.sum() <= 1 or per_marker.max() <= limit:
                return X_CT, rms, keep if X_CT is not None else np.zeros_like(keep)
            keep[np.flatnonzero(keep)[int(np.argmax(per_marker))]] = False

    def _solve_pose_once(self, markers, quads):
        if len(markers) == 0:
            return None, math.nan, None
        K = self.intrinsics.K
        obj = self._p_TM[markers].reshape(-1, 1, 3)
        img = quads.reshape(-1, 1, 2)
        faces = np.unique(self._face[markers])
        if len(faces) == 1:
            # Coplanar corners: IPPE (IPPE_SQUARE for one marker) in the face's frame F
            # (origin at the face centre, axes a, b, n), then X_CT = X_CF X_FT.
            c, n, a, b = self.model.face_frame(faces[0])
            square = np.column_stack([self._ab[markers].reshape(-1, 2),
                                      np.zeros(4 * len(markers))])
            flags = cv2.SOLVEPNP_IPPE_SQUARE if len(markers) == 1 else cv2.SOLVEPNP_IPPE
            if len(markers) == 1:
                # IPPE_SQUARE wants the square centred at the origin.
                centre = self.model.marker_centre_face(markers[0])
                square[:, :2] -= centre
            ok, rvec, tvec = cv2.solvePnP(square.reshape(-1, 1, 3), img, K, None, flags=flags)
            if not ok:
                return None, math.nan, None
            R_CF, _ = cv2.Rodrigues(rvec)
            X_CF = RigidTransform(RotationMatrix(R_CF), tvec.reshape(3))
            if len(markers) == 1:
                X_CF = X_CF.multiply(RigidTransform(-np.append(centre, 0.0)))
            X_TF = RigidTransform(RotationMatrix(np.column_stack([a, b, n])), c)
            X_CT = X_CF.multiply(X_TF.inverse())
            rvec, _ = cv2.Rodrigues(X_CT.rotation().matrix())
            tvec = X_CT.translation().reshape(3, 1).copy()
        else:
            # Corners of several faces are not coplanar: SQPnP is globally optimal.
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_SQPNP)
            if not ok:
                return None, math.nan, None
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
        reproj, _ = cv2.projectPoints(obj, rvec, tvec, K, None)
        squared = np.sum(np.square(reproj - img), axis=-1).reshape(-1, 4)
        rms = float(np.sqrt(np.mean(squared)))
        R_CT, _ = cv2.Rodrigues(rvec)
        X_CT = RigidTransform(RotationMatrix(R_CT), np.asarray(tvec, dtype=float).reshape(3))
        if X_CT.translation()[2] <= 0:
            return None, math.nan, None
        return X_CT, rms, np.sqrt(np.mean(squared, axis=1))

    def _face_plane_pose(self, ab, uv):
        """(R_CF, p_CF) of a face's plane frame from its markers' corners ``ab`` (k, 2, in the
        face's plane) seen at ``uv`` (k, 2): IPPE, a monocular estimate from that face alone;
        None when it fails."""
        plane = np.column_stack([ab, np.zeros(len(ab))])
        ok, rvec, tvec = cv2.solvePnP(plane.reshape(-1, 1, 3), uv.reshape(-1, 1, 2),
                                      self.intrinsics.K, None, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return None
        return cv2.Rodrigues(rvec)[0], tvec.reshape(3)

    def _face_depths(self, ab, uv, ab_box):
        """Without a depth image: the depths of a face's box corners ``ab_box`` (4, 2) from
        the face's own pose (a monocular estimate of the face's plane)."""
        pose = self._face_plane_pose(ab, uv)
        if pose is None:
            return None
        R_CF, p_CF = pose
        p_CB = (R_CF @ np.column_stack([ab_box, np.zeros(4)]).T).T + p_CF
        return p_CB[:, 2]

    def _face_pose(self, f, ab, uv):
        """X_CT from face f's own markers, or None, for ``_across``."""
        pose = self._face_plane_pose(ab, uv)
        if pose is None:
            return None
        R_CF, p_CF = pose
        c, n, a, b = self.model.face_frame(f)
        X_TF = RigidTransform(RotationMatrix(np.column_stack([a, b, n])), c)
        return RigidTransform(RotationMatrix(R_CF), p_CF).multiply(X_TF.inverse())

    def _across(self, f, ab, uv):
        """Box corners across face f (the opposite face's 4), placed by f's own pose and the
        box's edge lengths: (index (k,), uv (k, 2), z (k,)) of those that are in the image
        and not hidden by the box itself (a face next to them turned to the camera)."""
        X_CT = self._face_pose(f, ab, uv)
        if X_CT is None:
            return np.zeros(0, dtype=int), np.zeros((0, 2)), np.zeros(0)
        p_TC = X_CT.inverse().translation()
        half = 0.5 * self.model.size
        front = [n @ (p_TC - half * n) > 0 for n in (np.asarray(v[0], float) for v in _FACES)]
        p_TK = self.model.p_TK
        index = np.setdiff1d(np.arange(8), self._box_index[f])
        seen = [any(front[g] for g in range(6)
                    if np.sign(p_TK[k]) @ np.asarray(_FACES[g][0], float) > 0) for k in index]
        index = index[np.array(seen, dtype=bool)]
        p_CK = X_CT.multiply(p_TK[index].T).T
        uv_K, _ = cv2.projectPoints(p_CK.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                    self.intrinsics.K, None)
        return index, uv_K.reshape(-1, 2), p_CK[:, 2]

    def _keypoints(self, markers, quads, depth, rng):
        """Box-corner pixels and depths from each face with detected markers (see module
        docstring): one homography and one plane per face, over all its markers' corners."""
        best_area, uv_best, z_best = np.zeros(8), np.full((8, 2), np.nan), np.full(8, np.nan)
        across = []
        W, H = self.intrinsics.width, self.intrinsics.height
        faces = self._face[markers]
        for f in np.unique(faces):
            ab = self._ab[markers[faces == f]].reshape(-1, 2)
            uv = quads[faces == f].reshape(-1, 2)
            ab_box = self.model.box_corners_face(f)
            # A face measures only its corners within 1.25 grid cells of one of its detected
            # markers' corners: farther, the homography extrapolates (measured: 28 px off
            # from one marker seen at 70 deg, two cells away).
            w, h = self.model.face_extent(f)
            reach = 1.25 * min(w, h) / self.model.grid
            near = np.linalg.norm(ab_box[:, None] - ab[None], axis=-1).min(axis=1) <= reach
            area = sum(cv2.contourArea(q.astype(np.float32)) for q in quads[faces == f])
            homography, _ = cv2.findHomography(ab, uv, 0)
            if homography is None:
                continue
            uv_box = cv2.perspectiveTransform(ab_box.reshape(-1, 1, 2), homography).reshape(-1, 2)
            if depth is None:
                z_box = self._face_depths(ab, uv, ab_box)
                if z_box is None:
                    continue
            else:
                cols = np.clip(np.round(uv[:, 0]).astype(int), 0, W - 1)
                rows = np.clip(np.round(uv[:, 1]).astype(int), 0, H - 1)
                d = np.asarray(depth, dtype=float)[rows, cols].reshape(-1)
                if not np.all(np.isfinite(d) & (d > 0)):
                    continue
                if self.depth_sigma is not None and rng is not None:
                    d = d + rng.standard_normal(len(d)) * self.depth_sigma(d)
                P = back_project(self.intrinsics, uv, d)
                # The affine map (a, b) -> P of the face's plane, from its marker corners.
                design = np.column_stack([ab, np.ones(len(ab))])
                M, *_ = np.linalg.lstsq(design, P, rcond=None)
                z_box = (np.column_stack([ab_box, np.ones(4)]) @ M)[:, 2]
            # A corner on several faces takes the face whose markers look largest in the
            # image (closest and most square-on: the best-conditioned homography).
            for j, i in enumerate(self._box_index[f]):
                if near[j] and area > best_area[i]:
                    best_area[i], uv_best[i], z_best[i] = area, uv_box[j], z_box[j]
            across.append((area, f, ab, uv))
        # Corners no face measured: across the edges of the best-seen face (largest markers),
        # from its own pose. At the grasp the camera sees the top face cut by the image edge
        # and the side face toward it edge-on (no marker readable there): the far side's
        # bottom corners are in view but on no detected face.
        for area, f, ab, uv in sorted(across, key=lambda entry: -entry[0])[:1]:
            for i, uv_i, z_i in zip(*self._across(f, ab, uv)):
                if best_area[i] == 0:
                    best_area[i], uv_best[i], z_best[i] = -area, uv_i, z_i
        valid = best_area != 0
        uv, z = uv_best, z_best
        valid &= ((uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
                  & (z >= self.min_depth_m)) if np.any(valid) else valid
        uv[~valid] = np.nan
        z[~valid] = np.nan
        return uv, z, valid


def draw_detection(rgb, detection: MarkerDetection, intrinsics: CameraIntrinsics,
                   *, label: str = "") -> np.ndarray:
    """A copy of ``rgb`` (H, W, 3) with the detected markers, keypoints and pose axes drawn."""
    image = cv2.cvtColor(np.ascontiguousarray(rgb[..., :3]), cv2.COLOR_RGB2BGR)
    for quad in detection.rejected_uv:
        cv2.polylines(image, [np.round(quad).astype(np.int32)], True, (120, 120, 120), 1)
    if detection.num_markers:
        ids = np.array([[k] for k in detection.markers], dtype=np.int32)
        cv2.aruco.drawDetectedMarkers(image, [q.reshape(1, 4, 2).astype(np.float32)
                                              for q in detection.corners_uv], ids)
    for i in np.flatnonzero(detection.keypoint_valid):
        u, v = detection.uv[i]
        inlier = detection.pnp_inliers is not None and detection.pnp_inliers[i]
        cv2.circle(image, (int(round(u)), int(round(v))), 4,
                   (0, 220, 0) if inlier else (0, 0, 255), -1)
    if detection.X_CT is not None:
        rvec, _ = cv2.Rodrigues(detection.X_CT.rotation().matrix())
        cv2.drawFrameAxes(image, intrinsics.K, None, rvec, detection.X_CT.translation(), 0.04)
    if label:
        cv2.rectangle(image, (0, 0), (12 + 10 * len(label), 28), (255, 255, 255), -1)
        cv2.putText(image, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


class RenderedCamera:
    """Frames of the rendered wrist camera from its images (the analytic camera's ``Frame``).

    Per capture instant k: whether the frame is dropped (the first draw of the same per-frame
    generator ``camera.SimulatedCamera`` uses, so both cameras drop the same frames for a
    seed), the sensor's exposure (``rendering.expose``: read noise, gain, clipping), then
    ``MarkerDetector.detect``. Timing (frame index, delivery after the latency) is
    ``camera.FrameScheduler``'s. ``image`` callables are only called for frames not dropped.
    The frames carry the camera pose the perception believes, with the calibration error
    ``X_CCb`` (``camera.extrinsic_bias``; None: none), as the analytic camera's do.
    """

    def __init__(self, *, detector: MarkerDetector, seed: int, frame_rate_hz: float,
                 latency_s: float, dropout_rate: float = 0.0, exposure_gain: float = 1.0,
                 image_noise_std: float = 0.0, X_CCb=None):
        from dct_drake.camera import FrameScheduler

        self.detector = detector
        self.seed = int(seed)
        self.X_CCb = X_CCb
        self.dropout_rate = float(dropout_rate)
        self.exposure_gain = float(exposure_gain)
        self.image_noise_std = float(image_noise_std)
        self.scheduler = FrameScheduler(frame_rate_hz=frame_rate_hz, latency_s=latency_s)

    def rng(self, k: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(entropy=self.seed, spawn_key=(k,)))

    def capture(self, t, X_WC, color, depth=None):
        """The frame captured at t [s] from the true camera pose ``X_WC`` (the frame carries
        the believed one); ``color`` () -> (H, W, 3|4) uint8 and ``depth`` () -> (H, W) [m]
        give the rendered images. Returns ``(frame, image, detection)``: the exposed image and
        the ``MarkerDetection`` are None when the frame was dropped."""
        X_WC = believed_camera_pose(X_WC, self.X_CCb)
        k = self.scheduler.frame_index(t)
        rng = self.rng(k)
        dropped = rng.random() < self.dropout_rate
        t_delivery = self.scheduler.delivery_time(float(t))
        if dropped:
            nan = np.full((8, 2), np.nan)
            frame = Frame(index=k, t_capture=float(t), t_delivery=t_delivery, valid=False,
                          uv=nan, depth=np.full(8, np.nan), p_CK=np.full((8, 3), np.nan),
                          keypoint_valid=np.zeros(8, dtype=bool), X_WC=X_WC)
            return frame, None, None
        image = expose(color(), gain=self.exposure_gain, noise_std=self.image_noise_std,
                       rng=rng)
        detection = self.detector.detect(image, None if depth is None else depth(), rng=rng)
        frame = Frame(index=k, t_capture=float(t), t_delivery=t_delivery, valid=True,
                      uv=detection.uv, depth=detection.depth, p_CK=detection.p_CK,
                      keypoint_valid=detection.keypoint_valid, X_CT=detection.X_CT,
                      pnp_inliers=detection.pnp_inliers,
                      reprojection_rms_px=detection.reprojection_rms_px, X_WC=X_WC)
        return frame, image, detection


def expose(rgb, *, gain=1.0, noise_std=0.0, rng=None) -> np.ndarray:
    """The sensor's image from the rendered one (H, W, 3) uint8: Gaussian read noise of
    ``noise_std`` grey levels, then the exposure ``gain``, then clipping to 8 bits (a gain
    above 1 saturates bright faces; below 1 darkens, and noise then dominates)."""
    rgb = np.asarray(rgb)
    image = cv2.cvtColor(rgb, cv2.COLOR_RGBA2RGB) if rgb.shape[-1] == 4 else rgb.copy()
    if gain == 1.0 and (noise_std == 0.0 or rng is None):
        return image
    x = image.astype(np.float32)
    if noise_std > 0 and rng is not None:
        # One noise value per pixel, shared by its 3 channels, from OpenCV's generator seeded
        # by ``rng`` (numpy's normals for the full image cost 6x more at 640x480): still a
        # function of the frame's seed only.
        cv2.setRNGSeed(int(rng.integers(2**31 - 1)))
        noise = np.empty(x.shape[:2], np.float32)
        cv2.randn(noise, 0.0, float(noise_std))
        x += noise[..., None]
    x *= np.float32(gain)
    return np.clip(x, 0, 255, out=x).astype(np.uint8)
