"""Figure 5.3-style pictures: the planner's grid as the robot built it (start green, goal red,
known obstacles black, sensed obstacles brown, free white), the streamline blue, and, for the
reader, the true walls (grey lines), the true path (orange) and the odometry path (dashed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLOURS = {0: (1.0, 1.0, 1.0), 1: (0.0, 0.0, 0.0), 2: (0.55, 0.33, 0.14), 3: (0.85, 0.1, 0.1),
           4: (0.1, 0.7, 0.2)}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _rgb(labels: np.ndarray) -> np.ndarray:
    image = np.ones(labels.shape + (3,))
    for label, colour in COLOURS.items():
        image[labels == label] = colour
    return image


def _draw(ax, maze, geometry, labels, path, truth_xy=None, odom_xy=None, pose=None):
    extent = (geometry.origin_x_m, geometry.origin_x_m + geometry.size_x_m,
              geometry.origin_y_m, geometry.origin_y_m + geometry.size_y_m)
    ax.imshow(_rgb(labels), origin="lower", extent=extent, interpolation="nearest")
    for s in maze.segments:
        ax.plot([s.x0, s.x1], [s.y0, s.y1], color=(0.5, 0.5, 0.5), lw=1.0, alpha=0.8)
    if truth_xy is not None and len(truth_xy) > 1:
        ax.plot(truth_xy[:, 0], truth_xy[:, 1], color="tab:orange", lw=1.2, label="true path")
    if odom_xy is not None and len(odom_xy) > 1:
        ax.plot(odom_xy[:, 0], odom_xy[:, 1], "--", color="tab:purple", lw=0.8,
                label="odometry")
    if path is not None and len(path) > 1:
        ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1.5, label="streamline")
    if pose is not None:
        ax.plot(pose[0], pose[1], "o", color="tab:blue", ms=5)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def trial_figure(result, maze, geometry, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    _draw(ax, maze, geometry, result.labels, result.final_path, result.truth_path,
          result.odom_path)
    status = "reached the goal" if result.success else f"failed ({result.state})"
    ax.set_title(f"maze seed {result.seed}: {status}\n{result.bumps} bumps, path ratio "
                 f"{result.path_ratio:.2f}, {result.time_s:.0f} s", fontsize=10)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trial_animation(result, maze, geometry, path: Path, max_frames: int = 120) -> Path:
    """An animated GIF of the grid as it is built (one frame per snapshot)."""
    from PIL import Image

    plt = _plt()
    snapshots = result.snapshots
    step = max(1, len(snapshots) // max_frames)
    frames = []
    truth = result.truth_path
    for now, pose, labels, stream, truth_xy in snapshots[::step] + [snapshots[-1]]:
        fig, ax = plt.subplots(figsize=(4.2, 4.2))
        upto = np.flatnonzero(np.linalg.norm(truth - np.asarray(truth_xy), axis=1) < 1e-9)
        shown = truth[: (upto[0] + 1) if upto.size else len(truth)]
        _draw(ax, maze, geometry, labels, stream, shown, None, pose)
        ax.set_title(f"seed {result.seed}, t = {now:.0f} s", fontsize=9)
        fig.tight_layout()
        fig.canvas.draw()
        frames.append(Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3]))
        plt.close(fig)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=150, loop=0)
    return path
