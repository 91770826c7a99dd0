"""Cell numbers, formats, bolding, reference columns, improvement and significance."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ablate.report import build_report
from runfolders import write_runs_tree
from ablate.cli.report import main
from ablate.report.selectors import TableConfig
from ablate.report.tables import (AVERAGE, IMPROVEMENT, MISSING, PAPER_PREFIX, format_cell,
                                  improvement, paired_test)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One report of the runs tree for the tests that only read it (a report takes seconds)."""
    root = tmp_path_factory.mktemp("report")
    return build_report(write_runs_tree(root), root / "reports")


def _table(report, name):
    return next(t for t in report.tables if t.spec.name == name)


def test_cell_format():
    assert format_cell(5.0, math.sqrt(2), 2) == "5.00 ± 1.41"
    assert format_cell(5.333, math.nan, 1) == "5.33"
    assert format_cell(math.nan, math.nan, 0) == MISSING


def test_mean_std_over_seeds_and_single_seed(report):
    rmse = _table(report, "table1").metrics["rmse"].text
    # Two of Table 1's five seeds: the mean and std of the two, marked partial.
    assert rmse.loc["None", "Ours 256"] == "15.00 ± 1.41*"
    assert rmse.loc[AVERAGE, "Ours 256"] == "15.00 ± 1.41*"
    assert rmse.loc["Stripes", "PCA small"] == "19.00"
    pgp = _table(report, "table1").metrics["pgp5_percent"].text
    assert pgp.loc["None", "Ours 256"] == "60.00 ± 0.00*"  # percent
    assert pgp.loc["None", "PCA small"] == "30.00"


def test_bold_best_of_our_columns_only(report):
    rmse = _table(report, "table1").metrics["rmse"]
    # The paper's 5.33 is lower than our 15.00, but reference columns never take part.
    assert rmse.bold.loc["None"][rmse.bold.loc["None"]].index.tolist() == ["Ours 256"]
    assert not rmse.bold.filter(like=PAPER_PREFIX).to_numpy().any()
    pgp = _table(report, "table1").metrics["pgp10_percent"]
    assert pgp.bold.loc[AVERAGE, "Ours 256"] and not pgp.bold.loc[AVERAGE, "PCA small"]
    md = (report.files[0].parent / "table1.md").read_text()
    assert "**15.00 ± 1.41**" in md


def test_reference_columns_follow_ours_and_are_the_papers(report):
    text = _table(report, "table1").metrics["rmse"].text
    ours = [c.label for c in _table(report, "table1").spec.columns]
    assert text.columns[:len(ours)].tolist() == ours
    assert all(c.startswith(PAPER_PREFIX) for c in text.columns[len(ours):])
    assert text.loc["None", "paper: Ours 256"] == "5.33"
    assert text.loc[AVERAGE, "paper: DeepFit"] == "11.80"
    # PGP has no paper numbers.
    assert not any(c.startswith(PAPER_PREFIX)
                   for c in _table(report, "table1").metrics["pgp5_percent"].text.columns)


def test_missing_cells_marked_and_listed(report):
    table1 = _table(report, "table1")
    assert table1.metrics["rmse"].text.loc["None", "Ours 512"] == MISSING
    assert any(line.startswith("Ours 512: no complete run") for line in table1.missing)
    table2 = _table(report, "table2")
    assert "r=256 k=50: seed(s) 1 missing" in table2.missing
    # A classic estimator is deterministic: its one run serves every seed.
    assert not any(line.startswith("PCA small") for line in table1.missing)
    assert table1.cells() == (21, 84)  # Ours 256, PCA small and DeepFit 256 of 12 columns, 7 rows each


def test_failed_and_incomplete_runs_listed(report):
    assert "meshes/cpu/full/r512-k100-s0: failed: CUDA out of memory" in report.failed
    assert any(line.startswith("meshes/cpu/update/r256-s0: no summary") for line in report.failed)
    readme = (report.files[0].parent / "README.md").read_text()
    assert "CUDA out of memory" in readme
    assert "notes.md" not in readme  # no hand-written notes in that folder, so no link to them


def test_improvement_row(report):
    text = _table(report, "table3").metrics["rmse"].text
    assert text.loc[IMPROVEMENT, "256 +update+top-k"] == "11.76%"  # (17 - 15) / 17
    assert text.loc[IMPROVEMENT, "256 +top-k"] == "5.88%"  # (17 - 16) / 17
    assert text.loc[IMPROVEMENT, "256 baseline"] == "–"
    assert text.loc[IMPROVEMENT, "256 +update"] == MISSING
    assert text.loc[IMPROVEMENT, "paper: 256 +update"] == "3.64%"


def test_typed_paper_improvements_match_typed_averages():
    """Checks the typing of table3.yaml: the paper's improv. row from its Average row."""
    spec = TableConfig().table("table3")
    paper = {c.label: c.paper for c in spec.columns}
    for column in spec.columns:
        if column.baseline:
            value = improvement(paper[column.label][-1], paper[column.baseline][-1], True)
            assert round(value, 2) == column.paper_improvement


def test_significance(report):
    sig = _table(report, "table3").significance.set_index("column")
    both = sig.loc["256 +update+top-k"]
    # Every one of the 12 shapes improves, so the test over shapes finds it consistent (exact
    # two-sided p = 2 / 2**12), but the two training seeds (Averages 14 and 16 against 17 and 17)
    # are all the seed-level test has: Welch's t = 2 on 1 degree of freedom, not significant.
    assert both["clouds"] == 12 and both["meshes"] == 12
    assert both["p_shapes"] == pytest.approx(2 / 2**12)
    assert both["p_seed"] == pytest.approx(2 * stats.t.sf(2.0, 1))
    assert both["significant"] == "no"
    assert both["p_permutation"] == pytest.approx(2 / 6)  # 2 of the C(4, 2) relabellings reach |17 - 15|
    assert both["ci_low"] < 0 < both["ci_high"] and both["ci_low"] + both["ci_high"] == pytest.approx(2 * 2.0)
    assert both["gain_deg"] == pytest.approx(2.0)
    assert both["seed_std"] == pytest.approx(math.sqrt(2))
    assert sig.loc["256 +update", "significant"] == "n/a"
    # A column with tested_against gets a row per column it is tested against, its baseline first.
    table1 = _table(report, "table1").significance
    lenssen = table1[table1["column"] == "Lenssen et al."]
    assert list(lenssen["baseline"]) == ["DeepFit 256", "Ours 256"] and (lenssen["clouds"] == 0).all()
    deepfit = table1.set_index("column").loc["DeepFit 256"]
    assert deepfit["baseline"] == "Ours 256" and deepfit["clouds"] == 12
    assert deepfit["gain_deg"] == pytest.approx(15.0 - 17.0) and deepfit["significant"] == "no"


def test_paired_test_too_few_shapes_and_noise():
    index = pd.Index(["a", "b", "c"])
    n, p = paired_test(pd.Series([2.0, 3.0, 4.0], index), pd.Series([1.0, 2.0, 3.0], index))
    assert n == 3 and math.isnan(p)
    rng = np.random.default_rng(0)
    base = pd.Series(rng.normal(10, 1, 40))
    n, p = paired_test(base, base + rng.normal(0, 1, 40))
    assert n == 40 and p > 0.05


def test_from_csv_rebuilds_the_same_tables(report, tmp_path):
    out = report.files[0].parent
    (tmp_path / "again").mkdir()
    (tmp_path / "again" / "notes.md").write_text("# notes\n")  # hand-written: kept and linked
    again = build_report(tmp_path / "unused", tmp_path / "again", from_csv=out / "results.csv")
    for name in ("table1.csv", "table2.csv", "table3.csv", "table3_significance.csv"):
        assert (out / name).read_text() == (tmp_path / "again" / name).read_text()
    assert again.failed == []
    assert (tmp_path / "again" / "notes.md").read_text() == "# notes\n"
    assert "[notes.md](notes.md)" in (tmp_path / "again" / "README.md").read_text()


def test_cli(runs, tmp_path, capsys):
    # The tree holds a run whose summary.json is unreadable: the tables are written, and the
    # exit status says that a run was left out.
    two = ["--table", "table1", "--table", "table3"]  # every table is the module fixture's report
    assert main(["--runs", str(runs), "--out", str(tmp_path / "cli"), *two]) == 1
    printed = capsys.readouterr()
    assert "table3: 21/56 RMSE cells filled" in printed.out
    assert "1 run(s) left out" in printed.err
    assert main(["--from-csv", str(tmp_path / "cli" / "results.csv"), "--out", str(tmp_path / "again"), *two]) == 0
    assert {p.name for p in (tmp_path / "cli").iterdir()} >= {
        "table1.tex", "table1.md", "table1.csv", "table3.tex", "results.csv", "README.md"}
    capsys.readouterr()
    (tmp_path / "empty").mkdir()
    assert main(["--runs", str(tmp_path / "empty"), "--out", str(tmp_path / "empty_out"), *two]) == 0
    assert "no run folders or results found in" in capsys.readouterr().err
    assert main(["--runs", str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nope'} does not exist"


def test_runs_from_two_places_make_one_report(tmp_path, capsys):
    # Runs trained in two places (two --runs) give the tables one folder of all of them gives;
    # a run folder at the same place under both is refused (the report names runs by that place).
    one = write_runs_tree(tmp_path / "one")
    split = write_runs_tree(tmp_path / "split")
    elsewhere = tmp_path / "elsewhere" / "runs" / "meshes" / "cpu"
    elsewhere.mkdir(parents=True)
    shutil.move(split / "meshes" / "cpu" / "full", elsewhere / "full")
    two = ["--table", "table1", "--table", "table3"]
    assert main(["--runs", str(one), "--out", str(tmp_path / "a"), *two]) == 1  # its malformed run, as above
    assert main(["--runs", str(split), "--runs", str(elsewhere.parents[1]), "--out", str(tmp_path / "b"), *two]) == 1
    for name in ("table1.csv", "table3.csv", "table3_significance.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    assert f"run folders under {elsewhere.parents[1]} (2 complete runs," in (tmp_path / "b" / "README.md").read_text()
    capsys.readouterr()
    shutil.copytree(elsewhere / "full", split / "meshes" / "cpu" / "full")
    assert main(["--runs", str(split), "--runs", str(elsewhere.parents[1]), "--out", str(tmp_path / "c"), *two]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --runs: meshes/cpu/full/") and f"is under both {split} and {elsewhere.parents[1]}" in err
    assert "\n" not in err
    for nested in (split, split / "meshes"):  # the same folder twice, or one inside the other
        assert main(["--runs", str(split), "--runs", str(nested), "--out", str(tmp_path / "d"), *two]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"error: --runs {nested} is ") and "would be read twice" in err


def test_a_report_never_replaces_one_built_from_runs_it_lacks(report, tmp_path):
    """Two toy runs reported into a folder holding a report of more runs: refused, one line, nothing
    written; the same or more runs, or --replace, write."""
    out = tmp_path / "reports"
    shutil.copytree(report.files[0].parent, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    rows = pd.read_csv(out / "results.csv", dtype=str, keep_default_na=False)
    few = rows[rows["run_dir"] == rows["run_dir"].iloc[0]]
    few.to_csv(tmp_path / "few.csv", index=False)
    assert main(["--from-csv", str(tmp_path / "few.csv"), "--out", str(out)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # (One table each: which tables are built does not decide whether a report may be replaced.)
    assert main(["--from-csv", str(out / "results.csv"), "--out", str(out), "--table", "table1"]) == 0  # the same runs
    assert main(["--from-csv", str(tmp_path / "few.csv"), "--out", str(out), "--replace", "--table", "table1"]) == 0
    assert pd.read_csv(out / "results.csv")["run_dir"].nunique() == 1
