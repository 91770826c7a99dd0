"""Building a complete PCPNet-format benchmark folder from meshes and analytic shapes.

Clouds per shape (names as PCPNet's):
- every shape: ``NAME`` (clean) and ``NAME_noise_white_1.00e-02`` / ``_5.00e-02`` / ``_1.00e-01``;
- non-analytic test shapes also ``NAME_ddist_minmax`` (gradient) and
  ``NAME_ddist_minmax_layers`` (stripes).

Lists: ``trainingset_whitenoise.txt`` (train shapes × 4 variants), the six TEST_LISTS (None and
the noise splits include the analytic shapes, Gradient and Stripes leave them out), and
``validationset_whitenoise.txt``: the clean and noisy variants of the ``validation`` shapes
(a few test shapes named in the data config).

The random generator is reset to ``seed`` before each cloud, so every variant of a shape starts
from the same state (a noisy cloud is the clean sample plus noise) and a build is reproducible
byte for byte. The ``.pidx`` draw uses its own generator seeded with ``seed``: the same indices
for every cloud. ``ablate_benchmark.json`` is written last; a build without it is resumed,
skipping clouds already written by an interrupted build of the same parameters.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import filelock
import numpy as np

from ablate.core import console
from ablate.core.atomic import atomic_write_text, is_temporary, remove_leftovers
from ablate.core.memory import refuse_beyond_memory
from ablate.core.splits import TEST_LISTS
from ablate.data import recipe
from ablate.data.fetch import located_or_refused
from ablate.data.meshes import MeshFormatError, find_mesh, read_mesh
from ablate.data.pcpnet import (
    MARKER,
    TRAIN_LIST,
    VALIDATION_LIST,
    PCPNetFormatError,
    PointCloud,
    check_benchmark,
    write_shape,
    write_shape_list,
)
from ablate.data.recipe import RoundedBox
from ablate.data.shapes import ANALYTIC, PROCEDURAL

BUILDER_VERSION = 1
PARTIAL = "ablate_benchmark.partial.json"  # parameters of a build in progress
BUILD_LOCK = "ablate_benchmark.lock"  # held while a process builds or checks the folder
log = logging.getLogger(__name__)

Shape = tuple[np.ndarray, np.ndarray] | RoundedBox


BUILD_BYTES_PER_POINT = 200


class BenchmarkConfigError(ValueError):
    """A data configuration that cannot give a benchmark (one-line message)."""


@dataclass(frozen=True)
class Cloud:
    """One cloud to build: its name, its shape, a density variant and a noise level."""

    name: str
    shape: str
    density: str | None = None  # None, "gradient" or "stripes"
    noise: float = 0.0


def noise_name(shape: str, level: float) -> str:
    return f"{shape}_noise_white_{level:.2e}"


def _noise_variants(shape: str) -> list[Cloud]:
    return [Cloud(shape, shape)] + [Cloud(noise_name(shape, lv), shape, noise=lv) for lv in recipe.NOISE_LEVELS]


def plan_benchmark(
    train: list[str], test: list[str], analytic: list[str], validation: list[str] = ()
) -> tuple[list[Cloud], dict[str, list[str]]]:
    """The clouds to build and the list files, {list file name: cloud names}."""
    test_all = list(test) + list(analytic)
    noisy = {s: _noise_variants(s) for s in list(train) + test_all}
    gradient = [Cloud(f"{s}_ddist_minmax", s, density="gradient") for s in test]
    stripes = [Cloud(f"{s}_ddist_minmax_layers", s, density="stripes") for s in test]
    lists = {TRAIN_LIST: [c.name for s in train for c in noisy[s]]}
    for i, split in enumerate(list(TEST_LISTS)[:4]):  # None and the three noise levels
        lists[TEST_LISTS[split]] = [noisy[s][i].name for s in test_all]
    lists[TEST_LISTS["Gradient"]] = [c.name for c in gradient]
    lists[TEST_LISTS["Stripes"]] = [c.name for c in stripes]
    if validation:
        lists[VALIDATION_LIST] = [c.name for s in validation for c in noisy[s]]
    clouds = [c for s in noisy for c in noisy[s]] + gradient + stripes
    return clouds, lists


def make_cloud(cloud: Cloud, shape: Shape, n_points: int, seed: int, pidx: np.ndarray) -> PointCloud:
    """Sample one cloud with the generator reset to ``seed``."""
    rng = np.random.default_rng(seed)
    if isinstance(shape, RoundedBox):
        if cloud.density is not None:
            raise ValueError(f"{cloud.name}: analytic shapes have no density variants")
        points, normals = recipe.sample_rounded_box(shape, n_points, rng)
    else:
        vertices, faces = shape
        density = {
            None: None,
            "gradient": recipe.gradient_density,
            "stripes": recipe.stripes_density,
        }[cloud.density]
        factor = None if density is None else density(vertices, faces)
        points, normals = recipe.sample_mesh(vertices, faces, n_points, rng, factor)
    if cloud.noise:
        points = recipe.add_noise(points, cloud.noise, rng)
    return PointCloud(cloud.name, points.astype(np.float32), normals.astype(np.float32), pidx, None)


CLOUD_FILES = ("xyz", "normals", "pidx", "curv")


def _read_partial(partial: Path) -> dict | None:
    """The parameters of an unfinished build (its partial marker), or None (none, or unreadable)."""
    try:
        return json.loads(partial.read_text())
    except (OSError, ValueError):
        return None


def _remove_clouds(root: Path, params: dict | None) -> None:
    """Remove the cloud files of the unfinished build of ``params`` (every cloud file in root where
    its marker is unreadable)."""
    try:
        names = [cloud.name for cloud in plan_benchmark(**params["shapes"])[0]]
    except (TypeError, KeyError):
        names = sorted({p.stem for ext in CLOUD_FILES for p in root.glob(f"*.{ext}")})
    for name in names:
        for ext in CLOUD_FILES:
            (root / f"{name}.{ext}").unlink(missing_ok=True)


def _cloud_done(root: Path, name: str) -> bool:
    # write_shape writes .pidx last, each file atomically.
    return all((root / f"{name}.{ext}").is_file() for ext in ("xyz", "normals", "pidx"))


def _refuse_foreign(root: Path) -> None:
    """BenchmarkConfigError unless ``root`` is missing, empty or a build of ablate (finished or under
    way): what a user keeps there is never built over, nor removed by a later build."""
    if not root.is_dir() or (root / MARKER).exists() or (root / PARTIAL).exists():
        return
    foreign = next((e for e in sorted(root.iterdir()) if e.name != BUILD_LOCK and not is_temporary(e)), None)
    if foreign is not None:
        raise BenchmarkConfigError(f"data.root={root} holds {foreign.name} and no build of ablate: a benchmark is "
                                   "built only into an empty folder or one ablate built; give data.root a new folder")


def build_benchmark(
    out_root: str | Path,
    shapes: Mapping[str, Shape],
    train: list[str],
    test: list[str],
    analytic: list[str],
    validation: list[str] = (),
    n_points: int = 100_000,
    n_eval: int = 5000,
    seed: int = 3627473,
    progress: bool = True,
    source: str = "",
) -> Path:
    """Write a complete PCPNet benchmark folder into ``out_root``; return it.

    shapes: name -> (vertices (V, 3), faces (F, 3)) or RoundedBox; analytic names missing from
    it are taken from shapes.ANALYTIC. train / test / analytic / validation: shape names (test
    excludes the analytic ones; validation names are among test + analytic).
    """
    root = Path(out_root)
    shapes = dict(shapes)
    for name in analytic:
        shapes.setdefault(name, ANALYTIC.get(name))
    missing = [s for s in [*train, *test, *analytic] if shapes.get(s) is None]
    if missing:
        raise BenchmarkConfigError(f"no shape given for {', '.join(missing)}")
    stray = [s for s in validation if s not in [*test, *analytic]]
    if stray:
        raise BenchmarkConfigError(f"validation shapes {', '.join(stray)} are not test shapes")
    if n_eval > n_points:
        raise BenchmarkConfigError(f"n_eval={n_eval} exceeds n_points={n_points}")

    params = {
        "builder_version": BUILDER_VERSION,
        "seed": seed,
        "n_points": n_points,
        "n_eval": n_eval,
        "shapes": {"train": list(train), "test": list(test), "analytic": list(analytic), "validation": list(validation)},
        "source": source,
    }
    root.mkdir(parents=True, exist_ok=True)
    partial = root / PARTIAL
    _refuse_foreign(root)
    # Resume only a build of the same parameters. The clouds of an unfinished build of other
    # parameters are removed first, and only then is the partial marker rewritten: a later
    # resume of this build must never take them for its own (a build killed while removing
    # them removes them again).
    previous = _read_partial(partial)
    resume = previous == params
    if partial.is_file() and not resume:
        _remove_clouds(root, previous)
    atomic_write_text(partial, json.dumps(params, indent=2))
    remove_leftovers(root)  # a build killed inside a write: its temporary file

    clouds, lists = plan_benchmark(train, test, analytic, validation)
    pidx = np.random.default_rng(seed).choice(n_points, n_eval, replace=False).astype(np.int64)
    for cloud in console.progress(clouds, f"building the benchmark in {root}", "cloud", show=progress):
        if resume and _cloud_done(root, cloud.name):
            continue
        write_shape(root, make_cloud(cloud, shapes[cloud.shape], n_points, seed, pidx))
    for list_file, names in lists.items():
        write_shape_list(root, list_file, names)
    atomic_write_text(root / MARKER, json.dumps({**params, "clouds": len(clouds)}, indent=2))
    partial.unlink()
    return root


# ----------------------------------------------------------------------------- from a config


def _get(cfg: Any, key: str, default: Any = None) -> Any:
    value = cfg.get(key, default) if hasattr(cfg, "get") else getattr(cfg, key, default)
    return default if value is None else value


def _count(cfg: Any, key: str, default: int, minimum: int = 1) -> int:
    value = _get(cfg, key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise BenchmarkConfigError(f"data.{key}={value!r}: expected an integer >= {minimum}")
    return value


def _build_args(cfg: Any) -> dict[str, Any]:
    return {
        "train": list(_get(cfg, "train", [])),
        "test": list(_get(cfg, "test", [])),
        "analytic": list(_get(cfg, "analytic", [])),
        "validation": list(_get(cfg, "validation", [])),
        "n_points": _count(cfg, "n_points", 100_000),
        "n_eval": _count(cfg, "n_eval", 5000),
        "seed": _count(cfg, "seed", 3627473, minimum=0),
    }


def _load_shapes(kind: str, cfg: Any, names: list[str]) -> tuple[dict[str, Shape], str]:
    if kind == "procedural":
        unknown = [n for n in names if n not in PROCEDURAL]
        if unknown:
            raise BenchmarkConfigError(f"unknown procedural shapes {', '.join(unknown)} (known: {', '.join(PROCEDURAL)})")
        return {n: PROCEDURAL[n]() for n in names}, "procedural"
    mesh_dir = _mesh_dir(cfg)
    try:
        return {n: read_mesh(find_mesh(mesh_dir, n)) for n in names}, str(mesh_dir.resolve())
    except MeshFormatError as err:
        raise BenchmarkConfigError(str(err)) from None


def _mesh_dir(cfg: Any) -> Path:
    """The folder of a meshes benchmark's meshes: data.mesh_dir, or the fetched copy."""
    mesh_dir = _get(cfg, "mesh_dir")
    if not mesh_dir or str(mesh_dir) == "???":
        raise BenchmarkConfigError("data.mesh_dir is not set: point it at a folder of .off/.obj/.ply meshes")
    return _located("data.mesh_dir", mesh_dir, "meshes")


def _located(key: str, configured: str | Path, dataset: str) -> Path:
    """The folder ``key`` names, or else the copy ``ablate data fetch`` made (data/fetch.py)."""
    try:
        return located_or_refused(key, configured, dataset)
    except ValueError as err:
        raise BenchmarkConfigError(str(err)) from None


def ensure_benchmark(data_cfg: Any) -> Path:
    """The benchmark folder of a data config, built on first use; returns its root.

    kind=procedural: built from shapes.PROCEDURAL into ``root``; kind=meshes: built from the
    meshes in ``mesh_dir``; kind=pcpnet: ``root`` is only checked. A ``mesh_dir`` or pcpnet ``root``
    that does not exist means the copy ``ablate data fetch`` made, if there is one. A builder root whose marker
    records other parameters is an error (delete it or choose another root).
    Raises BenchmarkConfigError with a one-line message for a bad config.
    """
    kind = _get(data_cfg, "kind")
    root = _get(data_cfg, "root")
    if not root:
        raise BenchmarkConfigError("data.root is not set")
    root = Path(root)
    if kind == "pcpnet":
        root = _located("data.root", root, "pcpnet")
        try:
            check_benchmark(root)
        except PCPNetFormatError as err:
            raise BenchmarkConfigError(str(err)) from None
        return root
    if kind not in ("procedural", "meshes"):
        raise BenchmarkConfigError(f"data.kind={kind!r}: expected procedural, meshes or pcpnet")
    args = _build_args(data_cfg)
    if not args["train"] or not args["test"]:
        raise BenchmarkConfigError(f"data config of kind {kind} needs non-empty train and test shape lists")
    if (root / MARKER).is_file():  # built: the marker is written last, atomically
        return _built(root, kind, data_cfg, args)
    if kind == "meshes":  # before the root is made: a build refused for its meshes leaves nothing
        _mesh_dir(data_cfg)
    # A cloud is sampled, and its noisy variants made, in memory: about 200 bytes a point at its
    # peak (bench/bench_memory_sizes.py: 215 for a 1.5-million-point build, imports included).
    refuse_beyond_memory("data.n_points", args["n_points"], BUILD_BYTES_PER_POINT, "building a cloud of that many points",
                         error=BenchmarkConfigError)
    # Two runs started at once on a fresh root (a parallel sweep's first jobs) build it once:
    # the second waits for the first's marker instead of racing it through the same files.
    # An OS file lock: a killed builder leaves no stale lock, and the next one resumes its build.
    if root.exists() and not root.is_dir():
        raise BenchmarkConfigError(f"data.root={root} is a file, not a folder: set data.root to a folder")
    _refuse_foreign(root)
    lock = filelock.FileLock(root / BUILD_LOCK)
    try:
        root.mkdir(parents=True, exist_ok=True)
        try:
            lock.acquire(timeout=0)
        except filelock.Timeout:
            log.info("waiting for another process building %s", root)
            lock.acquire()
    except OSError as err:
        raise BenchmarkConfigError(f"data.root={root}: cannot build a benchmark there ({err.strerror}); "
                                   "set data.root to a writable folder") from None
    try:
        return _built(root, kind, data_cfg, args)
    finally:
        lock.release()


def _built(root: Path, kind: str, data_cfg: Any, args: dict) -> Path:
    """root, checked against its marker, or built there first (only under the build lock)."""
    marker = root / MARKER
    if marker.is_file():
        try:
            built = json.loads(marker.read_text())
        except ValueError as err:
            raise BenchmarkConfigError(f"{marker}: not a readable benchmark marker ({err}); "
                                       "delete the folder to build it again") from None
        wanted = {k: args[k] for k in ("n_points", "n_eval", "seed")}
        wanted["shapes"] = {k: args[k] for k in ("train", "test", "analytic", "validation")}
        if {k: built.get(k) for k in wanted} != wanted or built.get("builder_version") != BUILDER_VERSION:
            raise BenchmarkConfigError(
                f"{root} holds a benchmark built with other parameters ({marker.name}); delete it or set data.root elsewhere"
            )
        return root
    shapes, source = _load_shapes(kind, data_cfg, args["train"] + args["test"])
    return build_benchmark(root, shapes, source=source, progress=bool(_get(data_cfg, "progress", True)), **args)


def benchmark_record(name: str, root: Path) -> dict[str, Any]:
    """What a run records of the benchmark it was tested on: its name, folder and, from the
    folder's marker (absent for an official PCPNet folder), the builder version, seed and size."""
    try:
        marker = json.loads((Path(root) / MARKER).read_text())
    except (OSError, ValueError):
        marker = {}
    if not isinstance(marker, dict):
        marker = {}
    return {"name": name, "root": str(root), "builder_version": marker.get("builder_version"),
            "seed": marker.get("seed"), "n_points": marker.get("n_points")}
