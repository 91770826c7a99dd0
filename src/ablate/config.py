"""OmegaConf resolvers the configs in conf/ use, and config checks with one-line errors."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf


class ConfigError(ValueError):
    """A setting that cannot work; the message says what is wrong and what is allowed."""


def register_resolvers() -> None:
    # plus: classic baselines fit the query point and its `neighbors` (CGAL's k), so r = k + 1.
    OmegaConf.register_new_resolver("plus", lambda a, b: a + b, replace=True)
    # csv: a list override such as seeds=[0,1,2] becomes the sweep values "0,1,2".
    OmegaConf.register_new_resolver("csv", lambda xs: ",".join(str(x) for x in xs), replace=True)


def validate(cfg: DictConfig) -> None:
    """Checks that need no data; data-dependent checks happen where the data is read."""
    if not 1 <= int(cfg.jet_order) <= 4:
        raise ConfigError(f"jet_order={cfg.jet_order}: the jet order must be 1, 2, 3 or 4")
    r = int(cfg.points_per_patch)
    if r < 2:
        raise ConfigError(f"points_per_patch={r}: a patch needs at least 2 points")
    if int(cfg.neighbors) < 1:
        raise ConfigError(f"neighbors={cfg.neighbors}: must be at least 1")
    if cfg.selection.get("k") is not None and not 1 <= int(cfg.selection.k):
        raise ConfigError(f"k={cfg.selection.k}: top-k must keep at least 1 point (k <= points_per_patch={r})")
    if cfg.selection.get("k") is not None and int(cfg.selection.k) > r:
        raise ConfigError(f"k={cfg.selection.k} is larger than points_per_patch={r}: top-k keeps 1..{r} points")
