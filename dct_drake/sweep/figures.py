"""The sweep's figures: the tracking error and gripper paths of attempt 0 of the plot scenario
(``plan.PLOT_SCENARIO``), every method, and the success rate per category."""

from pathlib import Path

from dct_drake.sweep.plan import plot_scenario
from dct_drake.sweep.split import DEFAULT_SPLIT
from dct_drake.sweep.statistics import success_by_category
from dct_drake.sweep.store import save_figure, series_path


def write_figures(out_dir, rows, *, scenarios, methods, variant=(), split=DEFAULT_SPLIT):
    """``error_vs_time.png`` and ``paths_3d.png`` (attempt 0 of the plot scenario, the
    sweep's ``variant`` and ``split``) and ``success_by_category.png``; returns the files
    written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir = Path(out_dir)
    written = []
    plot = plot_scenario(scenarios)
    series = {}
    for method in methods:
        path = series_path(out_dir, plot.name, method, 0, variant, split)
        if path.is_file():
            with np.load(path) as data:
                series[method] = {key: data[key] for key in data.files}
    tolerance_mm = next(
        (1e3 * r["position_tolerance_m"] for r in rows
         if r["scenario"] == plot.name and r["position_tolerance_m"] is not None),
        10.0,
    )
    if series:
        fig, ax = plt.subplots(figsize=(7, 4))
        for method, s in series.items():
            ax.plot(s["t"], 1e3 * np.linalg.norm(s["p_WGoal"] - s["p_WG"], axis=1), label=method)
        ax.axhline(tolerance_mm, color="0.5", linestyle="--", label="grasp tolerance")
        ax.set_yscale("log")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("|p_WGoal - p_WG| (mm)")
        ax.set_title(f"Position error, {plot.name}, attempt 0")
        ax.legend(fontsize="small")
        fig.tight_layout()
        save_figure(fig, out_dir / "error_vs_time.png", dpi=120)
        plt.close(fig)
        written.append(out_dir / "error_vs_time.png")

        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(projection="3d")
        goal = next(iter(series.values()))["p_WGoal"]
        ax.plot(*goal.T, color="k", linestyle="--", label="goal")
        ax.scatter(*goal[-1], color="k", marker="x", label="final goal")
        for method, s in series.items():
            ax.plot(*s["p_WG"].T, label=method)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(f"Gripper paths, {plot.name}, attempt 0")
        ax.legend(fontsize="small")
        fig.tight_layout()
        save_figure(fig, out_dir / "paths_3d.png", dpi=120)
        plt.close(fig)
        written.append(out_dir / "paths_3d.png")

    by_category = success_by_category(rows, methods=methods)
    if by_category:
        fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(by_category) * len(methods) / 3), 4))
        width = 0.8 / max(1, len(methods))
        x = np.arange(len(by_category))
        for j, method in enumerate(methods):
            rates = [
                100 * cells[method][0] / cells[method][1] if method in cells else 0.0
                for cells in by_category.values()
            ]
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, rates, width, label=method)
        ax.set_xticks(x, list(by_category))
        ax.set_ylim(0, 105)
        ax.set_ylabel("success rate (%)")
        ax.legend(fontsize="small", ncols=min(4, len(methods)), loc="lower center",
                  bbox_to_anchor=(0.5, 1.0), frameon=False)
        fig.tight_layout()
        save_figure(fig, out_dir / "success_by_category.png", dpi=120)
        plt.close(fig)
        written.append(out_dir / "success_by_category.png")
    return written
