"""The other learned families end to end: `python -m ablate +experiment=NAME budget=smoke` trains,
evaluates and records a complete run, and `ablate predict run=` gives the run's own normals."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from ablate import runs
from ablate.core.config import ConfigError
from ablate.model import build_estimator
from ablate.pipeline.predict import predict
from ablate.report.selectors import TableConfig
from support import REPO, command, compose_config, run

CHOICES = {
    "regression": {"fit": "regression", "weighting": "uniform", "loss": "pcpnet", "update": "none"},
    "iterative": {"fit": "iterative", "weighting": "deepfit", "loss": "sin", "update": "none"},
    "offset_update": {"fit": "jet", "weighting": "deepfit", "loss": "deepfit", "update": "offset"},
    "adafit": {"fit": "jet", "weighting": "deepfit", "loss": "deepfit_release", "update": "head_offset"},
    "adafit_ms": {"fit": "jet", "weighting": "deepfit", "loss": "deepfit_release", "update": "head_offset"},
    "lenssen": {"backbone": "none", "fit": "lenssen", "weighting": "uniform", "loss": "lenssen", "update": "none"},
}
# Lenssen et al.'s graph at the release's k (48 / 64 neighbours of each of 256 patch points)
# trains for minutes at budget=smoke: a smaller graph, the same path.
SMALLER = {"lenssen": ["points_per_patch=64", "fit.k_train=16", "fit.k_test=16"]}


@pytest.mark.parametrize("experiment", list(CHOICES))
def test_a_smoke_run_of_each_family_is_complete_and_predicts_its_own_normals(experiment, tiny_data, tmp_path):
    summary = run([f"+experiment={experiment}", "budget=smoke", *SMALLER.get(experiment, []), *tiny_data],
                  tmp_path / "run")
    assert summary.status == "complete" and summary.experiment == experiment
    assert {group: summary.choices[group] for group in CHOICES[experiment]} == CHOICES[experiment]
    assert np.isfinite(summary.average["rmse"]) and (tmp_path / "run" / "checkpoints" / "last.ckpt").is_file()
    root = next(o.split("=", 1)[1] for o in tiny_data if o.startswith("data.root="))
    name = "octahedron_noise_white_1.00e-02"
    cfg = OmegaConf.load(REPO / "conf" / "predict.yaml")  # as tests/pipeline/test_predict.py composes it
    del cfg["defaults"], cfg["hydra"]
    _, normals, _ = predict(OmegaConf.merge(cfg, {"run": str(tmp_path / "run"), "input": f"{root}/{name}.xyz",
                                                  "output": str(tmp_path / "n.npy")}))
    index = np.loadtxt(tmp_path / "run" / runs.NORMALS_DIR / f"{name}.pidx", dtype=np.int64)
    evaluated = np.loadtxt(tmp_path / "run" / runs.NORMALS_DIR / f"{name}.normals")
    np.testing.assert_allclose(normals[index], evaluated, atol=2e-5)  # as tests/pipeline/test_predict.py


def test_a_smoke_run_of_pcpnet_as_released_on_the_default_benchmark_is_complete(procedural_root, tmp_path):
    """+experiment=pcpnet trains on ball patches with SGD and PCPNet's loss; ablate evaluate on the
    same benchmark makes the same ball patches (the run's seed draws the same subsets) and gives its
    numbers; ablate predict, whose patches are k-NN ones, refuses it in one line."""
    summary = run(["+experiment=pcpnet", "budget=smoke", "seed=1", f"data.root={procedural_root}"], tmp_path / "run")
    assert summary.status == "complete" and summary.experiment == "pcpnet"
    assert {g: summary.choices[g] for g in ("fit", "weighting", "loss", "update")} == {
        "fit": "regression", "weighting": "uniform", "loss": "pcpnet_release", "update": "none"}
    assert summary.identity["datamodule"]["ball"] == {"radius": 0.05, "pca": False}
    assert summary.identity["optimizer"]["_target_"] == "torch.optim.SGD"
    assert np.isfinite(summary.average["rmse"]) and (tmp_path / "run" / "checkpoints" / "last.ckpt").is_file()
    done = command("ablate evaluate", f"run={tmp_path / 'run'}", f"data.root={procedural_root}", "eval_points=16",
                   f"runs_dir={tmp_path / 'evaluated'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (folder,) = [p.parent for p in (tmp_path / "evaluated").rglob(runs.SUMMARY)]
    assert runs.read_summary(folder).average == summary.average
    cfg = OmegaConf.load(REPO / "conf" / "predict.yaml")
    del cfg["defaults"], cfg["hydra"]
    with pytest.raises(ConfigError, match=r"makes ball patches \(datamodule.ball\), and ablate predict makes k-NN"):
        predict(OmegaConf.merge(cfg, {"run": str(tmp_path / "run"), "input": f"{procedural_root}/box.xyz",
                                      "output": str(tmp_path / "n.npy")}))


@pytest.mark.parametrize(("experiment", "differ"), [
    ("regression", {"weighting", "fit", "loss"}), ("iterative", {"fit", "loss"}), ("offset_update", {"update"}),
    ("pcpnet", {"backbone", "weighting", "fit", "loss", "optimizer", "scheduler", "datamodule"}),
    # AdaFit is DeepFit's release (its backbone, fit, loss, optimizer and draws) with its own update and offset term.
    ("adafit", {"backbone", "update", "fit", "loss", "optimizer", "datamodule"}),
    ("adafit_ms", {"backbone", "update", "fit", "loss", "optimizer", "datamodule"}),
    ("lenssen", {"backbone", "weighting", "fit", "loss", "optimizer", "scheduler"})])
def test_each_experiment_file_states_only_its_differences(experiment, differ):
    ours, baseline = compose_config([f"+experiment={experiment}"]), compose_config(["+experiment=baseline"])
    sections = ("data", "backbone", "weighting", "selection", "update", "fit", "loss", "optimizer", "scheduler",
                "trainer", "datamodule")
    assert {section for section in sections if ours[section] != baseline[section]} == differ


@pytest.mark.parametrize("table", ["table1", "table8"])
def test_every_column_of_the_tables_composes_into_an_estimator(table, quadric_patches):
    for column in TableConfig().table(table).columns:
        estimator = build_estimator(compose_config([*column.overrides, "budget=smoke"]))
        assert estimator(quadric_patches(2, 64)).normal.shape == (2, 3), column.label
