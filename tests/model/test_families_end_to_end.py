"""The other learned families end to end: `python -m ablate +experiment=NAME budget=smoke` trains,
evaluates and records a complete run, and `ablate predict run=` gives the run's own normals."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from ablate import runs
from ablate.model import build_estimator
from ablate.pipeline.predict import predict
from ablate.report.selectors import TableConfig
from support import REPO, compose_config, run

CHOICES = {
    "regression": {"fit": "regression", "weighting": "uniform", "loss": "pcpnet", "update": "none"},
    "iterative": {"fit": "iterative", "weighting": "deepfit", "loss": "sin", "update": "none"},
    "offset_update": {"fit": "jet", "weighting": "deepfit", "loss": "deepfit", "update": "offset"},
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


@pytest.mark.parametrize(("experiment", "differ"), [
    ("regression", {"weighting", "fit", "loss"}), ("iterative", {"fit", "loss"}), ("offset_update", {"update"}),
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
