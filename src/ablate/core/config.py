"""Where the configs are, and typed reads of config values with one-line errors naming the key."""

from __future__ import annotations

import re
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

# The config groups an estimator is built from, one per component (conf/<group>/, ablate/model/<group>.py).
COMPONENT_GROUPS = ("backbone", "weighting", "selection", "update", "fit")

# The configs every command composes (python -m ablate, the sweeps, the report).
CONF_DIR = Path(__file__).parents[1] / "conf"  # ablate/conf: the top-level conf/ (a link to it in a checkout)


class ConfigError(ValueError):
    """A setting that cannot work; the message says what is wrong and what is allowed."""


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


def one_of(key: str, value, allowed: tuple[str, ...]):
    """``value`` if it is one of ``allowed``, or a ConfigError naming the key: the one check of a
    component's named options, made by the component and, before any work, by ablate.pipeline.checks."""
    if value not in allowed:
        raise ConfigError(f"{key}={value!r}: expected one of {', '.join(allowed)}")
    return value


def choice(cfg: DictConfig, key: str, allowed: tuple[str, ...]) -> str:
    """``cfg[key]`` if it is one of ``allowed``, or a ConfigError naming the key."""
    return one_of(key, OmegaConf.select(cfg, key), allowed)


PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")
# The settings that name a run's folders: runs/<data.name>/<budget.name>/<name>/...
FOLDER_NAMES = ("data.name", "budget.name", "name")


def plain_name(cfg: DictConfig, key: str) -> str:
    """``cfg[key]`` if it is a plain name (letters, digits, '.', '_', '-'; not starting with '.'),
    which can name a folder and nothing outside it, or a ConfigError naming the key."""
    value = OmegaConf.select(cfg, key)
    if not isinstance(value, str):  # Hydra reads name=nan, =1e3 or =true as a number or a bool
        raise ConfigError(f"{key}={value!r}: expected a name, not a number or a bool; quote it: {key}=\"'NAME'\"")
    if not PLAIN_NAME.fullmatch(value):
        raise ConfigError(f"{key}={value!r}: expected a plain name (letters, digits, '.', '_', '-'; not starting "
                          "with '.'), since it names a folder")
    return value
