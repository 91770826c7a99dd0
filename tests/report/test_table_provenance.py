"""Each table's provenance counts its own runs; columns whose runs no commit can reproduce are marked."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from ablate.report import build_report
from ablate.report.render import commit_marks
from runfolders import write_run

NO_COMMIT_NOTE = "† a run of this column recorded no commit (trained outside git): 1 of the table's 4 runs"


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, dict]:
    """A report of three seeds whose Tables 1 and 2 take runs of seeds 0 and 1 only.

    - baseline r=256: seeds 0, 1, 2, committed (Table 2 "r=256 k=256", Table 3 "256 baseline");
    - top-k r=256 k=50: seed 0 with no commit, seed 1 committed (Table 2 "r=256 k=50", Table 3 "256 +top-k");
    - full r=256 k=50: seed 0 from a dirty tree (Table 1 "Ours 256", Table 3 "256 +update+top-k");
    - update r=256: seed 0 dirty, seed 1 no commit (Table 3 "256 +update": no commit wins).
    """
    tmp = tmp_path_factory.mktemp("provenance")
    root, base = tmp / "runs", "meshes/cpu"
    for seed in (0, 1, 2):
        write_run(root, f"{base}/baseline/r256-s{seed}", ["+experiment=baseline"], seed, 17.0)
    write_run(root, f"{base}/topk/r256-k50-s0", ["+experiment=topk", "k=50"], 0, 16.0, git_commit=None)
    write_run(root, f"{base}/topk/r256-k50-s1", ["+experiment=topk", "k=50"], 1, 18.0)
    write_run(root, f"{base}/full/r256-k50-s0", ["+experiment=full", "k=50"], 0, 14.0, git_commit="c0ffee+dirty")
    write_run(root, f"{base}/update/r256-s0", ["+experiment=update"], 0, 15.0, git_commit="c0ffee+dirty")
    write_run(root, f"{base}/update/r256-s1", ["+experiment=update"], 1, 15.0, git_commit=None)
    out = tmp / "reports"
    report = build_report(root, out, tables=["table1", "table2", "table3"])
    return out, {t.spec.name: t for t in report.tables}


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _header(md: Path) -> list[str]:
    """The column labels of the first (RMSE) table of a table's Markdown file."""
    row = next(line for line in _lines(md) if line.startswith("|"))
    return [cell.strip() for cell in row.strip("|").split("|")][1:]


def _csv_labels(path: Path) -> set[str]:
    cells = pd.read_csv(path, keep_default_na=False, na_values=[""])
    return set(cells.loc[cells["source"] == "ours", "column"])


def test_a_two_seed_table_states_its_own_seeds_runs_and_commits(built):
    out, tables = built
    assert set(tables["table2"].used["run_dir"]) == {
        "meshes/cpu/baseline/r256-s0", "meshes/cpu/baseline/r256-s1",
        "meshes/cpu/topk/r256-k50-s0", "meshes/cpu/topk/r256-k50-s1"}
    md = _lines(out / "table2.md")
    assert "> Seeds: 0, 1  " in md
    assert "> Runs: 4 used by this table's cells  " in md
    assert "> Run commits: c0ffee (1 recorded no commit)  " in md
    assert {"% Seeds: 0, 1", "% Runs: 4 used by this table's cells"} <= set(_lines(out / "table2.tex"))
    assert "> Seeds: 0, 1, 2  " in _lines(out / "table3.md")
    # Table 1 (seeds 0-4) takes the seed-2 run Table 3 shares with it; its classic columns are seed 0 only.
    assert "> Seeds: 0, 1, 2  " in _lines(out / "table1.md")
    # The README keeps the whole report's lines.
    readme = _lines(out / "README.md")
    assert {"- Seeds: 0, 1, 2", "- Runs: 8 complete of 8 run folders", "- Run commits: c0ffee, c0ffee+dirty"} <= set(readme)


def test_a_column_with_a_run_that_recorded_no_commit_gets_a_dagger_and_the_footnote(built):
    out, tables = built
    assert _header(out / "table2.md")[:5] == ["r=256 k=30", "r=256 k=50†", "r=256 k=100", "r=256 k=150", "r=256 k=256"]
    md = out / "table2.md"
    assert _lines(md).count(NO_COMMIT_NOTE) == 3  # under each metric's table
    assert "‡" not in md.read_text()
    tex = (out / "table2.tex").read_text()
    assert "r=256 k=50$^\\dagger$ & " in tex
    # Under each float (or part) of our columns, whatever the layout.
    ours = [f for f in tex.split("\\begin{table}")[1:] if "-paper" not in f and "-significance" not in f]
    assert len(ours) >= 3 and all("\\par\\smallskip{\\footnotesize $^\\dagger$ a run of this column recorded no "
                                  "commit (trained outside git): 1 of the table's 4 runs\\par}\n\\end{table}" in f
                                  for f in ours)
    # The CSV keeps the table file's labels (the keys a reader looks columns up by) and the numbers.
    assert {"r=256 k=50", "r=256 k=256"} <= _csv_labels(out / "table2.csv")
    cells = pd.read_csv(out / "table2.csv", keep_default_na=False, na_values=[""]).set_index(["column", "row", "metric"])
    assert cells.loc[("r=256 k=50", "Average", "rmse"), "mean"] == pytest.approx(17.0)
    assert tables["table2"].metrics["rmse"].text.loc["Average", "r=256 k=50"] == "17.00 ± 1.41"


def test_a_dirty_run_gets_a_double_dagger_and_no_commit_wins_over_dirty(built):
    out, tables = built
    assert commit_marks(tables["table3"]) == {"256 baseline": "", "256 +update": "†", "256 +top-k": "†",
                                              "256 +update+top-k": "‡"}
    assert _header(out / "table3.md")[:4] == ["256 baseline", "256 +update†", "256 +top-k†", "256 +update+top-k‡"]
    assert ("† a run of this column recorded no commit (trained outside git): 2 of the table's 8 runs; "
            "‡ a run of this column was trained from a tree with uncommitted changes: 2 of the table's 8 runs"
            ) in _lines(out / "table3.md")
    assert "256 +update+top-k$^\\ddagger$ & " in (out / "table3.tex").read_text()
    assert _header(out / "table1.md")[0] == "Ours 256‡"
    assert {"256 baseline", "256 +update", "256 +top-k", "256 +update+top-k"} <= _csv_labels(out / "table3.csv")
    # The significance table names the columns as the table file does.
    assert "256 +update+top-k" in set(pd.read_csv(out / "table3_significance.csv")["column"])


def test_columns_of_committed_runs_get_no_mark_and_no_footnote(runs, tmp_path):
    out = tmp_path / "reports"
    build_report(runs, out, tables=["table1", "table2", "table3"])
    for name in ("table1", "table2", "table3"):
        for suffix in (".md", ".tex", ".csv"):
            text = (out / f"{name}{suffix}").read_text()
            assert "†" not in text and "‡" not in text and "dagger" not in text
            # The one footnote left is the significance float's key to its columns.
            floats = text.split("\\begin{table}")
            assert all("significance (RMSE)" in part for part in floats if "footnotesize" in part)
    assert _header(out / "table1.md")[0] == "Ours 256"


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not on PATH")
def test_the_marked_tables_compile(built, tmp_path):
    out, _ = built
    inputs = "\n\\clearpage\n".join(f"\\input{{{(out / name).as_posix()}}}" for name in ("table2.tex", "table3.tex"))
    (tmp_path / "doc.tex").write_text("\\documentclass{article}\n\\usepackage{booktabs,graphicx}\n"
                                      f"\\begin{{document}}\n{inputs}\n\\end{{document}}\n")
    done = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:]
    assert "Overfull \\hbox" not in (tmp_path / "doc.log").read_text()
