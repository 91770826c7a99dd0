"""A Hydra callback (conf/config.yaml, hydra.callbacks): the folder a run or a sweep writes to is
checked before Hydra creates it or opens its log there, so that a read-only one, or one inside a
benchmark or mesh folder (data/protected.py), is one line."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf


class WritableOutput(Callback):
    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        refuse_unwritable(config.hydra.run.dir, "hydra.run.dir")
        if OmegaConf.select(config, "hydra.job.name") == "run":  # a training run: its folder is named by its settings
            refuse_unplain_names(config)

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        refuse_unwritable(config.hydra.sweep.dir, "hydra.sweep.dir")


def unwritable(folder: str | Path) -> Path | None:
    """The folder that keeps ablate from writing in ``folder`` (``folder`` itself, or the existing
    folder it would be made in, when that is a file or not writable); None if nothing does."""
    from ablate.data.protected import resolved

    path = resolved(folder)
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):  # a read-only mount, a file, no permission
        return existing
    return None


def refuse_unwritable(folder: str, key: str) -> None:
    """Exit 2 with one line unless ``folder``, or the folder it would be made in, can be written
    and lies outside every benchmark and mesh folder."""
    from ablate.data.protected import protected_folder

    blocked = unwritable(folder)
    if blocked is not None:
        print(f"error: {key}={folder}: {blocked} is not a folder ablate can write in; give {key} one that is "
              "(a finished run there reads as it is: ablate runs show, ablate report --runs, ablate predict run=)",
              file=sys.stderr)
        sys.exit(2)
    protected = protected_folder(folder)
    if protected is not None:
        print(f"error: {key}={folder}: {protected}; give {key} a folder outside it", file=sys.stderr)
        sys.exit(2)


def refuse_unplain_names(config: DictConfig) -> None:
    """Exit 2 with one line when a setting that names the run's folders could name a place outside them."""
    from ablate.core.config import FOLDER_NAMES, ConfigError, plain_name

    for key in FOLDER_NAMES:
        try:
            plain_name(config, key)
        except ConfigError as err:
            print(f"error: {err}", file=sys.stderr)
            sys.exit(2)
