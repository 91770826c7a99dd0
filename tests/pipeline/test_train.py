"""End to end: one experiment from composed config to a complete run folder."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import lightning as L
import numpy as np
import pandas as pd
import pytest

from ablate import runs
from ablate.core.config import ConfigError
from ablate.data.pcpnet import PCPNetFormatError
from ablate.runs import RunFolderError
from support import run


@pytest.mark.slow
def test_classic_jet_over_the_whole_default_benchmark(procedural_root, tmp_path):
    summary = run(["+experiment=jet", "neighbors=18", f"data.root={procedural_root}", "datamodule.eval_points=null"], tmp_path)
    assert summary.status == "complete" and summary.choices["fit"] == "jet"
    assert summary.settings["fit.order"] == 2 and summary.settings["learned"] is False
    metrics = pd.read_csv(tmp_path / runs.METRICS_CSV, keep_default_na=False)
    assert list(metrics.columns) == ["split", "shape", "rmse", "pgp5_percent", "pgp10_percent", "n_points"]
    assert metrics["split"].unique().tolist() == ["None", "0.00125", "0.006", "0.012", "Gradient", "Stripes"]
    assert (metrics["n_points"] == 1000).all()  # every .pidx point of every test shape
    splits = summary.splits
    # Noise makes a small-neighbourhood jet worse, monotonically; clean shapes are easy.
    assert splits["None"]["rmse"] < splits["0.00125"]["rmse"] < splits["0.006"]["rmse"] < splits["0.012"]["rmse"]
    assert splits["None"]["rmse"] < 10
    assert summary.average["rmse"] == pytest.approx(np.mean([v["rmse"] for v in splits.values()]))
    # The analytic sphere is smooth: a clean 2-jet is nearly exact there.
    sphere = metrics.set_index("shape").loc["sphere_analytic"]
    assert sphere["rmse"] < 0.5 and sphere["pgp5_percent"] == 100.0
    # Predicted normals in PCPNet's result layout, one line per evaluated point.
    normals = np.loadtxt(tmp_path / runs.NORMALS_DIR / "sphere_analytic.normals")
    assert normals.shape == (1000, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("experiment", ["baseline", "update", "topk", "full", "deepfit_release"])
def test_smoke_training_of_each_experiment(experiment, small_data, tmp_path):
    summary = run([f"+experiment={experiment}", "budget=smoke", *small_data], tmp_path)
    assert summary.status == "complete" and summary.budget == "smoke"
    assert summary.choices["update"] == ("pointwise" if experiment in ("update", "full") else "none")
    assert summary.choices["selection"] == ("topk" if experiment in ("topk", "full") else "none")
    # The settings a report selects by: the identity inputs as dotted keys, without the seed.
    assert summary.settings["datamodule.points_per_patch"] == 256
    assert ("selection.k" in summary.settings) == (experiment in ("topk", "full"))
    assert "seed" not in summary.settings and "data.name" not in summary.settings
    assert (tmp_path / "checkpoints" / "last.ckpt").is_file()
    assert list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    assert np.isfinite(summary.average["rmse"])
    assert json.loads((tmp_path / runs.SUMMARY).read_text())["config_hash"] == summary.config_hash


@pytest.mark.slow
def test_bf16_mixed_precision_trains_and_predicts(small_data, tmp_path):
    """+trainer.precision=bf16-mixed on the CPU: the fused BatchNorm + max-pool keeps its running
    statistics in float32, and the normals written are unit float32 vectors."""
    summary = run(["+experiment=full", "budget=smoke", "+trainer.precision=bf16-mixed", *small_data], tmp_path)
    assert summary.status == "complete" and summary.settings["trainer.precision"] == "bf16-mixed"
    assert 0 < summary.average["rmse"] < 45
    normals = np.loadtxt(next((tmp_path / runs.NORMALS_DIR).glob("*.normals")))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-5)


@pytest.mark.slow
def test_complete_run_is_skipped_and_force_trains_from_scratch(small_data, tmp_path, monkeypatch):
    overrides = ["budget=smoke", *small_data]
    first = run(overrides, tmp_path)
    first_metrics = (tmp_path / runs.METRICS_CSV).read_bytes()
    first_logs = {p.name for p in (tmp_path / "tensorboard").glob("events.out.tfevents.*")}
    assert run(overrides, tmp_path) is None  # complete: skipped
    seen = {}
    original_fit = L.Trainer.fit

    def recording_fit(self, *args, **kwargs):
        seen["ckpt_path"] = kwargs.get("ckpt_path")
        return original_fit(self, *args, **kwargs)

    monkeypatch.setattr(L.Trainer, "fit", recording_fit)
    again = run([*overrides, "force=true"], tmp_path)
    assert seen["ckpt_path"] is None  # not resumed from the finished checkpoint: trained again
    assert again.config_hash == first.config_hash and again.started >= first.started
    assert (tmp_path / runs.METRICS_CSV).read_bytes() == first_metrics  # the same seed trains the same network
    logs = {p.name for p in (tmp_path / "tensorboard").glob("events.out.tfevents.*")}
    assert logs and not logs & first_logs  # the old logs went with it


@pytest.mark.slow
def test_a_forced_rerun_leaves_nothing_of_the_first(tiny_data, tmp_path):
    """Whatever the first run wrote (figures, the CSV logger's folder, a file of a logger ablate does
    not know), a forced rerun starts from an empty folder: only what the second run writes is there."""
    first = ["budget=smoke", "logger=[tensorboard,csv]", "figures.shapes=first", *tiny_data]
    run(first, tmp_path)
    assert (tmp_path / "figures").is_dir() and (tmp_path / "csv").is_dir()
    (tmp_path / "mlruns").mkdir()
    (tmp_path / "mlruns" / "meta.yaml").write_text("a store of the first run")
    before = {p.relative_to(tmp_path): p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    again = run([*first[:1], "logger=tensorboard", "figures.shapes=[]", *tiny_data, "force=true"], tmp_path)
    assert again.status == "complete"
    left = {p.relative_to(tmp_path) for p in tmp_path.rglob("*")}
    assert not any(part in {"figures", "csv", "mlruns"} for path in left for part in path.parts)
    stale = [p for p in left if p in before and p.name != runs.LOCK and (tmp_path / p).stat().st_mtime_ns == before[p]]
    assert stale == [], stale  # every file there but the lock was written by the second run


def test_another_config_never_uses_a_run_folder(small_data, tmp_path):
    base = ["+experiment=pca", "budget=smoke", *small_data]
    first = run(base, tmp_path)
    # A classic run does not depend on the seed, so another seed is the same run ...
    assert run([*base, "seed=1"], tmp_path) is None
    # ... but another neighbourhood is not: refused, and the complete run is left as it was.
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    for extra in ([], ["force=true"]):
        with pytest.raises(RunFolderError, match=rf"holds another configuration's run \(config {first.config_hash}"):
            run([*base, "neighbors=30", *extra], tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    assert runs.is_complete(tmp_path, first.config_hash)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["+experiment=topk", "jet_order=5"], "jet_order=5: the jet order must be 1, 2, 3 or 4"),
        (["+experiment=topk", "jet_order=a"], "jet_order='a': expected an integer (the jet order: 1, 2, 3 or 4)"),
        (["+experiment=topk", "k=300"], "k=300 is larger than points_per_patch=256"),
        (["+experiment=pca", "neighbors=-5"], "neighbors=-5: expected an integer >= 1"),
        (["datamodule.batch_size=1"], "datamodule.batch_size=1: expected an integer >= 2"),
        (["backbone.width=-1"], "backbone.width=-1: expected a number > 0"),
        (["seed=4294967296"], "seed=4294967296: expected an integer in [0, 2**32)"),
        (["checkpoint.every_n_train_steps=abc"], "checkpoint.every_n_train_steps='abc': expected an integer >= 1 or null"),
        (["optimizer.lr=-1"], "optimizer/scheduler settings (optimizer.lr=-1; optimizer.weight_decay=0.0; "
                              "scheduler.milestones=[8, 11]; scheduler.gamma=0.1): Invalid learning rate: -1"),
        (["optimizer.lr=abc"], "optimizer/scheduler settings (optimizer.lr='abc';"),
        (["fit.fallback_count=abc"], "fit.fallback_count='abc': expected an integer >= 0"),
        (["loss.center=-1"], "loss.center=-1: expected a number >= 0"),
        (["loss.neighbor_target=foo"], "loss.neighbor_target='foo': expected one of center, own"),
        (["backbone.stn_init=ones"], "backbone.stn_init='ones': expected one of zero, default"),
        (["datamodule.draws=random"], "datamodule.draws='random': expected one of per_shape, pooled"),
        (["optimizer.weight_decay=abc"], "optimizer.weight_decay='abc': expected a number >= 0"),
        (["loss.offset=-1"], "loss.offset=-1: expected a number >= 0"),
        (["+experiment=adafit_ms", "points_per_patch=300"], "backbone.scales=[350, 175]: expected [] or point "
                                                             "counts decreasing from at most points_per_patch=300"),
        (["backbone.scales=[100,200]"], "backbone.scales=[100, 200]: expected [] or point counts decreasing"),
        (["+experiment=topk", "k=50", "backbone.scales=[128,40]"], "k=50 is larger than the 40 points backbone.scales keeps"),
        # Top-k before a regressed normal selects points nothing reads: the same run under another identity.
        (["+experiment=pcpnet", "selection=topk", "k=10"], "selection keeps k points, but fit=regression"),
        (["+experiment=pcpnet", "datamodule.ball=5"], "datamodule.ball=5: expected null (k-NN patches)"),
    ],
)
def test_bad_settings_are_refused_before_any_work(overrides, message, tmp_path):
    with pytest.raises(ConfigError, match=re.escape(message)):
        run(overrides, tmp_path)
    # Checked once, before the folder is claimed: nothing is written (a sweep names the job that failed).
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("override, message", [
    ("datamodule.device=foo", "datamodule.device='foo': expected null, auto or a torch device (cpu, cuda, cuda:1)"),
    ("datamodule.num_workers=-1", "datamodule.num_workers=-1: expected an integer >= 0"),
])
def test_bad_driving_settings_are_refused_even_for_a_complete_run(override, message, small_data, tmp_path):
    """Keys outside the identity (where patches are made, worker processes) are checked before
    a complete run is skipped: a bad value is refused, not quietly accepted."""
    config = ["+experiment=pca", "neighbors=8", "budget=smoke", *small_data]
    assert run(config, tmp_path).status == "complete"
    with pytest.raises(ConfigError, match=re.escape(message)):
        run([*config, override], tmp_path)


def test_neighbourhood_larger_than_the_cloud_is_refused(small_data, tmp_path):
    with pytest.raises(ConfigError, match=r"neighbors \+ 1 .* larger than the smallest cloud .* \(4000 points\)"):
        run(["+experiment=pca", "neighbors=5000", *small_data], tmp_path)
    with pytest.raises(ConfigError, match=r"datamodule.eval_points=500 but a test shape of .* has only 100 .pidx points"):
        run(["+experiment=pca", "datamodule.eval_points=500", *small_data], tmp_path / "b")


@pytest.mark.slow
def test_same_seed_gives_the_same_run_within_one_process(small_data, tmp_path):
    # A multirun runs its jobs in one process: a run must not depend on what ran before it.
    cfg = ["+experiment=full", "budget=smoke", *small_data]
    first = run(cfg, tmp_path / "a")
    run([*cfg, "seed=1"], tmp_path / "other")
    again = run(cfg, tmp_path / "b")
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "a" / runs.METRICS_CSV), pd.read_csv(tmp_path / "b" / runs.METRICS_CSV))
    assert first.average == again.average


def test_a_training_that_takes_no_step_is_refused(small_data, tmp_path):
    # 24 training clouds x 1 patch < one batch of 32: the network would stay untrained.
    with pytest.raises(ConfigError, match=re.escape(
            "the training set yields no full batch: 24 training clouds x datamodule.patches_per_shape=1 patches "
            "< datamodule.batch_size=32")):
        run(["budget=smoke", "datamodule.patches_per_shape=1", "datamodule.batch_size=32", *small_data], tmp_path / "a")
    assert runs.read_summary(tmp_path / "a").status == "failed"
    with pytest.raises(RuntimeError, match="training took no optimizer step"):
        run(["budget=smoke", "+trainer.limit_train_batches=0", *small_data], tmp_path / "b")
    assert runs.read_summary(tmp_path / "b").status == "failed"


def test_a_hostile_shape_list_is_refused_and_nothing_is_written_outside(small_data, tmp_path):
    root = tmp_path / "bench"
    shutil.copytree(next(o.split("=", 1)[1] for o in small_data if o.startswith("data.root=")), root)
    with open(root / "testset_no_noise.txt", "a") as f:
        f.write("../victim/sphere_analytic\n")
    (tmp_path / "victim").mkdir()
    before = sorted(p for p in tmp_path.rglob("*"))
    with pytest.raises(PCPNetFormatError, match=r"testset_no_noise.txt line \d+: '../victim/sphere_analytic' is not a plain shape name"):
        run(["+experiment=pca", "data=pcpnet", f"data.root={root}"], tmp_path / "run")
    assert [p for p in sorted(tmp_path.rglob("*")) if not p.is_relative_to(tmp_path / "run")] == before


@pytest.mark.slow
def test_checkpoints_inside_long_epochs_when_asked(small_data, tmp_path, monkeypatch):
    saved = []
    original = L.Trainer.save_checkpoint

    def recording(self, filepath, *args, **kwargs):
        saved.append((Path(filepath).name, self.global_step))
        return original(self, filepath, *args, **kwargs)

    monkeypatch.setattr(L.Trainer, "save_checkpoint", recording)
    # 24 training clouds x 8 patches / batch 16 = 12 steps per epoch.
    run(["budget=smoke", "trainer.max_epochs=1", "checkpoint.every_n_train_steps=5", *small_data], tmp_path)
    assert saved == [("last.ckpt", 5), ("last.ckpt", 10), ("last.ckpt", 12)]


def test_a_diverging_training_stops_with_a_clear_error(tiny_data, tmp_path):
    with pytest.raises(FloatingPointError, match=r"the training loss is nan at epoch \d+, step \d+: the training diverged"):
        run(["budget=smoke", "optimizer.lr=1e30", *tiny_data], tmp_path)
    assert runs.read_summary(tmp_path).status == "failed"
