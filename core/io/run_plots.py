"""PNG plots of a headless run (matplotlib, Agg backend: no display, no GUI toolkit).

* ``trajectories.png``: the map, the true path and each estimate's, the goals and the
  obstacles dropped during the run;
* ``errors.png``: each estimate's position error against ground truth over time;
* ``map.png``: the final /map (the one served, or the one a mapper built) with the robot.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from core.messages import OccupancyGrid
    from core.run_scenario import RunResults

COLOURS = {"wheel_odometry": "tab:orange", "lidar_odometry": "tab:green",
           "filtered": "tab:blue", "amcl": "tab:purple", "slam": "tab:brown"}
LABELS = {"wheel_odometry": "wheel odometry (/RosAria/pose)",
          "lidar_odometry": "lidar odometry (/laser_odom)",
          "filtered": "EKF (/odometry/filtered)", "amcl": "AMCL (/amcl_pose)",
          "slam": "slam_toolbox (/pose)"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _draw_grid(ax, grid: "OccupancyGrid") -> None:
    info = grid.info
    data = np.asarray(grid.data, dtype=np.int16).reshape(info.height, info.width)
    image = np.where(data < 0, 205, 255 - np.clip(data, 0, 100) * 255 // 100).astype(np.uint8)
    x0, y0 = info.origin.position.x, info.origin.position.y
    ax.imshow(image, cmap="gray", vmin=0, vmax=255, origin="lower", interpolation="nearest",
              extent=(x0, x0 + info.width * info.resolution, y0, y0 + info.height * info.resolution))


def _broken(xy: np.ndarray, jump_m: float = 1.0) -> np.ndarray:
    """``xy`` (N, 2+) with a NaN row wherever two samples 0.1 s apart are more than
    ``jump_m`` apart (a kidnap, an estimate's jump), so the plot does not draw the jump."""
    if len(xy) < 2:
        return xy[:, :2]
    step = np.hypot(*np.diff(xy[:, :2], axis=0).T)
    cut = np.flatnonzero(step > jump_m) + 1
    return np.insert(xy[:, :2].astype(float), cut, np.nan, axis=0)


def write_plots(results: "RunResults", grid: "OccupancyGrid | None", out: Path) -> list[Path]:
    """Write the three plots into ``out``; returns their paths."""
    plt = _pyplot()
    traj = results.trajectories
    written = []
    title = f"{results.scenario} (seed {results.seed}): {results.outcome}"

    fig, ax = plt.subplots(figsize=(9, 6.5))
    if grid is not None:
        _draw_grid(ax, grid)
    for polygon in results.obstacles:
        p = np.asarray(polygon + polygon[:1])
        ax.fill(p[:, 0], p[:, 1], color="tab:red", alpha=0.6)
    truth = _broken(traj.truth)
    ax.plot(truth[:, 0], truth[:, 1], color="black", lw=4, alpha=0.35, label="ground truth")
    for name, e in traj.estimates.items():
        e = _broken(e)
        ax.plot(e[:, 0], e[:, 1], color=COLOURS.get(name), lw=1, label=LABELS.get(name, name))
    if results.goals:
        g = np.asarray(results.goals)
        ax.scatter(g[:, 0], g[:, 1], marker="*", s=160, color="gold", edgecolor="black",
                   zorder=5, label="goals")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map)")
    ax.set_ylabel("y (m, map)")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    written.append(out / "trajectories.png")
    fig.savefig(written[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    for name in traj.estimates:
        ax.plot(traj.times, traj.position_errors(name), color=COLOURS.get(name),
                label=f"{LABELS.get(name, name)}: ATE {results.estimates[name].ate_rmse_m:.3f} m")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("position error (m)")
    ax.set_title(f"{title}: error against ground truth")
    ax.grid(alpha=0.3)
    if traj.estimates:
        ax.legend(loc="best", fontsize=8)
    written.append(out / "errors.png")
    fig.savefig(written[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    if grid is not None:
        fig, ax = plt.subplots(figsize=(9, 6.5))
        _draw_grid(ax, grid)
        x, y, yaw = traj.truth[-1]
        ax.arrow(x, y, 0.4 * np.cos(yaw), 0.4 * np.sin(yaw), width=0.06, color="tab:red")
        ax.set_aspect("equal")
        iou = f", free-space IoU {results.map_iou:.3f}" if results.map_iou is not None else ""
        ax.set_title(f"{results.scenario}: final /map{iou}")
        written.append(out / "map.png")
        fig.savefig(written[-1], dpi=100, bbox_inches="tight")
        plt.close(fig)
    return written
