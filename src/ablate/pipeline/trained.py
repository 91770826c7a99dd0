"""A trained run folder as a ready estimator: its config, its checked weights, where they came from.

Used wherever a trained run is applied outside its own training: ``ablate predict`` on any
cloud, ``ablate evaluate run=``. Only a complete run is used, and only with the checkpoint its own
identity stamped. The folder's config says which classes build the model; a folder may come from
anyone, so only ablate's own components and PyTorch's optimizers and schedulers are built from it,
and the modules a user names (``trust=[my_heads]``): a blocklist of what not to call is never complete.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from ablate.core.config import COMPONENT_GROUPS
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


# What a run folder's config may build without being trusted: ablate's components, and torch's
# optimizers and learning-rate schedulers (classes in these modules, not below them).
ALLOWED_MODULES = ("torch.optim", "torch.optim.lr_scheduler")
ALLOWED_PACKAGES = ("ablate.model",)
BUILT_GROUPS = (*COMPONENT_GROUPS, "loss", "optimizer", "scheduler")  # what NormalEstimationModule.from_config builds


def untrusted_target(cfg: DictConfig, trust: tuple[str, ...] = ()) -> tuple[str, str] | None:
    """(key, target) of the first ``_target_`` among the groups a model is built from that is neither
    allowed nor in a module or package of ``trust``; None when every one is."""
    def allowed(target: str) -> bool:
        module = target.rpartition(".")[0]
        return (module in ALLOWED_MODULES or any(module == p or module.startswith(p + ".")
                                                 for p in (*ALLOWED_PACKAGES, *trust)))

    def walk(node, key: str):
        if OmegaConf.is_dict(node):
            target = node.get("_target_")
            if target is not None and not (isinstance(target, str) and allowed(target)):
                return f"{key}._target_", str(target)
            for name, child in node.items_ex(resolve=False):
                found = walk(child, f"{key}.{name}")
                if found:
                    return found
        elif OmegaConf.is_list(node):
            for i, child in enumerate(node):
                found = walk(child, f"{key}[{i}]")
                if found:
                    return found
        return None

    for group in BUILT_GROUPS:
        found = walk(cfg.get(group), group) if group in cfg else None
        if found:
            return found
    return None


def trusted(cfg: DictConfig) -> tuple[str, ...]:
    """The command's ``trust`` (a list of module names), checked; ConfigError naming the key."""
    from ablate.core.config import ConfigError

    value = OmegaConf.select(cfg, "trust", default=None) or []
    names = list(value) if OmegaConf.is_list(value) or isinstance(value, (list, tuple)) else [value]
    bad = [n for n in names if not isinstance(n, str) or not re.fullmatch(r"[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*", n)]
    if bad:
        raise ConfigError(f"trust={value!r}: expected a list of module names, e.g. trust=[my_heads]")
    return tuple(names)


def load_run(run_dir: str | Path, trust: tuple[str, ...] = ()) -> TrainedRun:
    """The trained module of a complete run folder; RunFolderError (one line) for anything else.
    ``trust``: modules (or packages) besides ablate's whose classes the folder's config may build."""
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
    untrusted = untrusted_target(cfg, tuple(trust))
    if untrusted is not None:
        key, target = untrusted
        module = target.rpartition(".")[0] or target
        raise RunFolderError(f"{config}: {key} is {target}, which is not ablate's and not trusted; nothing of it was "
                             f"imported. If you trust that run folder's code, add trust=[{module}]")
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
