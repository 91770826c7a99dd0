"""Write built tables as Markdown, LaTeX (booktabs, via pandas' Styler) and CSV, with provenance."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from ablate.runs.atomic import atomic_write_text
from ablate.runs import git_commit

from .collect import SPLIT_LABELS
from .tables import ALPHA, METRIC_TITLES, MIN_PAIRS, PAPER_PREFIX, PARTIAL, TableResult

# pdflatex reads UTF-8, but these marks are safer as LaTeX's own spellings (σ has no glyph in
# LaTeX's default text fonts).
_LATEX_MARKS = {"±": r"$\pm$", "—": "---", "–": "--", "σ": r"$\sigma$"}
# Every tabular is scaled down to the text width when wider, never up (graphicx's \resizebox
# gives its natural width as \width): the LaTeX preamble needs \usepackage{booktabs,graphicx}.
_FIT_BEGIN = "\\resizebox{\\ifdim\\width>\\linewidth\\linewidth\\else\\width\\fi}{!}{%\n"
_FIT_END = "}\n"
# Captions are not table cells, so Styler does not escape them; these are the characters the
# captions can hold that LaTeX would misread.
_CAPTION_ESCAPES = {"%": r"\%", "&": r"\&", "_": r"\_", "#": r"\#"}
SIGNIFICANCE_NOTE = (
    f"Paired two-sided Wilcoxon signed-rank test over test shapes on per-shape RMSE "
    f"(averaged over seeds), each column against its baseline column; significant = "
    f"p below {ALPHA}; n/a below {MIN_PAIRS} non-tied pairs. gain = baseline Average RMSE minus "
    f"the column's (degrees); seed std = std of the Average over seeds (NaN with one seed)."
)


@dataclass
class Provenance:
    """Where the numbers came from, as lines of text."""

    lines: list[str]
    runs: pd.DataFrame  # one row per run folder: run_dir, experiment, seed, hash, commit, status


def _values(frame: pd.DataFrame, column: str) -> str:
    """The distinct values of a column, comma-separated, or 'unknown'."""
    values = sorted({str(v) for v in frame[column].dropna()})
    return ", ".join(values) if values else "unknown"


def provenance(results: pd.DataFrame, status: pd.DataFrame, source: str, note: str | None
               ) -> Provenance:
    """Provenance of a report built from ``results`` (complete runs) and ``status`` (all)."""
    lines = [
        f"Source: {source}",
        f"Data: {_values(results, 'data')} (builder version {_values(results, 'builder_version')}, "
        f"data seed {_values(results, 'data_seed')})",
        f"Budget: {_values(results, 'budget')}",
        f"Seeds: {_values(results, 'seed')}",
        f"Runs: {results['run_dir'].nunique()} complete of {len(status)} run folders",
        f"Run commits: {_values(results, 'git_commit')}",
        f"Report built at commit {git_commit(Path(__file__).parent) or 'unknown'} on "
        f"{datetime.now(timezone.utc).isoformat(timespec='seconds')}",
    ]
    if note:
        lines.append(f"Note: {note}")
    columns = ["run_dir", "experiment", "seed", "config_hash", "git_commit", "status", "error"]
    return Provenance(lines, status[columns].sort_values("run_dir"))


def labelled(text: pd.DataFrame) -> pd.DataFrame:
    """Rows named as in the paper (split codes -> "Low noise (σ=0.00125)", ...)."""
    return text.rename(index=SPLIT_LABELS)


def to_latex(text: pd.DataFrame, bold: pd.DataFrame | None, caption: str, label: str) -> str:
    """A booktabs table float of display strings, bold where ``bold`` is True, at most as wide as the text."""
    styler = text.style.format(_latex_marks, escape="latex").format_index(_latex_marks, escape="latex", axis=0)
    styler = styler.format_index(escape="latex", axis=1)
    if bold is not None:
        styler = styler.apply(lambda _: bold.map(lambda b: "textbf:--rwrap;" if b else ""),
                              axis=None)
    # Wide tables (Table 1 has 22 columns) stay readable in a smaller font.
    styler = styler.set_table_styles([{"selector": "small", "props": ":;"}])
    # LaTeX numbers its floats itself: a title's own "Table 1: " would read "Table 1: Table 1: ".
    caption = re.sub(r"^Table \S+: ", "", caption)
    latex = styler.to_latex(hrules=True, caption=_replace(caption, _CAPTION_ESCAPES),
                            label=label, position="htbp", position_float="centering",
                            column_format="l" + "r" * text.shape[1])
    return latex.replace("\\begin{tabular}", _FIT_BEGIN + "\\begin{tabular}").replace(
        "\\end{tabular}\n", "\\end{tabular}\n" + _FIT_END)


def _replace(value: str, replacements: dict[str, str]) -> str:
    for old, new in replacements.items():
        value = value.replace(old, new)
    return value


def _latex_marks(value: str) -> str:
    return _replace(value, _LATEX_MARKS)


def to_markdown(text: pd.DataFrame, bold: pd.DataFrame | None) -> str:
    """A Markdown table of display strings, bold where ``bold`` is True."""
    if bold is not None:
        text = text.where(~bold, "**" + text + "**")
    # disable_numparse: tabulate would print the text "13.10" as the number 13.1.
    return text.to_markdown(stralign="right", disable_numparse=True)


def significance_text(frame: pd.DataFrame) -> pd.DataFrame:
    """The significance frame with numbers formatted for display."""
    def num(value: float, spec: str) -> str:
        return "n/a" if math.isnan(value) else format(value, spec)

    shown = frame.set_index("column")
    for column in ("gain_deg", "seed_std", "baseline_seed_std"):
        shown[column] = shown[column].map(lambda v: num(v, ".2f"))
    shown["p_value"] = shown["p_value"].map(lambda v: num(v, ".3g"))
    return shown.astype(str)


def _list(lines: list[str], empty: str) -> str:
    return "\n".join(f"- {line}" for line in lines) if lines else empty


def table_markdown(result: TableResult, prov: Provenance) -> str:
    """The whole Markdown file of one table."""
    parts = [f"# {result.spec.title}", "", "\n".join(f"> {line}  " for line in prov.lines), "",
             "Bold: best of our columns per row. Columns prefixed `paper:` are the paper's "
             "reported RMSE, for reference only. Cells: mean ± std over seeds (one seed: the "
             f"value); {PARTIAL} = fewer seeds than the table's ({', '.join(map(str, result.spec.seeds))}); "
             "— = no results.", ""]
    for metric, table in result.metrics.items():
        parts += [f"## {METRIC_TITLES[metric]}", "", to_markdown(labelled(table.text), labelled(table.bold)), ""]
    if not result.significance.empty:
        parts += ["## Significance (RMSE)", "", SIGNIFICANCE_NOTE, "",
                  significance_text(result.significance).to_markdown(stralign="right", disable_numparse=True), ""]
    parts += ["## Missing", "", _list(result.missing, "Nothing missing."), ""]
    return "\n".join(parts)


def table_latex(result: TableResult, prov: Provenance) -> str:
    """The whole LaTeX file of one table: a comment block, then one float per metric."""
    spec = result.spec
    parts = [f"% {spec.title}", "% Preamble: \\usepackage{booktabs,graphicx}", *(f"% {line}" for line in prov.lines),
             *(f"% missing: {line}" for line in result.missing), ""]
    for metric, table in result.metrics.items():
        # The paper's columns get a float of their own, so that ours stay legible on a page.
        ours = [c for c in table.text.columns if not c.startswith(PAPER_PREFIX)]
        paper = [c for c in table.text.columns if c.startswith(PAPER_PREFIX)]
        parts.append(to_latex(labelled(table.text[ours]), labelled(table.bold[ours]),
                              f"{spec.title}: {METRIC_TITLES[metric]}", f"tab:{spec.name}-{metric}"))
        if paper:
            reported = labelled(table.text[paper]).rename(columns=lambda c: c[len(PAPER_PREFIX):])
            parts.append(to_latex(reported, None, f"{spec.title}: {METRIC_TITLES[metric]} reported by the paper",
                                  f"tab:{spec.name}-{metric}-paper"))
    if not result.significance.empty:
        parts.append(to_latex(significance_text(result.significance), None,
                              f"{spec.title}: significance. {SIGNIFICANCE_NOTE}",
                              f"tab:{spec.name}-significance"))
    return "\n".join(parts)


def table_csv(result: TableResult) -> pd.DataFrame:
    """The numbers of every metric of one table, long format."""
    return pd.concat([t.numbers.assign(metric=m) for m, t in result.metrics.items()],
                     ignore_index=True)


def write_table(result: TableResult, prov: Provenance, out: Path) -> list[Path]:
    """Write <name>.md, .tex, .csv (and <name>_significance.csv); return the paths."""
    name = result.spec.name
    paths = [out / f"{name}.md", out / f"{name}.tex", out / f"{name}.csv"]
    atomic_write_text(paths[0], table_markdown(result, prov))
    atomic_write_text(paths[1], table_latex(result, prov))
    atomic_write_text(paths[2], table_csv(result).to_csv(index=False))
    if not result.significance.empty:
        paths.append(out / f"{name}_significance.csv")
        atomic_write_text(paths[-1], result.significance.to_csv(index=False))
    return paths


def failed_lines(status: pd.DataFrame) -> list[str]:
    """One line per run folder that is not complete, with its error."""
    bad = status[status["status"] != "complete"]
    return [f"{row.run_dir}: {row.status}" + (f": {row.error}" if isinstance(row.error, str) and row.error else "")
            for row in bad.itertuples()]


def write_readme(results: list[TableResult], prov: Provenance, out: Path) -> Path:
    """reports/README.md: provenance, the tables, what is missing, which runs failed, all runs."""
    parts = ["# ablate report", "", *(f"- {line}" for line in prov.lines), "", "## Tables", ""]
    for result in results:
        filled, total = result.cells()
        parts.append(f"- [{result.spec.title}]({result.spec.name}.md): {filled}/{total} "
                     f"RMSE cells filled")
    parts += ["", "## Missing", ""]
    parts += [f"- {r.spec.name}: {line}" for r in results for line in r.missing] or ["None."]
    parts += ["", "## Failed or incomplete runs", "", _list(failed_lines(prov.runs), "None."),
              "", "## Runs", "", prov.runs.to_markdown(index=False) if len(prov.runs) else
              "No run folders.", ""]
    path = out / "README.md"
    atomic_write_text(path, "\n".join(parts))
    return path
