"""The generated .tex compiles in a minimal one-column article with every tabular at its natural
size (never scaled) inside the text block, laid out with methods as rows or in parts where it is
wider, and prints every label as written."""

from __future__ import annotations

import re
import shutil
import subprocess

import pandas as pd
import pytest

from ablate.core.config import ConfigError
from ablate.report import build_report
from ablate.runs.catalogue import SPLIT_LABELS
from ablate.report.render import latex_text, to_latex
from ablate.report.texwidth import width

DOCUMENT = r"""\documentclass{article}
\usepackage{booktabs}
\begin{document}
%s
\end{document}
"""
needs_pdflatex = pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not on PATH")
ROWS = [*SPLIT_LABELS.values(), "Average"]
HOSTILE = "k_50 % & # > < $ \\ { } | ~ ^ x--y"


def _measured(tex: str) -> str:
    """``tex`` with each tabular (not the stacked labels inside one) set in a box whose natural
    width LaTeX logs beside \\linewidth."""
    tex = re.sub(r"^\\begin\{tabular\}\{", r"\\setbox0\\hbox{\\begin{tabular}{", tex, flags=re.M)
    return re.sub(r"^\\end\{tabular\}$", r"\\end{tabular}}\\typeout{TABULAR \\the\\wd0/\\the\\linewidth}\\box0",
                  tex, flags=re.M)


def _compile(tmp_path, body: str) -> str:
    """The log of pdflatex on ``body`` in DOCUMENT; fails on an error or a box out of the text block."""
    (tmp_path / "doc.tex").write_text(DOCUMENT % body)
    done = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:]
    log = (tmp_path / "doc.log").read_text()
    assert "Overfull \\hbox" not in log and "Float too large" not in log
    return log


def _assert_natural_size(log: str, tabulars: int) -> None:
    """Each of the ``tabulars`` tabulars is at most \\linewidth wide as set: printed at scale 1."""
    sizes = [(float(w), float(line)) for w, line in re.findall(r"^TABULAR ([\d.]+)pt/([\d.]+)pt", log, re.M)]
    assert len(sizes) == tabulars > 0
    assert all(w <= line for w, line in sizes), sizes


def _wide(methods: list[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A metric table as the report builds one (splits as rows, methods as columns), with
    "mean ± std" cells and the best of each row bold."""
    text = pd.DataFrame([[f"{10 + i + j / 10:.2f} ± 0.{j:02d}" for j in range(len(methods))] for i in range(len(ROWS))],
                        index=ROWS, columns=methods)
    bold = pd.DataFrame(False, index=ROWS, columns=methods)
    bold.iloc[:, 0] = True
    return text, bold


def _floats(latex: str) -> list[str]:
    return latex.split("\\begin{table}")[1:]


def _columns(float_: str) -> int:
    return len(re.search(r"\\begin\{tabular\}\{l(r*)\}", float_)[1])


def test_latex_text_spells_every_special_character_so_that_it_prints_as_written():
    assert latex_text(HOSTILE) == (r"k\_50 \% \& \# \textgreater{} \textless{} \char36{} \textbackslash{} \{ \} "
                                   r"\textbar{} $\sim$ \^{} x-{}-y")
    assert latex_text("6.19 ± 0.16 (σ=0.006) — †‡") == r"6.19 $\pm$ 0.16 ($\sigma$=0.006) --- $^\dagger$$^\ddagger$"


def test_a_table_keeps_splits_as_rows_where_it_fits_and_puts_methods_as_rows_where_not():
    narrow = to_latex(*_wide(["Ours 256", "PCA small"]), "Table 1: t", "tab:t", transposable=True)
    assert _columns(narrow) == 2 and "\nNo noise & \\textbf{10.00 $\\pm$ 0.00} & 10.10 $\\pm$ 0.01 \\\\" in narrow
    # Seven splits with "mean ± std" cells never fit beside the method labels: methods as rows, in parts.
    methods = ["Ours 256", "Ours 512", "PCA small", "Jet small"]
    wide = _floats(to_latex(*_wide(methods), "Table 1: t", "tab:t", transposable=True))
    assert [_columns(f) for f in wide] == [4, 3]  # noise levels | Gradient, Stripes, Average
    assert all(f.count(f"\n{m} & ") == 1 for f in wide for m in methods)
    assert "\\resizebox" not in narrow + "".join(wide) and "\\scalebox" not in narrow + "".join(wide)


def test_parts_split_the_columns_in_near_equal_groups_each_with_every_method_caption_label_and_note():
    methods = [f"method number {i}" for i in range(13)]
    floats = _floats(to_latex(*_wide(methods), "Table 6: t", "tab:t6-rmse", "† a note", transposable=True))
    assert [_columns(f) for f in floats] == [3, 2, 2]
    assert [re.search(r"\\caption\{(.*)\}", f)[1] for f in floats] == [f"t (part {i} of 3)" for i in (1, 2, 3)]
    # One table in three floats: LaTeX gives the later parts the first part's number.
    assert ["\\addtocounter{table}{-1}" in f for f in floats] == [False, True, True]
    assert [re.search(r"\\label\{(.*)\}", f)[1] for f in floats] == ["tab:t6-rmse", "tab:t6-rmse-part2",
                                                                     "tab:t6-rmse-part3"]
    assert all(f.count("\nmethod number ") == 13 and "{\\footnotesize $^\\dagger$ a note\\par}" in f for f in floats)


def test_a_label_too_wide_for_any_layout_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="'x{80}' is .* pt wide"):
        to_latex(*_wide(["x" * 80]), "Table 9: t", "tab:t9", transposable=True)


@needs_pdflatex
def test_every_table_compiles_at_natural_size_inside_the_text_block(runs, tmp_path):
    out = tmp_path / "reports"
    # The note lands in every file's provenance comments: a line break in it must not end them.
    report = build_report(runs, out, note="two lines,\n\\end{document} 100% & more")
    texts = [(out / f"{r.spec.name}.tex").read_text() for r in report.tables]
    assert all("\\resizebox" not in t and "\\scalebox" not in t for t in texts)
    log = _compile(tmp_path, "\n\\clearpage\n".join(map(_measured, texts)))
    _assert_natural_size(log, sum(t.count("\\begin{tabular}{") for t in texts))


@needs_pdflatex
def test_wide_tables_and_hostile_labels_compile_at_natural_size_and_the_width_estimate_errs_wide_by_little(tmp_path):
    methods = [f"256 +update+top-k x{i}" for i in range(15)] + [HOSTILE + "†"]
    metric = to_latex(*_wide(methods), f"Table 7: {HOSTILE}", "tab:t7-rmse", "† 50% & #1", transposable=True)
    stats = pd.DataFrame([[m, "126", "-0.97", "0.89", "0.06", "2", "2", "1.02e-21", "yes"] for m in methods],
                         index=pd.Index(methods, name="column"),
                         columns=["baseline", "shapes", "gain_deg", "seed_std", "baseline_seed_std", "seeds",
                                  "baseline_seeds", "p_value", "significant"])
    significance = to_latex(stats, None, f"Table 7: significance of {HOSTILE}", "tab:t7-significance")
    assert len(_floats(metric)) > 1 and len(_floats(significance)) > 1
    # Each probe as LaTeX sets it in the tables' \small, regular and bold.
    probes = [*methods, *ROWS, *stats.columns, "10.98 ± 0.10", "n/a", "1.02e-21"]
    measure = "\n".join(f"\\setbox0\\hbox{{\\small{font} {latex_text(p)}}}\\typeout{{PROBE \\the\\wd0}}"
                        for font in ("", "\\bfseries") for p in probes)
    log = _compile(tmp_path, "\n".join([_measured(metric), _measured(significance), measure]))
    _assert_natural_size(log, (metric + significance).count("\\begin{tabular}{"))
    set_widths = [float(w) for w in re.findall(r"^PROBE ([\d.]+)pt", log, re.M)]
    estimates = [width(p, bold) for bold in (False, True) for p in probes]
    assert all(0 <= e - w <= 0.05 * w + 0.3 for e, w in zip(estimates, set_widths, strict=True))


@needs_pdflatex
@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="pdftotext (poppler) not on PATH")
def test_a_hostile_label_prints_as_written(tmp_path):
    text, bold = _wide([HOSTILE, "Ours 256"])
    _compile(tmp_path, to_latex(text, bold, f"Table 1: caption {HOSTILE}", "tab:t", f"† note {HOSTILE}"))
    printed = subprocess.run(["pdftotext", "doc.pdf", "-"], cwd=tmp_path, capture_output=True, text=True).stdout
    # As Computer Modern prints them: "~" as "∼", "^" as "ˆ"; "_" is a rule, no character to extract.
    literal = "% & # > < $ \\ { } | ∼ ˆ x--y"
    assert printed.count(literal) == 3  # column label, caption, footnote
    assert "¡" not in printed and "¿" not in printed and "†" in printed
