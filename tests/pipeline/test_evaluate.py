"""``ablate evaluate``: a trained run on another benchmark, without training, into its own folder."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from ablate import runs
from ablate.report import build_report
from support import command, commands, run


@pytest.fixture(scope="module")
def source(tiny_data, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("source")
    run(["+experiment=full", "budget=smoke", *tiny_data], run_dir)
    root = next(o.split("=", 1)[1] for o in tiny_data if o.startswith("data.root="))
    return run_dir, root


@pytest.mark.slow
def test_a_run_evaluated_on_a_folder_without_training_list(source, tmp_path):
    run_dir, root = source
    other = tmp_path / "other"
    shutil.copytree(root, other)
    (other / "trainingset_whitenoise.txt").unlink()  # not needed to evaluate
    (other / "testset_high_noise.txt").unlink()  # any subset of the six test lists
    done = command("ablate evaluate", f"run={run_dir}", f"data.root={other}", "eval_points=16", f"runs_dir={tmp_path / 'runs'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (folder,) = [p.parent for p in (tmp_path / "runs").rglob(runs.SUMMARY)]
    assert folder.relative_to(tmp_path / "runs").parts[:3] == ("pcpnet", "smoke", "evaluate")
    summary = runs.read_summary(folder)
    source_summary = runs.read_summary(run_dir)
    assert summary.status == "complete" and summary.source["config_hash"] == source_summary.config_hash
    assert len(summary.source["checkpoint_sha256"]) == 64
    assert "0.012" not in summary.splits and len(summary.splits) == 5
    # The same network on the same clouds: the evaluation's normals are the source run's own.
    name = "octahedron_noise_white_1.00e-02"
    np.testing.assert_allclose(np.loadtxt(folder / runs.NORMALS_DIR / f"{name}.normals"),
                               np.loadtxt(run_dir / runs.NORMALS_DIR / f"{name}.normals"), atol=2e-6)
    # Run again: complete, skipped; the report selects it by the source's choices and settings.
    again = command("ablate evaluate", f"run={run_dir}", f"data.root={other}", "eval_points=16", f"runs_dir={tmp_path / 'runs'}", cwd=tmp_path)
    assert again.returncode == 0 and "is complete" in again.stdout + again.stderr
    # A table on the other benchmark takes it as the column of its source's settings ("Full n=3").
    build_report(tmp_path / "runs", tmp_path / "reports", tables=["table4"])
    cells = pd.read_csv(tmp_path / "reports" / "table4.csv", keep_default_na=False, na_values=[""])
    ours = cells[(cells["metric"] == "rmse") & (cells["source"] == "ours") & (cells["row"] == "None")].set_index("column")
    assert ours.loc["Full n=3", "n_seeds"] == 1
    assert ours.loc["Full n=3", "mean"] == pytest.approx(summary.splits["None"]["rmse"])
    assert ours.drop("Full n=3")["n_seeds"].eq(0).all()


def test_another_methods_results_become_a_column(source, tmp_path):
    run_dir, root = source
    # Our own run's normals/ folder is in PCPNet's result layout (NAME.normals + NAME.pidx).
    done = command("ablate evaluate", f"normals_dir={run_dir / runs.NORMALS_DIR}", "label=mine", "budget_name=smoke",
                   "data=procedural", f"data.root={root}", "data.n_points=3000", "data.n_eval=50",
                   "data.train=[box,torus]", "data.test=[octahedron]", "data.analytic=[sphere_analytic]",
                   "data.validation=[octahedron]", "eval_points=16", f"runs_dir={tmp_path / 'runs'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (folder,) = [p.parent for p in (tmp_path / "runs").rglob(runs.SUMMARY)]
    assert folder.relative_to(tmp_path / "runs").parts[:3] == ("procedural", "smoke", "external")
    ours = pd.read_csv(run_dir / runs.METRICS_CSV, keep_default_na=False)
    theirs = pd.read_csv(folder / runs.METRICS_CSV, keep_default_na=False)
    # The same normals scored again (as written, 6 decimals): the same per-shape numbers.
    pd.testing.assert_frame_equal(theirs[["split", "shape", "n_points"]], ours[["split", "shape", "n_points"]])
    np.testing.assert_allclose(theirs["rmse"], ours["rmse"], atol=1e-3)
    conf = tmp_path / "conf" / "table"
    conf.mkdir(parents=True)
    (conf / "ext.yaml").write_text("# @package _global_\ntable:\n"
                                   "  title: ext\n  seeds: [0]\n  columns:\n    - {label: theirs, external: mine}\n")
    build_report(tmp_path / "runs", tmp_path / "reports", tables=["ext"], config_dirs=[tmp_path / "conf"])
    cells = pd.read_csv(tmp_path / "reports" / "ext.csv", keep_default_na=False, na_values=[""])
    none = cells[(cells["metric"] == "rmse") & (cells["row"] == "None")]
    assert none["mean"].iloc[0] == pytest.approx(ours.loc[ours["split"] == "None", "rmse"].mean(), abs=1e-3)


@pytest.mark.slow
def test_refusals_are_one_line(source, tmp_path):
    run_dir, root = source
    cases = [
        ([f"run={tmp_path}", f"data.root={root}"], f"error: {tmp_path}: not a run folder"),
        ([f"run={run_dir}", f"data.root={tmp_path / 'nope'}"], "error: "),
        ([f"run={run_dir}", f"data.root={root}", "eval_points=100000"], "error: eval_points=100000 but a test shape"),
        ([f"data.root={root}"], "error: give run=RUN_DIR (a trained run) or normals_dir=DIR"),
        ([f"normals_dir={tmp_path}", f"data.root={root}"], "error: normals_dir=... needs label=NAME"),
        ([f"normals_dir={tmp_path}", "label=x", "budget_name=cpu", f"data.root={root}"], f"error: {tmp_path}/"),
    ]
    results = commands("ablate evaluate", [[*args, f"runs_dir={tmp_path / 'runs'}"] for args, _ in cases], cwd=tmp_path)
    for (_, message), result in zip(cases, results):
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert result.stderr.strip().startswith(message), result.stderr
