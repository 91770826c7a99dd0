"""The files ablate wrote into a folder, so that writing there again replaces only those.

A folder ablate writes several files into (a report) holds a manifest, MANIFEST, of each file's
name and SHA-256 as written. Writing there again replaces a file only if the manifest lists it and
it is unchanged since: a file it does not list (a hand-written README.md, another tool's figure)
or one edited since is a user's, and the write is refused before any file is written, unless the
caller was told to overwrite.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .atomic import atomic_write_bytes, atomic_write_text

MANIFEST = ".ablate-written.json"  # {name: [sha256, ...]}: the contents each file may hold as ablate wrote it


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def manifest(folder: Path) -> dict[str, list[str]]:
    """The manifest of ``folder`` ({} if it has none, or one that cannot be read: then nothing
    there counts as ablate's)."""
    try:
        listed = json.loads((Path(folder) / MANIFEST).read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(listed, dict):
        return {}
    return {name: digests for name, digests in listed.items()
            if isinstance(digests, list) and all(isinstance(d, str) for d in digests)}


def not_ours(folder: Path, names: list[str], listed: dict[str, list[str]]) -> list[str]:
    """Those of ``names`` that exist in ``folder`` and are not files ablate wrote there, unchanged,
    as its manifest ``listed`` records them."""
    foreign = []
    for name in names:
        path = Path(folder) / name
        if path.is_symlink() or (path.exists() and not path.is_file()):
            foreign.append(name)
        elif path.is_file() and digest(path.read_bytes()) not in listed.get(name, []):
            foreign.append(name)
    return foreign


def write_files(folder: Path, files: dict[str, bytes], overwrite: bool, way_out: str) -> list[Path]:
    """Write ``files`` ({name: bytes}) into ``folder`` and list them in its manifest; their paths.

    Refused (ValueError, nothing written) if a file of that name is there that ablate did not
    write or that was edited since, unless ``overwrite``; ``way_out`` completes the message (what
    else the user can do, e.g. "give --out a new folder"). The manifest takes the new contents
    before the files are written and keeps only them after: a write killed mid-way leaves each
    file as it was or as new, and both are recognised as ablate's.
    """
    folder = Path(folder)
    listed = manifest(folder)
    foreign = not_ours(folder, list(files), listed)
    if foreign and not overwrite:
        more = f" (and {len(foreign) - 1} more: {', '.join(foreign[1:4])}{', ...' if len(foreign) > 4 else ''})" \
            if len(foreign) > 1 else ""
        raise ValueError(f"{folder / foreign[0]}: was not written by ablate, or was edited since{more}; it is kept and "
                         f"nothing was written: move it away, {way_out}, or --overwrite to replace it")
    folder.mkdir(parents=True, exist_ok=True)
    new = {name: digest(data) for name, data in files.items()}
    during = {**listed, **{name: sorted({*listed.get(name, []), d}) for name, d in new.items()}}
    _write_manifest(folder, during)
    for name, data in files.items():
        atomic_write_bytes(folder / name, data)
    _write_manifest(folder, {**listed, **{name: [d] for name, d in new.items()}})
    return [folder / name for name in files]


def _write_manifest(folder: Path, listed: dict[str, list[str]]) -> None:
    atomic_write_text(folder / MANIFEST, json.dumps(dict(sorted(listed.items())), indent=1) + "\n")
