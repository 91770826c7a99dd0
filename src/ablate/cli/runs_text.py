"""``ablate runs show`` and ``ablate runs diff`` as text: one run's record, and what differs
between two runs.

A run's numbers are shown only when they pass the same checks as the report's
(:mod:`ablate.runs.catalogue`): a complete run whose summary or metrics.csv was edited is
``malformed`` and gets none.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ablate.core.console import metrics_table, missing, number, split_order, text_table
from ablate.core.metrics import METRIC_NAMES, METRICS
from ablate.core.splits import SPLIT_LABELS
from ablate.report.tables import MIN_PAIRS, MISSING, paired_test
from ablate.runs.catalogue import CHOICE, canonical
from ablate.runs.folder import RunState, read_state
from ablate.runs.identity import benchmark_id, selected_choices
from ablate.runs.schema import Summary, load_summary


def _pairs(values: dict) -> str:
    """``key value, key value`` of a dict (provenance, machine, data)."""
    return ", ".join(f"{k} {canonical(v)}" for k, v in values.items())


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
    lines.append(metrics_table(summary.splits or {}, summary.average or {},
                               state.metrics.groupby("split", sort=False).size().to_dict()))
    return "\n".join(lines)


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
        title = METRIC_NAMES[m]
        header += [f"{title} A", f"{title} B", "B−A"]
    for split, label in [*((s, SPLIT_LABELS.get(s, s)) for s in split_order(sa.splits or {}, sb.splits or {})), (None, "Average")]:
        ma, mb = [((s.splits or {}).get(split, {}) if split else s.average or {}) for s in (sa, sb)]
        row = [label]
        for m in METRICS:
            x, y = ma.get(m), mb.get(m)
            delta = "" if missing(x) or missing(y) else f"{y - x:+.2f}"
            row += [number(x), number(y), delta]
        rows.append(row)
    lines += ["metrics (PGP in %):", text_table(header, rows, right=tuple(range(1, len(header)))), ""]
    # One run a side has no seed spread: the only test is whether the difference holds over these shapes.
    test = ("consistency over shapes (two-sided Wilcoxon signed-rank on per-shape RMSE; not whether another "
            "training would repeat it: compare seeds with ablate report)")
    if benchmark_id(sa.identity) != benchmark_id(sb.identity):
        return "\n".join([*lines, f"{test}: n/a (the runs are on different benchmarks: their shapes do not pair)"])
    points = [(s.settings or {}).get("datamodule.eval_points") for s in (sa, sb)]
    if points[0] != points[1]:  # a shape's RMSE over 250 points against one over 16: not the same quantity
        return "\n".join([*lines, f"{test}: n/a (A was evaluated on {points[0]} points a shape, B on {points[1]}: "
                                   "their per-shape errors do not pair)"])
    shape_rmse = [s.metrics.set_index(["split", "shape"])["rmse"] for s in states.values()]
    n_pairs, p = paired_test(*shape_rmse)
    result = f"p n/a (fewer than {MIN_PAIRS} non-tied pairs)" if math.isnan(p) else f"p = {p:.4g}"
    lines.append(f"{test}: {n_pairs} shape pairs, {result}")
    return "\n".join(lines)
