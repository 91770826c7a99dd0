"""Reading triangle meshes (.off, .obj, .ply) for the benchmark builder.

Faces are kept as they are in the file (no merging, no reordering); polygons are triangulated
as fans. Orientation is not checked: the benchmark is about unoriented normals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".off", ".obj", ".ply")


class MeshFormatError(ValueError):
    """A mesh file that cannot be read."""


def fan_triangulate(polygon: list[int]) -> list[tuple[int, int, int]]:
    """Triangles (v0, vi, vi+1) of a polygon given by its vertex indices."""
    return [(polygon[0], polygon[i], polygon[i + 1]) for i in range(1, len(polygon) - 1)]


def _read_off(path: Path) -> tuple[np.ndarray, np.ndarray]:
    # Comments and blank lines may appear anywhere; the counts may share the header's line.
    lines = [ln.split("#", 1)[0].split() for ln in path.read_text().splitlines()]
    tokens = [t for t in lines if t]
    if not tokens:
        raise MeshFormatError(f"{path}: empty file, expected an OFF header")
    head = tokens[0]
    if not head[0].endswith("OFF"):
        raise MeshFormatError(f"{path}: expected an OFF header, got {' '.join(head)!r}")
    counts, body = (head[1:], tokens[1:]) if len(head) > 1 else (tokens[1], tokens[2:])
    nv, nf = int(counts[0]), int(counts[1])
    if len(body) < nv + nf:
        raise MeshFormatError(f"{path}: expected {nv} vertices and {nf} faces, file ends early")
    vertices = np.array([row[:3] for row in body[:nv]], dtype=np.float64)
    triangles: list[tuple[int, int, int]] = []
    for row in body[nv : nv + nf]:
        k = int(row[0])  # extra tokens after the k indices are a colour
        triangles.extend(fan_triangulate([int(t) for t in row[1 : k + 1]]))
    return vertices, np.array(triangles, dtype=np.int64).reshape(-1, 3)


def _read_trimesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    # process=False keeps vertices and faces as in the file; force="mesh" joins a scene's parts.
    mesh = trimesh.load(path, process=False, force="mesh")
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh: vertices (V, 3) float64, faces (F, 3) int64.

    Raises MeshFormatError naming the file when it is missing, unreadable, inconsistent or has
    no area to sample (the builder reads every mesh before it writes the first cloud).
    """
    path = Path(path)
    if not path.is_file():
        raise MeshFormatError(f"{path}: mesh file not found")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshFormatError(f"{path}: unsupported mesh format, expected one of {', '.join(MESH_SUFFIXES)}")
    try:
        vertices, faces = _read_off(path) if suffix == ".off" else _read_trimesh(path)
    except MeshFormatError:
        raise
    except Exception as err:  # any parser failure is reported as the file being unreadable
        raise MeshFormatError(f"{path}: cannot read mesh ({type(err).__name__}: {err})") from None
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(faces) == 0:
        raise MeshFormatError(f"{path}: expected vertices and at least one triangle")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshFormatError(f"{path}: face index out of range [0, {len(vertices)})")
    if not np.isfinite(vertices).all():
        raise MeshFormatError(f"{path}: non-finite vertex coordinates")
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    if not np.linalg.norm(np.cross(b - a, c - a), axis=1).sum() > 0:
        raise MeshFormatError(f"{path}: every face has zero area, nothing to sample; check the file")
    return vertices, faces


def find_mesh(mesh_dir: str | Path, name: str) -> Path:
    """The file ``mesh_dir/name`` with a supported suffix; MeshFormatError if there is none."""
    for suffix in MESH_SUFFIXES:
        path = Path(mesh_dir) / f"{name}{suffix}"
        if path.is_file():
            return path
    raise MeshFormatError(f"{Path(mesh_dir) / name}: mesh not found (tried {', '.join(MESH_SUFFIXES)})")
