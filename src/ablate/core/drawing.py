"""Pictures of a run's errors (paper Figs. 6-7) and of its patches (Figs. 4-5), with matplotlib.

error_map: the test cloud from three sides (VIEWS), rendered as a shaded surface, with the evaluated
points each view sees drawn on top, coloured by their angle error on one fixed scale (0 to
ERROR_SCALE degrees) with a colour bar; write_error_ply: the same colours per point for MeshLab;
patch_view: one patch in three projections of its QSTN frame, the update's displacement as
arrows, its learned weights as colour and the top-k selected points ringed; error_sheet: error
maps of several runs side by side.
"""

from __future__ import annotations

from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only: no display is needed or wanted

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from ablate.core.splits import SPLIT_LABELS  # noqa: E402
from ablate.core.atomic import atomic_write, atomic_write_bytes  # noqa: E402

ERROR_SCALE = 45.0  # degrees: one scale for every map, so that maps compare by eye
ERROR_COLORS = "jet"  # the heat-map colours of the paper's Figs. 6-7
ERROR_LABEL = "angle error (degrees)"
# (elevation, azimuth) in degrees about the shape's longest axis (_shape_frame): three sides 120°
# apart, slightly from above, so that every side of a shape faces a view.
VIEWS = ((20.0, 0.0), (20.0, 120.0), (20.0, 240.0))
PIXELS = 320  # a view's rendered surface, pixels across
NEIGHBOURS = 12  # the points of the PCA normal that shades a point
LIGHT = np.array([-0.6, 0.6, 0.5]) / np.linalg.norm([-0.6, 0.6, 0.5])  # from the upper left, in front


class EvaluatedCloud(NamedTuple):
    """A test shape as a sheet draws it: points (N, 3), evaluated indices (M,), readable split(s)."""

    points: np.ndarray
    index: np.ndarray
    split: str | None = None


def split_label(name: str, splits: dict[str, list[str]]) -> str | None:
    """The readable name(s) (SPLIT_LABELS) of the test splits whose lists hold shape ``name``."""
    labels = [SPLIT_LABELS.get(split, split) for split, names in splits.items() if name in names]
    return ", ".join(labels) or None


def shape_title(name: str, split: str | None) -> str:
    """'NAME · No noise': a shape and the readable name of its split (split_label), for a title."""
    return f"{name} · {split}" if split else name


@dataclass
class _View:
    """One orthographic view of a cloud: its shaded surface and where its points land."""

    image: np.ndarray  # (PIXELS, PIXELS, 4) RGBA, transparent off the shape; row 0 at the bottom
    xy: np.ndarray  # (N, 2) screen positions, in the cloud's units about its centre
    depth: np.ndarray  # (N,) distance behind the view's plane through the centre (nearer: smaller)
    visible: np.ndarray  # (N,) bool: not hidden behind the surface in this view


def _shape_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), rotation (3, 3)) of a cloud (N, 3): ``(points - centre) @ rotation`` has its
    longest principal axis as z (up) and its shortest as x (toward the first view), each signed
    to point along the world axis it is closest to (so y-up and z-up files stand upright)."""
    center = (points.max(axis=0) + points.min(axis=0)) / 2
    sample = points[:: max(1, len(points) // 20000)] - center
    axes = np.linalg.eigh(sample.T @ sample)[1]  # columns by increasing variance
    axes = axes * np.sign(axes[np.abs(axes).argmax(axis=0), range(3)])
    front, up = axes[:, 0], axes[:, 2]
    return center, np.stack([front, np.cross(up, front), up], axis=1)


def _toward(elev: float, azim: float) -> np.ndarray:
    """(3,) unit vector from the shape to the viewer of view (elev, azim), z up, as matplotlib's."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _unit_normals(local: np.ndarray) -> tuple[np.ndarray, float]:
    """(unoriented unit normals (N, 3) by PCA of each point's NEIGHBOURS nearest, the median
    distance (> 0 where any) of a point to its nearest other point) of a cloud (N, 3)."""
    distance, index = cKDTree(local).query(local, k=min(NEIGHBOURS, len(local)))
    patches = local[index] - local[index].mean(axis=1, keepdims=True)  # (N, k, 3)
    normals = np.linalg.eigh(np.einsum("nki,nkj->nij", patches, patches))[1][:, :, 0]
    gaps = distance[:, 1] if distance.shape[1] > 1 else np.zeros(len(local))
    return normals, float(np.median(gaps[gaps > 0])) if (gaps > 0).any() else 0.0


def _render(local: np.ndarray, normals: np.ndarray, spacing: float, radius: float, elev: float,
            azim: float) -> _View:
    """Points (N, 3) about the origin with unit normals (N, 3), seen from (elev, azim) as an
    orthographic image of [-radius, radius]²: each point a disc of twice its spacing, nearer discs
    over farther ones, grey by its normal's angle to the light (Lambert)."""
    toward, a = _toward(elev, azim), np.radians(azim)
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    frame = np.stack([right, np.cross(toward, right), toward], axis=1)  # world -> (right, up, toward)
    seen = local @ frame
    xy, depth = seen[:, :2], -seen[:, 2]  # nearer: smaller depth
    step = 2 * radius / PIXELS  # a pixel, in the cloud's units
    pixel = np.floor((xy + radius) / step).astype(np.int64)
    half = int(np.clip(np.ceil(spacing / step), 1, PIXELS // 16))  # disc radius, pixels
    dy, dx = np.mgrid[-half:half + 1, -half:half + 1]
    disc = np.hypot(dy, dx) <= half + 0.5
    rows = (pixel[:, 1, None] + dy[disc]).ravel()
    cols = (pixel[:, 0, None] + dx[disc]).ravel()
    owner = np.repeat(np.arange(len(local)), int(disc.sum()))
    inside = (rows >= 0) & (rows < PIXELS) & (cols >= 0) & (cols < PIXELS)
    rows, cols, owner = rows[inside], cols[inside], owner[inside]
    order = np.argsort(-depth[owner], kind="stable")  # far first: the nearest disc is written last
    winner = np.full((PIXELS, PIXELS), -1)
    winner[rows[order], cols[order]] = owner[order]
    on = winner >= 0
    facing = normals @ frame
    facing *= np.where(facing[:, 2:] < 0, -1.0, 1.0)  # unoriented: the side facing the viewer
    shade = np.clip(facing @ LIGHT, 0.0, 1.0)
    image = np.ones((PIXELS, PIXELS, 4))
    image[..., :3] = np.where(on, 0.4 + 0.55 * shade[winner], 1.0)[..., None]
    image[..., 3] = on
    # A point is seen when no disc nearer than it by more than a few spacings covers its pixel
    # (a surface at a grazing angle lies that much in front of its own points).
    front = np.where(on, depth[winner], np.inf)[np.clip(pixel[:, 1], 0, PIXELS - 1), np.clip(pixel[:, 0], 0, PIXELS - 1)]
    return _View(image, xy, depth, depth <= front + 6 * max(spacing, step))


def _draw_error_views(fig, points: np.ndarray, eval_index: np.ndarray, errors: np.ndarray, title: str):
    """The VIEWS of error_map in ``fig`` (a Figure or SubFigure), one axes each; the mappable."""
    center, rotation = _shape_frame(points)
    local = (points - center) @ rotation
    radius = float(np.linalg.norm(local, axis=1).max()) or 1.0  # any view fits
    normals, spacing = _unit_normals(local)
    norm, cmap = Normalize(0, ERROR_SCALE), colormaps[ERROR_COLORS]
    size = float(np.clip(3000 / max(len(eval_index), 1), 2, 16))  # marker area: dense sets, small dots
    axes = fig.subplots(1, len(VIEWS), squeeze=False)[0]
    for ax, (elev, azim) in zip(axes, VIEWS):
        view = _render(local, normals, spacing, radius, elev, azim)
        ax.imshow(view.image, origin="lower", extent=(-radius, radius, -radius, radius), interpolation="bilinear")
        seen = np.flatnonzero(view.visible[eval_index])
        seen = seen[np.argsort(-view.depth[eval_index[seen]], kind="stable")]  # far to near: nearer on top
        ax.scatter(*view.xy[eval_index[seen]].T, s=size, c=errors[seen], cmap=cmap, norm=norm,
                   linewidths=0.3 if size >= 8 else 0, edgecolors="0.2")
        ax.set_xlim(-radius, radius), ax.set_ylim(-radius, radius)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"azim {azim:g}°, elev {elev:g}°\n{len(seen)} of {len(eval_index)} points seen", fontsize=7)
    rmse = float(np.sqrt(np.mean(np.square(errors))))
    fig.suptitle(f"{title}\nRMSE {rmse:.2f}° over {len(eval_index)} evaluated points; views about the shape's "
                 "longest axis", fontsize=8)
    return ScalarMappable(norm, cmap)


def error_map(points: np.ndarray, eval_index: np.ndarray, errors: np.ndarray, title: str):
    """Cloud (N, 3) from the three VIEWS, the evaluated points eval_index (M,) each view sees
    coloured by errors (M,) in degrees, a colour bar; a Figure."""
    fig = plt.figure(figsize=(2.4 * len(VIEWS) + 1.0, 3.2), layout="constrained")
    shown = _draw_error_views(fig, points, eval_index, errors, title)
    fig.colorbar(shown, ax=fig.axes, shrink=0.8, extend="max", label=ERROR_LABEL)
    return fig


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


# The arrows' magnifications: the largest that draws the fitted points' displacements at most
# about ARROW_LENGTH long.
ARROW_GAINS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)
ARROW_LENGTH = 0.25  # patch radii, for the 90th percentile of the displacements
PROJECTIONS = ((0, 1), (0, 2), (1, 2))  # the patch frame's axes (x, y, z) each panel shows


def arrow_gain(displacement: np.ndarray) -> int:
    """How much patch_view magnifies displacements (lengths (k,), patch radii) to show them."""
    typical = float(np.quantile(displacement, 0.9)) if len(displacement) else 0.0
    fitting = [g for g in ARROW_GAINS if g * typical <= ARROW_LENGTH]
    return fitting[-1] if fitting and typical > 0 else 1


def patch_view(before: np.ndarray, after: np.ndarray | None, weights: np.ndarray, selected: np.ndarray | None,
               title: str):
    """One patch (r, 3) in its QSTN frame (query point: row 0, at the origin; unit: the patch
    radius), before and after the update (``after`` (r, 3); None: no update), in three
    projections: the points before in grey, after coloured by their weights (r,) with the
    selected ones (indices (k,); None: all) large and ringed, the query point a red star, and
    each point's displacement an arrow from its position before, magnified by :func:`arrow_gain`
    of the selected points' displacements; a Figure."""
    after = before if after is None else after
    moved = after - before
    length = np.linalg.norm(moved, axis=1)
    chosen = np.zeros(len(before), bool)
    chosen[np.arange(len(before)) if selected is None else selected] = True
    gain = arrow_gain(length[chosen])
    fig = plt.figure(figsize=(10.0, 4.4), layout="constrained")
    norm = Normalize(float(weights.min()), float(weights.max()) if weights.max() > weights.min() else float(weights.min()) + 1)
    half = 1.05 * float(np.abs(np.concatenate([before, after])).max() or 1.0)
    axes = fig.subplots(1, len(PROJECTIONS))
    for ax, (i, j) in zip(axes, PROJECTIONS):
        ax.scatter(before[:, i], before[:, j], s=4, c="0.55", linewidths=0, label="before the update")
        ax.scatter(after[~chosen, i], after[~chosen, j], s=8, c=weights[~chosen], cmap="viridis", norm=norm,
                   alpha=0.6, linewidths=0, label="after, not selected")
        shown = ax.scatter(after[chosen, i], after[chosen, j], s=24, c=weights[chosen], cmap="viridis", norm=norm,
                           edgecolors="black", linewidths=0.6,
                           label="after, selected (top-k)" if selected is not None else "after (all fitted)")
        for arrows, alpha in ((~chosen, 0.35), (chosen, 1.0)):  # over the points, so that the fitted ones' show
            if length[arrows].max(initial=0) > 0:
                ax.quiver(before[arrows, i], before[arrows, j], moved[arrows, i], moved[arrows, j], angles="xy",
                          scale_units="xy", scale=1 / gain, width=0.004, headwidth=3.5, color="#d62728",
                          alpha=alpha, zorder=3, label=f"displacement ×{gain}" if alpha == 1 else None)
        ax.plot(before[0, i], before[0, j], "*", ms=14, mfc="none", mec="red", mew=1.0, zorder=4,
                label="query point, before")
        ax.plot(after[0, i], after[0, j], "*", ms=14, color="red", mec="black", mew=0.5, zorder=4,
                label="query point, after")
        ax.set_xlim(-half, half), ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'xyz'[i]} (patch radii)", fontsize=8)
        ax.set_ylabel(f"{'xyz'[j]} (patch radii)", fontsize=8)
        ax.set_title(f"{'xyz'[i]}–{'xyz'[j]} projection", fontsize=8)
        ax.grid(alpha=0.25)
        ax.tick_params(labelsize=7)
    fig.colorbar(shown, ax=axes, shrink=0.75, label="learned weight")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=7, frameon=False)
    fitted = (f"{int(chosen.sum())} of {len(before)} points selected (large, ringed)" if selected is not None
              else f"all {len(before)} points fitted")
    motion = (f"displacement: median {np.median(length[chosen]):.2g}, max {length[chosen].max():.2g} patch radii "
              f"(fitted points), arrows ×{gain}" if length.max() > 0 else "no displacement: the update leaves the points")
    fig.suptitle(f"{title}\nQSTN frame, query point at the origin, unit: the patch radius (its r-th neighbour's "
                 f"distance)\n{fitted}; {motion}", fontsize=8)
    return fig


def error_sheet(clouds: dict[str, tuple], errors: dict[str, dict[str, np.ndarray]]):
    """Error maps side by side: a row per shape, a column per run, on the one scale.

    clouds: shape -> EvaluatedCloud (or (points (N, 3), evaluated indices (M,))); errors: run
    label -> shape -> (M,).
    """
    labels, shapes = list(errors), list(clouds)
    fig = plt.figure(figsize=((2.2 * len(VIEWS) + 0.3) * len(labels) + 1.0, 3.0 * len(shapes)), layout="constrained")
    maps, bar = fig.subfigures(1, 2, width_ratios=[(2.2 * len(VIEWS) + 0.3) * len(labels), 1.0])
    cells = maps.subfigures(len(shapes), len(labels), squeeze=False)
    shown = None
    for row, shape in enumerate(shapes):
        cloud = EvaluatedCloud(*clouds[shape])
        for col, label in enumerate(labels):
            shown = _draw_error_views(cells[row, col], cloud.points, cloud.index, errors[label][shape],
                                      f"{label}: {shape_title(shape, cloud.split)}")
    bar.colorbar(shown, cax=bar.add_axes((0.2, 0.2, 0.18, 0.6)), extend="max", label=ERROR_LABEL)
    return fig


def encode(fig, suffix: str, close: bool = True) -> bytes:
    """A figure as PNG (150 dpi) or PDF bytes (``suffix`` png or pdf), without a timestamp, so the
    same numbers give the same bytes; the figure is closed unless ``close`` is False."""
    buffer = BytesIO()
    fig.savefig(buffer, format=suffix, dpi=150, metadata={"CreationDate": None} if suffix == "pdf" else {"Software": None})
    if close:
        plt.close(fig)
    return buffer.getvalue()


def save(fig, path: Path, close: bool = True) -> None:
    """Write a figure as PNG or PDF, by the path's suffix (:func:`encode`)."""
    atomic_write_bytes(path, encode(fig, Path(path).suffix.lstrip("."), close))
