"""Killing a command for real at a chosen point (tests/pipeline/test_faults.py and the tests of
other packages that kill): DRIVER wraps one function so that its n-th call ends in SIGKILL, or
another signal, before or after it runs, or so that every call first sleeps."""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import torch

from support import REPO


DRIVER = """
import importlib, os, runpy, signal, sys, time
target, count, when, entry, *args = sys.argv[1:]
module_name, attribute = target.split(":")
owner = importlib.import_module(module_name)
*parents, name = attribute.split(".")
for parent in parents:
    owner = getattr(owner, parent)
original, calls = getattr(owner, name), [0]

moment, _, signal_name = when.partition(":")  # before|after[:SIGNAL] (SIGKILL unless named), or slow
sent = getattr(signal, signal_name or "SIGKILL")

def wrapped(*a, **k):
    calls[0] += 1
    if moment == "slow":
        time.sleep(float(count))
    if moment == "before" and calls[0] == int(count):
        os.kill(os.getpid(), sent)
    result = original(*a, **k)
    if moment == "after" and calls[0] == int(count):
        os.kill(os.getpid(), sent)
    return result

setattr(owner, name, wrapped)
sys.argv = [entry, *args]
runpy.run_module(entry, run_name="__main__", alter_sys=True)
"""


def command(*args: str, module: str = "ablate") -> list[str]:
    return [sys.executable, "-m", module, *args]


def killed_at(target: str, count: int, when: str, *args: str, module: str = "ablate") -> subprocess.CompletedProcess:
    """Run ``python -m MODULE ARGS`` and SIGKILL it at the count-th call of ``target``."""
    result = subprocess.run(driven(target, count, when, module, *args),
                            cwd=REPO, capture_output=True, text=True, timeout=300, env=child_env())
    assert result.returncode == -signal.SIGKILL, result.stderr[-2000:]
    return result


def driven(target: str, count: float, when: str, module: str, *args: str) -> list[str]:
    """The command line of ``python -m MODULE ARGS`` under DRIVER."""
    return [sys.executable, "-c", DRIVER, target, str(count), when, module, *args]


def child_env() -> dict:
    return {**os.environ, "HYDRA_FULL_ERROR": "0"}


def flip_tensor_bytes(path: Path) -> str:
    """Overwrite bytes in the middle of the largest tensor record of a torch checkpoint; its name."""
    with zipfile.ZipFile(path) as archive:
        record = max((i for i in archive.infolist() if "/data/" in i.filename), key=lambda i: i.file_size)
    with open(path, "r+b") as f:
        f.seek(record.header_offset + 26)
        name_length, extra_length = struct.unpack("<HH", f.read(4))
        f.seek(record.header_offset + 30 + name_length + extra_length + record.file_size // 2)
        f.write(bytes(64))
    return record.filename


def checkpoint_epoch(path: Path) -> int | None:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=False)["epoch"])
    except Exception:  # noqa: BLE001 - not there yet
        return None
