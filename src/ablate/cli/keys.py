"""Keys checked before a command runs: an override that names no setting, with or without ``+``, is
one line naming it and the nearest known key (was Hydra's multi-line message and its advice to
add ``+neighbours=18``, which then ran silently with the default of ``neighbors``).

The command's config is composed once with the overrides (a sweep's first values); anything this
check cannot judge (a group option that does not exist, Hydra's own flags) is left to Hydra.
"""

from __future__ import annotations

import difflib
import inspect
from typing import NoReturn

from ablate.core.config import CONF_DIR, ConfigError

# Where ``+key=value`` may add a key the config does not have: the arguments of the object built there.
OPEN_NODES = {"trainer": "lightning.pytorch.Trainer"}


def check_keys(config_name: str, command: str, args: list[str]) -> None:
    """ConfigError for the first override in ``args`` that names no key of ``config_name``;
    ``command`` is how the user runs it (its --help lists the keys)."""
    if any(a.startswith("-") and a not in ("-m", "--multirun") for a in args):
        return  # --help, --cfg, -sc ...: Hydra's
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import ConfigCompositionException, OverrideParseException

    try:
        parsed = OverridesParser.create().parse_overrides([a for a in args if not a.startswith("-")])
    except OverrideParseException:
        return  # Hydra says what does not parse
    if any(o.is_sweep_override() and _is_group(o.key_or_group) for o in parsed):
        return  # each option of a swept group has keys of its own: Hydra judges each job
    given = [(o, f"{o.get_key_element()}={next(o.sweep_string_iterator()) if o.is_sweep_override() else o.get_value_element_as_str()}")
             for o in parsed]

    def composed(without=None):
        with initialize_config_dir(str(CONF_DIR), version_base="1.3", job_name="check"):
            return compose(config_name, overrides=[text for o, text in given if o is not without])

    try:
        composed()
    except ConfigCompositionException as err:
        key = getattr(err.__cause__, "full_key", None)
        # The key Hydra names may be the missing section above the override's (datamodule of datamodule.x).
        unknown = next((o for o, _ in given if key and (o.key_or_group == key or o.key_or_group.startswith(f"{key}."))
                        and not o.is_add() and not o.is_force_add()), None)
        if unknown is None:
            return  # another composition error: Hydra's message names it
        _refuse(unknown, composed(without=unknown), command)
    for override, _ in given:
        if (override.is_add() or override.is_force_add()) and not _is_group(override.key_or_group):
            key = override.key_or_group
            node, _, leaf = key.rpartition(".")
            if node in OPEN_NODES:
                arguments = _arguments(OPEN_NODES[node])
                if leaf not in arguments:
                    raise ConfigError(f"{override.input_line}: {OPEN_NODES[node]} takes no argument {leaf!r}"
                                      f"{_nearest(leaf, arguments, node + '.')}")
                continue
            without = composed(without=override)
            if _select(without, key) is _MISSING:
                _refuse(override, without, command)


_MISSING = object()


def _select(cfg, key: str):
    from omegaconf import OmegaConf

    return OmegaConf.select(cfg, key, default=_MISSING, throw_on_missing=False)


def _is_group(key: str) -> bool:
    return key.startswith("hydra/") or (CONF_DIR / key.replace(".", "/")).is_dir()


def _arguments(target: str) -> list[str]:
    import importlib

    module, _, name = target.rpartition(".")
    return [p for p in inspect.signature(getattr(importlib.import_module(module), name)).parameters if p != "self"]


def _keys(cfg) -> list[str]:
    """Every key of ``cfg`` (dotted), Hydra's own left out."""
    from omegaconf import DictConfig

    found = []

    def walk(node, prefix):
        for name in node:
            key = f"{prefix}{name}"
            if key == "hydra":
                continue
            found.append(key)
            child = node._get_node(name)
            if isinstance(child, DictConfig) and not child._is_missing() and not child._is_none():
                walk(child, f"{key}.")

    walk(cfg, "")
    return found


def _nearest(key: str, known: list[str], prefix: str = "") -> str:
    """``; did you mean KEY?`` for the known key nearest to ``key`` (its whole name or its last part)."""
    leaves = {k.rsplit(".", 1)[-1]: k for k in known}
    match = difflib.get_close_matches(key, known, n=1, cutoff=0.75) or [
        leaves[m] for m in difflib.get_close_matches(key.rsplit(".", 1)[-1], list(leaves), n=1, cutoff=0.75)]
    return f"; did you mean {prefix}{match[0]}?" if match else ""


def _refuse(override, cfg, command: str) -> NoReturn:
    key = override.key_or_group
    raise ConfigError(f"{override.input_line}: {command} has no setting {key}{_nearest(key, _keys(cfg))} "
                      f"({command} --help lists them)")
