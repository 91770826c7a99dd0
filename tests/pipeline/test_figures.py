"""Pictures: error maps and patch views in a run's figures/ and TensorBoard, and the two-run sheet."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from matplotlib.quiver import Quiver
from plyfile import PlyData
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from ablate import runs
from ablate.core import drawing
from ablate.core.config import ConfigError
from ablate.cli.sheet import main as sheet
from ablate.pipeline.figures import figure_title
from support import run

AXES = np.array([3.0, 2.0, 1.0])  # the test ellipsoid's semi-axes along world x, y, z


def _ellipsoid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3), outward unit normals (n, 3)) of the ellipsoid AXES, evenly spread (Fibonacci)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5 ** 0.5) * i
    unit = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    normals = unit / AXES
    return unit * AXES, normals / np.linalg.norm(normals, axis=1, keepdims=True)


def test_error_map_views_the_shape_upright_from_three_sides_and_each_sees_its_own_side():
    """The longest axis (world x) is up, the shortest (z) faces the first view; a view draws the
    evaluated points on the side facing it, coloured by their own errors, and not the far side."""
    points, normals = _ellipsoid(20000)
    index = np.arange(0, len(points), 7)
    errors = np.arange(len(index)) * 0.01  # unique: a drawn colour value names its point
    fig = drawing.error_map(points, index, errors, "ellipsoid · No noise")
    views = [ax for ax in fig.axes if ax.images]
    assert len(views) == len(drawing.VIEWS) == 3
    front, side, up = np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    for ax, (elev, azim) in zip(views, drawing.VIEWS):
        e, a = np.radians(elev), np.radians(azim)
        toward = np.cos(e) * np.cos(a) * front + np.cos(e) * np.sin(a) * side + np.sin(e) * up
        facing = normals[index] @ toward
        drawn = ax.collections[0]
        seen = np.rint(drawn.get_array() / 0.01).astype(int)
        assert set(np.flatnonzero(facing > 0.3)) <= set(seen)
        assert not set(np.flatnonzero(facing < -0.3)) & set(seen)
        assert drawn.norm.vmin == 0 and drawn.norm.vmax == drawing.ERROR_SCALE
        assert f"{len(seen)} of {len(index)} points seen" in ax.get_title()
    bar = next(ax for ax in fig.axes if ax.get_ylabel() == drawing.ERROR_LABEL)
    assert bar.get_ylabel() == "angle error (degrees)"
    assert "ellipsoid · No noise" in fig.get_suptitle()


def test_patch_view_labels_its_frame_and_draws_the_update_as_arrows():
    """A flat patch whose points all rise by 0.004 patch radii: arrows magnified x50 (the largest
    gain that keeps them under 0.25), the query point marked before and after, the selected
    points ringed, the weights' colour bar."""
    u, v = np.meshgrid(np.linspace(-0.7, 0.7, 8), np.linspace(-0.7, 0.7, 8))
    before = np.stack([u.ravel(), v.ravel(), np.zeros(64)], axis=1)
    before[[0, 27]] = before[[27, 0]]  # the query point (row 0) at the origin's neighbour, moved there
    before[0] = 0.0
    after = before + [0.0, 0.0, 0.004]
    selected = np.arange(0, 64, 4)
    fig = drawing.patch_view(before, after, np.linspace(0.1, 0.9, 64), selected, "shape · No noise, point 7")
    panels = [ax for ax in fig.axes if "patch radii" in ax.get_xlabel()]
    assert [(ax.get_xlabel(), ax.get_ylabel()) for ax in panels] == [
        ("x (patch radii)", "y (patch radii)"), ("x (patch radii)", "z (patch radii)"), ("y (patch radii)", "z (patch radii)")]
    assert drawing.arrow_gain(np.full(16, 0.004)) == 50
    xz = panels[1]
    arrows = [c for c in xz.collections if isinstance(c, Quiver)]
    assert [q.N for q in arrows] == [48, 16] and all(q.scale == pytest.approx(1 / 50) for q in arrows)
    assert np.allclose(arrows[1].U, 0.0) and np.allclose(arrows[1].V, 0.004)
    stars = [line.get_xydata()[0] for line in xz.lines if line.get_marker() == "*"]
    assert np.allclose(stars, [[0.0, 0.0], [0.0, 0.004]])  # the query point before and after
    ringed = [c for c in xz.collections if not isinstance(c, Quiver) and len(c.get_edgecolors())
              and np.allclose(c.get_edgecolors()[0][:3], 0.0)]
    assert len(ringed) == 1 and len(ringed[0].get_offsets()) == 16
    assert any(ax.get_ylabel() == "learned weight" for ax in fig.axes)
    assert "16 of 64 points selected" in fig.get_suptitle() and "arrows ×50" in fig.get_suptitle()
    still = drawing.patch_view(before, None, np.ones(64), None, "no update")
    assert not any(isinstance(c, Quiver) for ax in still.axes for c in ax.collections)
    assert "no displacement" in still.get_suptitle() and "all 64 points fitted" in still.get_suptitle()


def test_split_names_in_titles_are_the_readable_ones():
    splits = {"None": ["a", "b"], "0.00125": ["c"], "Gradient": ["c"]}
    assert drawing.split_label("c", splits) == "Low noise (σ=0.00125), Gradient"
    assert drawing.shape_title("a", drawing.split_label("a", splits)) == "a · No noise"
    assert drawing.shape_title("z", drawing.split_label("z", splits)) == "z"
    run_dir = Path("runs/meshes/cpu/full/r256-k50-o3-s0-34ef6b6657")
    assert figure_title(run_dir, "a", splits) == "full/r256-k50-o3-s0-34ef6b6657: a · No noise"


def test_error_sheet_is_a_map_per_shape_and_run_on_one_scale():
    points, _ = _ellipsoid(3000)
    clouds = {"e": drawing.EvaluatedCloud(points, np.arange(0, 3000, 30), "No noise"),
              "f": drawing.EvaluatedCloud(points * 2, np.arange(0, 3000, 30), "Stripes")}
    errors = {run: {shape: np.full(100, level) for shape in clouds} for run, level in (("A", 5.0), ("B", 30.0))}
    fig = drawing.error_sheet(clouds, errors)
    assert len([ax for ax in fig.axes if ax.images]) == 2 * 2 * len(drawing.VIEWS)
    cells = fig.subfigs[0].subfigs  # a subfigure per (shape, run), row by row
    assert [cell.get_suptitle().splitlines()[0] for cell in cells] == [
        "A: e · No noise", "B: e · No noise", "A: f · Stripes", "B: f · Stripes"]
    assert all(len([ax for ax in cell.axes if ax.images]) == 3 for cell in cells)
    assert fig.subfigs[1].axes[0].get_ylabel() == drawing.ERROR_LABEL


def _picture(path) -> np.ndarray:
    """The image of a PNG, checked to be a real picture: several colours, not one flat fill."""
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 200
    assert len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 50
    return image


@pytest.fixture(scope="module")
def pictured(tiny_data, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("pictured")
    summary = run(["+experiment=full", "k=20", "budget=smoke", *tiny_data, "figures.shapes=[octahedron]"], run_dir)
    return run_dir, summary


def test_run_writes_error_maps_patch_views_and_tensorboard_images(pictured):
    run_dir, _ = pictured
    _picture(run_dir / "figures" / "octahedron_errors.png")
    _picture(run_dir / "figures" / "octahedron_patch.png")
    vertex = PlyData.read(str(run_dir / "figures" / "octahedron_errors.ply"))["vertex"]
    index = np.loadtxt(run_dir / runs.NORMALS_DIR / "octahedron.pidx", dtype=np.int64)
    assert len(vertex) == len(index) and {"red", "green", "blue", "error"} <= set(vertex.data.dtype.names)
    metrics = np.genfromtxt(run_dir / runs.METRICS_CSV, delimiter=",", names=True, dtype=None, encoding=None)
    rmse = float(metrics["rmse"][metrics["shape"] == "octahedron"][0])
    assert np.sqrt(np.mean(vertex["error"] ** 2)) == pytest.approx(rmse, abs=1e-3)  # the errors the metrics hold
    images = EventAccumulator(str(run_dir / "tensorboard"), size_guidance={"images": 0}).Reload().Tags()["images"]
    assert {"errors/octahedron", "patch/octahedron"} <= set(images)


def test_an_unknown_figure_shape_is_refused_before_training(tiny_data, tmp_path):
    with pytest.raises(ConfigError, match="figures.shapes: nope not among the test shapes"):
        run(["budget=smoke", *tiny_data, "figures.shapes=[nope]"], tmp_path)
    assert not (tmp_path / "checkpoints").exists()


def test_sheet_of_two_runs(pictured, tiny_data, tmp_path):
    run_dir, _ = pictured
    other = tmp_path / "baseline"
    run(["+experiment=baseline", "budget=smoke", *tiny_data], other)
    out = tmp_path / "sheet.png"
    assert sheet([str(run_dir), str(other), "--shapes", "octahedron", "sphere_analytic", "--label", "full",
                  "--label", "baseline", "--out", str(out)]) == 0
    _picture(out)
    assert sheet([str(run_dir), str(tmp_path), "--out", str(out)]) == 2  # not a run folder: refused
