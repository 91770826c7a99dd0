"""Every generated .tex compiles inside a minimal document."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from ablate.report import build_report

DOCUMENT = r"""\documentclass{article}
\usepackage{booktabs}
\begin{document}
\input{%s}
\end{document}
"""


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not on PATH")
@pytest.mark.parametrize("name", ["table1", "table2", "table3"])
def test_tex_compiles(runs, tmp_path, name):
    out = tmp_path / "reports"
    build_report(runs, out)
    (tmp_path / "doc.tex").write_text(DOCUMENT % (out / f"{name}.tex").as_posix())
    done = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout[-2000:]
    assert (tmp_path / "doc.pdf").exists()
