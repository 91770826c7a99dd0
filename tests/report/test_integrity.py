"""The report never prints a number from a truncated, edited or partial result: it flags the run
and names the file; a truncated results.csv is refused or its partial run flagged."""

from __future__ import annotations

import hashlib

import pandas as pd
import pytest
from runfolders import write_run

from ablate import runs
from ablate.cli.report import main
from ablate.report import build_report
from ablate.runs.catalogue import SPLITS, collect_status

COLUMN = "256 baseline"


def two_seeds(root):
    for seed in (0, 1):
        write_run(root, f"meshes/cpu/baseline/r256-s{seed}", ["+experiment=baseline"], seed, 10.0 + seed)
    return root / "meshes/cpu/baseline/r256-s1"


def table3_cell(out, row="Average", metric="rmse"):
    cells = pd.read_csv(out / "table3.csv", keep_default_na=False, na_values=[""])
    cell = cells[(cells["column"] == COLUMN) & (cells["row"] == row) & (cells["metric"] == metric)]
    return cell.iloc[0]


@pytest.mark.parametrize("corrupt", [
    lambda m: m.write_bytes(m.read_bytes()[:200]),  # truncated
    lambda m: m.write_text(m.read_text().replace("10.9", "abc", 1)),  # a non-number
    lambda m: m.write_text("".join(line for line in m.read_text().splitlines(True) if not line.startswith("Stripes,"))),
])
def test_a_corrupted_metrics_file_is_flagged_and_not_averaged(tmp_path, capsys, corrupt):
    bad = two_seeds(tmp_path)
    corrupt(bad / "metrics.csv")
    status = collect_status(tmp_path).set_index("run_dir")
    error = status.loc["meshes/cpu/baseline/r256-s1", "error"]
    assert status.loc["meshes/cpu/baseline/r256-s1", "status"] == "malformed"
    assert f"{bad / 'metrics.csv'}: not the file the run wrote" in error
    assert main(["--runs", str(tmp_path), "--out", str(tmp_path / "out"), "--table", "table3"]) == 1
    printed = capsys.readouterr()
    assert "meshes/cpu/baseline/r256-s1: malformed" in printed.out and "1 run(s) left out" in printed.err
    cell = table3_cell(tmp_path / "out")
    assert cell["n_seeds"] == 1 and cell["mean"] == pytest.approx(10.0)  # seed 0 only, and said so
    assert f"{COLUMN}: seed(s) 1, 2, 3, 4 missing" in (tmp_path / "out" / "README.md").read_text()


def test_a_run_without_a_split_is_listed(tmp_path):
    run = write_run(tmp_path, "meshes/cpu/baseline/r256-s0", ["+experiment=baseline"], 0, 10.0, splits=SPLITS[:5])
    assert collect_status(tmp_path).loc[0, "status"] == "complete"
    report = build_report(tmp_path, tmp_path / "out", tables=["table3"])
    table3 = next(t for t in report.tables if t.spec.name == "table3")
    assert f"{COLUMN}: run meshes/cpu/baseline/r256-s0 has no results for split(s) Stripes" in table3.missing
    assert pd.isna(table3_cell(tmp_path / "out")["mean"])  # no Average from five splits
    assert table3_cell(tmp_path / "out", row="None")["mean"] == pytest.approx(10.0)
    assert run.exists()


def test_a_truncated_results_csv_is_refused_or_its_partial_run_flagged(tmp_path, capsys):
    two_seeds(tmp_path / "runs")
    build_report(tmp_path / "runs", tmp_path / "out", tables=["table3"])
    results = tmp_path / "out" / "results.csv"
    lines = results.read_text().splitlines(True)

    cut = tmp_path / "cut.csv"
    cut.write_text("".join(lines)[:-7])  # inside the last line
    assert main(["--from-csv", str(cut), "--out", str(tmp_path / "a"), "--table", "table3"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"error: {cut}: the last line is incomplete (the file was truncated); rebuild it from the run folders")

    for keep, runs_left in ((len(lines) - 3, 2), (9, 1)):  # at a line boundary, in the second run or the only one
        cut.write_text("".join(lines[:keep]))
        out = tmp_path / f"b{keep}"  # a folder each: a report never replaces one of more runs
        assert main(["--from-csv", str(cut), "--out", str(out), "--table", "table3"]) == 1
        printed = capsys.readouterr()
        shortened = "meshes/cpu/baseline/r256-s1" if runs_left == 2 else "meshes/cpu/baseline/r256-s0"
        assert f"{shortened}: malformed: " in printed.out and "but its run_shapes column says 12" in printed.out
        if runs_left == 2:
            assert table3_cell(out)["n_seeds"] == 1
        else:
            assert table3_cell(out, row="None")["n_seeds"] == 0  # nothing from the partial run

    cut.write_text(lines[0])  # only the header is left
    assert main(["--from-csv", str(cut), "--out", str(tmp_path / "h"), "--table", "table3"]) == 2
    assert "no result rows below the header" in capsys.readouterr().err

    bad = lines[:]
    bad[5] = bad[5].replace(",100\n", ",many\n")
    cut.write_text("".join(bad))
    assert main(["--from-csv", str(cut), "--out", str(tmp_path / "c"), "--table", "table3"]) == 1
    assert f"{cut} line 6: n_points='many' is not a valid number" in capsys.readouterr().out


def test_the_report_refuses_impossible_metrics_and_contradicting_runs(tmp_path):
    from ablate.runs.folder import metrics_bytes

    root = tmp_path / "runs"
    a = write_run(root, "meshes/cpu/baseline/a", ["+experiment=baseline"], 0, 10.0)
    b = write_run(root, "meshes/cpu/baseline/b", ["+experiment=baseline"], 0, 11.0)  # one run, other numbers
    forged = write_run(root, "meshes/cpu/update/c", ["+experiment=update"], 0, 10.0)
    frame = pd.read_csv(forged / runs.METRICS_CSV, keep_default_na=False)
    frame.loc[0, "rmse"] = -15151504.63
    summary = runs.read_summary(forged)
    data = metrics_bytes(frame)
    summary.metrics["sha256"] = hashlib.sha256(data).hexdigest()  # the digest recomputed: a careful forger
    (forged / runs.METRICS_CSV).write_bytes(data)
    runs.write_summary(forged, summary)
    report = build_report(root, tmp_path / "out", data="meshes", budget="cpu", tables=["table3"])
    assert report.malformed == 1
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "rmse=-15151504.63 is outside [0, 90]" in readme
    table = report.tables[0]
    assert any(f"contradiction at seed 0: {a.relative_to(root)}, {b.relative_to(root)} are one run with different "
               "per-shape metrics; none is used" in line for line in table.missing)
    assert table.metrics["rmse"].text.loc["Average", "256 baseline"] == "—"


def test_a_setting_added_later_keeps_its_runs_out_of_the_columns_of_its_earlier_value(tmp_path):
    """weighting.init came after the release's runs: it is left out of their identity at its
    earlier value, so the "release" column's selector has no such key. A run with
    ``weighting.init: joint`` (+experiment=deepfit_release_init) is still not that column's run."""
    for seed in (0, 1):
        write_run(tmp_path, f"meshes/cpu/deepfit_release/s{seed}", ["+experiment=deepfit_release"], seed, 12.0)
        write_run(tmp_path, f"meshes/cpu/deepfit_release_init/s{seed}", ["+experiment=deepfit_release_init"], seed, 13.0)
    report = build_report(tmp_path, tmp_path / "out", tables=["table6"])
    average = report.tables[0].metrics["rmse"].text.loc["Average"]
    assert average["release"] == "12.00 ± 0.00" and average["release DeepFit init"] == "13.00 ± 0.00"
    assert not any("contradiction" in line for line in report.tables[0].missing)
