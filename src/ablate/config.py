"""OmegaConf resolvers the configs in conf/ use, and config checks with one-line errors."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

# The configs every command composes (python -m ablate, the sweeps, the report).
CONF_DIR = Path(__file__).parent / "conf"  # the top-level conf/ (a link to it in a checkout)


class ConfigError(ValueError):
    """A setting that cannot work; the message says what is wrong and what is allowed."""


def register_resolvers() -> None:
    # plus: classic baselines fit the query point and its `neighbors` (CGAL's k), so r = k + 1.
    OmegaConf.register_new_resolver("plus", lambda a, b: a + b, replace=True)
    # csv: a list override such as seeds=[0,1,2] becomes the sweep values "0,1,2".
    # times: a budget's epochs and LR milestones scaled by train_scale (Table 7's 1x, 4x, 16x).
    OmegaConf.register_new_resolver("times", lambda a, b: a * b, replace=True)
    OmegaConf.register_new_resolver("csv", lambda xs: ",".join(str(x) for x in xs), replace=True)
    # run_id: the identity hash of the whole config, for the run folder's name (ablate/runs/identity.py).
    OmegaConf.register_new_resolver("run_id", _run_id, replace=True)


def _run_id(*, _root_: DictConfig) -> str:
    from ablate.runs.identity import run_id  # identity reads ConfigError from here

    try:
        return run_id(_root_)
    except ConfigError:
        # Raised here, Hydra would print a traceback; the runner computes the identity again and
        # reports the same error in one line.
        return "invalid"


def integer(cfg: DictConfig, key: str, minimum: int | None = None, hint: str = "") -> int:
    """``cfg[key]`` as an int, or a ConfigError naming the key, the value and what is allowed."""
    value = OmegaConf.select(cfg, key)
    allowed = "an integer" if minimum is None else f"an integer >= {minimum}"
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}={value!r}: expected {allowed}{hint}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{key}={value}: expected {allowed}{hint}")
    return value


def boolean(cfg: DictConfig, key: str, default: bool | None = None, true: str = "", false: str = "") -> bool:
    """``cfg[key]`` (``default`` where absent) as a bool, or a ConfigError naming the key; ``true``
    and ``false`` say what each value means in the message."""
    value = OmegaConf.select(cfg, key, default=default)
    if not isinstance(value, bool):
        raise ConfigError(f"{key}={value!r}: expected true{true} or false{false}")
    return value


def number(cfg: DictConfig, key: str, minimum: float = 0.0, hint: str = "") -> float:
    """``cfg[key]`` as a real number >= minimum, or a ConfigError naming the key."""
    value = OmegaConf.select(cfg, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= minimum:
        raise ConfigError(f"{key}={value!r}: expected a number >= {minimum:g}{hint}")
    return float(value)


def choice(cfg: DictConfig, key: str, allowed: tuple[str, ...]) -> str:
    """``cfg[key]`` if it is one of ``allowed``, or a ConfigError naming the key."""
    value = OmegaConf.select(cfg, key)
    if value not in allowed:
        raise ConfigError(f"{key}={value!r}: expected one of {', '.join(allowed)}")
    return value


# The settings of ablate's own components, checked when a config uses that component (a user's
# own component with keys of the same names is left to its own checks).
_LOSS_WEIGHTS = ("alpha1", "alpha2", "center", "consistency", "log_weight", "point_transform", "feature_transform")


def _check_components(cfg: DictConfig) -> None:
    from ablate.data.datamodule import DRAWS
    from ablate.model.backbone import STN_INITS
    from ablate.model.losses import NEIGHBOR_TARGETS, TRANSFORM_FORMS

    def uses(group: str, target: str) -> bool:
        return OmegaConf.select(cfg, f"{group}._target_") == target

    if uses("loss", "ablate.model.losses.DeepFitLoss"):
        for key in _LOSS_WEIGHTS:
            if key in cfg.loss:
                number(cfg, f"loss.{key}")
        for key, allowed in (("neighbor_target", NEIGHBOR_TARGETS), ("transform_form", TRANSFORM_FORMS)):
            if key in cfg.loss:
                choice(cfg, f"loss.{key}", allowed)
    if uses("backbone", "ablate.model.backbone.PointNetBackbone") and "stn_init" in cfg.backbone:
        choice(cfg, "backbone.stn_init", STN_INITS)
    if uses("fit", "ablate.model.fit.JetFitter"):
        if "fallback_count" in cfg.fit:
            integer(cfg, "fit.fallback_count", 0, hint=" (weights above fallback_weight needed to keep them)")
        if "fallback_weight" in cfg.fit:
            number(cfg, "fit.fallback_weight")
    if "weight_decay" in (cfg.get("optimizer") or {}):
        number(cfg, "optimizer.weight_decay")
    if "draws" in cfg.datamodule:
        choice(cfg, "datamodule.draws", DRAWS)


def validate_driving(cfg: DictConfig) -> None:
    """The settings that drive a run without changing its result (not in its identity), checked
    before a complete run is skipped, so that a bad one is never accepted quietly."""
    import torch

    integer(cfg, "datamodule.num_workers", 0, hint=" (0: patches made in the main process)")
    device = OmegaConf.select(cfg, "datamodule.device")
    if device in (None, "auto"):
        return
    try:
        kind = torch.device(device).type
    except (RuntimeError, TypeError):
        raise ConfigError(f"datamodule.device={device!r}: expected null, auto or a torch device (cpu, cuda, cuda:1)") from None
    if kind == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"datamodule.device={device}: this machine has no CUDA device; use null or auto")


def validate(cfg: DictConfig) -> None:
    """Checks that need no data; data-dependent checks happen where the data is read.

    The keys a user sets are checked before the values derived from them, so an error names
    what was typed (``neighbors=-5``, not the ``points_per_patch=-4`` computed from it).
    """
    order = integer(cfg, "jet_order", hint=" (the jet order: 1, 2, 3 or 4)")
    if not 1 <= order <= 4:
        raise ConfigError(f"jet_order={order}: the jet order must be 1, 2, 3 or 4")
    if not cfg.learned:
        integer(cfg, "neighbors", 1, hint=" (neighbours besides the query point)")
    r = integer(cfg, "points_per_patch", 2, hint=" (a patch needs at least 2 points)")
    if cfg.selection.get("k") is not None:
        k = integer(cfg, "k", 1, hint=f" (top-k keeps 1..points_per_patch={r} points)")
        if k > r:
            raise ConfigError(f"k={k} is larger than points_per_patch={r}: top-k keeps 1..{r} points")
    every = OmegaConf.select(cfg, "checkpoint.every_n_train_steps")
    if every is not None:
        integer(cfg, "checkpoint.every_n_train_steps", 1, hint=" or null (checkpoints at epoch ends only)")
    if cfg.learned:
        if integer(cfg, "seed", 0) >= 2**32:
            raise ConfigError(f"seed={cfg.seed}: expected an integer in [0, 2**32)")
        width = OmegaConf.select(cfg, "backbone.width")
        if isinstance(width, bool) or not isinstance(width, (int, float)) or not width > 0:
            raise ConfigError(f"backbone.width={width!r}: expected a number > 0 (the scale of every hidden layer)")
        integer(cfg, "train_scale", 1, hint=" (the budget's epochs and LR milestones times this)")
        integer(cfg, "trainer.max_epochs", 1)
        integer(cfg, "datamodule.batch_size", 2, hint=" (BatchNorm needs at least 2 patches per batch)")
        integer(cfg, "datamodule.patches_per_shape", 1)
        _check_components(cfg)
    eval_points = OmegaConf.select(cfg, "datamodule.eval_points")
    if eval_points is not None:
        integer(cfg, "datamodule.eval_points", 1, hint=" or null (every .pidx point)")
