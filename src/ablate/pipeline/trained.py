"""A trained run folder as a ready estimator: its config, its checked weights, where they came from.

Used wherever a trained run is applied outside its own training: ``ablate predict`` on any
cloud. Only a complete run is used, and only with the checkpoint its own identity stamped.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from ablate.model.lit import NormalEstimationModule

from ablate.runs.checkpoints import LAST, read_checkpoint
from ablate.runs.folder import RunFolderError
from ablate.runs.schema import RESOLVED_CONFIG, SUMMARY, Summary, read_summary


@dataclass
class TrainedRun:
    """A complete run's module (eval mode), its config and record, identity and checkpoint digest."""

    run_dir: Path
    cfg: DictConfig
    summary: Summary
    module: NormalEstimationModule
    identity: str
    checkpoint_sha256: str

    @property
    def points_per_patch(self) -> int:
        return int(self.cfg.points_per_patch)


def load_run(run_dir: str | Path) -> TrainedRun:
    """The trained module of a complete run folder; RunFolderError (one line) for anything else."""
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    if summary is None:
        raise RunFolderError(f"{run_dir}: not a run folder (no readable {SUMMARY}); pass the folder of a trained run")
    if not summary.complete:
        raise RunFolderError(f"{run_dir}: the run is {summary.status}, not complete; finish it first "
                             "(run its command again)")
    config = run_dir / RESOLVED_CONFIG
    if not config.is_file():
        raise RunFolderError(f"{run_dir}: {RESOLVED_CONFIG} is missing; the run folder is incomplete")
    cfg = OmegaConf.load(config)
    identity = summary.config_hash
    try:
        module = NormalEstimationModule.from_config(cfg)
    except InstantiationException as err:  # a target Hydra refuses (os.system), cannot find or cannot call
        raise RunFolderError(f"{config}: {_built_key(err)}: {_reason(err)}; that run folder's config does not build "
                             "(was it edited?): use a run folder as its run wrote it") from None
    digest = ""
    if module.trainable:
        found = read_checkpoint(run_dir, identity)  # weights only; CRC and identity stamp checked
        if found is None:
            raise RunFolderError(f"{run_dir / LAST}: missing; a learned run needs its checkpoint")
        path, checkpoint = found
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        try:
            module.load_state_dict(checkpoint["state_dict"])
        except (KeyError, TypeError, RuntimeError) as err:
            reason = (str(err).splitlines() or [type(err).__name__])[0]
            raise RunFolderError(f"{path}: not this run's weights ({reason}); the run folder is damaged") from None
    module.eval()
    return TrainedRun(run_dir, cfg, summary, module, identity, digest)


def _built_key(err: InstantiationException) -> str:
    """The config key Hydra names as ``full_key:`` in ``err`` (the one it could not build)."""
    key = next((line.split(":", 1)[1].strip() for line in str(err).splitlines() if line.startswith("full_key:")), "")
    return f"{key}._target_" if key else "a _target_"


def _reason(err: InstantiationException) -> str:
    """Hydra's words without its ``full_key`` line, on one line, to the end of the first sentence."""
    text = " ".join(line.strip() for line in str(err).splitlines() if line.strip() and not line.startswith("full_key:"))
    return text.split(". ")[0].split(", set env var HYDRA_FULL_ERROR")[0].rstrip(".")
