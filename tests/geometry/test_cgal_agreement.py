"""Our classic PCA / jet normals reproduce CGAL's on the official PCPNet armadillo.

CGAL's ``k`` counts neighbours besides the query: its fit uses the query and its k nearest
neighbours, so ours uses k + 1 points (see /work/shared/paper/NOTES.md, protocol section).
CGAL estimates every point of the cloud (its run dominates the test: ~1 s for the jet at k = 18,
~5 s at k = 112 on the 2-core dev machine); we compare on 2,000 random queries. Measured
differences: median ~1e-11 degrees (jet) and ~1e-14 (PCA), maximum ~3e-9 degrees.
"""

from pathlib import Path

import numpy as np
import pytest
import torch

from ablate.geometry.jet import jet_normals
from ablate.geometry.pca import pca_normals

CLOUD = Path("/work/shared/data/pcpnet/armadillo100k.xyz")

cgal_ps3 = pytest.importorskip("CGAL.CGAL_Point_set_3", reason="the `cgal` package is not installed")
cgal_psp3 = pytest.importorskip("CGAL.CGAL_Point_set_processing_3", reason="the `cgal` package is not installed")
cKDTree = pytest.importorskip("scipy.spatial").cKDTree


@pytest.fixture(scope="module")
def cloud():
    if not CLOUD.exists():
        pytest.skip(f"official PCPNet cloud not found at {CLOUD}")
    points = np.loadtxt(CLOUD, dtype=np.float64)
    point_set = cgal_ps3.Point_set_3()
    point_set.read(str(CLOUD))  # far faster than inserting Point_3s one by one from Python
    assert point_set.size() == len(points)
    return points, point_set, cKDTree(points)


def _cgal_normals(point_set, method: str, k: int) -> np.ndarray:
    """CGAL's normals (N, 3); the estimators add the normal map themselves."""
    estimate = {"jet": cgal_psp3.jet_estimate_normals, "pca": cgal_psp3.pca_estimate_normals}[method]
    if method == "jet":
        estimate(point_set, k, degree_fitting=2)
    else:
        estimate(point_set, k)
    return np.array([(n.x(), n.y(), n.z()) for n in point_set.normals()])


def _unoriented_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unoriented angle in degrees, atan2 form (arccos loses all digits below ~1e-6 degrees)."""
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.abs((a * b).sum(-1))))


@pytest.mark.parametrize("method", ["jet", "pca"])
@pytest.mark.parametrize("k", [18, 112])
def test_matches_cgal(cloud, method, k):
    points, point_set, tree = cloud
    reference = _cgal_normals(point_set, method, k)
    queries = np.random.default_rng(k).choice(len(points), 2000, replace=False)
    _, idx = tree.query(points[queries], k + 1)  # the query itself comes first
    patches = torch.from_numpy(points)[torch.from_numpy(idx)]
    ours = (jet_normals(patches, 2) if method == "jet" else pca_normals(patches)).numpy()
    diff = _unoriented_degrees(ours, reference[queries])
    assert np.median(diff) < 1e-6
    assert np.percentile(diff, 99) < 1e-5
    assert diff.max() < 1e-4
