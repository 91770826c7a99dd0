"""Atomic file writes: a killed process never leaves a half-written file under the final name.

Files get the mode an ordinary ``open`` would give them (0666 less the umask): ``mkstemp``
makes them 0600, which would hide shared results from colleagues.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def _umask() -> int:
    """The process's umask. Reading it means setting it: set straight back. Read at each write,
    not at import, so importing ablate changes nothing global and a later os.umask counts."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# The temporary file of an atomic write of NAME: .NAME.XXXXXXXX.tmp (mkstemp's 8 random letters).
_TEMPORARY = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")


def is_temporary(path: Path) -> bool:
    """Whether ``path`` is the temporary file of an atomic write (one left by a killed write)."""
    return bool(_TEMPORARY.fullmatch(Path(path).name))


def atomic_write(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Call ``write(file)`` on a temporary file beside ``path`` (so on its filesystem), flush it to
    disk, then rename it into place: ``path`` holds the old bytes or the new, never a part."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())  # on disk before it takes the name: a crash never leaves an empty file there
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        if err.filename is None:  # e.g. a full disk: say which file could not be written
            raise OSError(err.errno, err.strerror or str(err), str(path)) from None
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def remove_leftovers(folder: Path) -> None:
    """Delete the temporary files that atomic writes killed mid-way (SIGKILL, SIGTERM) left in
    ``folder`` and below; only for a folder this process holds, where no other write is under way."""
    for parent, _, names in os.walk(folder):  # os.walk does not follow links into other folders
        for path in (Path(parent) / name for name in names if _TEMPORARY.fullmatch(name)):
            if path.is_file() and not path.is_symlink():
                path.unlink()
