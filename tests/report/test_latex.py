"""Every generated .tex compiles inside a minimal document."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from ablate.report import build_report

DOCUMENT = r"""\documentclass{article}
\usepackage{booktabs,graphicx}
\begin{document}
%s
\end{document}
"""


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not on PATH")
def test_every_table_compiles_and_fits_the_page(runs, tmp_path):
    out = tmp_path / "reports"
    report = build_report(runs, out)
    inputs = "\n\\clearpage\n".join(f"\\input{{{(out / (r.spec.name + '.tex')).as_posix()}}}" for r in report.tables)
    (tmp_path / "doc.tex").write_text(DOCUMENT % inputs)
    done = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:]
    assert (tmp_path / "doc.pdf").exists()
    # Nothing sticks out of the text block (wide tabulars are scaled down).
    assert "Overfull \\hbox" not in (tmp_path / "doc.log").read_text()
