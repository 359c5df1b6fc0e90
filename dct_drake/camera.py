"""A simulated RealSense-class wrist camera that measures target keypoints (numpy + OpenCV).

The camera frame C follows Drake's ``RgbdSensor`` (and OpenCV's) convention: +z forward
(optical axis), +x right, +y down in the image. So a pose that ``cv2.solvePnP`` returns is
directly Drake's ``X_CT``.

What is modelled, per frame: Gaussian pixel noise on each keypoint, stereo depth noise that grows
with the square of range (``sigma_Z = s Z^2 / (f B)``, the D400 RMS model), per-keypoint gross
outliers, whole-frame dropout, a frame rate and a delivery latency. Per trial: a hand-eye
calibration error (``extrinsic_bias``), the camera pose the perception believes off the true
one by a fixed rigid transform. Depth is taken as aligned to the colour image (as the
RealSense SDK's aligned depth stream provides), so a keypoint's depth is its camera-frame z.
No image is rendered: keypoints are projected geometrically, which is what a perfect detector
would report before noise.

Two detector profiles: ``marker`` (the model above: white pixel noise, a fiducial-like
detector) and ``learned_keypoints`` (``LearnedKeypointNoise``: a learned keypoint detector's
larger, time-correlated errors, per-frame confidence, keypoint misses and label swaps).

Every frame's noise is drawn from a generator seeded by ``(seed, frame index)``, so a trial
replays bit-identically no matter how many other frames or cameras ran before it; the
calibration error from one of its own (``EXTRINSIC_BIAS_SPAWN_KEY``), drawn once. The learned
profile's AR(1) error also carries the previous frame's error (held in the previous ``Frame``),
so it replays identically for the same sequence of frames.

The parameter dataclasses (``CameraIntrinsics``, ``CameraNoise``, ``LearnedKeypointNoise``) are
also the scenario's ``perception.intrinsics``, ``perception.noise`` and
``perception.learned_keypoints`` sections: mutable and keyword-only, as Drake's
``yaml_load_typed`` needs, with their value ranges as rows beside them (``*_RANGES``), which
both their ``__post_init__`` and the scenario loader check.
"""

from collections import deque
from dataclasses import dataclass
import math
import typing

import cv2
import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from dct_drake.validation import Bound, Rule, check_component, show


def _require(condition, cls, field_name, problem):
    if not condition:
        raise ValueError(f"{cls}.{field_name}: {problem}")


CAMERA_INTRINSICS_RANGES = (
    Bound("width", 16, 8192, "px", integer=True, why="an image sensor"),
    Bound("height", 16, 8192, "px", integer=True),
    Bound("fx", 1.0, 1e5, "px"),
    Bound("fy", 1.0, 1e5, "px"),
    Bound("cx", 0.0, lambda c: c.width, "px", doc="[0, width] px",
          why="the principal point is on the image"),
    Bound("cy", 0.0, lambda c: c.height, "px", doc="[0, height] px"),
)
"""The ranges of ``CameraIntrinsics`` (``perception.intrinsics`` of a scenario)."""


@dataclass(kw_only=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the colour stream, no distortion (ranges:
    ``CAMERA_INTRINSICS_RANGES``).

    Defaults: Kinova Gen3 vision module, 640x480 colour, Kinova's default calibration.
    """

    width: int = 640
    """Image width (px)."""
    height: int = 480
    """Image height (px)."""
    fx: float = 653.68
    """Focal length along the image x axis (px)."""
    fy: float = 651.86
    """Focal length along the image y axis (px)."""
    cx: float = 311.75
    """Principal point, image x (px)."""
    cy: float = 232.40
    """Principal point, image y (px)."""

    def __post_init__(self):
        check_component(self, CAMERA_INTRINSICS_RANGES)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx],
                         [0.0, self.fy, self.cy],
                         [0.0, 0.0, 1.0]])


def _check_depth_focal(noise):
    f = noise.depth_focal_px
    if f is None:
        return None
    if isinstance(f, bool) or not isinstance(f, (int, float, np.number)) or not (
            math.isfinite(f) and 1.0 <= f <= 1e5):
        return "depth_focal_px", (f"{show(f)} is out of range; allowed [1, 100000] px or null "
                                  "(the colour stream's fx)")
    return None


CAMERA_NOISE_RANGES = (
    Bound("pixel_sigma_px", 0.0, 20.0, "px", why="noise, not a different image"),
    Bound("depth_subpixel_px", 0.0, 10.0, "px", why="0: exact depth"),
    Bound("depth_baseline_m", 0.0, 1.0, "m", lo_open=True),
    Rule("depth_focal_px", _check_depth_focal, "[1, 100000] px, or null (the colour fx)",
         "the depth model's focal length"),
    Bound("dropout_rate", 0.0, 0.9, why="a probability; above 0.9 hardly a frame arrives"),
    Bound("outlier_rate", 0.0, 0.5, why="RANSAC PnP needs a majority of inliers"),
    Bound("outlier_px", 0.0, 1000.0, "px"),
    Bound("extrinsic_bias_position_m", 0.0, 0.05, "m", optional=True,
          why="a hand-eye calibration off by millimetres; 0 or null: exact"),
    Bound("extrinsic_bias_angle_rad", 0.0, 0.2, "rad", optional=True,
          why="a hand-eye calibration off by degrees (0.2 rad is 11 deg); 0 or null: exact"),
)
"""The ranges of ``CameraNoise`` (``perception.noise`` of a scenario)."""


@dataclass(kw_only=True)
class CameraNoise:
    """Measurement noise of the keypoint detector and the stereo depth (ranges:
    ``CAMERA_NOISE_RANGES``)."""

    pixel_sigma_px: float = 0.5
    """Standard deviation of each pixel coordinate (px)."""
    depth_subpixel_px: float = 0.08
    """Stereo subpixel disparity error s (px) of ``sigma_Z = s Z^2 / (f B)``."""
    depth_baseline_m: float = 0.050
    """Stereo baseline B (m) (D435: 50 mm)."""
    depth_focal_px: typing.Optional[float] = None
    """Focal length f (px) of the depth model; None uses the colour intrinsics' fx."""
    dropout_rate: float = 0.0
    """Probability that a whole frame is lost (no measurement)."""
    outlier_rate: float = 0.0
    """Probability that a keypoint is a gross outlier; above 0 PnP runs RANSAC."""
    outlier_px: float = 40.0
    """Pixel displacement of an outlier, in a uniformly random direction (px)."""
    extrinsic_bias_position_m: typing.Optional[float] = None
    """Hand-eye calibration error, translation: how far (m) the camera origin the perception
    believes is from the true one, in a direction drawn once per trial (``extrinsic_bias``).
    None, the default, is 0: no error, and not written to a scenario's dump, so that the
    digests of the scenarios (which key the stored sweep trials) stay as they were."""
    extrinsic_bias_angle_rad: typing.Optional[float] = None
    """Hand-eye calibration error, rotation: the angle (rad) between the believed and the
    true camera frames, about an axis drawn once per trial; None, the default, is 0."""

    def __post_init__(self):
        check_component(self, CAMERA_NOISE_RANGES)

    def depth_sigma_m(self, Z, focal_px):
        """RMS depth error [m] at range ``Z`` [m]: ``s Z^2 / (f B)``."""
        f = self.depth_focal_px if self.depth_focal_px is not None else focal_px
        return self.depth_subpixel_px * np.square(Z) / (f * self.depth_baseline_m)


EXTRINSIC_BIAS_SPAWN_KEY = (0xCA11B, 0)
"""Spawn key of the calibration error's random stream: two entries, so it never equals a
frame's one-entry key, and not the target's or the obstacles' (``target_motion``,
``obstacles``)."""


def extrinsic_bias(noise: CameraNoise, seed: int) -> RigidTransform | None:
    """``X_CCb``: the camera frame Cb the perception believes, in the true camera frame C.

    A real wrist camera's hand-eye calibration ``X_EC`` is off by a few mm and a degree, the
    same error all trial: the perception composes its measurements into the world with
    ``X_WCb = X_WE X_EC X_CCb`` while the image comes from C. The translation has length
    ``noise.extrinsic_bias_position_m`` (m) and the rotation angle
    ``noise.extrinsic_bias_angle_rad`` (rad), along a direction and about an axis uniform on
    the sphere, drawn from ``seed`` by a generator of their own (``EXTRINSIC_BIAS_SPAWN_KEY``),
    so the frames' draws do not change. None (no error) when both are 0 or None.
    """
    position_m = noise.extrinsic_bias_position_m or 0.0
    angle_rad = noise.extrinsic_bias_angle_rad or 0.0
    if position_m == 0 and angle_rad == 0:
        return None
    rng = np.random.default_rng(
        np.random.SeedSequence(entropy=int(seed), spawn_key=EXTRINSIC_BIAS_SPAWN_KEY))
    # A fixed draw layout: the direction, then the axis, whatever the magnitudes.
    direction, axis = rng.standard_normal((2, 3))
    direction /= np.linalg.norm(direction)
    axis /= np.linalg.norm(axis)
    return RigidTransform(AngleAxis(angle_rad, axis), position_m * direction)


def believed_camera_pose(X_WC: RigidTransform, X_CCb: RigidTransform | None) -> RigidTransform:
    """``X_WCb = X_WC X_CCb``, the camera pose the perception composes its measurements with
    (``extrinsic_bias``); ``X_WC`` itself when there is no calibration error."""
    return X_WC if X_CCb is None else X_WC.multiply(X_CCb)


LEARNED_KEYPOINT_NOISE_RANGES = (
    Bound("sigma_px", 0.0, 50.0, "px", why="keypoint error, per image axis"),
    Bound("correlation", 0.0, 1.0, hi_open=True,
          why="an AR(1) coefficient; 1 would never decorrelate"),
    Bound("miss_rate", 0.0, 0.9, why="a probability; above 0.9 hardly a keypoint is seen"),
    Bound("swap_rate", 0.0, 1.0, why="a probability per frame"),
    Bound("confidence_a", 0.0, 1e3, lo_open=True, why="Beta shape"),
    Bound("confidence_b", 0.0, 1e3, lo_open=True, why="Beta shape"),
    Bound("min_confidence", 0.0, 1.0, why="a confidence"),
    Bound("ransac_reprojection_px", 0.0, 100.0, "px", lo_open=True,
          why="RANSAC PnP inlier threshold"),
)
"""The ranges of ``LearnedKeypointNoise`` (``perception.learned_keypoints`` of a scenario)."""


@dataclass(kw_only=True)
class LearnedKeypointNoise:
    """Error model of a learned keypoint detector (the ``learned_keypoints`` profile; ranges:
    ``LEARNED_KEYPOINT_NOISE_RANGES``).

    Added on top of ``CameraNoise`` (whose white pixel noise stays as the sensor's). The
    figures, and where they come from (a label says where a figure is our assumption):

    - ``sigma_px = 3.0`` px per image coordinate (radial RMS 4.2 px). COCO-style keypoint
      detectors are scored by OKS = exp(-d^2 / (2 s^2 kappa^2)) (s^2 the object's area,
      kappa = 2 sigma_i, 0.05 for COCO's sharpest keypoints, the eyes); HRNet-W32 (Sun et al.,
      CVPR 2019: 74.4 AP on COCO val, 256x192) and RTMPose-m (Jiang et al., arXiv 2303.07399:
      75.8 AP) reach AP 74-76, i.e. about three quarters of the keypoints within OKS 0.75,
      d <= 0.76 s kappa. For our box at the grasp approach (6 cm edge at 0.25-0.35 m, s about
      130 px) that is d <= 5 px, which a 3 px per-axis Gaussian meets for 75 % of the draws.
      For object keypoints, PVNet (Peng et al., CVPR 2019) reaches a mean reprojection error
      below 5 px (the "2D projection" metric) on 99 % of LINEMOD images, after RANSAC voting
      and PnP over many keypoints: a pose-level error, consistent with a few px per keypoint.
    - ``correlation = 0.8`` between consecutive 30 Hz frames, AR(1): e_k = rho e_(k-1) +
      sqrt(1 - rho^2) sigma w_k (stationary std sigma, correlation time 4.5 frames, 0.15 s).
      Assumption: SmoothNet (Zeng et al., ECCV 2022) documents that detector errors persist
      over consecutive frames (jitter is not white); the value of rho is ours, not measured.
    - ``miss_rate = 0.03`` per keypoint and frame: a keypoint whose heatmap confidence falls
      below the detector's threshold is not reported. Assumption (Ruggero Ronchi & Perona,
      ICCV 2017, name misses as one of the four error types of keypoint detectors, with jitter,
      inversions and swaps; the rate is ours).
    - ``swap_rate = 0.02`` per frame: two keypoints' labels exchanged (a cube's corners look
      alike: the inversion/swap errors of the same taxonomy). Assumption for the rate.
    - ``confidence_a, confidence_b = 8, 2`` and ``min_confidence = 0.5``: the per-frame
      detection confidence is Beta(8, 2) distributed (mean 0.8); a frame below 0.5 (2 % of
      them) reports no detection. Assumption.
    - ``ransac_reprojection_px = 9.0``: with learned keypoints PnP always runs RANSAC, with
      the 99 % radius of the 2-D error (sqrt(9.21) sigma = 9.1 px) as its inlier threshold.
    """

    sigma_px: float = 3.0
    """Stationary std of the correlated keypoint error, per image axis (px)."""
    correlation: float = 0.8
    """AR(1) coefficient of that error between consecutive frames."""
    miss_rate: float = 0.03
    """Probability that a keypoint is not reported in a frame."""
    swap_rate: float = 0.02
    """Probability per frame that two keypoints' labels are exchanged."""
    confidence_a: float = 8.0
    """Shape a of the Beta(a, b) distribution of the per-frame detection confidence."""
    confidence_b: float = 2.0
    """Shape b of that Beta distribution."""
    min_confidence: float = 0.5
    """Frames below this confidence report no detection."""
    ransac_reprojection_px: float = 9.0
    """RANSAC PnP inlier threshold (px)."""

    def __post_init__(self):
        check_component(self, LEARNED_KEYPOINT_NOISE_RANGES)


def project(intrinsics: CameraIntrinsics, p_CP, *, min_depth_m: float = 0.07):
    """Projects points ``p_CP`` (n, 3) [m] in the camera frame to pixels.

    Returns ``(uv, visible)``: ``uv`` (n, 2) [px] from ``cv2.projectPoints`` (no distortion),
    and ``visible`` (n,) True where the point is at depth >= ``min_depth_m`` and inside the
    image, ``0 <= u < width`` and ``0 <= v < height``. Points behind the camera still get a
    (meaningless) uv; use ``visible``.
    """
    p_CP = _as_points(p_CP, "p_CP")
    if len(p_CP) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    uv, _ = cv2.projectPoints(p_CP.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                              intrinsics.K, None)
    uv = uv.reshape(-1, 2)
    visible = ((p_CP[:, 2] >= min_depth_m)
               & (uv[:, 0] >= 0) & (uv[:, 0] < intrinsics.width)
               & (uv[:, 1] >= 0) & (uv[:, 1] < intrinsics.height))
    return uv, visible


def back_project(intrinsics: CameraIntrinsics, uv, depth):
    """Camera-frame points (n, 3) [m] from pixels ``uv`` (n, 2) and depths (n,) [m] (z)."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    depth = np.asarray(depth, dtype=float).reshape(-1)
    if len(uv) == 0:
        return np.zeros((0, 3))
    xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), intrinsics.K, None).reshape(-1, 2)
    return np.column_stack([xy * depth[:, None], depth])


def _as_points(p, name):
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected an (n, 3) array of points, got shape {p.shape}")
    return p


def _as_rigid_transform(X, name):
    if isinstance(X, RigidTransform):
        return X
    try:
        R, p = X
        return RigidTransform(RotationMatrix(np.asarray(R, dtype=float)),
                              np.asarray(p, dtype=float).reshape(3))
    except Exception as e:
        raise ValueError(f"{name}: expected a RigidTransform or (R (3x3), p (3,)): {e}") from e


@dataclass(frozen=True, kw_only=True, eq=False)
class Frame:
    """One camera measurement of n target keypoints.

    Unmeasured entries (keypoint out of view, or the whole frame dropped) are NaN.
    """

    index: int
    """Frame number k; captured at about k / frame_rate_hz."""
    t_capture: float
    """Time the image was exposed [s]; the time the measurement refers to."""
    t_delivery: float
    """Time the measurement reaches the controller [s] (capture + latency)."""
    valid: bool
    """False when the frame was dropped: nothing in it is measured."""
    uv: np.ndarray
    """Measured pixels (n, 2) [px]."""
    depth: np.ndarray
    """Measured depth (camera z) of each keypoint (n,) [m]."""
    p_CK: np.ndarray
    """Keypoints back-projected from measured pixel and depth, camera frame (n, 3) [m]."""
    keypoint_valid: np.ndarray
    """(n,) True where the keypoint was measured (visible, and the frame not dropped)."""
    X_CT: RigidTransform | None = None
    """Target pose from PnP on the measured pixels, or None (no model, < 4 points, failure)."""
    pnp_inliers: np.ndarray | None = None
    """(n,) True for keypoints PnP kept (all valid ones unless RANSAC rejected some)."""
    reprojection_rms_px: float = math.nan
    """RMS reprojection error of the PnP pose over its inliers [px]."""
    X_WC: RigidTransform | None = None
    """Camera pose at capture as the perception believes it (not a target measurement): the
    kinematics' pose composed with the calibration error (``believed_camera_pose``)."""
    confidence: float = 1.0
    """Detection confidence of the frame in [0, 1] (1 with the marker profile)."""
    detector_error_px: np.ndarray | None = None
    """(n, 2) the learned detector's correlated pixel error at this frame (before misses
    and swaps), carried to the next frame's AR(1) draw; None with the marker profile."""

    @property
    def num_valid(self) -> int:
        return int(np.count_nonzero(self.keypoint_valid))

    def __deepcopy__(self, memo):
        # A frame is never modified once made (faults make new ones), so copies of a Drake
        # state that holds frames may share them: Drake copies abstract state every update.
        return self


class FrameScheduler:
    """Frame timing: capture at ``t = k / frame_rate_hz``, delivery at capture + latency.

    Holds the frames not yet superseded; ``latest_delivered`` forgets those older than the
    frame it returns, so queries must move forward in time.
    """

    def __init__(self, *, frame_rate_hz: float = 30.0, latency_s: float = 0.030):
        _require(math.isfinite(frame_rate_hz) and frame_rate_hz > 0, "FrameScheduler",
                 "frame_rate_hz", f"must be finite and > 0 Hz, got {frame_rate_hz!r}")
        _require(math.isfinite(latency_s) and latency_s >= 0, "FrameScheduler", "latency_s",
                 f"must be finite and >= 0 s, got {latency_s!r}")
        self.frame_rate_hz = float(frame_rate_hz)
        self.latency_s = float(latency_s)
        self._frames = deque()

    @property
    def period_s(self) -> float:
        return 1.0 / self.frame_rate_hz

    def frame_index(self, t: float) -> int:
        """Index of the nearest capture instant to ``t`` (t = k / frame_rate_hz)."""
        return int(round(t * self.frame_rate_hz))

    def capture_time(self, k: int) -> float:
        return k / self.frame_rate_hz

    def delivery_time(self, t_capture: float) -> float:
        return t_capture + self.latency_s

    def push(self, frame: Frame):
        """Queues a captured frame; capture times must increase."""
        if self._frames and frame.t_capture <= self._frames[-1].t_capture:
            raise ValueError(
                f"FrameScheduler.push: t_capture {frame.t_capture} is not after the previous "
                f"frame's {self._frames[-1].t_capture}")
        self._frames.append(frame)

    def latest_delivered(self, t: float) -> Frame | None:
        """The newest frame with ``t_delivery <= t``, or None."""
        for i in range(len(self._frames) - 1, -1, -1):
            if self._frames[i].t_delivery <= t:
                for _ in range(i):
                    self._frames.popleft()
                return self._frames[0]
        return None


class SimulatedCamera:
    """A wrist camera that measures known target keypoints with noise, dropout and latency.

    ``capture`` makes the frame for one capture instant and queues it; ``latest_delivered``
    returns what the controller may see at a given time. The frames carry the camera pose
    with the trial's calibration error (``X_CCb``, from ``noise`` and ``seed``).
    """

    def __init__(self, intrinsics: CameraIntrinsics | None = None,
                 noise: CameraNoise | None = None, *, seed: int,
                 frame_rate_hz: float = 30.0, latency_s: float = 0.030,
                 min_depth_m: float = 0.07, ransac_reprojection_px: float = 3.0,
                 min_pnp_points: int = 4, learned: LearnedKeypointNoise | None = None):
        self.intrinsics = intrinsics if intrinsics is not None else CameraIntrinsics()
        self.noise = noise if noise is not None else CameraNoise()
        self.learned = learned
        """The learned-detector error model, or None for the marker profile."""
        if learned is not None:
            ransac_reprojection_px = learned.ransac_reprojection_px
        self._previous = None
        _require(int(seed) == seed and seed >= 0, "SimulatedCamera", "seed",
                 f"must be a non-negative integer, got {seed!r}")
        _require(min_pnp_points >= 4, "SimulatedCamera", "min_pnp_points",
                 f"must be >= 4 (3 points give up to four poses), got {min_pnp_points!r}")
        self.seed = int(seed)
        self.X_CCb = extrinsic_bias(self.noise, self.seed)
        """The believed camera frame in the true one (``extrinsic_bias``), or None."""
        self.min_depth_m = float(min_depth_m)
        self.ransac_reprojection_px = float(ransac_reprojection_px)
        self.min_pnp_points = int(min_pnp_points)
        self.scheduler = FrameScheduler(frame_rate_hz=frame_rate_hz, latency_s=latency_s)

    @property
    def consistency_px(self) -> float:
        """Reprojection error [px] beyond which a keypoint is not an inlier of the pose: the
        RANSAC threshold, or the 99 % radius of the modelled 2-D pixel error if larger."""
        sigma = self.noise.pixel_sigma_px
        if self.learned is not None:
            sigma = math.hypot(sigma, self.learned.sigma_px)
        return max(self.ransac_reprojection_px, math.sqrt(9.21) * sigma)

    def project(self, p_CP):
        """See :func:`project`."""
        return project(self.intrinsics, p_CP, min_depth_m=self.min_depth_m)

    def _rng(self, k: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(entropy=self.seed, spawn_key=(k,)))

    def capture(self, t: float, X_WC, p_WK, *, p_TK=None, queue: bool = True,
                previous: Frame | None | str = "last") -> Frame:
        """Measures world keypoints ``p_WK`` (n, 3) [m] from the true camera pose ``X_WC`` at
        time t (the frame carries the believed one, ``believed_camera_pose``).

        ``p_TK`` (n, 3) are the same keypoints in the target frame T (the detector's model);
        given them, the frame also carries the PnP pose ``X_CT``. With ``queue`` the frame is
        also handed to the scheduler for delayed delivery. ``previous`` is the frame captured
        before this one, whose detector error the learned profile's AR(1) draw continues
        (None: a fresh, stationary start); by default the last frame this camera captured. A
        Drake system passes it from its own state.
        """
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"SimulatedCamera.capture: t must be finite and >= 0, got {t!r}")
        X_WC = _as_rigid_transform(X_WC, "X_WC")
        p_WK = _as_points(p_WK, "p_WK")
        n = len(p_WK)
        if p_TK is not None:
            p_TK = _as_points(p_TK, "p_TK")
            if len(p_TK) != n:
                raise ValueError(f"p_TK: has {len(p_TK)} points but p_WK has {n}")
        k = self.scheduler.frame_index(t)
        rng = self._rng(k)
        # A fixed draw layout, so each keypoint's noise depends only on (seed, k, i).
        dropped = rng.random() < self.noise.dropout_rate
        pixel_noise = rng.standard_normal((n, 2)) * self.noise.pixel_sigma_px
        depth_unit_noise = rng.standard_normal(n)
        is_outlier = rng.random(n) < self.noise.outlier_rate
        outlier_angle = rng.uniform(0.0, 2.0 * np.pi, n)
        if isinstance(previous, str):
            previous = self._previous
        detector = self._detector_draw(rng, n, k, previous)

        p_CK_true = X_WC.inverse().multiply(p_WK.T).T
        uv_true, visible = self.project(p_CK_true)
        uv = uv_true + pixel_noise
        uv[is_outlier] += self.noise.outlier_px * np.column_stack(
            [np.cos(outlier_angle), np.sin(outlier_angle)])[is_outlier]
        Z = p_CK_true[:, 2]
        depth = Z + depth_unit_noise * self.noise.depth_sigma_m(Z, self.intrinsics.fx)
        confidence, error_px = 1.0, None
        if detector is not None:
            confidence, error_px, missed, swap = detector
            uv += error_px
            dropped = dropped or confidence < self.learned.min_confidence
            visible = visible & ~missed
            # A swap exchanges the labels of two reported keypoints (pixel and the depth read
            # there travel together).
            i, j = swap if swap is not None else (0, 0)
            if swap is not None and visible[i] and visible[j]:
                uv[[i, j]] = uv[[j, i]]
                depth[[i, j]] = depth[[j, i]]
        keypoint_valid = visible & (not dropped)
        uv[~keypoint_valid] = np.nan
        depth[~keypoint_valid] = np.nan
        p_CK = np.full((n, 3), np.nan)
        p_CK[keypoint_valid] = back_project(self.intrinsics, uv[keypoint_valid],
                                            depth[keypoint_valid])

        X_CT, inliers, rms = None, None, math.nan
        if p_TK is not None and not dropped:
            X_CT, inliers, rms = self._solve_pnp(p_TK, uv, keypoint_valid)
        frame = Frame(index=k, t_capture=float(t),
                      t_delivery=self.scheduler.delivery_time(float(t)),
                      valid=not dropped, uv=uv, depth=depth, p_CK=p_CK,
                      keypoint_valid=keypoint_valid, X_CT=X_CT, pnp_inliers=inliers,
                      reprojection_rms_px=rms, X_WC=believed_camera_pose(X_WC, self.X_CCb),
                      confidence=float(confidence),
                      detector_error_px=error_px)
        self._previous = frame
        if queue:
            self.scheduler.push(frame)
        return frame

    def _detector_draw(self, rng, n, k, previous):
        """The learned detector's draws for frame k: (confidence, AR(1) error (n, 2) px,
        missed (n,), swapped pair or None); None with the marker profile. Drawn after the
        marker model's draws, so the marker profile's stream is unchanged."""
        L = self.learned
        if L is None:
            return None
        confidence = rng.beta(L.confidence_a, L.confidence_b)
        missed = rng.random(n) < L.miss_rate
        swap_draw = rng.random()
        pair = rng.choice(n, size=2, replace=False) if n >= 2 else np.zeros(2, dtype=int)
        innovation = rng.standard_normal((n, 2)) * L.sigma_px
        prior = None if previous is None else previous.detector_error_px
        if prior is None or prior.shape != (n, 2) or previous.index >= k:
            error = innovation
        else:
            rho = L.correlation ** (k - previous.index)
            error = rho * prior + math.sqrt(1.0 - rho * rho) * innovation
        swap = tuple(int(i) for i in pair) if (swap_draw < L.swap_rate and n >= 2) else None
        return confidence, error, missed, swap

    def latest_delivered(self, t: float) -> Frame | None:
        """The newest queued frame delivered by time t, or None."""
        return self.scheduler.latest_delivered(t)

    def _solve_pnp(self, p_TK, uv, keypoint_valid):
        index = np.flatnonzero(keypoint_valid)
        if len(index) < self.min_pnp_points:
            return None, None, math.nan
        K = self.intrinsics.K
        obj = np.ascontiguousarray(p_TK[index]).reshape(-1, 1, 3)
        img = np.ascontiguousarray(uv[index]).reshape(-1, 1, 2)
        inliers = np.zeros(len(uv), dtype=bool)
        # SQPnP: globally optimal, planar or not, >= 3 points (ITERATIVE needs >= 6
        # non-planar points for its DLT start).
        if self.noise.outlier_rate > 0 or self.learned is not None:
            ok, rvec, tvec, kept = cv2.solvePnPRansac(
                obj, img, K, None, reprojectionError=self.ransac_reprojection_px,
                iterationsCount=100, confidence=0.999, flags=cv2.SOLVEPNP_SQPNP)
            if not ok or kept is None or len(kept) < self.min_pnp_points:
                return None, None, math.nan
            kept = kept.reshape(-1)
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_SQPNP)
            if not ok:
                return None, None, math.nan
            kept = np.arange(len(index))
        rvec, tvec = cv2.solvePnPRefineLM(obj[kept], img[kept], K, None, rvec, tvec)
        # Inliers: the kept keypoints that the refined pose reprojects within the threshold
        # (without RANSAC this flags what a plain solve had to average over).
        reproj_all, _ = cv2.projectPoints(obj, rvec, tvec, K, None)
        error_px = np.linalg.norm(reproj_all - img, axis=-1).reshape(-1)
        consistent = np.zeros(len(index), dtype=bool)
        consistent[kept] = error_px[kept] <= self.consistency_px
        if np.count_nonzero(consistent) < self.min_pnp_points:
            return None, None, math.nan
        inliers[index[consistent]] = True
        rms = float(np.sqrt(np.mean(np.square(error_px[kept]))))
        R_CT, _ = cv2.Rodrigues(rvec)
        X_CT = RigidTransform(RotationMatrix(R_CT), tvec.reshape(3))
        return X_CT, inliers, rms
