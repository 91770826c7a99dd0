"""Pictures of a run's errors (paper Figs. 6-7) and of its patches (Figs. 4-5), with matplotlib.

error_map: the test cloud from one fixed view, each evaluated point coloured by its angle error
on one fixed scale (0 to ERROR_SCALE degrees) with a colour bar; write_error_ply: the same colours
per point for MeshLab; patch_view: one patch with its learned weights as colour and the top-k
selected points ringed, before and after the point update.
"""

from __future__ import annotations

from io import BytesIO
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display is needed or wanted

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from ablate.runs.atomic import atomic_write, atomic_write_bytes  # noqa: E402

ERROR_SCALE = 45.0  # degrees: one scale for every map, so that maps compare by eye
ERROR_COLORS = "jet"  # the heat-map colours of the paper's Figs. 6-7
VIEW = {"elev": 25.0, "azim": -60.0}  # one fixed view for every map


def _frame(points: np.ndarray) -> tuple[np.ndarray, float]:
    center = (points.max(axis=0) + points.min(axis=0)) / 2
    return center, float(np.abs(points - center).max()) or 1.0


def error_map(points: np.ndarray, eval_index: np.ndarray, errors: np.ndarray, title: str, ax=None):
    """Cloud (N, 3) in light grey, points eval_index (M,) coloured by errors (M,) in degrees."""
    fig = None
    if ax is None:
        fig = plt.figure(figsize=(4.6, 4.0), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    center, half = _frame(points)
    # The evaluated points on top of the grey cloud: matplotlib's depth sort of whole collections
    # would otherwise bury them under it.
    ax.computed_zorder = False
    context = points[:: max(1, len(points) // 20000)]  # the shape's outline needs no more
    ax.scatter(*(context - center).T, s=0.3, c="0.85", depthshade=False, linewidths=0, zorder=1)
    shown = ax.scatter(*(points[eval_index] - center).T, s=6, c=errors, cmap=ERROR_COLORS,
                       norm=Normalize(0, ERROR_SCALE), depthshade=False, linewidths=0, zorder=2)
    ax.view_init(**VIEW)
    for axis in "xyz":
        getattr(ax, f"set_{axis}lim")(-half, half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    rmse = float(np.sqrt(np.mean(np.square(errors))))
    ax.set_title(f"{title}\nRMSE {rmse:.2f}°", fontsize=8)
    if fig is not None:
        fig.colorbar(shown, ax=ax, shrink=0.7, label="angle error (degrees)")
        return fig
    return shown


def write_error_ply(path: Path, points: np.ndarray, errors: np.ndarray) -> None:
    """The evaluated points (M, 3) with their error colours (same scale as error_map), binary PLY."""
    from plyfile import PlyData, PlyElement

    rgb = (colormaps[ERROR_COLORS](Normalize(0, ERROR_SCALE, clip=True)(errors))[:, :3] * 255).round().astype(np.uint8)
    vertex = np.empty(len(points), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"),
                                          ("blue", "u1"), ("error", "f4")])
    for i, axis in enumerate("xyz"):
        vertex[axis] = points[:, i]
    vertex["red"], vertex["green"], vertex["blue"] = rgb.T
    vertex["error"] = errors
    atomic_write(path, lambda f: PlyData([PlyElement.describe(vertex, "vertex")]).write(f))


def patch_view(before: np.ndarray, after: np.ndarray, weights: np.ndarray, selected: np.ndarray | None, title: str):
    """One patch (r, 3) before and after the update, coloured by its weights (r,), the selected
    points (indices) ringed in black; the QSTN frame, with the query point at the origin."""
    fig = plt.figure(figsize=(8.4, 4.0), layout="constrained")
    norm = Normalize(float(weights.min()), float(weights.max()) if weights.max() > weights.min() else float(weights.min()) + 1)
    half = float(np.abs(np.concatenate([before, after])).max()) or 1.0
    for i, (points, name) in enumerate(((before, "before the update"), (after, "after the update"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        shown = ax.scatter(*points.T, s=10, c=weights, cmap="viridis", norm=norm, depthshade=False, linewidths=0)
        if selected is not None:
            ax.scatter(*points[selected].T, s=30, facecolors="none", edgecolors="black", linewidths=0.6, depthshade=False)
        ax.view_init(**VIEW)
        for axis in "xyz":
            getattr(ax, f"set_{axis}lim")(-half, half)
            getattr(ax, f"set_{axis}ticklabels")([])
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"{name}" + (f" ({len(selected)} selected, ringed)" if selected is not None else ""), fontsize=8)
    fig.colorbar(shown, ax=fig.axes, shrink=0.7, label="learned weight")
    fig.suptitle(title, fontsize=9)
    return fig


def error_sheet(clouds: dict[str, tuple[np.ndarray, np.ndarray]], errors: dict[str, dict[str, np.ndarray]]):
    """Error maps side by side: a row per shape, a column per run, on the one scale.

    clouds: shape -> (points (N, 3), evaluated indices (M,)); errors: run label -> shape -> (M,).
    """
    labels, shapes = list(errors), list(clouds)
    fig = plt.figure(figsize=(3.6 * len(labels) + 1.2, 3.3 * len(shapes)), layout="constrained")
    shown = None
    for row, shape in enumerate(shapes):
        points, index = clouds[shape]
        for col, label in enumerate(labels):
            ax = fig.add_subplot(len(shapes), len(labels), row * len(labels) + col + 1, projection="3d")
            shown = error_map(points, index, errors[label][shape], f"{label}: {shape}", ax=ax)
    fig.colorbar(shown, ax=fig.axes, shrink=0.6, label="angle error (degrees)")
    return fig


def save(fig, path: Path, close: bool = True) -> None:
    """Write a figure as PNG (150 dpi) or PDF, by the path's suffix, without a timestamp, so the
    same numbers give the same file; close it unless ``close`` is False."""
    suffix = Path(path).suffix.lstrip(".")
    buffer = BytesIO()
    fig.savefig(buffer, format=suffix, dpi=150, metadata={"CreationDate": None} if suffix == "pdf" else {"Software": None})
    atomic_write_bytes(path, buffer.getvalue())
    if close:
        plt.close(fig)
