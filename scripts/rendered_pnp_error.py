#!/usr/bin/env python3
"""The rendered camera's pose error against ground truth, per light level, beside the
analytic camera model's; and the analytic pixel noise that matches the rendered error.

For ``--views`` random camera poses that see the box (``render_probe.random_views``: the box
on the table, the camera 0.2-0.45 m away within 35 deg of straight down), at each key-light
level (the fill and ambient light scaled with it, read noise fixed at the default 2 grey
levels), the
marker box is rendered (``render_probe.MarkerProbe``), detected and PnP solved
(``marker_detection``), and the pose compared with the truth: detection rate, position error
[mm] and rotation error [deg] of the detected views (median, 90th percentile). The analytic
camera (``camera.SimulatedCamera``, default 0.5 px noise, the 8 box corners, no
self-occlusion) is scored on the same views. ``--calibrate`` then finds, on the same views,
the analytic ``pixel_sigma_px`` whose median position (and rotation) error equals the
rendered one at full light. Writes ``pnp_error.csv`` (and ``calibration.csv``) into
``--out``.

    python scripts/rendered_pnp_error.py --calibrate            # 200 views, ~5 min
    python scripts/rendered_pnp_error.py --views 20 --levels 1,0.05
"""

import argparse
import csv
from pathlib import Path
import sys
import time

import numpy as np

from dct_drake.camera import CameraIntrinsics, CameraNoise, SimulatedCamera
from dct_drake.render_probe import MarkerProbe, pose_error, random_views
from dct_drake.scenario import RenderedCameraConfig
from dct_drake.target_motion import box_corners

SIZE = np.full(3, 0.06)
FIELDS = ["camera", "light_intensity", "pixel_sigma_px", "views", "detected", "detection_rate",
          "position_median_mm", "position_p90_mm", "angle_median_deg", "angle_p90_deg",
          "seconds_per_view"]


def _row(camera, level, sigma, errors, n, seconds):
    e = np.asarray(errors, dtype=float).reshape(-1, 2)
    stat = (lambda q, k, scale: float(np.percentile(e[:, k], q) * scale)) if len(e) else (
        lambda q, k, scale: float("nan"))
    return {"camera": camera, "light_intensity": level, "pixel_sigma_px": sigma, "views": n,
            "detected": len(e), "detection_rate": len(e) / n,
            "position_median_mm": stat(50, 0, 1e3), "position_p90_mm": stat(90, 0, 1e3),
            "angle_median_deg": stat(50, 1, 180 / np.pi),
            "angle_p90_deg": stat(90, 1, 180 / np.pi), "seconds_per_view": seconds / n}


def rendered_errors(views, level, *, seed):
    """[(dp [m], angle [rad])] of the views with a pose, at key-light ``level``."""
    default = RenderedCameraConfig()
    probe = MarkerProbe(rendered=RenderedCameraConfig(
                            light_intensity=level, fill_intensity=default.fill_intensity * level,
                            ambient_intensity=default.ambient_intensity * level),
                        size=SIZE, seed=seed)
    errors = []
    for X_WC, X_WT in views:
        detection = probe.capture(X_WC, X_WT)[2]
        if detection.X_CT is not None:
            errors.append(pose_error(detection.X_CT, X_WC.inverse() @ X_WT))
    return errors


def analytic_errors(views, sigma_px, *, seed, repeats=1):
    """The analytic camera's [(dp, angle)] on the same views (``repeats`` noise draws each)."""
    camera = SimulatedCamera(CameraIntrinsics(), CameraNoise(pixel_sigma_px=sigma_px), seed=seed)
    p_TK = box_corners(SIZE)
    errors = []
    for k in range(repeats):
        for i, (X_WC, X_WT) in enumerate(views):
            frame = camera.capture((k * len(views) + i) / 30.0, X_WC, X_WT.multiply(p_TK.T).T,
                                   p_TK=p_TK, queue=False)
            if frame.X_CT is not None:
                errors.append(pose_error(frame.X_CT, X_WC.inverse() @ X_WT))
    return errors


def calibrate(views, target_mm, target_deg, *, seed):
    """[(sigma, median position mm, median angle deg)] over a sigma grid, and the sigmas
    (by interpolation) that match ``target_mm`` and ``target_deg``."""
    grid = np.geomspace(0.05, 5.0, 41)
    table = []
    for sigma in grid:
        e = np.array(analytic_errors(views, float(sigma), seed=seed, repeats=3))
        table.append((float(sigma), float(np.median(e[:, 0]) * 1e3),
                      float(np.degrees(np.median(e[:, 1])))))
    t = np.array(table)
    # Both medians grow with sigma (proportionally, for small noise): interpolate in logs.
    match_mm = float(np.exp(np.interp(np.log(target_mm), np.log(t[:, 1]), np.log(t[:, 0]))))
    match_deg = float(np.exp(np.interp(np.log(target_deg), np.log(t[:, 2]), np.log(t[:, 0]))))
    return table, match_mm, match_deg


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--views", type=int, default=200)
    parser.add_argument("--levels", default="1,0.3,0.1,0.05,0.035,0.025",
                        help="key-light intensities, comma separated")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--calibrate", action="store_true",
                        help="also print the analytic sigma_px matching the rendered error")
    parser.add_argument("--out", type=Path, default=Path("out/rendered_pnp"))
    args = parser.parse_args(argv)
    levels = [float(x) for x in args.levels.split(",")]
    if not 1 <= args.views <= 10000 or not all(0 <= x <= 5 for x in levels):
        parser.error("--views in [1, 10000], --levels in [0, 5]")
    views = random_views(args.views, seed=args.seed, size=SIZE)
    rows = []
    for level in levels:
        start = time.perf_counter()
        errors = rendered_errors(views, level, seed=args.seed)
        rows.append(_row("rendered", level, "", errors, len(views), time.perf_counter() - start))
        print({k: (round(v, 3) if isinstance(v, float) else v) for k, v in rows[-1].items()},
              flush=True)
    sigma = CameraNoise.pixel_sigma_px
    start = time.perf_counter()
    errors = analytic_errors(views, sigma, seed=args.seed)
    rows.append(_row("analytic", "", sigma, errors, len(views), time.perf_counter() - start))
    print({k: (round(v, 3) if isinstance(v, float) else v) for k, v in rows[-1].items()})
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "pnp_error.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v)
                             for k, v in row.items()})
    print(f"wrote {args.out / 'pnp_error.csv'}")
    if args.calibrate:
        full = next(r for r in rows if r["camera"] == "rendered" and r["light_intensity"] ==
                    max(levels))
        table, match_mm, match_deg = calibrate(views, full["position_median_mm"],
                                               full["angle_median_deg"], seed=args.seed)
        with open(args.out / "calibration.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["pixel_sigma_px", "analytic_position_median_mm",
                             "analytic_angle_median_deg"])
            writer.writerows([[f"{a:.4g}", f"{b:.4g}", f"{c:.4g}"] for a, b, c in table])
        print(f"rendered at light {max(levels):g}: median {full['position_median_mm']:.3f} mm, "
              f"{full['angle_median_deg']:.3f} deg")
        print(f"analytic sigma_px matching the position error: {match_mm:.2f} px; the "
              f"rotation error: {match_deg:.2f} px")
        print(f"wrote {args.out / 'calibration.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
