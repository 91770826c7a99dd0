"""Pictures: error maps and patch views in a run's figures/ and TensorBoard, and the two-run sheet."""

from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest
from plyfile import PlyData
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from ablate import runs
from ablate.config import ConfigError
from ablate.cli.sheet import main as sheet
from support import run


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
