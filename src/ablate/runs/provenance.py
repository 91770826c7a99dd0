"""Where a run's numbers come from: the code (commit, uncommitted changes), the packages, the machine."""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

# The packages whose versions can change a result.
PACKAGES = ("torch", "lightning", "hydra-core", "omegaconf", "numpy")


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _git(cwd: Path | None, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout


def git_state(cwd: Path | None = None) -> dict[str, Any]:
    """{commit, dirty, diff_sha256} of the code's work tree: ``dirty`` when tracked files differ
    from the commit, ``diff_sha256`` the SHA-256 of ``git diff HEAD`` (None when clean), so a
    reviewer holding the diff can check it is the one the run had. All None outside git."""
    try:
        commit = _git(cwd, "rev-parse", "HEAD").strip()
        diff = _git(cwd, "diff", "HEAD", "--binary")
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None, "diff_sha256": None}
    return {"commit": commit, "dirty": bool(diff),
            "diff_sha256": hashlib.sha256(diff.encode()).hexdigest() if diff else None}


def git_commit(cwd: Path | None = None) -> str | None:
    """The commit of the code, with '+dirty' when the work tree has changes; None outside git."""
    return _commit_text(git_state(cwd))


def _commit_text(state: dict[str, Any]) -> str | None:
    """A git_state as summaries and reports write it: the commit, '+dirty' appended if dirty."""
    if state["commit"] is None:
        return None
    return state["commit"] + ("+dirty" if state["dirty"] else "")


def versions() -> dict[str, str | None]:
    """The versions of python and of the packages that can change a result (None: not installed)."""
    found: dict[str, str | None] = {"python": platform.python_version()}
    for package in PACKAGES:
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            found[package] = None
    return found


def cpu_model() -> str | None:
    """The CPU's model name (Linux's /proc/cpuinfo; else what platform knows, or None). Recorded
    because CPUs of other kinds round float32 products differently (other kernels, other vector
    widths): a run repeats its numbers in every bit on its own kind of CPU, not on another."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def machine() -> dict[str, Any]:
    import torch  # here, so that the report (which reads run folders) does not load torch

    return {
        "host": platform.node(),
        "cpu": cpu_model(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }


def provenance(code: Path) -> tuple[str | None, dict[str, Any]]:
    """(git_commit, provenance) for a summary: the code at ``code`` and the package versions."""
    state = git_state(code)
    return _commit_text(state), {**state, "versions": versions()}
