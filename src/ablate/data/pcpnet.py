"""Reading and writing the PCPNet benchmark format.

A benchmark folder holds, per shape NAME, the text files ``NAME.xyz`` (x y z per line),
``NAME.normals`` (nx ny nz), ``NAME.pidx`` (one 0-based evaluation index per line) and
optionally ``NAME.curv`` (two principal curvatures), plus list files naming the shapes of each
set, one name a line, without extension.

Parsed shapes are cached as ``.npz`` files outside the benchmark folder (which may be
read-only), keyed by a digest of the source files' contents (a file edited in place with the
same size and modification time is parsed again); a second load reads the files' bytes for the
digest but does not parse them.

Shape names come from list files and become file names, so they must be plain names: no path
separators, no ``..``, nothing absolute. Nothing here writes into a benchmark folder except
``write_shape`` / ``write_shape_list``, which the builder calls on its own output folder.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ablate.core.splits import TEST_LISTS
from ablate.core.atomic import atomic_write, atomic_write_bytes, atomic_write_text

TRAIN_LIST = "trainingset_whitenoise.txt"
MARKER = "ablate_benchmark.json"  # written last by ablate's build (data/benchmark.py): a built benchmark
VALIDATION_LIST = "validationset_whitenoise.txt"  # optional in a benchmark folder

_CACHE_VERSION = "2"


class PCPNetFormatError(ValueError):
    """A benchmark file or folder that does not follow the PCPNet format."""


@dataclass(frozen=True)
class PointCloud:
    """One PCPNet shape.

    points: (N, 3) float32; normals: (N, 3) float32; pidx: (M,) int64 0-based evaluation
    indices; curv: (N, 2) float32 principal curvatures, or None when the shape has no .curv file.
    """

    name: str
    points: np.ndarray
    normals: np.ndarray
    pidx: np.ndarray
    curv: np.ndarray | None = None


# ----------------------------------------------------------------------------- parsing


def check_name(name: str, where: str = "") -> str:
    """``name`` if it is a plain shape name (a file stem inside its folder), else PCPNetFormatError."""
    bad = (not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name
           or Path(name).is_absolute() or name != name.strip())
    if bad:
        raise PCPNetFormatError(
            f"{where or 'shape name'}: {name!r} is not a plain shape name (expected a file name without "
            "folders, '..' or surrounding spaces)"
        )
    return name


def _read_lines(path: Path) -> list[str]:
    if not path.is_file():
        raise PCPNetFormatError(f"{path}: file not found")
    try:
        return path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise PCPNetFormatError(f"{path}: cannot read as text ({err})") from None


def _well_formed_table(path: Path, ncols: int) -> np.ndarray | None:
    """The table as numpy's C reader parses it, if that reader takes the file and finds ``ncols``
    finite numbers on every non-blank line (a 100k-point cloud in a tenth of the line-by-line
    time); else None, and parse_table's own reading names the first bad line."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an empty file is a warning to loadtxt, an error here
            values = np.loadtxt(path, dtype=np.float64, comments=None, ndmin=2, encoding="utf-8")
    except (ValueError, UnicodeDecodeError, UserWarning, OSError):
        return None
    if values.shape[1] != ncols or len(values) == 0 or not np.isfinite(values).all():
        return None
    return values[:, 0] if ncols == 1 else values


def parse_table(path: Path, ncols: int, dtype: type) -> np.ndarray:
    """Parse a whitespace-separated text table with ``ncols`` numbers per non-blank line.

    Returns (rows, ncols) float64 or int64 (``ncols == 1`` gives (rows,)). Raises
    PCPNetFormatError naming the file and the 1-based line of the first bad row.
    """
    values = _well_formed_table(path, ncols)
    if values is not None and dtype is not np.int64:
        return values
    if values is not None and (values == np.trunc(values)).all():
        return values.astype(np.int64)
    lines = _read_lines(path)
    rows = [line.split() for line in lines]
    # Line numbers of the non-blank rows, so that errors found on the flat array name the line.
    line_no = np.fromiter((i + 1 for i, r in enumerate(rows) if r), dtype=np.int64)
    what = f"{ncols} number" + ("s" if ncols > 1 else "")
    for i, r in enumerate(rows):
        if r and len(r) != ncols:
            raise PCPNetFormatError(f"{path} line {i + 1}: expected {what}, got {len(r)}")
    if len(line_no) == 0:
        raise PCPNetFormatError(f"{path}: empty file, expected {what} per line")
    flat = [tok for r in rows for tok in r]
    try:
        values = np.array(flat, dtype=np.float64)
    except ValueError:
        bad = _first_unparsable(rows, float)
        raise PCPNetFormatError(f"{path} line {bad}: expected {what}, got {lines[bad - 1]!r}") from None
    values = values.reshape(len(line_no), ncols)
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        bad = line_no[np.argmin(finite)]
        raise PCPNetFormatError(f"{path} line {bad}: expected finite numbers, got {lines[bad - 1]!r}")
    if dtype is np.int64:
        ints = values.astype(np.int64)
        integral = (ints == values).all(axis=1)
        if not integral.all():
            bad = line_no[np.argmin(integral)]
            raise PCPNetFormatError(f"{path} line {bad}: expected an integer index, got {lines[bad - 1]!r}")
        values = ints
    return values[:, 0] if ncols == 1 else values


def _first_unparsable(rows: list[list[str]], kind: type) -> int:
    """1-based line number of the first row holding a token ``kind`` cannot parse."""
    for i, r in enumerate(rows):
        try:
            [kind(tok) for tok in r]
        except ValueError:
            return i + 1
    raise AssertionError("no unparsable row")  # only called after a parse failed


def _line_of(path: Path, row: int) -> int:
    """1-based file line of the ``row``-th non-blank line of ``path``."""
    return [i + 1 for i, line in enumerate(_read_lines(path)) if line.strip()][row]


def check_directions(path: Path, normals: np.ndarray) -> np.ndarray:
    """``normals`` (N, 3) parsed from ``path`` if none is zero, else PCPNetFormatError naming its line."""
    zero = np.linalg.norm(normals, axis=1) < 1e-6
    if zero.any():
        raise PCPNetFormatError(
            f"{path} line {_line_of(path, int(np.argmax(zero)))}: a zero normal "
            "(no direction to score against); fix or drop that point"
        )
    return normals


def check_indices(path: Path, pidx: np.ndarray, n: int) -> np.ndarray:
    """``pidx`` (M,) parsed from ``path`` if each is a point index in [0, n) listed once, else
    PCPNetFormatError naming the line of the first that is not."""
    out = (pidx < 0) | (pidx >= n)
    if out.any():
        bad = int(np.argmax(out))
        raise PCPNetFormatError(f"{path} line {_line_of(path, bad)}: expected an index in [0, {n}), got {pidx[bad]}")
    _, first = np.unique(pidx, return_index=True)
    if len(first) != len(pidx):
        repeat = np.ones(len(pidx), dtype=bool)
        repeat[first] = False
        i = int(np.argmax(repeat))  # the first entry in file order that repeats an earlier one
        raise PCPNetFormatError(
            f"{path} line {_line_of(path, i)}: index {pidx[i]} is listed twice "
            "(each evaluation point must be listed once)"
        )
    return pidx


def _parse_shape(root: Path, name: str) -> PointCloud:
    xyz = root / f"{name}.xyz"
    points = parse_table(xyz, 3, np.float64)
    normals_path = root / f"{name}.normals"
    normals = parse_table(normals_path, 3, np.float64)
    n = len(points)
    if len(normals) != n:
        raise PCPNetFormatError(f"{normals_path}: expected {n} normals (one per point of {xyz.name}), got {len(normals)}")
    check_directions(normals_path, normals)
    pidx_path = root / f"{name}.pidx"
    pidx = check_indices(pidx_path, parse_table(pidx_path, 1, np.int64), n)
    curv_path = root / f"{name}.curv"
    curv = None
    if curv_path.exists():
        curv = parse_table(curv_path, 2, np.float64)
        if len(curv) != n:
            raise PCPNetFormatError(f"{curv_path}: expected {n} rows (one per point of {xyz.name}), got {len(curv)}")
        curv = curv.astype(np.float32)
    return PointCloud(name, points.astype(np.float32), normals.astype(np.float32), pidx, curv)


# ----------------------------------------------------------------------------- cache


def default_cache_dir() -> Path:
    """``$ABLATE_CACHE`` if set, else ``~/.cache/ablate``."""
    env = os.environ.get("ABLATE_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "ablate"


def _cache_path(root: Path, name: str, cache_dir: Path | None) -> Path:
    """Cache file for a shape: one folder per benchmark root, one key per content of its files.

    BLAKE2b of the bytes: the only work on the source files that a cached load does.
    """
    root = root.resolve()
    folder = (cache_dir or default_cache_dir()) / "pcpnet" / hashlib.sha1(str(root).encode()).hexdigest()[:16]
    key = hashlib.blake2b(_CACHE_VERSION.encode(), digest_size=16)
    for ext in ("xyz", "normals", "pidx", "curv"):
        path = root / f"{name}.{ext}"
        if path.exists():
            key.update(f"{ext}:".encode())
            key.update(path.read_bytes())
    return folder / f"{name}.{key.hexdigest()}.npz"


def read_shape(root: str | Path, name: str, cache_dir: str | Path | None = None) -> PointCloud:
    """Read shape ``name`` of the benchmark folder ``root`` (validated, cached).

    cache_dir: where parsed arrays are kept; default ``$ABLATE_CACHE`` or ``~/.cache/ablate``.
    Raises PCPNetFormatError for a missing or malformed file.
    """
    root = Path(root)
    check_name(name)
    if not (root / f"{name}.xyz").is_file():
        raise PCPNetFormatError(f"{root / (name + '.xyz')}: file not found")
    cache = _cache_path(root, name, Path(cache_dir) if cache_dir is not None else None)
    if cache.exists():
        try:
            with np.load(cache) as z:
                curv = z["curv"] if "curv" in z.files else None
                return PointCloud(name, z["points"], z["normals"], z["pidx"], curv)
        except (OSError, ValueError, KeyError):
            pass  # a corrupt cache entry is re-parsed and rewritten below
    cloud = _parse_shape(root, name)
    arrays = {"points": cloud.points, "normals": cloud.normals, "pidx": cloud.pidx}
    if cloud.curv is not None:
        arrays["curv"] = cloud.curv
    try:
        # Drop entries of earlier versions of the same files, so the cache does not grow.
        for old in cache.parent.glob(f"{name}.*.npz"):
            old.unlink(missing_ok=True)
        atomic_write(cache, lambda f: np.savez(f, **arrays))
    except OSError:
        pass  # caching is an optimisation: an unwritable cache folder only costs speed
    return cloud


def read_shape_list(root: str | Path, list_file: str) -> list[str]:
    """Shape names listed in ``root/list_file``, one a line, blank lines ignored.

    Each must be a plain name (check_name) and appear once; errors name the file and line.
    """
    path = Path(root) / list_file
    names: dict[str, int] = {}
    for number, line in enumerate(_read_lines(path), start=1):
        name = line.strip()
        if not name:
            continue
        check_name(name, f"{path} line {number}")
        if name in names:
            raise PCPNetFormatError(
                f"{path} line {number}: {name} is listed twice (first on line {names[name]}); list each shape once"
            )
        names[name] = number
    if not names:
        raise PCPNetFormatError(f"{path}: empty list, expected one shape name per line")
    return list(names)


# ----------------------------------------------------------------------------- writing


def _format_rows(values: np.ndarray, fmt: str) -> bytes:
    """Rows of ``values`` (N, C) formatted with ``fmt`` per number, one row a line."""
    values = np.asarray(values)
    row = " ".join([fmt] * values.shape[1]) + "\n"
    return ((row * len(values)) % tuple(values.ravel().tolist())).encode()


def write_table(path: Path, values: np.ndarray, fmt: str) -> None:
    """Write ``values`` (N, C) as a PCPNet text table, one row a line, atomically."""
    atomic_write_bytes(Path(path), _format_rows(values, fmt))


def write_shape(root: str | Path, cloud: PointCloud) -> None:
    """Write ``cloud`` as PCPNet text files into ``root``; each file atomically.

    The .pidx file is written last, so its presence means the shape is complete.
    """
    root = Path(root)
    files = [("xyz", cloud.points, "%.6f"), ("normals", cloud.normals, "%.6f")]
    if cloud.curv is not None:
        files.append(("curv", cloud.curv, "%.6f"))
    files.append(("pidx", np.asarray(cloud.pidx, dtype=np.int64)[:, None], "%d"))
    for ext, values, fmt in files:
        write_table(root / f"{cloud.name}.{ext}", values, fmt)


def write_shape_list(root: str | Path, list_file: str, names: list[str]) -> None:
    """Write a list file naming ``names`` one a line, atomically."""
    atomic_write_text(Path(root) / list_file, "".join(f"{n}\n" for n in names))


def check_benchmark(root: str | Path) -> None:
    """Raise PCPNetFormatError (one line) unless ``root`` holds the training and test lists."""
    root = Path(root)
    expected = [TRAIN_LIST, *TEST_LISTS.values()]
    if not root.is_dir():
        raise PCPNetFormatError(f"{root}: benchmark folder not found (expected a PCPNet folder with {', '.join(expected)})")
    missing = [f for f in expected if not (root / f).is_file()]
    if missing:
        raise PCPNetFormatError(
            f"{root}: not a complete PCPNet benchmark, missing {', '.join(missing)} "
            f"(expected {', '.join(expected)})"
        )
