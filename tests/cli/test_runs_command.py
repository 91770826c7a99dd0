"""`ablate runs`: listing, filters, show and diff over real run folders (two PCA runs, one failed Jet)."""

from __future__ import annotations

import io
import json
import math
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from ablate.cli.runs import main
from ablate.cli.runs_text import diff, show
from ablate.runs.catalogue import FIXED_COLUMNS, runs_frame, select
from support import run


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory, small_data) -> Path:
    """runs/a: PCA with 18 neighbours (r=19), runs/b: 30 (r=31), both complete; runs/c: a 4-jet
    asking for more evaluation points than the test shapes have, failed once its data was read."""
    root = tmp_path_factory.mktemp("query") / "runs"
    smoke = ["budget=smoke", *small_data]
    run(["+experiment=pca", "neighbors=18", *smoke], root / "a")
    run(["+experiment=pca", "neighbors=30", *smoke], root / "b")
    with pytest.raises(ValueError, match="pidx points"):
        run(["+experiment=jet", "jet_order=4", *smoke, "datamodule.eval_points=500"], root / "c")
    return root


@pytest.fixture
def copied(runs_dir, tmp_path) -> Path:
    """A copy of the runs, for tests that damage one."""
    return Path(shutil.copytree(runs_dir, tmp_path / "runs"))


def by_run(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.set_index("run")


def test_listing_has_every_run_and_numbers_only_for_complete_ones(runs_dir):
    frame = runs_frame(runs_dir)
    assert list(frame.columns[:len(FIXED_COLUMNS)]) == list(FIXED_COLUMNS)
    rows = by_run(frame)
    assert rows["status"].to_dict() == {"a": "complete", "b": "complete", "c": "failed"}
    assert rows.loc[["a", "b"], ["rmse", "pgp5_percent", "pgp10_percent"]].notna().all().all()
    assert rows.loc["c", ["rmse", "pgp5_percent", "pgp10_percent"]].isna().all()
    assert "pidx points" in rows.loc["c", "error"]
    assert rows.loc["a", "choice.fit"] == "pca" and rows.loc["c", "choice.fit"] == "jet"
    # Settings keep the recorded Python values (an int stays an int beside a run lacking it).
    assert rows.loc["b", "datamodule.points_per_patch"] == 31
    assert isinstance(rows.loc["b", "datamodule.points_per_patch"], int)
    assert rows.loc["c", "fit.order"] == 4 and pd.isna(rows.loc["a", "fit.order"])
    assert rows.loc["a", "commit"] is None or re.fullmatch(r"[0-9a-f]{7}(\+dirty)?", rows.loc["a", "commit"])


def test_damaged_runs_get_no_numbers(copied):
    with open(copied / "a" / "metrics.csv", "ab") as file:
        file.write(b"0")
    (copied / "b" / "summary.json").write_text("{not json")
    (copied / "d" / ".hydra").mkdir(parents=True)  # killed before it wrote its summary
    rows = by_run(runs_frame(copied))
    assert rows["status"].to_dict() == {"a": "malformed", "b": "malformed", "c": "failed", "d": "no summary"}
    assert rows[["rmse", "pgp5_percent", "pgp10_percent"]].isna().all().all()
    assert "metrics.csv" in rows.loc["a", "error"] and "summary.json" in rows.loc["b", "error"]
    assert "no metrics: the run is malformed" in show(copied / "a")


def test_a_summary_whose_numbers_are_not_its_metrics_gets_none(copied):
    """An Average edited in summary.json (10.74 -> 1.23, say) is no result: every reader goes by metrics.csv."""
    summary = json.loads((copied / "a" / "summary.json").read_text())
    summary["average"]["rmse"] = 1.23
    (copied / "a" / "summary.json").write_text(json.dumps(summary))
    rows = by_run(runs_frame(copied))
    assert rows.loc["a", "status"] == "malformed" and pd.isna(rows.loc["a", "rmse"])
    assert "Average rmse is 1.23 there" in rows.loc["a", "error"]
    assert "no metrics: the run is malformed" in show(copied / "a")
    assert "A: no metrics: the run is malformed" in diff(copied / "a", copied / "b")


def test_filters(runs_dir):
    frame = runs_frame(runs_dir)

    def runs(*filters):
        return sorted(select(frame, list(filters))["run"])

    assert runs("status=failed") == ["c"]
    assert runs("datamodule.points_per_patch=19") == ["a", "c"]
    assert runs("fit=pca") == ["a", "b"]
    assert runs("fit=pca", "datamodule.points_per_patch=31") == ["b"]
    assert runs("seed=0", "budget=smoke") == ["a", "b", "c"]
    assert runs("experiment=jet", "fit.order=4") == ["c"]
    assert runs("learned=false") == ["a", "b", "c"]
    assert runs("seed=1") == []


def test_bad_filters_say_what_is_known(runs_dir):
    frame = runs_frame(runs_dir)
    with pytest.raises(ValueError, match=r"unknown filter key 'fitt'; known: fit"):
        select(frame, ["fitt=pca"])
    with pytest.raises(ValueError, match="KEY=VALUE"):
        select(frame, ["pca"])


def test_show_is_a_readable_record(runs_dir):
    text = show(runs_dir / "a")
    for part in ("status      complete", "experiment  pca", "fit=pca", "datamodule.points_per_patch  19",
                 "Low noise (σ=0.00125)", "High noise (σ=0.012)", "Average", "versions", "machine"):
        assert part in text, part
    failed = show(runs_dir / "c")
    assert "pidx points" in failed and "no metrics: the run is failed" in failed and "Average" not in failed


def test_diff_lists_the_differing_setting_and_the_paired_test(runs_dir):
    text = diff(runs_dir / "a", runs_dir / "b")
    line = next(line for line in text.splitlines() if line.startswith("datamodule.points_per_patch"))
    assert line.split() == ["datamodule.points_per_patch", "19", "31"]
    assert "datamodule.eval_points" not in text  # the same in both
    assert "Med noise (σ=0.006)" in text and "B−A" in text
    test = next(line for line in text.splitlines() if line.startswith("consistency over shapes"))
    assert "60 shape pairs" in test and ("p = " in test or "n/a" in test)
    # A run against itself: every pair tied, so the test says nothing.
    assert "p n/a" in diff(runs_dir / "a", runs_dir / "a")
    failed = diff(runs_dir / "a", runs_dir / "c")
    assert "B: no metrics: the run is failed" in failed and "consistency over shapes" not in failed
    assert next(line for line in failed.splitlines() if line.startswith("fit.order")).split() == ["fit.order", "—", "4"]


def test_cli_formats_parse_back(runs_dir, capsys):
    assert main(["--runs", str(runs_dir), "--format", "csv"]) == 0
    frame = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert sorted(frame["run"]) == ["a", "b", "c"] and "choice.fit" in frame.columns
    assert main(["--runs", str(runs_dir), "--format", "json", "fit=pca"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert sorted(r["run"] for r in records) == ["a", "b"] and all(not math.isnan(r["rmse"]) for r in records)
    assert main(["--runs", str(runs_dir), "--format", "md"]) == 0
    assert capsys.readouterr().out.startswith("| run")


def test_diff_pairs_no_shapes_evaluated_on_other_points(runs_dir, small_data, tmp_path):
    """issue 36: runs evaluated on 250 and on 16 points a shape were paired without a word."""
    run(["+experiment=pca", "neighbors=18", "budget=smoke", *small_data, "datamodule.eval_points=8"], tmp_path / "few")
    test = diff(runs_dir / "a", tmp_path / "few").splitlines()[-1]
    assert test.startswith("consistency over shapes") and test.endswith(
        "n/a (A was evaluated on 16 points a shape, B on 8: their per-shape errors do not pair)")


def test_cli_table_show_diff_and_errors(runs_dir, capsys):
    assert main(["--runs", str(runs_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["run", "status", "experiment"]
    assert {line.split()[0]: line.split()[1] for line in lines[2:]} == {"a": "complete", "b": "complete", "c": "failed"}
    assert main(["--runs", str(runs_dir), "seed=5"]) == 0
    assert capsys.readouterr().out.strip() == f"no runs matched seed=5 under {runs_dir}"
    assert main(["show", "a", "--runs", str(runs_dir)]) == 0  # a run as the listing names it
    assert "Low noise (σ=0.00125)" in capsys.readouterr().out
    assert main(["--runs", str(runs_dir), "diff", str(runs_dir / "a"), "b"]) == 0
    assert "consistency over shapes" in capsys.readouterr().out
    (runs_dir.parent / "empty").mkdir(exist_ok=True)
    assert main(["--runs", str(runs_dir.parent / "empty"), "fit=pca"]) == 0
    assert capsys.readouterr().out.strip() == f"no runs matched fit=pca under {runs_dir.parent / 'empty'}"
    for argv, message in ((["--runs", str(runs_dir), "nope=1"], "unknown filter key 'nope'"),
                          (["--runs", str(runs_dir / "missing")], "no such folder"),
                          (["--runs", str(runs_dir), "show", "zzz"], "no such run folder")):
        assert main(argv) == 2
        error = capsys.readouterr().err.strip()
        assert error.startswith("error: ") and message in error and len(error.splitlines()) == 1
