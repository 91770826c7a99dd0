"""Folders whose files ablate reads and never writes into: a benchmark's root, a folder of
meshes and, for one named output file (``ablate predict output=``), a run folder.

One check for every place a user names: predict's ``output=``, a run's or a sweep's folder
(``hydra.run.dir``, ``hydra.sweep.dir``), evaluate's ``runs_dir`` and ``ablate report --out``.
A place is refused when it is such a folder or lies anywhere inside one. It is judged where the
writes will land, before any folder is made: ``..`` and symbolic links are resolved first, so
``new/../BENCH`` (``new`` missing) is the benchmark, and so is a link to it.
"""

from __future__ import annotations

import os
from pathlib import Path

from ablate.data.meshes import MESH_SUFFIXES
from ablate.data.pcpnet import MARKER, TRAIN_LIST
from ablate.runs.schema import SUMMARY

# Files that make a folder a benchmark's: ablate's build marker, the PCPNet training list.
BENCHMARK_MARKERS = (MARKER, TRAIN_LIST)
# Files that make a folder a mesh folder: the mesh formats that are never point clouds (a .ply
# may be either; predict checks an existing .ply output itself).
MESH_ONLY = tuple(suffix for suffix in MESH_SUFFIXES if suffix != ".ply")


def protected_folder(path: str | Path, runs: bool = False) -> str | None:
    """Why ``path`` may not be written, as a clause for a message ("inside the benchmark folder
    ROOT, whose files are ..." or "the benchmark folder ROOT itself, ..."); None where it may.
    ``runs``: inside a run folder too (for one output file: a run's folder is its own run's alone)."""
    path = resolved(path)
    for folder in (path, *path.parents):
        if not folder.is_dir():
            continue
        if any((folder / marker).is_file() for marker in BENCHMARK_MARKERS):
            return _place(folder, path, "the benchmark folder", "whose files are inputs and ground truth")
        if runs and (folder / SUMMARY).is_file():
            return _place(folder, path, "the run folder", "whose files are that run's record and results")
        mesh = _a_mesh(folder)
        if mesh is not None:
            return _place(folder, path, "the mesh folder", f"whose meshes (such as {mesh}) benchmarks are built from")
    return None


def resolved(path: str | Path) -> Path:
    """Where writing to ``path`` lands: absolute, symbolic links followed and ``..`` applied as the
    system will once the missing folders are made (``new/../x`` is ``x``, ``link/..`` the link
    target's parent)."""
    return Path(os.path.realpath(Path(path).expanduser()))


def _place(folder: Path, path: Path, kind: str, why: str) -> str:
    return f"{kind} {folder} itself, {why}" if folder == path else f"inside {kind} {folder}, {why}"


def _a_mesh(folder: Path) -> str | None:
    """The name of a mesh file directly in ``folder``, if there is one."""
    try:
        return next((entry.name for entry in folder.iterdir() if entry.suffix.lower() in MESH_ONLY), None)
    except OSError:  # not listable (no read permission): not taken for a mesh folder
        return None
