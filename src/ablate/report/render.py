"""Write built tables as Markdown, LaTeX (booktabs, laid out to fit a page unscaled) and CSV, with provenance."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from ablate.core.config import ConfigError
from ablate.runs import git_commit

from ablate.core.splits import SPLIT_LABELS
from ablate.core.metrics import METRIC_NAMES
from ablate.core.statistics import ALPHA, POWER

from .claims import CLAIMS_MD
from .seed_rule import decide
from .tables import METRIC_TITLES, MIN_PAIRS, PAPER_PREFIX, PARTIAL, TableResult
from .texwidth import TABCOLSEP, TEXT_WIDTH, width

# A column label's mark when a run its cells took cannot be traced to committed code: no commit
# recorded (trained outside git), or a tree with uncommitted changes (``ablate.runs.git_commit``).
NO_COMMIT, DIRTY = "\u2020", "\u2021"  # †, ‡
DIRTY_SUFFIX = "+dirty"
# LaTeX's spelling of each character it would misread, or print as another glyph in its default
# (OT1) fonts ("<" as "¡", ">" as "¿", "|" as "—"), and of the marks the tables hold (σ has no
# glyph in those fonts): the .tex needs no font package. "$", "~" and "^" are spelled so that they
# come from Computer Modern itself: \$, \textasciitilde and \textasciicircum take them from the
# TS1 fonts, bitmaps that a TeX installation without cm-super must first generate.
_LATEX_CHARS = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\char36{}", "&": r"\&", "%": r"\%", "#": r"\#",
    "_": r"\_", "~": r"$\sim$", "^": r"\^{}", "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}",
    "\n": " ",
    "±": r"$\pm$", "—": "---", "–": "--", "σ": r"$\sigma$", NO_COMMIT: r"$^\dagger$", DIRTY: r"$^\ddagger$",
}
# A tabular is never scaled: it is laid out to fit the text block (texwidth.TEXT_WIDTH) at \small.
# Row labels wrap at spaces past half of it.
_ROW_LABEL_WIDTH = TEXT_WIDTH / 2
SIGNIFICANCE_NOTE = (
    "Each column against its baseline on the Average RMSE, with the training run (seed) as the unit and the base "
    "mesh as the cluster. gain: the baseline's Average minus the column's (degrees; positive: the column is "
    "better). 95% CI: a hierarchical bootstrap, each column's seeds then the base meshes resampled over paired "
    "per-cloud differences (the seeds' spread corrected by sqrt(n/(n-1))), the gain ± t times its standard error "
    "with Satterthwaite's degrees of freedom for the seed and mesh parts (Davison & Hinkley 1997, sec. 3.8). "
    "p seed: Welch's t on the per-seed Averages (against a classic column, one deterministic run, a one-sample t); "
    f"significant: p seed below {ALPHA} (n/a: a learned column has one seed). p perm.: the exact permutation test "
    "over seeds, whose floor is 2/C(n_b+n_c, n_c) (0.33 at 2 v 2 seeds, 0.1 at 3 v 3, 0.008 at 5 v 5). detectable: "
    f"the smallest gain p seed detects at these seeds with power {POWER:g} at level {ALPHA}, from the seed std of "
    "the Average pooled over the table's learned columns; seeds for 0.1 / 0.2: seeds per column for a 0.1° / "
    "0.2° gain (>100: more than 100). p shapes: the Wilcoxon signed-rank test over test clouds of the "
    "seed-averaged RMSE: whether a difference is consistent over these shapes, not whether another training run "
    f"would repeat it (n/a below {MIN_PAIRS} non-tied pairs). The CSV holds the same numbers unrounded."
)
# The LaTeX float's footnote: the same, short enough to stand under each part of a wide table.
SIGNIFICANCE_KEY = (
    "gain: the baseline's Average RMSE minus the column's (°). 95% CI: hierarchical bootstrap (seeds, then base "
    f"meshes). p seed: Welch's t on per-seed Averages; significant below {ALPHA}. p perm.: exact permutation over "
    f"seeds. detectable: smallest gain found with power {POWER:g}. seeds for 0.1 / 0.2: seeds per column for that "
    "gain (°). p shapes: Wilcoxon over test clouds (consistency over shapes, not over training runs)."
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


def _commits(runs: pd.DataFrame) -> pd.Series:
    """The git_commit of each row as text, '' where none was recorded (None from a run folder,
    NaN from a results.csv); astype: an empty column may be float, which has no .str."""
    return runs["git_commit"].map(lambda commit: commit if isinstance(commit, str) else "").astype(str)


def _run_lines(runs: pd.DataFrame, counted: str) -> list[str]:
    """The Seeds, Runs, Run commits and Run CPUs lines of some runs (any rows of them)."""
    return [f"Seeds: {_values(runs, 'seed')}", f"Runs: {counted}", f"Run commits: {_values(runs, 'git_commit')}",
            f"Run CPUs: {_cpus(runs)}"]


def _cpus(runs: pd.DataFrame) -> str:
    """'AMD EPYC (12 runs), not recorded (40 runs)': the CPUs some runs were trained on."""
    cpus = runs.drop_duplicates("run_dir")["cpu"].astype("object").where(lambda c: c.notna() & (c != ""), "not recorded")
    return ", ".join(f"{cpu} ({count} run{'s' if count > 1 else ''})" for cpu, count in cpus.value_counts().items()) or "none"


def provenance(results: pd.DataFrame, status: pd.DataFrame, source: str, note: str | None
               ) -> Provenance:
    """Provenance of a report built from ``results`` (complete runs) and ``status`` (all)."""
    lines = [
        f"Source: {source}",
        f"Data: {_values(results, 'data')} (builder version {_values(results, 'builder_version')}, "
        f"data seed {_values(results, 'data_seed')})",
        f"Budget: {_values(results, 'budget')}",
        *_run_lines(results, f"{results['run_dir'].nunique()} complete of {len(status)} run folders"),
        f"Report built at commit {git_commit(Path(__file__).parent) or 'unknown'} on "
        f"{datetime.now(timezone.utc).isoformat(timespec='seconds')}",
    ]
    if note:
        lines.append(f"Note: {note}")
    columns = ["run_dir", "experiment", "seed", "config_hash", "git_commit", "status", "error"]
    return Provenance(lines, status[columns].sort_values("run_dir"))


def table_provenance(prov: Provenance, result: TableResult) -> list[str]:
    """The report's provenance lines, with Seeds, Runs, Run commits and Run CPUs of the runs this
    table's cells took: a two-seed table in a three-seed report says so."""
    runs = result.used.drop_duplicates("run_dir")
    none = int(_commits(runs).eq("").sum())
    own = _run_lines(runs, f"{len(runs)} used by this table's cells")
    if none:
        own[2] += f" ({none} recorded no commit)"  # the Run commits line
    by_prefix = {line.split(": ", 1)[0]: line for line in own}
    return [by_prefix.get(line.split(": ", 1)[0], line) for line in prov.lines]


def commit_marks(result: TableResult) -> dict[str, str]:
    """Column label -> NO_COMMIT if a run it took recorded no commit, else DIRTY if one was
    trained from a dirty tree, else ''. No commit comes first: such a run is traceable to no code
    at all, a dirty one at least to the commit its changes were made on."""
    commits = _commits(result.used)
    none = commits.eq("").groupby(result.used["column"]).any()
    dirty = commits.str.endswith(DIRTY_SUFFIX).groupby(result.used["column"]).any()
    return {label: NO_COMMIT if none[label] else DIRTY if dirty[label] else "" for label in none.index}


def commit_footnote(result: TableResult) -> str | None:
    """The line under a table that explains its column marks (None when no column is marked)."""
    marks = set(commit_marks(result).values())
    runs = result.used.drop_duplicates("run_dir")
    commits = _commits(runs)
    parts = []
    if NO_COMMIT in marks:
        parts.append(f"{NO_COMMIT} a run of this column recorded no commit (trained outside git): "
                     f"{int(commits.eq('').sum())} of the table's {len(runs)} runs")
    if DIRTY in marks:
        parts.append(f"{DIRTY} a run of this column was trained from a tree with uncommitted changes: "
                     f"{int(commits.str.endswith(DIRTY_SUFFIX).sum())} of the table's {len(runs)} runs")
    return "; ".join(parts) or None


def _marked(frame: pd.DataFrame, marks: dict[str, str]) -> pd.DataFrame:
    return frame.rename(columns=lambda label: label + marks.get(label, ""))


def labelled(text: pd.DataFrame) -> pd.DataFrame:
    """Rows named as in the paper (split codes -> "Low noise (σ=0.00125)", ...)."""
    return text.rename(index=SPLIT_LABELS)


def latex_text(value: str) -> str:
    """``value`` as LaTeX that prints it as written ("-{}-": TeX would join "--" into a dash)."""
    return "".join(_LATEX_CHARS.get(char, char) + ("{}" if char + following == "--" else "")
                   for char, following in zip(value, value[1:] + " "))


def _comment(text: str) -> str:
    """``text`` as LaTeX comment lines, so that a line break in it cannot end the comment."""
    return "\n".join(f"% {line}" for line in text.splitlines() or [""])


def _wrap(label: str, limit: float) -> list[str]:
    """``label`` broken at spaces into lines at most ``limit`` pt wide, or as wide as its widest word."""
    words = label.split(" ")
    limit = max(limit, *map(width, words))
    lines: list[str] = []
    for word in words:
        if lines and width(f"{lines[-1]} {word}") <= limit:
            lines[-1] += f" {word}"
        else:
            lines.append(word)
    return lines


class _Tabular:
    """A tabular of display strings, bold where ``bold`` is True, laid out for the text block: row
    labels wrapped past half of it, each column label on one line or (``wrap``) wrapped to its
    column's widest cell; ``width``: its natural width (pt), as texwidth estimates it."""

    def __init__(self, text: pd.DataFrame, bold: pd.DataFrame, wrap: bool):
        self.text, self.bold = text, bold
        self.rows = [_wrap(str(label), _ROW_LABEL_WIDTH) for label in text.index]
        self.corner = "" if text.index.name is None else str(text.index.name)
        widths = [max(width(line) for line in [self.corner, *sum(self.rows, [])])]
        self.headers = []
        for label, cells, flags in zip(text.columns, text.to_numpy().T.tolist(), bold.to_numpy().T.tolist()):
            body = max((width(cell, flag) for cell, flag in zip(cells, flags)), default=0.0)
            self.headers.append(_wrap(str(label), body if wrap else math.inf))
            widths.append(max(body, *map(width, self.headers[-1])))
        self.width = sum(widths) + 2 * TABCOLSEP * len(widths)

    def latex(self) -> str:
        lines = ["\\begin{tabular}{l" + "r" * self.text.shape[1] + "}", "\\toprule",
                 " & ".join([latex_text(self.corner), *(_stacked(h, "r", "b") for h in self.headers)]) + " \\\\",
                 "\\midrule"]
        for row, cells, flags in zip(self.rows, self.text.to_numpy().tolist(), self.bold.to_numpy().tolist()):
            shown = [f"\\textbf{{{latex_text(cell)}}}" if flag else latex_text(cell) for cell, flag in zip(cells, flags)]
            lines.append(" & ".join([_stacked(row, "l", "t"), *shown]) + " \\\\")
        return "\n".join([*lines, "\\bottomrule", "\\end{tabular}"])


def _stacked(lines: list[str], align: str, anchor: str) -> str:
    """Lines of a cell, one above the other in a tabular of their own when more than one."""
    if len(lines) == 1:
        return latex_text(lines[0])
    return f"\\begin{{tabular}}[{anchor}]{{@{{}}{align}@{{}}}}" + "\\\\".join(map(latex_text, lines)) + "\\end{tabular}"


def _fitting(text: pd.DataFrame, bold: pd.DataFrame, transposable: bool) -> list[_Tabular]:
    """``text`` laid out to fit the text block unscaled, the first of: as it is; where
    ``transposable`` (rows are splits, columns methods), methods as rows; that split into the
    fewest parts of consecutive columns, of near-equal counts, each repeating the row labels.
    Column labels stay on one line in each of these where that fits, else wrap."""
    layouts = [(text, bold)] + ([(text.T, bold.T)] if transposable else [])
    for layout in layouts:
        for wrap in (False, True):
            if (tabular := _Tabular(*layout, wrap)).width <= TEXT_WIDTH:
                return [tabular]
    text, bold = layouts[-1]
    for count in range(2, text.shape[1] + 1):
        chunks = np.array_split(np.arange(text.shape[1]), count)
        for wrap in (False, True):
            parts = [_Tabular(text.iloc[:, chunk], bold.iloc[:, chunk], wrap) for chunk in chunks]
            if all(part.width <= TEXT_WIDTH for part in parts):
                return parts
    word = max((word for label in [*text.index, *text.columns] for word in str(label).split(" ")), key=width)
    raise ConfigError(f"table label word {word!r} is {width(word):.0f} pt wide in LaTeX: too wide for one column "
                      f"of a table in a {TEXT_WIDTH:.0f} pt text block; shorten it in conf/table/")


def to_latex(text: pd.DataFrame, bold: pd.DataFrame | None, caption: str, label: str,
             footnote: str | None = None, transposable: bool = False) -> str:
    """Booktabs table floats of display strings (bold where ``bold`` is True) that fit a one-column
    article unscaled (see ``_fitting``; a layout in parts: one float per part, "part i of n" in its
    caption, ``label`` on the first), each with ``footnote`` (a line explaining marks) below."""
    bold = pd.DataFrame(False, index=text.index, columns=text.columns) if bold is None else bold
    # LaTeX numbers its floats itself: a title's own "Table 1: " would read "Table 1: Table 1: ".
    caption = re.sub(r"^Table \S+: ", "", caption)
    parts = _fitting(text, bold, transposable)
    note = f"\\par\\smallskip{{\\footnotesize {latex_text(footnote)}\\par}}\n" if footnote else ""
    floats = []
    for number, part in enumerate(parts, 1):
        title, key = (caption, label) if len(parts) == 1 else (f"{caption} (part {number} of {len(parts)})",
                                                                label if number == 1 else f"{label}-part{number}")
        # A later part continues its table: it keeps the first part's number.
        same_number = "\\addtocounter{table}{-1}\n" if number > 1 else ""
        floats.append(f"\\begin{{table}}[htbp]\n\\centering\n{same_number}\\caption{{{latex_text(title)}}}\n\\label{{{key}}}\n"
                      f"\\small\n{part.latex()}\n{note}\\end{{table}}\n")
    return "\n".join(floats)


def to_markdown(text: pd.DataFrame, bold: pd.DataFrame | None) -> str:
    """A Markdown table of display strings, bold where ``bold`` is True."""
    if bold is not None:
        text = text.where(~bold, "**" + text + "**")
    # disable_numparse: tabulate would print the text "13.10" as the number 13.1.
    return text.to_markdown(stralign="right", disable_numparse=True)


def significance_text(frame: pd.DataFrame) -> pd.DataFrame:
    """The significance frame as display text: one row per test, the CSV's numbers in fewer columns
    (seeds "column v baseline", the gain with its interval, the seeds needed for 0.1° / 0.2°)."""
    def num(value: float, spec: str) -> str:
        return "n/a" if math.isnan(value) else format(value, spec)

    def seeds(value: float) -> str:
        return "n/a" if math.isnan(value) else (">100" if math.isinf(value) else f"{value:.0f}")

    return pd.DataFrame({
        "against": frame["baseline"].to_numpy(),
        "seeds": [f"{a} v {b}" for a, b in zip(frame["seeds"], frame["baseline_seeds"])],
        "gain (95% CI)": [f"{num(g, '.2f')} [{num(lo, '.2f')}, {num(hi, '.2f')}]"
                          for g, lo, hi in zip(frame["gain_deg"], frame["ci_low"], frame["ci_high"])],
        "p seed": frame["p_seed"].map(lambda v: num(v, ".2g")).to_numpy(),
        "significant": frame["significant"].to_numpy(),
        "p perm.": frame["p_permutation"].map(lambda v: num(v, ".2g")).to_numpy(),
        "detectable": frame["detectable_deg"].map(lambda v: num(v, ".2f")).to_numpy(),
        "seeds for 0.1 / 0.2": [f"{seeds(a)} / {seeds(b)}" for a, b in zip(frame["seeds_for_0.1deg"],
                                                                           frame["seeds_for_0.2deg"])],
        "p shapes": frame["p_shapes"].map(lambda v: num(v, ".2g")).to_numpy(),
    }, index=pd.Index(frame["column"].to_numpy(), name="column"))


def _list(lines: list[str], empty: str) -> str:
    return "\n".join(f"- {line}" for line in lines) if lines else empty


def _fewer(spec) -> str:
    """What the PARTIAL mark means for this table's seeds."""
    if spec.seed_rule is not None:
        return f"fewer than the seed rule's minimum of {spec.seed_rule.minimum} seeds"
    return f"fewer seeds than the table's ({', '.join(map(str, spec.seeds))})"


def table_markdown(result: TableResult, prov: Provenance) -> str:
    """The whole Markdown file of one table."""
    marks, footnote = commit_marks(result), commit_footnote(result)
    parts = [f"# {result.spec.title}", "", "\n".join(f"> {line}  " for line in table_provenance(prov, result)), "",
             "Bold: best of our columns per row. Columns prefixed `paper:` are the paper's "
             "reported RMSE, for reference only. Cells: mean ± std over seeds (one seed: the "
             f"value); {PARTIAL} = {_fewer(result.spec)}; "
             "— = no results.", ""]
    for metric, table in result.metrics.items():
        parts += [f"## {METRIC_TITLES[metric]}", "", to_markdown(_marked(labelled(table.text), marks),
                                                                 _marked(labelled(table.bold), marks)), ""]
        parts += [footnote, ""] if footnote else []
    if not result.significance.empty:
        parts += ["## Significance (RMSE)", "", SIGNIFICANCE_NOTE, "",
                  significance_text(result.significance).to_markdown(stralign="right", disable_numparse=True), ""]
    if result.spec.seed_rule is not None:
        parts += ["## Seeds", "", f"Seed rule: {result.spec.seed_rule.describe()} (the table sweep adds seeds by "
                  "it; each column's state):", "", _list(seed_rule_lines(result), "No learned column."), ""]
    parts += ["## Missing", "", _list(result.missing, "Nothing missing."), ""]
    return "\n".join(parts)


def seed_rule_lines(result: TableResult) -> list[str]:
    """Per learned column of a seed-rule table: its seeds and why it stopped (or what it still needs)."""
    seeds = {label: int(rows["seed"].nunique()) for label, rows in result.rows.items()}
    decisions = decide(result.spec, result.significance, seeds, result.learned)
    return [f"{label}: {d.seeds} seeds; " + (f"needs another seed ({d.reason})" if d.more else d.reason)
            for label, d in decisions.items()]


def table_latex(result: TableResult, prov: Provenance) -> str:
    """The whole LaTeX file of one table: a comment block, then one float per metric."""
    spec = result.spec
    marks, footnote = commit_marks(result), commit_footnote(result)
    parts = [_comment(spec.title), f"% Preamble: \\usepackage{{booktabs}}. Laid out unscaled for a one-column "
             f"10pt article ({TEXT_WIDTH:.0f} pt text block): methods as rows, or in parts, where wider.",
             *map(_comment, table_provenance(prov, result)), *(_comment(f"missing: {line}") for line in result.missing), ""]
    for metric, table in result.metrics.items():
        # The paper's columns get a float of their own, so that ours stay legible on a page.
        ours = [c for c in table.text.columns if not c.startswith(PAPER_PREFIX)]
        paper = [c for c in table.text.columns if c.startswith(PAPER_PREFIX)]
        parts.append(to_latex(_marked(labelled(table.text[ours]), marks), _marked(labelled(table.bold[ours]), marks),
                              f"{spec.title}: {METRIC_TITLES[metric]}", f"tab:{spec.name}-{METRIC_NAMES[metric].lower()}", footnote,
                              transposable=True))
        if paper:
            reported = labelled(table.text[paper]).rename(columns=lambda c: c[len(PAPER_PREFIX):])
            parts.append(to_latex(reported, None, f"{spec.title}: {METRIC_TITLES[metric]} reported by the paper",
                                  f"tab:{spec.name}-{METRIC_NAMES[metric].lower()}-paper", transposable=True))
    if not result.significance.empty:
        parts.append(to_latex(significance_text(result.significance), None, f"{spec.title}: significance (RMSE)",
                              f"tab:{spec.name}-significance", SIGNIFICANCE_KEY))
    return "\n".join(parts)


def table_csv(result: TableResult) -> pd.DataFrame:
    """The numbers of every metric of one table, long format. The labels stay the table file's:
    they are the keys a reader looks columns up by (the commit marks are in the .md and .tex)."""
    return pd.concat([t.numbers.assign(metric=m) for m, t in result.metrics.items()], ignore_index=True)


def table_files(result: TableResult, prov: Provenance) -> dict[str, bytes]:
    """{file name: bytes} of <name>.md, .tex, .csv (and <name>_significance.csv)."""
    name = result.spec.name
    files = {f"{name}.md": table_markdown(result, prov), f"{name}.tex": table_latex(result, prov),
             f"{name}.csv": table_csv(result).to_csv(index=False)}
    if not result.significance.empty:
        files[f"{name}_significance.csv"] = result.significance.to_csv(index=False)
    return {file: text.encode() for file, text in files.items()}


def failed_lines(status: pd.DataFrame) -> list[str]:
    """One line per run folder that is not complete, with its error."""
    bad = status[status["status"] != "complete"]
    return [f"{row.run_dir}: {row.status}" + (f": {row.error}" if isinstance(row.error, str) and row.error else "")
            for row in bad.itertuples()]


NOTES = "notes.md"


def readme_text(results: list[TableResult], prov: Provenance, notes: bool, claims: bool) -> str:
    """reports/README.md: provenance, the tables, what is missing, which runs failed, all runs;
    with links to the hand-written notes.md and the claims.md beside it where there are."""
    parts = ["# ablate report", "", *(f"- {line}" for line in prov.lines), ""]
    if notes:
        parts += [f"What the results say, and how each was made: [{NOTES}]({NOTES}) (hand-written).", ""]
    if claims:
        parts += [f"Each claim made of these tables, with its test and verdict: [{CLAIMS_MD}]({CLAIMS_MD}).", ""]
    parts += ["## Tables", ""]
    for result in results:
        filled, total = result.cells()
        parts.append(f"- [{result.spec.title}]({result.spec.name}.md): {filled}/{total} "
                     f"RMSE cells filled")
    parts += ["", "## Missing", ""]
    parts += [f"- {r.spec.name}: {line}" for r in results for line in r.missing] or ["None."]
    parts += ["", "## Failed or incomplete runs", "", _list(failed_lines(prov.runs), "None."),
              "", "## Runs", "", prov.runs.to_markdown(index=False) if len(prov.runs) else
              "No run folders.", ""]
    return "\n".join(parts)
