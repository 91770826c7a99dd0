from __future__ import annotations

import numpy as np
import pytest

from ablate.data import recipe
from ablate.data.meshes import MeshFormatError, read_mesh
from ablate.data.recipe import RoundedBox, sample_mesh, sample_rounded_box
from ablate.data.shapes import ANALYTIC, PROCEDURAL, convex_mesh, grid_mesh


def cube():
    """The cube [-1, 1]³ as 12 triangles."""
    return convex_mesh(np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T)


def strip(n_cells=300):
    """A flat strip along x over [0, 1], so that the density position f is x (to 1e-6)."""
    return grid_mesh(lambda u, v: np.stack([u, 1e-6 * v, 0 * u], -1), n_cells + 1, 2, False, False)


@pytest.mark.parametrize("level", recipe.NOISE_LEVELS)
def test_noise_profile(level):
    vertices, faces = cube()
    clean, normals = sample_mesh(vertices, faces, 20000, np.random.default_rng(0))
    np.testing.assert_allclose(np.abs((clean * normals).sum(1)), 1, atol=1e-12)  # on the faces
    noisy = recipe.add_noise(clean, level, np.random.default_rng(1))
    sigma = level / (4.2 * np.sqrt(3)) * 2.0  # largest bounding-box side of the cube: 2
    distance = np.abs((noisy * normals).sum(1)) - 1  # to each point's face plane
    assert np.sqrt(np.mean(distance**2)) == pytest.approx(sigma, rel=0.03)

    sphere, _ = sample_rounded_box(ANALYTIC["sphere_analytic"], 20000, np.random.default_rng(2))
    noisy = recipe.add_noise(sphere, level, np.random.default_rng(3))
    sigma = recipe.noise_sigma(sphere, level)
    assert sigma == pytest.approx(level / (4.2 * np.sqrt(3)) * 2.0, rel=1e-3)
    assert np.sqrt(np.mean((np.linalg.norm(noisy, axis=1) - 1) ** 2)) == pytest.approx(sigma, rel=0.03)


def test_gradient_density():
    vertices, faces = strip()
    factor = recipe.gradient_density(vertices, faces)
    assert factor.max() == pytest.approx(1, abs=0.03) and factor.min() == pytest.approx(0.0013, rel=0.05)
    points, _ = sample_mesh(vertices, faces, 200_000, np.random.default_rng(0), factor)
    counts = np.histogram(points[:, 0], bins=10, range=(0, 1))[0]
    # Expected mass of a bin: the integral of exp(c f) over it, c = log2(0.01) as the generator writes.
    c = np.log2(0.01)
    edges = np.linspace(0, 1, 11)
    expected = np.diff(np.exp(c * edges)) / c
    assert np.log(counts[0] / counts[-1]) == pytest.approx(np.log(expected[0] / expected[-1]), abs=0.15)
    np.testing.assert_allclose(counts / counts.sum(), expected / expected.sum(), rtol=0.12)


def test_stripes_density():
    d = recipe.stripe_layer_densities()
    rising = 2 ** np.linspace(np.log2(0.1), np.log2(10), 30)
    # Layer 1, 3, ... (1-based) take rising[0], rising[2], ...; layers 2, 4, ... rising[29], rising[27], ...
    np.testing.assert_allclose(d[[0, 1, 2, 3, 29]], rising[[0, 29, 2, 27, 1]])
    assert sorted(d) == pytest.approx(rising)
    vertices, faces = strip()
    points, _ = sample_mesh(vertices, faces, 200_000, np.random.default_rng(0), recipe.stripes_density(vertices, faces))
    counts = np.bincount(recipe.stripe_layer(points[:, 0]), minlength=30)
    expected = 200_000 * d / d.sum()  # layers of equal area
    assert np.all(np.abs(counts - expected) < 5 * np.sqrt(expected) + 5)
    # Neighbouring outer layers alternate sparse / dense.
    steps = np.sign(np.diff(counts[:10]))
    assert np.all(steps[::2] > 0) and np.all(steps[1::2] < 0)


@pytest.mark.parametrize("name", list(ANALYTIC))
def test_analytic_exact(name):
    box = ANALYTIC[name]
    points, normals = sample_rounded_box(box, 20000, np.random.default_rng(0))
    half = np.asarray(box.lengths) / 2
    core = np.clip(points, -half, half)  # closest point of the inner box
    np.testing.assert_allclose(np.linalg.norm(points - core, axis=1), box.radius, rtol=1e-9)
    np.testing.assert_allclose(normals, (points - core) / box.radius, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-12)
    if name == "sphere_analytic":
        np.testing.assert_allclose(normals, points / np.linalg.norm(points, axis=1, keepdims=True), atol=1e-6)


def test_analytic_area_split():
    points, _ = sample_rounded_box(RoundedBox(1.0, (2.0, 0.0, 0.0)), 40000, np.random.default_rng(0))
    # Capsule: lateral area 2πrL = 4π equals the two caps' 4πr².
    assert np.mean(np.abs(points[:, 0]) <= 1) == pytest.approx(0.5, abs=0.01)


def test_read_mesh_polygons(tmp_path):
    off = tmp_path / "poly.off"
    off.write_text("OFF\n# a quad and a pentagon\n6 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n"
                   "4 0 1 2 3\n5 1 4 5 2 3 255 0 0\n")
    vertices, faces = read_mesh(off)
    assert vertices.shape == (6, 3) and faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 3]]
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    vertices, faces = read_mesh(obj)
    assert vertices.shape == (4, 3) and faces.shape == (2, 3)


@pytest.mark.parametrize(("text", "message"), [
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n", "file ends early"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "face index out of range"),
    ("PLY?\n", "expected an OFF header"),
    ("", "empty file, expected an OFF header"),
    ("# only a comment\n\n", "empty file"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n", "every face has zero area"),
])
def test_read_mesh_errors(tmp_path, text, message):
    bad = tmp_path / "bad.off"
    bad.write_text(text)
    with pytest.raises(MeshFormatError, match=f"bad.off: .*{message}"):
        read_mesh(bad)
    with pytest.raises(MeshFormatError, match="nothing.off"):
        read_mesh(tmp_path / "nothing.off")


@pytest.mark.parametrize("name", list(PROCEDURAL))
def test_procedural_meshes(name):
    vertices, faces = PROCEDURAL[name]()
    assert vertices.dtype == np.float64 and faces.dtype == np.int64 and faces.shape[1] == 3
    assert faces.min() >= 0 and faces.max() < len(vertices)
    _, areas = recipe.face_normals_areas(vertices, faces)
    assert areas.sum() > 0
    if name == "lshape":  # fan-triangulated caps cover the L exactly: 2 × 3 + perimeter 8 × height 0.8
        assert areas.sum() == pytest.approx(12.4)
