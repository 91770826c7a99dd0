"""Find and compare run folders (``ablate runs``): a frame of every run, filters, one run's
record and the difference between two runs.

A run's numbers are shown only when they pass the same checks as the report's
(:mod:`ablate.report.collect`): a complete run whose summary or metrics.csv was edited is
``malformed`` and gets none. Nothing here imports torch, so listing runs stays quick.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ablate.report.collect import canonical, find_run_dirs
from ablate.report.tables import MIN_PAIRS, MISSING, paired_test
from ablate.runs.folder import RunState, read_state
from ablate.runs.identity import benchmark_id, selected_choices
from ablate.runs.schema import METRICS, SPLIT_LABELS, SPLITS, Summary, load_summary

__all__ = ["FIXED_COLUMNS", "runs_frame", "select", "show", "diff", "metrics_table", "text_table"]

FIXED_COLUMNS = ("run", "status", "experiment", "budget", "data", "seed", *METRICS,
                 "commit", "finished", "config_hash", "error")
CHOICE = "choice."  # prefix of the group choice columns (choice.selection: topk)
TITLES = {"rmse": "RMSE (°)", "pgp5": "PGP5 (%)", "pgp10": "PGP10 (%)"}
SCALE = {"rmse": 1.0, "pgp5": 100.0, "pgp10": 100.0}  # PGP is stored as a fraction, shown in percent


def short_commit(summary: Summary) -> str | None:
    """The 7-character commit, with ``+dirty`` when the tree had uncommitted changes."""
    if not summary.commit:
        return None
    return summary.commit[:7] + ("+dirty" if summary.dirty else "")


def runs_frame(runs_dir: Path = Path("runs")) -> pd.DataFrame:
    """One row per run folder under ``runs_dir`` (none if it does not exist): the
    :data:`FIXED_COLUMNS`, then ``choice.<group>`` per group choice, then the settings as dotted
    columns holding their Python values. rmse/pgp5/pgp10 (the Average) are NaN unless the run
    is complete and intact."""
    runs_dir = Path(runs_dir)
    records = []
    for run_dir in find_run_dirs(runs_dir):
        state = read_state(run_dir)
        record: dict[str, Any] = {"run": str(run_dir.relative_to(runs_dir)), "status": state.status,
                                  "error": state.error}
        summary = state.summary
        if summary is not None:
            average = (summary.average or {}) if state.metrics is not None else {}
            record.update(
                experiment=summary.experiment, budget=summary.budget, data=summary.data.get("name"),
                seed=summary.seed, commit=short_commit(summary), finished=summary.finished,
                config_hash=summary.config_hash, **{m: average.get(m) for m in METRICS},
                **{CHOICE + group: option for group, option in selected_choices(summary.choices).items()},
                **summary.settings,
            )
        records.append(record)
    # Choices and settings in the order runs record them; runs that lack one hold NaN there.
    extra = list(dict.fromkeys(k for r in records for k in r if k not in FIXED_COLUMNS))
    choices = [k for k in extra if k.startswith(CHOICE)]
    settings = [k for k in extra if not k.startswith(CHOICE)]
    # object dtype keeps settings as the runs recorded them (an epoch count stays 48, not 48.0).
    frame = pd.DataFrame(records, columns=[*FIXED_COLUMNS, *choices, *settings], dtype=object)
    frame[list(METRICS)] = frame[list(METRICS)].astype(float)
    return frame


def _parse(text: str) -> Any:
    """A filter value as YAML reads it (``50`` an int, ``true`` a bool, ``null`` None), with
    ``1e-3`` (a string to YAML 1.1) read as the float a learning rate means."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value


def _missing(cell: Any) -> bool:
    return cell is None or (isinstance(cell, float) and math.isnan(cell))


def _matches(cell: Any, value: Any, text: str) -> bool:
    """Whether a frame cell equals a filter's parsed value (or its text)."""
    if value is None or _missing(cell):
        return value is None and _missing(cell)
    if isinstance(cell, bool) == isinstance(value, bool):  # true is no 1, 1 is no true
        try:
            if bool(cell == value):
                return True
        except (TypeError, ValueError):
            pass
    return str(cell) == text


def select(frame: pd.DataFrame, filters: list[str]) -> pd.DataFrame:
    """The rows of ``frame`` matching every ``KEY=VALUE`` filter. KEY is a group choice
    (``selection``, the ``choice.selection`` column) or a column (``seed``, ``selection.k``).
    ValueError for a filter without ``=`` or an unknown key (the message lists known keys)."""
    keep = pd.Series(True, index=frame.index)
    for item in filters:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"filter {item!r}: expected the form KEY=VALUE (e.g. selection=topk, seed=0)")
        column = CHOICE + key if CHOICE + key in frame.columns else key
        if column not in frame.columns:
            known = [c.removeprefix(CHOICE) for c in frame.columns]
            shown = list(dict.fromkeys([*difflib.get_close_matches(key, known, n=3), *known]))[:12]
            raise ValueError(f"unknown filter key {key!r}; known: {', '.join(shown)}"
                             + (", ..." if len(known) > len(shown) else ""))
        value = _parse(text)
        keep &= frame[column].map(lambda cell: _matches(cell, value, text)).astype(bool)
    return frame[keep]


# ----------------------------------------------------------------------------- text


def text_table(header: list[str], rows: list[list[str]], right: tuple[int, ...] = ()) -> str:
    """Rows of text as aligned columns under ``header``; columns in ``right`` right-aligned."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "  ".join(str(c).rjust(w) if i in right else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, rows)])


def _number(value: Any, metric: str) -> str:
    return "" if _missing(value) else f"{value * SCALE[metric]:.2f}"


def _pairs(values: dict) -> str:
    """``key value, key value`` of a dict (provenance, machine, data)."""
    return ", ".join(f"{k} {canonical(v)}" for k, v in values.items())


def _split_order(*summaries: Summary) -> list[str]:
    """The splits the summaries hold, in the paper's order (unknown ones last)."""
    found = list(dict.fromkeys(s for summary in summaries for s in (summary.splits or {})))
    return [s for s in SPLITS if s in found] + [s for s in found if s not in SPLITS]


def _unusable(state: RunState) -> str:
    """Why a run has no numbers to show."""
    return f"no metrics: the run is {state.status}" + (f" ({state.error})" if state.error else "")


def show(run_dir: Path) -> str:
    """A readable multi-line record of one run: folder, status, experiment, choices, every
    setting, seed, budget, data, commit, provenance, machine, times and, for a complete intact
    run, RMSE/PGP5/PGP10 per split and their Average. ValueError if its summary is missing or
    unreadable."""
    run_dir = Path(run_dir)
    state = read_state(run_dir)
    if state.summary is None:
        load_summary(run_dir)  # raises the ValueError that says what is wrong
    summary = state.summary
    field = "{:<12}{}".format
    lines = [field("run", run_dir), field("status", state.status)]
    if state.error:
        lines.append(field("error", state.error))
    lines += [field("experiment", summary.experiment),
              field("choices", " ".join(f"{g}={o}" for g, o in selected_choices(summary.choices).items())),
              "settings"]
    width = max((len(k) for k in summary.settings), default=0)
    lines += [f"  {key:<{width}}  {canonical(value)}" for key, value in summary.settings.items()]
    details = {k: v for k, v in summary.data.items() if k != "name"}
    lines += [field("seed", summary.seed), field("budget", summary.budget),
              field("data", f"{summary.data.get('name')}" + (f" ({_pairs(details)})" if details else ""))]
    if summary.source:
        lines.append(field("source", _pairs(summary.source)))
    lines.append(field("commit", summary.git_commit or "not recorded"))
    if summary.provenance:
        prov = summary.provenance
        lines.append(field("provenance", f"dirty {canonical(prov.get('dirty'))}, diff sha256 {prov.get('diff_sha256')}"))
        if prov.get("versions"):
            lines.append(field("versions", _pairs(prov["versions"])))
    if summary.machine:
        lines.append(field("machine", _pairs(summary.machine)))
    lines += [field("started", summary.started), field("finished", summary.finished), ""]
    if state.metrics is None:
        lines.append(f"no metrics: the run is {state.status}")  # the error is above
        return "\n".join(lines)
    lines.append(metrics_table(summary, state.metrics.groupby("split", sort=False).size().to_dict()))
    return "\n".join(lines)


def metrics_table(summary: Summary, shapes: dict[str, int]) -> str:
    """RMSE / PGP5 / PGP10 of each split (readable names, the paper's order) and their Average, with
    the test shapes scored in each (shapes: split -> count)."""
    splits = summary.splits or {}
    rows = [[SPLIT_LABELS.get(s, s), str(shapes.get(s, 0)), *(_number(splits[s].get(m), m) for m in METRICS)]
            for s in _split_order(summary)]
    rows.append(["Average", str(sum(shapes.values())), *(_number((summary.average or {}).get(m), m) for m in METRICS)])
    return text_table(["split", "shapes", *(TITLES[m] for m in METRICS)], rows, right=(1, 2, 3, 4))


def _compared(summary: Summary) -> dict[str, Any]:
    """The labels, choices and settings two runs are compared by."""
    return {"experiment": summary.experiment, "budget": summary.budget, "data": summary.data.get("name"),
            "seed": summary.seed,
            **{CHOICE + g: o for g, o in selected_choices(summary.choices).items()}, **summary.settings}


def diff(a: Path, b: Path) -> str:
    """What differs between two runs: the choices and settings that differ (— where one run
    lacks the key), the metrics per split side by side (A, B, B−A) and a two-sided Wilcoxon
    signed-rank test on per-shape RMSE, for complete intact runs. ValueError if a summary is
    missing or unreadable."""
    states = {}
    for name, run_dir in (("A", Path(a)), ("B", Path(b))):
        states[name] = read_state(run_dir)
        if states[name].summary is None:
            load_summary(run_dir)  # raises the ValueError that says what is wrong
    sa, sb = states["A"].summary, states["B"].summary
    lines = [f"A  {a}  ({states['A'].status})", f"B  {b}  ({states['B'].status})", ""]
    va, vb = _compared(sa), _compared(sb)
    differing = [[k, canonical(va[k]) if k in va else MISSING, canonical(vb[k]) if k in vb else MISSING]
                 for k in dict.fromkeys([*va, *vb]) if k not in va or k not in vb or va[k] != vb[k]]
    if differing:
        lines += ["choices and settings that differ:", text_table(["key", "A", "B"], differing)]
    else:
        lines.append("choices and settings: the same")
    lines.append("")
    lacking = [f"{name}: {_unusable(s)}" for name, s in states.items() if s.metrics is None]
    if lacking:
        return "\n".join([*lines, *lacking])
    header, rows = ["split"], []
    for m in METRICS:
        title = TITLES[m].split()[0]
        header += [f"{title} A", f"{title} B", "B−A"]
    for split, label in [*((s, SPLIT_LABELS.get(s, s)) for s in _split_order(sa, sb)), (None, "Average")]:
        ma, mb = [((s.splits or {}).get(split, {}) if split else s.average or {}) for s in (sa, sb)]
        row = [label]
        for m in METRICS:
            x, y = ma.get(m), mb.get(m)
            delta = "" if _missing(x) or _missing(y) else f"{(y - x) * SCALE[m]:+.2f}"
            row += [_number(x, m), _number(y, m), delta]
        rows.append(row)
    lines += ["metrics (PGP in %):", text_table(header, rows, right=tuple(range(1, len(header)))), ""]
    # One run a side has no seed spread: the only test is whether the difference holds over these shapes.
    test = ("consistency over shapes (two-sided Wilcoxon signed-rank on per-shape RMSE; not whether another "
            "training would repeat it: compare seeds with ablate report)")
    if benchmark_id(sa.identity) != benchmark_id(sb.identity):
        return "\n".join([*lines, f"{test}: n/a (the runs are on different benchmarks: their shapes do not pair)"])
    shape_rmse = [s.metrics.set_index(["split", "shape"])["rmse"] for s in states.values()]
    n_pairs, p = paired_test(*shape_rmse)
    result = f"p n/a (fewer than {MIN_PAIRS} non-tied pairs)" if math.isnan(p) else f"p = {p:.4g}"
    lines.append(f"{test}: {n_pairs} shape pairs, {result}")
    return "\n".join(lines)
