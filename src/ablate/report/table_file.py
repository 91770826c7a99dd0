"""Table files (``conf/table/NAME.yaml``): a table's columns, rows, seeds, caption and the paper's
numbers, parsed and checked once, for the table sweep (which runs a table's columns) and the
report (which fills them). A malformed file is a ConfigError naming it and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ablate.core.config import ConfigError
from ablate.runs.schema import SPLITS  # the rows a table may have, in the paper's order

AVERAGE = "Average"


@dataclass(frozen=True)
class Column:
    """One column: its label, the overrides of its run, and what it is compared with."""

    label: str
    overrides: tuple[str, ...]
    baseline: str | None = None  # label of the column it is tested against (and its "improv." cell)
    paper: tuple[float, ...] | None = None  # the paper's RMSE: the six splits, then the Average
    paper_improvement: float | None = None  # the paper's "improv." cell (%), if it prints one
    external: str | None = None  # another method's results (`ablate evaluate normals_dir=... label=NAME`)
    series: str | None = None  # the line of the gain figure the column belongs to (e.g. "256 +update")
    x: float | None = None  # its position on that figure's x axis (e.g. its train_scale); needs series, baseline
    tested_against: tuple[str, ...] = ()  # further columns it is tested against (significance rows only)

    @property
    def compared_with(self) -> tuple[str, ...]:
        """The labels of the columns it has a paired test against: its baseline first."""
        return (*([self.baseline] if self.baseline else []), *self.tested_against)


@dataclass(frozen=True)
class SeedRule:
    """As many seeds as a table's comparisons need: each learned column starts with ``minimum``
    seeds; while a comparison (a column against its baseline or a ``tested_against`` column) is not
    settled, the side with fewer seeds (both, when equal) gets one more, up to ``maximum``.
    Settled: ``until: sign``, the seed-level test significant and the 95% interval clear of zero;
    ``until: {half_width: H}``, the interval's half-width at most H degrees."""

    minimum: int
    maximum: int
    half_width: float | None = None  # None: until the sign is settled

    def describe(self) -> str:
        until = "the sign of each gain is settled" if self.half_width is None else \
            f"each gain's 95% interval is at most ±{self.half_width:g}°"
        return f"{self.minimum} to {self.maximum} seeds a column, until {until}"


@dataclass(frozen=True)
class TableSpec:
    """A table: name (file stem), caption, columns, seeds, rows, and the paper's own columns."""

    name: str
    title: str
    columns: tuple[Column, ...]
    seeds: tuple[int, ...] = (0,)
    rows: tuple[str, ...] = SPLITS  # splits, in order; the Average row follows
    improvement_row: bool = False
    references: tuple[Column, ...] = field(default=())  # paper-only columns (no overrides)
    # The gain figure (columns with series and x): its x axis's label, scale and tick-label suffix.
    x_label: str | None = None
    x_log: bool = False
    x_suffix: str = ""  # "x": ticks "1x", "4x", "16x"
    seed_rule: SeedRule | None = None  # with a rule, ``seeds`` are 0 .. maximum - 1, the seeds a column may get

    @property
    def expected_seeds(self) -> int:
        """The seeds a learned column must have before its cells are complete (a rule's minimum)."""
        return len(self.seeds) if self.seed_rule is None else self.seed_rule.minimum


def table_spec(name: str, cfg) -> TableSpec:
    """The spec of the table a config composed with ``+table=NAME`` holds (the sweep's and the report's)."""
    where = f"table/{name}.yaml"
    node = cfg.get("table")
    if not OmegaConf.is_config(node):
        raise ConfigError(f"{where}: expected a `table:` section with title, seeds and columns "
                          "(and `# @package _global_` as the file's first line)")
    if "table" in node and "title" not in node:  # a file without the package line lands under table.table
        raise ConfigError(f"{where}: the file's first line must be `# @package _global_`")
    try:
        raw = OmegaConf.to_container(node, resolve=True)
    except OmegaConfBaseException as err:
        raise ConfigError(f"{where}: {str(err).splitlines()[0]}") from None
    return parse_table(name, raw, where)


def parse_table(name: str, raw: dict, where: str) -> TableSpec:
    """A TableSpec from a table file's ``table:`` mapping, or a ConfigError naming the key."""
    def need(mapping: dict, key: str, kind, at: str):
        value = mapping.get(key)
        if not isinstance(value, kind):
            raise ConfigError(f"{where}: {at}{key} = {value!r}: expected {getattr(kind, '__name__', kind)}")
        return value

    title = need(raw, "title", str, "table.")
    rule = _seed_rule(raw["seeds"], where) if isinstance(raw.get("seeds"), dict) else None
    seeds = tuple(range(rule.maximum)) if rule else tuple(need(raw, "seeds", list, "table."))
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise ConfigError(f"{where}: table.seeds = {list(seeds)}: expected a non-empty list of integers >= 0")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{where}: table.seeds = {list(seeds)}: a seed appears twice")
    rows = tuple(str(r) for r in raw.get("rows") or SPLITS)
    unknown = [r for r in rows if r not in SPLITS]
    if unknown:
        raise ConfigError(f"{where}: table.rows: unknown split(s) {unknown}; the splits are {', '.join(SPLITS)}")
    columns = tuple(_column(c, i, where) for i, c in enumerate(need(raw, "columns", list, "table.")))
    references = tuple(_column(c, i, where, reference=True)
                       for i, c in enumerate(raw.get("references") or []))
    labels = [c.label for c in (*columns, *references)]
    twice = sorted({label for label in labels if labels.count(label) > 1})
    if twice:
        raise ConfigError(f"{where}: column label(s) {twice} appear more than once; labels must be unique")
    for column in columns:
        for other in column.compared_with:
            if other not in {c.label for c in columns}:
                raise ConfigError(f"{where}: column {column.label!r}: {other!r} (its baseline or tested_against) "
                                  "is not a column label")
            if other == column.label:
                raise ConfigError(f"{where}: column {column.label!r} is tested against itself; name another column")
        if len(set(column.compared_with)) != len(column.compared_with):
            raise ConfigError(f"{where}: column {column.label!r}: a column is named twice in its baseline and "
                              "tested_against")
    if not columns:
        raise ConfigError(f"{where}: table.columns is empty")
    points = [(c.series, c.x) for c in columns if c.x is not None]
    twice = sorted({f"{series} at x = {x:g}" for series, x in points if points.count((series, x)) > 1})
    if twice:
        raise ConfigError(f"{where}: series {', '.join(twice)}: more than one column; each (series, x) is one point")
    x_label = raw.get("x_label")
    if x_label is not None and (not isinstance(x_label, str) or not x_label):
        raise ConfigError(f"{where}: table.x_label = {x_label!r}: expected a non-empty text")
    x_log = raw.get("x_log", False)
    if not isinstance(x_log, bool):
        raise ConfigError(f"{where}: table.x_log = {x_log!r}: expected true or false")
    x_suffix = raw.get("x_suffix", "")
    if not isinstance(x_suffix, str):
        raise ConfigError(f"{where}: table.x_suffix = {x_suffix!r}: expected a text (e.g. x for ticks 1x, 4x)")
    return TableSpec(name, title, columns, seeds, rows, bool(raw.get("improvement_row", False)), references,
                     x_label, x_log, x_suffix, rule)


def _seed_rule(raw: dict, where: str) -> SeedRule:
    """table.seeds as a rule: {min: N, max: M, until: sign | {half_width: H}}."""
    at = f"{where}: table.seeds"
    unknown = sorted(set(raw) - {"min", "max", "until"})
    if unknown:
        raise ConfigError(f"{at}: unknown key(s) {unknown}; a seed rule has min, max and until (or give a list of seeds)")
    low, high, until = raw.get("min"), raw.get("max"), raw.get("until", "sign")
    for key, value in (("min", low), ("max", high)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 2:
            raise ConfigError(f"{at}.{key} = {value!r}: expected an integer >= 2 (a seed-level test needs two seeds)")
    if high < low:
        raise ConfigError(f"{at}: max = {high} is below min = {low}")
    if until == "sign":
        return SeedRule(low, high)
    width = until.get("half_width") if isinstance(until, dict) and set(until) == {"half_width"} else None
    if isinstance(width, bool) or not isinstance(width, (int, float)) or not math.isfinite(width) or width <= 0:
        raise ConfigError(f"{at}.until = {until!r}: expected sign or {{half_width: DEGREES}} (a positive number)")
    return SeedRule(low, high, float(width))


def override_key(override: str) -> str:
    """The key an override sets: ``+experiment=topk`` -> ``experiment``, ``~k`` -> ``k``."""
    return str(override).split("=", 1)[0].lstrip("+~")


_COLUMN_KEYS = {"label", "overrides", "external", "baseline", "tested_against", "paper", "paper_improvement", "series", "x"}
# What a reference column (the paper's numbers only, no runs) cannot have.
_RUN_KEYS = {"overrides", "baseline", "tested_against", "paper_improvement", "series", "x"}


def _column(raw, index: int, where: str, reference: bool = False) -> Column:
    at = f"table.{'references' if reference else 'columns'}[{index}]"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: {at} = {raw!r}: expected a mapping with label and overrides")
    unknown = sorted(set(raw) - (_COLUMN_KEYS - (_RUN_KEYS if reference else set())))
    if unknown:
        raise ConfigError(f"{where}: {at}: unknown key(s) {unknown}; a column has {', '.join(sorted(_COLUMN_KEYS))}")
    label = raw.get("label")
    if not isinstance(label, str) or not label:
        raise ConfigError(f"{where}: {at}.label = {label!r}: expected a non-empty text")
    external = raw.get("external")
    if external is not None and (not isinstance(external, str) or not external or "overrides" in raw):
        raise ConfigError(f"{where}: {at}.external = {external!r}: expected the label given to ablate evaluate "
                          "normals_dir=... label=NAME, and no overrides")
    overrides = [] if external is not None else raw.get("overrides")
    if not reference and (not isinstance(overrides, list) or not all(isinstance(o, str) and "=" in o for o in overrides)):
        raise ConfigError(f"{where}: {at}.overrides = {overrides!r}: expected a list of key=value overrides "
                          "([] for the default run)")
    for key in ("seed", "table"):
        if key in {override_key(o) for o in overrides or []}:
            raise ConfigError(f"{where}: {at}.overrides sets {key}; the table's seeds are table.seeds")
    paper = raw.get("paper")
    if paper is not None:
        if not isinstance(paper, list) or len(paper) != len(SPLITS) + 1 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in paper):
            raise ConfigError(f"{where}: {at}.paper = {paper!r}: expected {len(SPLITS) + 1} numbers "
                              f"(the splits {', '.join(SPLITS)}, then the Average)")
        paper = tuple(float(v) for v in paper)
    elif reference:
        raise ConfigError(f"{where}: {at}.paper: a reference column needs the paper's numbers")
    improvement = raw.get("paper_improvement")
    if improvement is not None and (isinstance(improvement, bool) or not isinstance(improvement, (int, float))):
        raise ConfigError(f"{where}: {at}.paper_improvement = {improvement!r}: expected a number (%)")
    series, x = raw.get("series"), raw.get("x")
    if series is not None and (not isinstance(series, str) or not series):
        raise ConfigError(f"{where}: {at}.series = {series!r}: expected a non-empty text (the line of the gain figure)")
    if x is not None and (isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0):
        raise ConfigError(f"{where}: {at}.x = {x!r}: expected a positive number (the column's place on the x axis)")
    if x is not None and series is None:
        raise ConfigError(f"{where}: {at}: x needs a series (the line of the gain figure the point belongs to)")
    if x is not None and raw.get("baseline") is None:
        raise ConfigError(f"{where}: {at}: x needs a baseline (the figure plots the gain over it)")
    if series is not None and x is None:
        raise ConfigError(f"{where}: {at}: series needs an x (the column's place on the x axis)")
    tested_against = raw.get("tested_against") or []
    if not isinstance(tested_against, list) or not all(isinstance(t, str) and t for t in tested_against):
        raise ConfigError(f"{where}: {at}.tested_against = {tested_against!r}: expected a list of column labels")
    return Column(label, tuple(overrides or ()), raw.get("baseline"), paper,
                  None if improvement is None else float(improvement), external,
                  series, None if x is None else float(x), tuple(tested_against))
