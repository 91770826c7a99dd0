"""Reading run folders: complete runs only, text split names, bad runs reported not fatal."""

from __future__ import annotations

import pandas as pd

from ablate.runs.catalogue import (CONFIG_COLUMNS, SHAPE_COLUMNS, SPLITS, choose_benchmark, collect_runs,
                                   collect_status, filter_benchmark, read_table)

from runfolders import write_run


def test_collect_runs_keeps_complete_runs_with_config_columns(runs):
    results = collect_runs(runs)
    # Config columns, then each recorded choice and setting (text), then the per-shape columns.
    assert list(results.columns[:len(CONFIG_COLUMNS)]) == list(CONFIG_COLUMNS)
    assert list(results.columns[-len(SHAPE_COLUMNS):]) == list(SHAPE_COLUMNS)
    assert {"weighting", "selection", "update", "selection.k", "fit.order", "optimizer.lr"} <= set(results.columns)
    # 2 full + 2 baseline + 1 topk + 1 pca complete runs, 12 shapes each.
    assert results["run_dir"].nunique() == 6
    assert len(results) == 6 * 12
    # "None" is a split name and "0.00125" a label, not a missing value or a float.
    assert set(results["split"]) == set(SPLITS)
    full = results[results["run_dir"] == "meshes/cpu/full/r256-k50-s1"]
    config = full[["experiment", "datamodule.points_per_patch", "selection", "selection.k", "update", "seed",
                   "data", "budget"]].iloc[0]
    assert config.tolist() == ["full", "256", "topk", "50", "pointwise", 1, "meshes", "cpu"]
    # A setting a run does not have is empty (the baseline selects nothing: it has no k).
    assert results.loc[results["experiment"] == "baseline", "selection.k"].isna().all()
    assert full.groupby("split")["rmse"].mean().round(10).eq(16.0).all()


def test_collect_status_lists_failed_killed_and_malformed(runs):
    status = collect_status(runs).set_index("run_dir")
    assert len(status) == 9
    assert status.loc["meshes/cpu/full/r512-k100-s0", "status"] == "failed"
    assert status.loc["meshes/cpu/full/r512-k100-s0", "error"] == "CUDA out of memory"
    assert status.loc["meshes/cpu/update/r256-s0", "status"] == "no summary"
    assert status.loc["meshes/cpu/update/r512-s0", "status"] == "malformed"
    assert (status["status"] == "complete").sum() == 6


def test_complete_run_without_metrics_is_reported(tmp_path):
    run = write_run(tmp_path, "a/r0", ["+experiment=full"], 0, 5.0)
    (run / "metrics.csv").unlink()
    status = collect_status(tmp_path)
    assert status.loc[0, "status"] == "malformed"
    assert "metrics.csv" in status.loc[0, "error"]
    assert collect_runs(tmp_path).empty


def test_results_csv_round_trip_keeps_text_columns(runs, tmp_path):
    results = collect_runs(runs)
    path = tmp_path / "results.csv"
    results.to_csv(path, index=False)
    back = read_table(path)
    assert back["split"].tolist() == results["split"].tolist()
    assert back["config_hash"].tolist() == results["config_hash"].tolist()
    pd.testing.assert_frame_equal(back[results.columns[11:-6]], results[results.columns[11:-6]])


def test_choose_benchmark_picks_most_runs_and_says_so(tmp_path):
    for seed in range(2):
        write_run(tmp_path, f"big/r{seed}", ["+experiment=full"], seed, 5.0, data="meshes")
    write_run(tmp_path, "small/r0", ["+experiment=full"], 0, 5.0, data="other")
    status = collect_status(tmp_path)
    data, budget, note = choose_benchmark(status, None, None)
    assert (data, budget) == ("meshes", "cpu")
    assert "other/cpu (1 runs)" in note
    assert choose_benchmark(status, "other", None)[:2] == ("other", "cpu")
    unknown = pd.concat([status, pd.DataFrame([{"run_dir": "x", "status": "no summary"}])])
    assert len(filter_benchmark(unknown, "meshes", "cpu", keep_unknown=True)) == 3
    assert len(filter_benchmark(unknown, "meshes", "cpu")) == 2


def test_a_results_csv_from_before_the_cpu_column_reads_with_the_cpu_not_recorded(tmp_path):
    from ablate.report import build_report
    from support import REPO

    rows = pd.read_csv(REPO / "reports" / "results.csv", dtype=str, keep_default_na=False)
    table3 = rows[rows["git_commit"].str.startswith("d46d50d") & (rows["experiment"] == "baseline")]
    first = rows[rows["run_dir"].isin(table3["run_dir"].unique()[:2])].drop(columns=["cpu"])
    first.to_csv(tmp_path / "old.csv", index=False)
    report = build_report(None, tmp_path / "out", from_csv=tmp_path / "old.csv", tables=["table3"])
    assert "> Run CPUs: not recorded (2 runs)" in (tmp_path / "out" / "table3.md").read_text()
    columns = pd.read_csv(tmp_path / "out" / "results.csv").columns.tolist()
    assert columns[columns.index("git_commit") + 1] == "cpu"
    assert report.tables[0].used["cpu"].isna().all()


def test_a_loggers_folder_inside_a_run_is_no_run(tmp_path):
    """issue 36: with logger=[tensorboard,csv] `ablate runs` listed the CSV logger's csv/ folder
    (its metrics.csv) as a run with "no summary"."""
    from ablate.runs.catalogue import find_run_dirs

    run = write_run(tmp_path, "meshes/cpu/pca/run", ["+experiment=pca"], 0, 10.0)
    (run / "csv").mkdir()
    (run / "csv" / "metrics.csv").write_text("epoch,train_loss\n0,0.5\n")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "metrics.csv").write_text("split,shape\n")  # a folder of its own: still listed
    assert find_run_dirs(tmp_path) == [tmp_path / "elsewhere", run]
