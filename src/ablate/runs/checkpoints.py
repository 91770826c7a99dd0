"""``checkpoints/last.ckpt``: written during training, stamped with the run's identity, resumed
only by the same identity.

Lightning's ModelCheckpoint decides when (at the end of every epoch and, when
``every_n_train_steps`` is set, also every that many optimizer steps); :class:`AtomicCheckpointIO`
writes it: to a temporary file in the same folder, flushed to disk, then renamed over the previous
one, so a kill at any moment or a full disk leaves the previous checkpoint whole. (Lightning's own
writer goes through a temporary file in $TMPDIR; on another filesystem than the run folder its
rename is a copy into the old file, which a kill leaves truncated.)
A checkpoint taken inside an epoch resumes with that epoch's batch counters, but the epoch's
patches are drawn again from its start, so such a resume is not bit-identical to an
uninterrupted run; one taken at an epoch end is (tests/pipeline/test_faults.py).
"""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch
from lightning.fabric.plugins import TorchCheckpointIO
from lightning.pytorch.callbacks import Callback, ModelCheckpoint

from ablate.core.atomic import atomic_write_bytes

from ablate.runs.folder import RunFolderError

LAST = Path("checkpoints") / "last.ckpt"
IDENTITY_KEY = "ablate_identity"


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's checkpoint writer for local files, made atomic on every filesystem."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError(f"{type(self).__name__} takes no storage_options (got {storage_options!r})")
        # Serialised in memory first: on a full disk torch's zip writer fails with "unexpected pos"
        # (a RuntimeError); the file's own write names the disk and the file.
        buffer = io.BytesIO()
        torch.save(checkpoint, buffer)
        atomic_write_bytes(Path(path), buffer.getbuffer())


class IdentityStamp(Callback):
    """Puts the run's identity hash into every checkpoint Lightning saves."""

    def __init__(self, identity: str):
        self.identity = identity

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        checkpoint[IDENTITY_KEY] = self.identity


def checkpoint_callbacks(run_dir: Path, identity: str, every_n_train_steps: int | None) -> list[Callback]:
    """The callbacks that keep ``run_dir/checkpoints/last.ckpt`` current and stamped."""
    common = {"dirpath": str(Path(run_dir) / LAST.parent), "filename": LAST.stem, "save_top_k": 1,
              "enable_version_counter": False}
    callbacks: list[Callback] = [IdentityStamp(identity),
                                 ModelCheckpoint(every_n_epochs=1, save_on_train_epoch_end=True, **common)]
    if every_n_train_steps:
        callbacks.append(ModelCheckpoint(every_n_train_steps=int(every_n_train_steps), **common))
    return callbacks


def read_checkpoint(run_dir: Path, identity: str) -> tuple[Path, dict[str, Any]] | None:
    """(path, contents) of the run's last checkpoint if it belongs to ``identity``; None when there is none.

    Loaded without running code: ``torch.load(weights_only=True)`` unpickles tensors and plain
    values only, so a checkpoint from someone else that holds any other object (a pickle payload)
    is refused by name before anything of it runs. RunFolderError (one line, with the way out)
    also when it is not a file, unreadable, damaged or was written by another configuration.
    """
    path = Path(run_dir) / LAST
    if not path.exists() and not path.is_symlink():
        return None
    way_out = f"delete {path} to train this run from scratch, or pass force=true"
    if path.is_symlink() or not path.is_file():
        raise RunFolderError(f"{path}: not a regular file ({'a symbolic link' if path.is_symlink() else 'a folder or device'}); "
                             f"{way_out}")
    try:
        # torch.save writes a zip archive with a CRC-32 per record, which torch.load does not
        # check: damaged tensor bytes would load silently as other weights.
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
    except (zipfile.BadZipFile, OSError) as err:
        raise RunFolderError(f"{path}: unreadable checkpoint ({err}); {way_out}") from None
    if damaged is not None:
        raise RunFolderError(f"{path}: corrupt checkpoint ({damaged} fails its CRC check); {way_out}")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        refused = next((line.strip() for line in str(err).splitlines() if "global" in line.lower()), "an object")
        raise RunFolderError(f"{path}: refused: it holds more than weights and plain values ({refused}), and "
                             f"loading it could run code; {way_out}") from None
    except Exception as err:  # noqa: BLE001 - any unreadable file is one message: torch raises many kinds
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise RunFolderError(f"{path}: unreadable checkpoint ({reason}); {way_out}") from None
    stamp = checkpoint.get(IDENTITY_KEY) if isinstance(checkpoint, dict) else None
    if stamp != identity:
        raise RunFolderError(f"{path}: written by another configuration (identity {stamp}, this run {identity}); {way_out}")
    return path, checkpoint


def resume_point(run_dir: Path, identity: str) -> tuple[Path, dict[str, int]] | None:
    """(path, {"epoch", "step"}) of the run's last checkpoint if it belongs to ``identity``
    (:func:`read_checkpoint`); None when there is none."""
    found = read_checkpoint(run_dir, identity)
    if found is None:
        return None
    path, checkpoint = found
    try:
        return path, {"epoch": int(checkpoint["epoch"]), "step": int(checkpoint["global_step"])}
    except (KeyError, TypeError, ValueError):
        raise RunFolderError(f"{path}: unreadable checkpoint (no epoch or step); delete it to train this run "
                             "from scratch, or pass force=true") from None
