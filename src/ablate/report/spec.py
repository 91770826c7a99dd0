"""Table files composed as the sweep composes them (ablate.table_spec parses them), and the
selector of each column's runs.

A table file is the one source for its table (its columns, rows, seeds, caption and the paper's
numbers), read here through Hydra exactly as the sweep composes it. A column's selector is
what the runner records for the run its overrides define (``ablate.runs.identity``): the group
choices and the dotted settings, composed with the report's benchmark and budget. The report
selects runs by comparing those records, never by looking at built objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import yaml
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from ablate.config import CONF_DIR, ConfigError
from ablate.resolvers import register_resolvers
from ablate.runs.identity import EXTERNAL_DIGEST, external_inputs, flat_settings, identity_inputs, selected_choices
from ablate.table_spec import AVERAGE, Column, TableSpec, override_key, table_spec

from .collect import canonical

__all__ = ["AVERAGE", "Column", "Selector", "TableConfig", "TableSpec", "override_key", "table_spec"]


@dataclass(frozen=True)
class Selector:
    """What the runs of one column (at one seed) recorded: choices and settings, and ``learned``."""

    choices: dict
    settings: dict  # dotted key -> JSON text of the value (how the report frames hold them)

    @property
    def learned(self) -> bool:
        return self.settings.get("learned") == canonical(True)


class TableConfig:
    """Composes table files and column configs from ``conf/`` plus the given config dirs.

    ``config_dirs`` are added to Hydra's search path, as ``hydra.searchpath`` does for a run,
    so a user's table files and components in their own folder are found the same way.
    """

    def __init__(self, config_dirs: Sequence[Path] = ()):
        self.config_dirs = [Path(d).resolve() for d in config_dirs]
        for directory in self.config_dirs:
            if not directory.is_dir():
                raise ConfigError(f"config dir {directory} does not exist")
        self._open = False

    @contextmanager
    def session(self):
        """Keep Hydra initialised while composing many configs (each initialisation costs ~0.3 s)."""
        if self._open:
            yield
            return
        register_resolvers()
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            self._open = True
            try:
                yield
            finally:
                self._open = False

    def _compose(self, overrides: list[str], hydra: bool = False):
        searchpath = [f"hydra.searchpath=[{','.join(f'file://{d}' for d in self.config_dirs)}]"] if self.config_dirs else []
        try:
            return compose("config", overrides=[*searchpath, *overrides], return_hydra_config=hydra)
        except (HydraException, OmegaConfBaseException, yaml.YAMLError) as err:
            raise ConfigError(f"overrides {' '.join(overrides)}: {str(err).splitlines()[0]}") from None

    def names(self) -> list[str]:
        """Every table file's name, in conf/table/ and the config dirs' table/ folders."""
        folders = [CONF_DIR / "table", *(d / "table" for d in self.config_dirs)]
        return sorted({p.stem for folder in folders if folder.is_dir() for p in folder.glob("*.yaml")})

    def table(self, name: str) -> TableSpec:
        """The spec of ``table/NAME.yaml``; a malformed file is a ConfigError naming it and the key."""
        with self.session():
            cfg = self._compose([f"+table={name}"], hydra=True)
        return table_spec(name, cfg)

    def selector(self, column: Column, data: str, budget: str, seed: int, extra: Sequence[str] = ()) -> Selector:
        """What the runner records for the run of ``column`` on ``data``/``budget`` at ``seed``."""
        overrides = [f"data={data}", f"budget={budget}", *extra, *column.overrides, f"seed={seed}"]
        key = (tuple(self.config_dirs), column.external, *overrides)
        if key not in _SELECTORS:
            with self.session():
                cfg = self._compose(overrides, hydra=True)
            if column.external is not None:
                # Another method's results: what `ablate evaluate normals_dir=... label=NAME` records.
                inputs = external_inputs(column.external, "", {}, cfg.datamodule.eval_points)
                _SELECTORS[key] = Selector({"external": column.external}, {
                    k: canonical(v) for k, v in flat_settings(inputs).items() if k != EXTERNAL_DIGEST})
            else:
                choices = selected_choices(dict(cfg.hydra.runtime.choices))
                inputs = identity_inputs(cfg)
                _SELECTORS[key] = Selector(choices, {k: canonical(v) for k, v in flat_settings(inputs).items()})
        return _SELECTORS[key]


# Composed selectors, per process: the config files do not change while a report is built.
_SELECTORS: dict[tuple, Selector] = {}
