"""The PCPNet point-cloud recipe: area sampling, white noise, density variants, analytic shapes.

Follows the PCPNet authors' generator (their published generation script, as the data README beside the meshes describes it): points drawn on faces
with probability proportional to area times a density factor, uniform inside the face; the
ground-truth normal of a point is its face's normal; Gaussian noise per coordinate with
σ = level / (4.2·√3) × the largest bounding-box side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NOISE_LEVELS: tuple[float, ...] = (0.01, 0.05, 0.1)
N_LAYERS = 30  # stripes of the layered density variant


def face_normals_areas(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (F, 3) and areas (F,) of triangles; degenerate faces get a zero normal."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    norm = np.linalg.norm(cross, axis=1)
    normals = np.divide(cross, norm[:, None], out=np.zeros_like(cross), where=norm[:, None] > 0)
    return normals, 0.5 * norm


def sample_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    n_points: int,
    rng: np.random.Generator,
    density: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``n_points`` on a triangle mesh, faces drawn ∝ area × density.

    vertices: (V, 3); faces: (F, 3) int; density: (F,) non-negative factors or None.
    Returns points (n, 3) float64 and their faces' unit normals (n, 3) float64.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    normals, areas = face_normals_areas(vertices, faces)
    weight = areas if density is None else areas * density
    if not weight.sum() > 0:
        raise ValueError("mesh has no face of positive (density-weighted) area")
    cdf = np.cumsum(weight)
    # searchsorted on the cumulative weights: exact inverse-CDF draw, and the last face is
    # clipped in for u that rounds to the total.
    face = np.minimum(np.searchsorted(cdf, rng.random(n_points) * cdf[-1], side="right"), len(faces) - 1)
    u, v = rng.random(n_points), rng.random(n_points)
    su = np.sqrt(u)
    bary = np.stack([1 - su, su * (1 - v), su * v], axis=1)
    corners = vertices[faces[face]]  # (n, 3 corners, 3)
    points = np.einsum("nk,nkd->nd", bary, corners)
    return points, normals[face]


def noise_sigma(points: np.ndarray, level: float) -> float:
    """σ of the white noise of ``level``: level / (4.2·√3) × the largest bounding-box side."""
    extent = float(np.max(points.max(axis=0) - points.min(axis=0)))
    return level / (4.2 * np.sqrt(3.0)) * extent


def add_noise(points: np.ndarray, level: float, rng: np.random.Generator) -> np.ndarray:
    """``points`` (N, 3) plus independent Gaussian noise of σ = noise_sigma(points, level) per axis."""
    return points + rng.normal(0.0, noise_sigma(points, level), size=points.shape)


def _position_along_diagonal(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """f ∈ [0, 1] per face: its centroid's position along (1, 1, 1) within the bounding box."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centroid = vertices[faces].mean(axis=1)
    return (centroid - lo).sum(axis=1) / (hi - lo).sum()


def gradient_density(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Density factor (F,) of the ``_ddist_minmax`` variant.

    exp((1 − f)·log2(1) + f·log2(0.01)), exactly as the generator writes it (mixing exp and
    log2), so the density falls from 1 at f = 0 to about 0.0013 at f = 1.
    """
    f = _position_along_diagonal(np.asarray(vertices, dtype=np.float64), faces)
    return np.exp((1 - f) * np.log2(1.0) + f * np.log2(0.01))


def stripe_layer_densities(n_layers: int = N_LAYERS) -> np.ndarray:
    """Density of each layer (n_layers,): 2^linspace(log2 0.1, log2 10, n), interleaved.

    Even (0-based) layers take the rising values d[0], d[2], ...; odd layers the falling values
    d[-1], d[-3], ..., so neighbouring layers alternate between sparse and dense.
    """
    d = 2.0 ** np.linspace(np.log2(0.1), np.log2(10.0), n_layers)
    out = np.empty_like(d)
    out[0::2] = d[0::2]
    out[1::2] = d[1::2][::-1]
    return out


def stripe_layer(f: np.ndarray, n_layers: int = N_LAYERS) -> np.ndarray:
    """0-based layer of each f ∈ [0, 1]: min(n, ⌊n·f⌋ + 1) − 1."""
    return np.minimum(n_layers, np.floor(n_layers * f).astype(np.int64) + 1) - 1


def stripes_density(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Density factor (F,) of the ``_ddist_minmax_layers`` variant: the density of each face's layer."""
    f = _position_along_diagonal(np.asarray(vertices, dtype=np.float64), faces)
    return stripe_layer_densities()[stripe_layer(f)]


# ----------------------------------------------------------------------------- analytic shapes


@dataclass(frozen=True)
class RoundedBox:
    """A box of side lengths ``lengths`` (centred at the origin) grown by ``radius``.

    Its surface: 6 flat faces, 12 quarter-cylinder edges and 8 sphere-octant corners.
    """

    radius: float
    lengths: tuple[float, float, float]


def _rounded_box_parts(box: RoundedBox) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The surface parts of a rounded box.

    Returns kind (P,) 0 = face, 1 = edge, 2 = corner; axis (P,) the face normal's axis or the
    edge's direction; signs (P, 3) of the part's offset from the centre (0 where unused); and
    area (P,).
    """
    r, L = box.radius, np.asarray(box.lengths, dtype=np.float64)
    parts = []  # (kind, axis, signs, area)
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        for s in (-1.0, 1.0):  # faces normal to axis a
            parts.append((0, a, s * np.eye(3)[a], L[b] * L[c]))
        for sb in (-1.0, 1.0):  # edges along axis a
            for sc in (-1.0, 1.0):
                parts.append((1, a, sb * np.eye(3)[b] + sc * np.eye(3)[c], L[a] * np.pi / 2 * r))
    for sx in (-1.0, 1.0):  # sphere octants at the corners
        for sy in (-1.0, 1.0):
            for sz in (-1.0, 1.0):
                parts.append((2, 0, np.array([sx, sy, sz]), np.pi * r * r / 2))
    kinds, axes, signs, areas = zip(*parts)
    return np.array(kinds), np.array(axes), np.array(signs), np.array(areas)


def sample_rounded_box(box: RoundedBox, n_points: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``n_points`` uniformly by area on a rounded box, with exact normals.

    Returns points (n, 3) float64 and unit normals (n, 3) float64. Every point is
    core + radius·normal, core being its closest point on the inner box.
    """
    kind, axis, signs, area = _rounded_box_parts(box)
    half = np.asarray(box.lengths, dtype=np.float64) / 2
    cdf = np.cumsum(area)
    part = np.minimum(np.searchsorted(cdf, rng.random(n_points) * cdf[-1], side="right"), len(area) - 1)
    u = rng.random((n_points, 2))
    k, a, s = kind[part], axis[part], signs[part]
    rows = np.arange(n_points)
    b, c = (a + 1) % 3, (a + 2) % 3

    core = s * half  # corner of the inner box, or the face / edge's offset
    normal = np.zeros((n_points, 3))
    # Flat faces: normal ±e_a, position free along the two other axes.
    face = k == 0
    normal[face] = s[face]
    for other, col in ((b, 0), (c, 1)):
        core[rows[face], other[face]] = (2 * u[face, col] - 1) * half[other[face]]
    # Edges: position free along a; normal sweeps a quarter circle between ±e_b and ±e_c.
    edge = k == 1
    core[rows[edge], a[edge]] = (2 * u[edge, 0] - 1) * half[a[edge]]
    theta = u[edge, 1] * np.pi / 2
    normal[rows[edge], b[edge]] = s[rows[edge], b[edge]] * np.cos(theta)
    normal[rows[edge], c[edge]] = s[rows[edge], c[edge]] * np.sin(theta)
    # Corners: uniform on the sphere octant of the corner's signs (z uniform, azimuth uniform).
    corner = k == 2
    z = u[corner, 0]
    phi = u[corner, 1] * np.pi / 2
    rho = np.sqrt(1 - z * z)
    normal[corner] = s[corner] * np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    return core + box.radius * normal, normal
