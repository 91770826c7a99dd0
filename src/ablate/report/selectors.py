"""Table files composed as the sweep composes them (ablate.report.table_file parses them), and the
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

from ablate.core.config import CONF_DIR, ConfigError
from ablate.runs.resolvers import register_resolvers
from ablate.runs.identity import EXTERNAL_DIGEST, external_inputs, flat_settings, identity_inputs, selected_choices
from ablate.report.table_file import AVERAGE, Column, TableSpec, override_key, table_spec

from ablate.runs.catalogue import canonical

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
        # The config files as they are now: compositions are shared between reports of one
        # process (tests, a notebook) while no file was changed, added or removed.
        self._files = tuple(sorted((str(path), path.stat().st_mtime_ns, path.stat().st_size)
                                   for folder in (CONF_DIR, *self.config_dirs) for path in folder.rglob("*.yaml")))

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
        return table_spec(name, self._composed([f"+table={name}"]))

    def selector(self, column: Column, data: str, budget: str, seed: int, extra: Sequence[str] = ()) -> Selector:
        """What the runner records for the run of ``column`` on ``data``/``budget`` at ``seed``."""
        overrides = [f"data={data}", f"budget={budget}", *extra, *column.overrides]
        key = (self._files, tuple(self.config_dirs), column.external, *overrides, f"seed={seed}")
        if key not in _SELECTORS:
            cfg = self._composed(overrides)
            # The seed, given last, is a value and no choice of a group: one composition serves every
            # seed (a test compares it with composing each), a third of a report's time otherwise.
            cfg.seed = seed
            if column.external is not None:
                # Another method's results: what `ablate evaluate normals_dir=... label=NAME` records.
                inputs = external_inputs(column.external, "", {}, cfg.datamodule.eval_points)
                _SELECTORS[key] = Selector({"external": column.external}, {
                    k: canonical(v) for k, v in flat_settings(inputs).items() if k != EXTERNAL_DIGEST})
            else:
                _SELECTORS[key] = config_selector(cfg)
        return _SELECTORS[key]

    def _composed(self, overrides: list[str]):
        key = (self._files, tuple(self.config_dirs), *overrides)
        if key not in _COMPOSED:
            with self.session():
                _COMPOSED[key] = self._compose(overrides, hydra=True)
        return _COMPOSED[key]


def config_selector(cfg) -> Selector:
    """What the runner records for the run of a composed config (with its Hydra node): the runs a
    report takes for it, and the records a seed-rule sweep reads instead of training again."""
    choices = selected_choices(dict(cfg.hydra.runtime.choices))
    return Selector(choices, {k: canonical(v) for k, v in flat_settings(identity_inputs(cfg)).items()})


# Composed configs and selectors, per process, keyed by the config files' state (TableConfig._files).
_COMPOSED: dict[tuple, object] = {}
_SELECTORS: dict[tuple, Selector] = {}
