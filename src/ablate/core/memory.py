"""Sizes checked against the memory there is before they are allocated: a setting that cannot fit
(``datamodule.patches_per_shape=1e8`` grew to 22.9 GB until the kernel killed the run, its
summary left ``running``) is one line naming the key and the largest value that fits."""

from __future__ import annotations

import os

from ablate.core.config import ConfigError


def available_bytes() -> int | None:
    """The memory a new allocation can have without swapping (Linux: MemAvailable), or None where
    it is not known (then nothing is refused)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def refuse_beyond_memory(key: str, value: int, bytes_each: float, what: str, error=ConfigError) -> None:
    """Raise ``error`` if ``value`` items of ``bytes_each`` bytes (``what`` names them, as in "an
    epoch's draw of 8 shapes' patches") need more memory than is available."""
    free = available_bytes()
    need = value * bytes_each
    if free is None or need <= free:
        return
    raise error(f"{key}={value:,}: {what} would need about {need / 1e9:.3g} GB of memory, more than the "
                f"{free / 1e9:.3g} GB available; give {key} <= {int(free // bytes_each):,}")
