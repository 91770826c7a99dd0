"""Files and settings from someone else: outputs stay where they belong, nothing ablate reads runs
code, and values that would be silently wrong are refused (issue 22's cases, each the real thing)."""

from __future__ import annotations

import errno
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from support import predict_cfg, run

from ablate import runs
from ablate.core.config import ConfigError
from ablate.data.clouds import CloudFormatError, read_cloud
from ablate.pipeline.predict import predict
from ablate.core.atomic import atomic_write, atomic_write_text
from ablate.runs.checkpoints import LAST
from ablate.pipeline.trained import load_run


class Payload:
    """What a hostile checkpoint holds: unpickling it would create ``marker`` (a command could be anything)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


@pytest.fixture(scope="module")
def learned(tiny_data, tmp_path_factory):
    """A complete smoke run of the baseline on the tiny benchmark (its folder, its overrides)."""
    run_dir = tmp_path_factory.mktemp("learned")
    config = ["budget=smoke", *tiny_data]
    run(config, run_dir)
    return run_dir, config


def _copy(run_dir: Path, tmp_path: Path, status: str | None = None) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    if status is not None:  # an incomplete run, as a kill leaves it
        summary = runs.read_summary(copy)
        summary.status = status
        runs.write_summary(copy, summary)
    return copy


def _plant_payload(run_dir: Path, marker: Path) -> None:
    original = torch.load(run_dir / LAST, weights_only=True)
    torch.save({**original, "extra": Payload(marker)}, run_dir / LAST)  # a valid zip: its CRCs pass


def test_a_pickle_payload_in_a_checkpoint_never_runs(learned, tmp_path):
    run_dir, config = learned
    marker = tmp_path / "payload-ran"
    # Resumed by the run's own command (an incomplete run).
    resumable = _copy(run_dir, tmp_path, status="running")
    _plant_payload(resumable, marker)
    with pytest.raises(runs.RunFolderError, match=r"last.ckpt: refused: it holds more than weights and plain values"):
        run(config, resumable)
    # Loaded by ablate predict run= / ablate evaluate run= (a complete run).
    complete = tmp_path / "complete"
    shutil.copytree(run_dir, complete)
    _plant_payload(complete, marker)
    with pytest.raises(runs.RunFolderError, match=r"refused: .*loading it could run code"):
        load_run(complete)
    assert not marker.exists()
    # The real checkpoint loads: weights and plain values only.
    assert load_run(run_dir).module is not None


def test_lightning_loads_the_resumed_checkpoint_weights_only_even_when_the_environment_says_otherwise(
        learned, tmp_path, monkeypatch):
    """The second load, Lightning's own in trainer.fit(ckpt_path=), of a checkpoint replaced after
    the resume check accepted it: with TORCH_FORCE_NO_WEIGHTS_ONLY_LOAD=1, a load that does not
    pass weights_only unpickles in full (torch's rule), and the payload ran."""
    from ablate.pipeline import train as experiment

    run_dir, config = learned
    marker = tmp_path / "payload-ran"
    resumable = _copy(run_dir, tmp_path, status="running")
    checked = experiment.resume_point(resumable, runs.read_summary(resumable).config_hash)
    _plant_payload(resumable, marker)  # replaced after the check
    monkeypatch.setattr(experiment, "resume_point", lambda folder, identity: checked)
    monkeypatch.setenv("TORCH_FORCE_NO_WEIGHTS_ONLY_LOAD", "1")
    with pytest.raises(pickle.UnpicklingError, match="Weights only load failed"):
        run(config, resumable)
    assert not marker.exists()
    assert runs.read_summary(resumable).status == "failed"


@pytest.mark.slow
def test_a_symlink_planted_in_a_killed_run_is_never_written_through(learned, tmp_path):
    run_dir, config = learned
    for name in ("checkpoints", runs.NORMALS_DIR):
        killed = _copy(run_dir, tmp_path / name, status="running")
        elsewhere = tmp_path / name / "elsewhere"
        shutil.move(killed / name, elsewhere)
        os.symlink(elsewhere, killed / name)
        before = sorted(p.name for p in elsewhere.iterdir())
        with pytest.raises(runs.RunFolderError, match=rf"{name}: a symbolic link \(to {elsewhere}\) inside the run folder"):
            run(config, killed)
        assert sorted(p.name for p in elsewhere.iterdir()) == before
        # force=true starts from an empty folder: the link goes, what it pointed to stays.
        assert run([*config, "force=true"], killed).status == "complete"
        assert not (killed / name).is_symlink() and sorted(p.name for p in elsewhere.iterdir()) == before


def test_a_lock_that_is_a_symlink_and_a_checkpoint_that_is_a_folder_are_refused(learned, tmp_path):
    run_dir, config = learned
    linked = _copy(run_dir, tmp_path / "lock", status="running")
    (linked / runs.LOCK).unlink(missing_ok=True)
    os.symlink(linked / runs.LOCK, linked / runs.LOCK)  # a loop, as in the report of the case
    with pytest.raises(runs.RunFolderError, match=r"\.lock: a symbolic link, not the folder's lock file; remove it"):
        run(config, linked)
    folder = _copy(run_dir, tmp_path / "ckpt", status="running")
    (folder / LAST).unlink()
    (folder / LAST).mkdir()
    with pytest.raises(runs.RunFolderError, match=r"last.ckpt: not a regular file \(a folder or device\)"):
        run(config, folder)
    assert list((folder / LAST).iterdir()) == []


def test_force_accepts_only_true_or_false(learned, tmp_path):
    run_dir, config = learned
    copy = _copy(run_dir, tmp_path)
    before = (copy / runs.METRICS_CSV).read_bytes()
    for value in ("no", "1", "'false'"):
        with pytest.raises(ConfigError, match=r"^force=.*: expected true.* or false"):
            run([*config, f"force={value}"], copy)
    assert run([*config, "force=false"], copy) is None  # complete: skipped
    assert (copy / runs.METRICS_CSV).read_bytes() == before


def test_predict_never_overwrites_its_input_or_a_benchmark(tiny_data, tmp_path):
    cloud = tmp_path / "c.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(200, 3)))
    before = cloud.read_bytes()
    for output in (cloud, tmp_path / "." / "c.npy"):
        with pytest.raises(CloudFormatError, match=r"is the input cloud; give output= another file"):
            predict(predict_cfg(input=str(cloud), output=str(output)))
    assert cloud.read_bytes() == before
    root = Path(next(o.split("=", 1)[1] for o in tiny_data if o.startswith("data.root=")))
    truth = next(root.glob("*.normals"))
    kept = truth.read_bytes()
    with pytest.raises(CloudFormatError, match=rf"inside the benchmark folder {root}, whose files are inputs"):
        predict(predict_cfg(input=str(cloud), output=str(truth)))
    assert truth.read_bytes() == kept


def test_coordinates_whose_distances_overflow_are_refused(tmp_path):
    cloud = tmp_path / "huge.xyz"
    cloud.write_text("0 0 0\n1e300 0 0\n0 1 0\n")
    with pytest.raises(CloudFormatError, match=r"coordinates up to 1e\+300: squared distances overflow"):
        read_cloud(cloud)


def test_a_full_disk_names_the_file(tmp_path):
    target = tmp_path / "out" / "summary.json"

    def full(_file):
        raise OSError(errno.ENOSPC, "No space left on device")  # what a write() on a full disk raises

    with pytest.raises(OSError, match=rf"No space left on device: '{target}'"):
        atomic_write(target, full)
    assert list(target.parent.iterdir()) == []  # nothing partial left
    atomic_write_text(target, "{}")  # and the folder still takes a write


def test_a_label_must_be_a_plain_name(tmp_path):
    from ablate.pipeline.evaluate import external_source

    (tmp_path / "normals").mkdir()
    for label in ("../../elsewhere/ESCAPED", "a/b", ".hidden", ""):
        cfg = OmegaConf.create({"normals_dir": str(tmp_path / "normals"), "label": label, "budget_name": "cpu"})
        with pytest.raises(ConfigError, match="label=|needs label"):
            external_source(cfg)


def test_degenerate_neighbourhoods_are_named_and_a_cloud_of_them_refused(tmp_path, caplog):
    rng = np.random.default_rng(1)
    plane = np.c_[rng.uniform(size=(400, 2)), np.zeros(400)]
    line = np.c_[np.linspace(5, 6, 100), np.full(100, 5.0), np.full(100, 5.0)]  # far from the plane
    cloud, coincident = tmp_path / "mixed.npy", tmp_path / "spot.npy"
    np.save(cloud, np.r_[plane, line])
    np.save(coincident, np.ones((500, 3)))
    with caplog.at_level("WARNING", logger="ablate.pipeline.predict"):
        points, normals, _ = predict(predict_cfg(input=str(cloud), output=str(tmp_path / "n.npy"), neighbors=18))
    assert "100 of 500 points have a neighbourhood of 19 points that is coincident or collinear" in caplog.text
    np.testing.assert_allclose(np.abs(normals[:400, 2]), 1, atol=1e-6)  # the plane's are right
    with pytest.raises(ConfigError, match=r"spot.npy: the neighbourhood of every point \(19 points\) is coincident"):
        predict(predict_cfg(input=str(coincident), output=str(tmp_path / "m.npy"), neighbors=18))


def test_a_path_with_non_ascii_letters_needs_no_quoting(tmp_path):
    from support import command

    cloud = tmp_path / "données d'été.xyz"
    cloud.write_text("".join(f"{x} {y} 0\n" for x in range(4) for y in range(4)))
    done = command("ablate predict", "method=pca", "neighbors=5", f"input={cloud}", f"output={tmp_path / 'n.npy'}")
    assert done.returncode == 0, done.stderr
    assert np.load(tmp_path / "n.npy").shape == (16, 3)


@pytest.mark.parametrize(("overrides", "message"), [
    (["+experiment=update", "update_neighbors=1000"], "update_neighbors=1000: a point has only points_per_patch - 1 = 255 "
                                                      "other points in its patch; give m <= 255"),
    (["+experiment=update", "update_neighbors=256"], "update_neighbors=256: a point has only"),
    (["+experiment=update", "update_neighbors=0"], "update_neighbors=0: expected an integer >= 1"),
    (["+experiment=jet", "neighbors=2", "jet_order=3"], "neighbors=2: a 3-jet has 10 coefficients, so it needs at least "
                                                        "10 fitted points; give neighbors >= 9 or a lower jet_order"),
    (["+experiment=full", "k=9", "jet_order=3"], "k=9: a 3-jet has 10 coefficients"),
])
def test_values_that_change_nothing_or_cannot_work_are_refused(overrides, message, tmp_path):
    """m >= r computes what m = r - 1 does under another identity; fewer points than a jet's
    coefficients fit nothing: both refused in one line naming the key that was typed."""
    with pytest.raises(ConfigError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        run([*overrides, "budget=smoke"], tmp_path)
    assert list(tmp_path.iterdir()) == []  # refused before the folder is claimed, like every setting of a run

