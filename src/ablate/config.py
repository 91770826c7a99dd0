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
    OmegaConf.register_new_resolver("csv", lambda xs: ",".join(str(x) for x in xs), replace=True)
    # run_id: the identity hash of the whole config, for the run folder's name (ablate/identity.py).
    OmegaConf.register_new_resolver("run_id", _run_id, replace=True)


def _run_id(*, _root_: DictConfig) -> str:
    from ablate.identity import run_id  # identity reads ConfigError from here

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
        integer(cfg, "trainer.max_epochs", 1)
        integer(cfg, "datamodule.batch_size", 2, hint=" (BatchNorm needs at least 2 patches per batch)")
        integer(cfg, "datamodule.patches_per_shape", 1)
    eval_points = OmegaConf.select(cfg, "datamodule.eval_points")
    if eval_points is not None:
        integer(cfg, "datamodule.eval_points", 1, hint=" or null (every .pidx point)")
