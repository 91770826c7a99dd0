"""A run's folder: its identity, atomic writes, and whether it is already complete."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from ablate.atomic import atomic_write_text

SUMMARY = "summary.json"
METRICS = "metrics.csv"
NORMALS_DIR = "normals"
# Keys that say how to run, not what is run: they do not change a run's identity.
_NOT_IDENTITY = ("hydra", "force", "seeds")


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def atomic_write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def config_hash(cfg: DictConfig) -> str:
    """Short hash of the resolved config, leaving out keys that do not change results."""
    plain = OmegaConf.to_container(cfg, resolve=True)
    for key in _NOT_IDENTITY:
        plain.pop(key, None)
    blob = json.dumps(plain, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


def git_commit(cwd: Path | None = None) -> str | None:
    """The commit of the code, with '+dirty' when the work tree has changes; None outside git."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd, capture_output=True, text=True, check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return sha + ("+dirty" if dirty else "")


def machine() -> dict[str, Any]:
    return {
        "host": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }


def read_json(path: Path) -> dict[str, Any] | None:
    """The parsed file, or None if it is missing or unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return None


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    return read_json(Path(run_dir) / SUMMARY)


def is_complete(run_dir: Path, identity: str) -> bool:
    """True when the folder holds finished results of this very configuration."""
    summary = read_summary(run_dir)
    return bool(summary) and summary.get("status") == "complete" and summary.get("config_hash") == identity
