"""Classic PCA / Jet normals of whole clouds: exact on planes, and equal to CGAL's.

CGAL's ``k`` counts neighbours besides the query: its fit uses the query and its k nearest
neighbours, so ``neighbors=k`` here means patches of k + 1 points (../shared/paper/NOTES.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import torch

from ablate.pipeline.classic import classic_estimator, estimate_normals
from ablate.data.patches import PatchExtractor
from ablate.geometry.frames import to_world
from support import SHARED

CLOUD = SHARED / "data" / "pcpnet" / "armadillo100k.xyz"


def unoriented_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """atan2 form: arccos loses every digit below ~1e-6 degrees."""
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.abs((a * b).sum(-1))))


@pytest.mark.parametrize("method", ["pca", "jet"])
def test_tilted_plane_is_exact_in_the_world_frame(method):
    rng = np.random.default_rng(5)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, rng.normal(size=3))
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    st = rng.uniform(-1, 1, size=(500, 2)) * [1.0, 0.4]
    cloud = st[:, :1] * u + st[:, 1:] * v + rng.normal(size=3)
    got = estimate_normals(cloud, method, neighbors=18).normals
    assert got.shape == (500, 3)
    assert unoriented_degrees(got, np.broadcast_to(normal, got.shape)).max() < 1e-3  # float32 patches


def test_pca_shortcut_equals_the_experiment_path():
    # estimate_normals fits PCA to the raw neighbourhood; a classic experiment runs the PCA
    # estimator on the (float32) patches in their frame. The plane is the same.
    cloud = np.random.default_rng(6).normal(size=(3000, 3)) * [1.0, 0.5, 0.1]
    extractor = PatchExtractor(cloud)
    patches = extractor.extract(np.arange(len(cloud)), 19)
    with torch.no_grad():
        expected = to_world(classic_estimator("pca")(patches.points).normal, patches.rotation).double().numpy()
    assert unoriented_degrees(estimate_normals(cloud, "pca", neighbors=18).normals, expected).max() < 1e-3


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_jet_shortcut_equals_the_experiment_path_in_every_bit(order):
    # estimate_normals calls the classic estimator's fit_jet without its per-point normals.
    cloud = np.random.default_rng(7).normal(size=(3000, 3)) * [1.0, 0.5, 0.1]
    patches = PatchExtractor(cloud).extract(np.arange(len(cloud)), 19)
    with torch.no_grad():
        expected = to_world(classic_estimator("jet", order)(patches.points).normal, patches.rotation).numpy()
    np.testing.assert_array_equal(estimate_normals(cloud, "jet", neighbors=18, order=order).normals, expected)


def test_an_unknown_method_or_order_is_refused():
    cloud = np.random.default_rng(8).normal(size=(100, 3))
    with pytest.raises(ValueError, match="classic method must be 'pca' or 'jet', got 'svd'"):
        estimate_normals(cloud, "svd")
    with pytest.raises(ValueError, match="jet order must be 1, 2, 3 or 4, got 5"):
        estimate_normals(cloud, "jet", order=5)


@pytest.fixture(scope="module")
def cgal_cloud():
    ps3 = pytest.importorskip("CGAL.CGAL_Point_set_3", reason="the `cgal` package is not installed")
    if not CLOUD.exists():
        pytest.skip(f"official PCPNet cloud not found at {CLOUD}")
    point_set = ps3.Point_set_3()
    point_set.read(str(CLOUD))  # far faster than inserting Point_3s one by one from Python
    return np.loadtxt(CLOUD), point_set


def cgal_normals(point_set, method: str, k: int) -> np.ndarray:
    """CGAL's normals (N, 3) of every point; the estimators add the normal map themselves."""
    from CGAL import CGAL_Point_set_processing_3 as psp3

    if method == "jet":
        psp3.jet_estimate_normals(point_set, k, degree_fitting=2)
    else:
        psp3.pca_estimate_normals(point_set, k)
    return np.array([(n.x(), n.y(), n.z()) for n in point_set.normals()])


@pytest.mark.parametrize("method", ["jet", "pca"])
@pytest.mark.parametrize("k", [18, 112])
def test_matches_cgal_on_the_official_armadillo(cgal_cloud, method, k):
    points, point_set = cgal_cloud
    reference = cgal_normals(point_set, method, k)
    ours = estimate_normals(points, method, neighbors=k, order=2).normals
    diff = unoriented_degrees(ours, reference)
    assert np.median(diff) < 0.01
    assert np.percentile(diff, 99) < 0.1
