"""Procedural shapes for the built-in benchmark: triangle meshes made in code.

Sharp CAD-like solids (box, L- and staircase prisms, capped cylinder, hexagonal prism,
polyhedra), smooth ones (tori, ellipsoid, bumpy sphere, wavy and saddle height-field sheets),
and the three analytic rounded boxes of PCPNet. Every mesh function returns
(vertices (V, 3) float64, faces (F, 3) int64); face orientation is not made consistent, since
the benchmark is about unoriented normals.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import ConvexHull

from ablate.data.meshes import fan_triangulate
from ablate.data.recipe import RoundedBox

Mesh = tuple[np.ndarray, np.ndarray]


def convex_mesh(points: np.ndarray) -> Mesh:
    """Triangulated convex hull of ``points`` (coplanar facets split into triangles)."""
    hull = ConvexHull(points)
    return np.asarray(points, dtype=np.float64), hull.simplices.astype(np.int64)


def extrude(polygon: np.ndarray, height: float) -> Mesh:
    """Prism of a simple 2-D ``polygon`` (n, 2) extruded along z over [-height/2, height/2].

    The caps are fan-triangulated from vertex 0, so the polygon must be star-shaped about it.
    """
    n = len(polygon)
    bottom = np.column_stack([polygon, np.full(n, -height / 2)])
    top = np.column_stack([polygon, np.full(n, height / 2)])
    cap = np.array(fan_triangulate(list(range(n))), dtype=np.int64)
    i, j = np.arange(n), (np.arange(n) + 1) % n
    sides = np.concatenate([np.stack([i, j, j + n], 1), np.stack([i, j + n, i + n], 1)])
    return np.concatenate([bottom, top]), np.concatenate([cap, cap + n, sides])


def grid_mesh(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], nu: int, nv: int, wrap_u: bool, wrap_v: bool) -> Mesh:
    """Mesh of a parametric surface fn(u, v) -> (..., 3) on [0, 1]², two triangles per cell.

    wrap_u / wrap_v join the last row / column to the first (closed directions).
    """
    us = np.arange(nu) / nu if wrap_u else np.linspace(0, 1, nu)
    vs = np.arange(nv) / nv if wrap_v else np.linspace(0, 1, nv)
    u, v = np.meshgrid(us, vs, indexing="ij")
    vertices = fn(u, v).reshape(-1, 3)
    iu = np.arange(nu if wrap_u else nu - 1)
    iv = np.arange(nv if wrap_v else nv - 1)
    a_u, a_v = np.meshgrid(iu, iv, indexing="ij")
    b_u, b_v = (a_u + 1) % nu, (a_v + 1) % nv
    idx = lambda uu, vv: (uu * nv + vv).ravel()  # noqa: E731 - local index helper
    p00, p10, p11, p01 = idx(a_u, a_v), idx(b_u, a_v), idx(b_u, b_v), idx(a_u, b_v)
    faces = np.concatenate([np.stack([p00, p10, p11], 1), np.stack([p00, p11, p01], 1)])
    return vertices, faces.astype(np.int64)


def radial_mesh(radius: Callable[[np.ndarray], np.ndarray], n: int = 4000) -> Mesh:
    """Star-shaped closed surface: a Fibonacci sphere of ``n`` points moved to radius(dir).

    The triangulation is the unit sphere's convex hull, valid for any positive radius function.
    """
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    rho = np.sqrt(1 - z * z)
    dirs = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    _, faces = convex_mesh(dirs)
    return dirs * radius(dirs)[:, None], faces


def torus(major: float, minor: float, nu: int = 128, nv: int = 48) -> Mesh:
    def fn(u, v):
        a, b = 2 * np.pi * u, 2 * np.pi * v
        ring = major + minor * np.cos(b)
        return np.stack([ring * np.cos(a), ring * np.sin(a), minor * np.sin(b)], -1)

    return grid_mesh(fn, nu, nv, wrap_u=True, wrap_v=True)


def height_field(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], n: int = 96) -> Mesh:
    """Open sheet z = fn(x, y) over [-1, 1]²."""
    return grid_mesh(lambda u, v: np.stack([2 * u - 1, 2 * v - 1, fn(2 * u - 1, 2 * v - 1)], -1), n, n, False, False)


def regular_polygon(n: int, radius: float = 1.0) -> np.ndarray:
    a = 2 * np.pi * np.arange(n) / n
    return radius * np.column_stack([np.cos(a), np.sin(a)])


_PHI = (1 + 5**0.5) / 2
_CUBE = np.array(np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], indexing="ij")).reshape(3, -1).T

# Polygons are listed from a vertex they are star-shaped about (see `extrude`).
PROCEDURAL: dict[str, Callable[[], Mesh]] = {
    # sharp
    "box": lambda: convex_mesh(_CUBE * [1.0, 0.7, 0.4]),
    "lshape": lambda: extrude(np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float), 0.8),
    "staircase": lambda: extrude(np.array([[0, 0], [3, 0], [3, 1], [2, 1], [2, 2], [1, 2], [1, 3], [0, 3]], float), 1.2),
    "hex_prism": lambda: convex_mesh(extrude(regular_polygon(6), 1.5)[0]),
    "capped_cylinder": lambda: convex_mesh(extrude(regular_polygon(64), 2.0)[0]),
    "tetrahedron": lambda: convex_mesh(np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)),
    "octahedron": lambda: convex_mesh(np.concatenate([np.eye(3), -np.eye(3)])),
    "icosahedron": lambda: convex_mesh(
        np.array([p for s1 in (-1, 1) for s2 in (-1, 1) for p in ([0, s1, s2 * _PHI], [s1, s2 * _PHI, 0], [s2 * _PHI, 0, s1])], float)
    ),
    # smooth
    "torus": lambda: torus(1.0, 0.35),
    "ring_torus": lambda: torus(1.0, 0.15, nu=160, nv=32),
    "ellipsoid": lambda: radial_mesh(lambda d: 1 / np.sqrt((d**2 / np.array([1.0, 0.6, 0.4]) ** 2).sum(1))),
    "bumpy_sphere": lambda: radial_mesh(lambda d: 1 + 0.15 * np.sin(3 * d[:, 0]) * np.sin(3 * d[:, 1]) * np.sin(3 * d[:, 2] + 1)),
    "wavy_sheet": lambda: height_field(lambda x, y: 0.15 * np.sin(3 * x) * np.cos(2 * y)),
    "saddle_sheet": lambda: height_field(lambda x, y: 0.3 * (x * x - y * y)),
}

ANALYTIC: dict[str, RoundedBox] = {
    "sphere_analytic": RoundedBox(1.0, (0.0, 0.0, 0.0)),
    "cylinder_analytic": RoundedBox(1.0, (2.0, 0.0, 0.0)),
    "sheet_analytic": RoundedBox(0.01, (1.98, 0.5, 0.0)),
}
