"""Figures of one trial, like the paper's tracking-error plots."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dct_drake.metrics import ape, position_errors  # noqa: E402


def plot_tracking_errors(result, filename):
    """Position error per axis (mm) and APE over time, with the tolerance band."""
    log, m = result.log, result.metrics
    e_mm = 1e3 * position_errors(log.p_WG, log.p_WGoal)
    fig, (ax_p, ax_r) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for axis, label in enumerate("xyz"):
        ax_p.plot(log.t, e_mm[:, axis], label=f"e_{label}")
    band = 1e3 * m.position_tolerance_m
    ax_p.axhspan(-band, band, color="0.9", zorder=0, label="grasp tolerance")
    ax_p.set_ylabel("position error (mm)")
    ax_p.legend(loc="upper right", ncol=4, fontsize="small")
    ax_r.plot(log.t, ape(log.R_WGoal, log.R_WG), color="C3")
    ax_r.axhline(m.orientation_tolerance, color="0.5", linestyle="--")
    ax_r.set_ylabel("APE")
    ax_r.set_xlabel("time (s)")
    for ax in (ax_p, ax_r):
        ax.axvline(m.disturbance_end_s, color="0.6", linestyle=":")
        if m.settled:
            ax.axvline(m.duration_s, color="C2", linestyle="--")
    fig.suptitle(f"{m.scenario}: {m.method}")
    fig.tight_layout()
    fig.savefig(filename, dpi=110)
    plt.close(fig)


def plot_paths(result, filename):
    """3-D paths of the gripper, the grasp goal and the committed control points."""
    log = result.log
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*log.p_WG.T, label="gripper (grasp frame)")
    ax.plot(*log.p_WGoal.T, label="grasp goal", color="C1")
    control = result.series.get("control_point")
    if control is not None:
        ax.scatter(*control[::10, 1:4].T, s=4, color="C2", label="control points")
    ax.scatter(*log.p_WG[0], color="k", marker="o", label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize="small")
    ax.set_box_aspect(np.ptp(np.vstack([log.p_WG, log.p_WGoal]), axis=0) + 1e-3)
    fig.tight_layout()
    fig.savefig(filename, dpi=110)
    plt.close(fig)
