"""Point clouds from and normals to the files people have, chosen by extension.

Readers: PCPNet ``.xyz`` and ``.pts`` (text, x y z per line; a leading count line and extra
columns are allowed in ``.pts``), ``.ply`` (ASCII or binary, with or without faces, through
plyfile), ``.npy`` / ``.npz`` (an (N, 3) array), ``.las`` / ``.laz`` (through laspy, an
optional extra). Writers: ``.normals`` (PCPNet's layout), ``.ply`` (x y z nx ny nz, binary),
``.npy`` ((N, 3) float32). Every malformed file is a CloudFormatError of one line naming it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ablate.data.pcpnet import PCPNetFormatError, parse_table, write_table
from ablate.data.protected import protected_folder, resolved
from ablate.core.atomic import atomic_write

READ_SUFFIXES = (".xyz", ".pts", ".ply", ".npy", ".npz", ".las", ".laz")
WRITE_SUFFIXES = (".normals", ".ply", ".npy")


class CloudFormatError(ValueError):
    """A point-cloud file that cannot be read; the message names the file and what is wrong."""


# Coordinates whose squares (distances) stay far inside float64: |x| above this overflows.
MAX_COORDINATE = 1e150
# What write_normals writes in a .ply: one element of these vertex properties.
PLY_PROPERTIES = ("x", "y", "z", "nx", "ny", "nz")


def read_cloud(path: str | Path) -> np.ndarray:
    """The points (N, 3) float64 of a point-cloud file; N >= 1, every coordinate finite."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READ_SUFFIXES:
        raise CloudFormatError(f"{path}: unknown point-cloud format {suffix or '(no extension)'}; "
                               f"expected one of {', '.join(READ_SUFFIXES)}")
    if not path.is_file():
        raise CloudFormatError(f"{path}: no such file")
    reader = {".xyz": _read_xyz, ".pts": _read_pts, ".ply": _read_ply, ".npy": _read_npy, ".npz": _read_npz,
              ".las": _read_las, ".laz": _read_las}[suffix]
    points = np.asarray(reader(path), dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise CloudFormatError(f"{path}: expected an (N, 3) array of points with N >= 1, got shape {points.shape}")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise CloudFormatError(f"{path}: point {int(np.argmax(bad))} (0-based) is not finite "
                               f"({int(bad.sum())} such points); remove them first")
    largest = float(np.abs(points).max())
    if largest > MAX_COORDINATE:
        raise CloudFormatError(f"{path}: coordinates up to {largest:.3g}: squared distances overflow above "
                               f"{MAX_COORDINATE:.0e}; rescale the cloud (normals do not change with the scale)")
    return points


def _read_xyz(path: Path) -> np.ndarray:
    try:
        return parse_table(path, 3, float)
    except PCPNetFormatError as err:
        raise CloudFormatError(str(err)) from None


def _read_pts(path: Path) -> np.ndarray:
    """x y z [more columns] per line, optionally after a line with the point count."""
    try:
        lines = [line.split() for line in path.read_text(encoding="utf-8", errors="strict").splitlines()]
    except UnicodeDecodeError:
        raise CloudFormatError(f"{path}: not a text file (a .pts file holds x y z per line)") from None
    lines = [(number, fields) for number, fields in enumerate(lines, 1) if fields]
    if lines and len(lines[0][1]) == 1:  # a leading count line
        count = lines[0][1][0]
        if not count.isdigit() or int(count) != len(lines) - 1:
            raise CloudFormatError(f"{path}:{lines[0][0]}: a count line ({count!r}) that is not the number of points "
                                   f"({len(lines) - 1}) that follow")
        lines = lines[1:]
    points = np.empty((len(lines), 3))
    for row, (number, fields) in enumerate(lines):
        try:
            if len(fields) < 3:
                raise ValueError
            points[row] = [float(v) for v in fields[:3]]
        except ValueError:
            raise CloudFormatError(f"{path}:{number}: expected x y z (numbers), got {' '.join(fields)[:60]!r}") from None
    return points


def _read_ply(path: Path) -> np.ndarray:
    from plyfile import PlyData, PlyHeaderParseError, PlyElementParseError

    try:
        ply = PlyData.read(str(path))
    except (PlyHeaderParseError, PlyElementParseError, ValueError, EOFError, UnicodeDecodeError) as err:
        raise CloudFormatError(f"{path}: not a readable PLY file ({str(err).splitlines()[0] if str(err) else type(err).__name__})") from None
    if "vertex" not in ply:
        raise CloudFormatError(f"{path}: PLY file without a 'vertex' element")
    vertex = ply["vertex"]
    missing = [axis for axis in "xyz" if axis not in vertex.data.dtype.names]
    if missing:
        raise CloudFormatError(f"{path}: PLY vertices lack the propert{'ies' if len(missing) > 1 else 'y'} "
                               f"{', '.join(missing)}")
    return np.stack([vertex[axis] for axis in "xyz"], axis=1)


def _check_npy_header(path: Path, stream, size: int) -> None:
    """Refuse, before any of it is read, an .npy array (``stream``, ``size`` bytes) that cannot be
    a cloud: values that are not real numbers (complex, objects, text, records), a shape other
    than (N, 3), or more data than the file holds (a header claiming (1e10, 3) was a MemoryError)."""
    version = np.lib.format.read_magic(stream)
    read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    shape, _, dtype = read(stream)
    if dtype.kind not in "fiu":
        raise CloudFormatError(f"{path}: holds {dtype} values; expected real coordinates (float or integer)")
    if len(shape) != 2 or shape[1] != 3:
        raise CloudFormatError(f"{path}: expected an (N, 3) array of points with N >= 1, got shape {shape}")
    claimed, held = math.prod(shape) * dtype.itemsize, size - stream.tell()
    if claimed > held:
        raise CloudFormatError(f"{path}: its header claims {shape[0]:,} points ({claimed:,} bytes) but the file holds "
                               f"{held:,} bytes of them; the file is cut short or not an array of points")


def _read_npy(path: Path) -> np.ndarray:
    try:
        with open(path, "rb") as stream:
            _check_npy_header(path, stream, path.stat().st_size)
        return np.load(path, allow_pickle=False)
    except CloudFormatError:
        raise
    except (ValueError, OSError, EOFError) as err:
        raise CloudFormatError(f"{path}: not a readable .npy array ({str(err).splitlines()[0]})") from None


def _read_npz(path: Path) -> np.ndarray:
    try:
        with np.load(path, allow_pickle=False) as archive:
            names = list(archive.files)
            chosen = names[0] if len(names) == 1 else next((n for n in ("points", "xyz", "pos") if n in names), None)
            if chosen is None:
                raise CloudFormatError(f"{path}: .npz with arrays {names}: expected one array, or one named points, "
                                       "xyz or pos")
            member = f"{chosen}.npy"
            with archive.zip.open(member) as stream:
                _check_npy_header(Path(f"{path}[{chosen}]"), stream, archive.zip.getinfo(member).file_size)
            return archive[chosen]
    except CloudFormatError:
        raise
    except (ValueError, OSError, EOFError, KeyError) as err:
        raise CloudFormatError(f"{path}: not a readable .npz archive ({str(err).splitlines()[0]})") from None


def _read_las(path: Path) -> np.ndarray:
    try:
        import laspy
    except ImportError:
        raise CloudFormatError(f"{path}: reading {path.suffix} needs laspy: pip install \"ablate[las]\"") from None
    try:
        las = laspy.read(str(path))
    except Exception as err:  # noqa: BLE001 - laspy raises its own and lazrs' errors
        raise CloudFormatError(f"{path}: not a readable {path.suffix} file ({str(err).splitlines()[0]})") from None
    return np.stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)], axis=1)


def check_output(path: str | Path, inputs: tuple[Path, ...] = (), overwrite: bool = False) -> Path:
    """``path`` if normals can be written there (a known extension, not a folder, its parent a
    folder or creatable), else CloudFormatError: checked before the normals are computed.

    Never one of ``inputs`` (the cloud being read), nor a file inside a benchmark, mesh or run
    folder (data/protected.py), nor an existing file that holds anything but normals as this
    function's writer writes them (a mesh, a cloud, another array): outputs never replace what
    they were computed from, a benchmark's ground truth, a run's results or a file of the user's.
    An existing file of normals is replaced only with ``overwrite``: a float32 (N, 3) cloud, an
    oriented PLY or another tool's normals read just as ablate's do."""
    path = Path(path)
    for source in inputs:
        if resolved(path) == resolved(source) or (path.exists() and Path(source).exists() and path.samefile(source)):
            raise CloudFormatError(f"{path}: is the input cloud; give output= another file")
    protected = protected_folder(path, runs=True)
    if protected is not None:
        raise CloudFormatError(f"{path}: {protected}; write the normals elsewhere")
    suffix = path.suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise CloudFormatError(f"{path}: cannot write {suffix or '(no extension)'}; expected one of "
                               f"{', '.join(WRITE_SUFFIXES)}")
    if path.is_dir():
        raise CloudFormatError(f"{path}: is a folder; give output= a file name")
    held = _not_normals(path) if path.is_file() else None
    if held is not None:
        raise CloudFormatError(f"{path}: exists and holds {held}, not normals as ablate writes them; predict replaces "
                               "only such a file: delete it or give output= another file")
    if path.is_file() and not overwrite:
        raise CloudFormatError(f"{path}: exists; predict replaces a file only when asked: give overwrite=true, or "
                               "output= another file")
    parent = next((p for p in resolved(path).parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise CloudFormatError(f"{path}: {parent} is a file, not a folder")
    if parent is not None and not os.access(parent, os.W_OK):
        raise CloudFormatError(f"{path}: {parent} is not writable")
    return path


def _not_normals(path: Path) -> str | None:
    """What the existing file ``path`` holds if that is not what write_normals writes there (an
    empty file holds nothing to lose); None if it is."""
    if path.stat().st_size == 0:
        return None
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            array = np.load(path, mmap_mode="r", allow_pickle=False)
        except (ValueError, OSError, EOFError):
            return "no readable array"
        ours = array.ndim == 2 and array.shape[1] == 3 and array.dtype == np.float32
        return None if ours else f"an array of shape {array.shape} {array.dtype}"
    if suffix == ".normals":
        with open(path, "rb") as f:
            first = f.readline().split()
        try:
            return None if len(first) == 3 and all(np.isfinite([float(v) for v in first])) else "other lines"
        except ValueError:
            return "other lines"
    from plyfile import PlyData, PlyHeaderParseError, PlyElementParseError

    try:
        ply = PlyData.read(str(path))
    except (PlyHeaderParseError, PlyElementParseError, ValueError, EOFError, UnicodeDecodeError):
        return "no readable PLY"
    elements = [element.name for element in ply.elements]
    if elements != ["vertex"]:
        return f"the PLY elements {', '.join(elements)}" + (" (a mesh)" if "face" in elements else "")
    properties = tuple(ply["vertex"].data.dtype.names)
    return None if properties == PLY_PROPERTIES else f"vertices with the properties {', '.join(properties)}"


def write_normals(path: str | Path, points: np.ndarray, normals: np.ndarray, overwrite: bool = False) -> None:
    """Write normals (N, 3) by extension: .normals (text, PCPNet), .ply (with the points), .npy;
    an existing file only with ``overwrite`` (:func:`check_output`)."""
    path = check_output(path, overwrite=overwrite)
    suffix = path.suffix.lower()
    normals = np.asarray(normals, dtype=np.float32)
    if suffix == ".normals":
        write_table(path, normals, "%.6f")
    elif suffix == ".npy":
        atomic_write(path, lambda f: np.save(f, normals))
    else:
        from plyfile import PlyData, PlyElement

        vertex = np.empty(len(points), dtype=[(n, "f4") for n in PLY_PROPERTIES])
        for i, name in enumerate("xyz"):
            vertex[name] = points[:, i]
            vertex["n" + name] = normals[:, i]
        atomic_write(path, lambda f: PlyData([PlyElement.describe(vertex, "vertex")]).write(f))


__all__ = ["CloudFormatError", "read_cloud", "write_normals", "READ_SUFFIXES", "WRITE_SUFFIXES"]
