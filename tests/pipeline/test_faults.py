"""Fault injection: runs, predictions, benchmark builds and sweeps killed (SIGKILL) or corrupted
at several points; the rerun must end complete and correct, or refuse with one clear line.

A process is killed for real: from outside while it trains, or by itself at a chosen point
(DRIVER wraps one function so that its n-th call ends in SIGKILL, or another signal, before or
after it runs, or so that every call first sleeps, which stretches a training in time without
changing it). Nothing in ablate knows about these tests.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from ablate import runs
from ablate.runs.checkpoints import LAST
from ablate.data.benchmark import MARKER
from killing import checkpoint_epoch, child_env, command, driven, flip_tensor_bytes, killed_at
from support import REPO, build_procedural, run

pytestmark = pytest.mark.slow

def test_training_killed_in_epoch_2_resumes_to_the_same_result(tiny_data, tmp_path):
    """SIGKILL from outside while epoch 2 or later trains; a second process meanwhile is turned
    away; the same command again resumes from the last epoch's checkpoint and ends with exactly
    the metrics of an uninterrupted run."""
    config = ["budget=smoke", "trainer.max_epochs=8", "datamodule.patches_per_shape=16", *tiny_data]
    folder = tmp_path / "killed"
    args = [*config, f"hydra.run.dir={folder}"]
    # Each training step of the first process sleeps 0.15 s first: its epochs last seconds.
    first = subprocess.Popen(driven("ablate.model.lit:NormalEstimationModule.training_step", 0.15, "slow", "ablate", *args),
                             cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=child_env())
    try:
        deadline = time.monotonic() + 240
        while not (folder / runs.OWNER).exists():  # the first process holds the folder
            assert first.poll() is None and time.monotonic() < deadline, "the first run ended early"
            time.sleep(0.05)
        second = subprocess.run(command(*args), cwd=REPO, capture_output=True, text=True, timeout=120, env=child_env())
        while (checkpoint_epoch(folder / LAST) or -1) < 1:  # epochs 0 and 1 done: in epoch 2 or later
            assert first.poll() is None and time.monotonic() < deadline, "training ended before it was killed"
            time.sleep(0.05)
        assert first.poll() is None, "training ended before it was killed"
        first.send_signal(signal.SIGKILL)
    finally:
        first.kill()
        first.wait()
    assert second.returncode == 2, second.stderr[-2000:]
    refusal = second.stderr.strip().splitlines()[-1]
    assert refusal.startswith(f"error: {folder} is in use by pid {first.pid} on {os.uname().nodename} since ")
    assert refusal.endswith(": wait for it to finish, or give this run another folder (hydra.run.dir=...)")
    killed_in = checkpoint_epoch(folder / LAST)
    assert runs.read_summary(folder).status == "running" and 1 <= killed_in <= 6  # of epochs 0..7: mid-training
    assert not (folder / runs.METRICS_CSV).exists()

    again = subprocess.run(command(*args), cwd=REPO, capture_output=True, text=True, timeout=300, env=child_env())
    assert again.returncode == 0, again.stderr[-2000:]
    log = (folder / "run.log").read_text()
    assert f"resuming {folder} from checkpoints/last.ckpt (saved in epoch {killed_in} at step" in log
    assert log.count("resuming") == 1 and "is in use by" not in log  # the turned-away process wrote nothing
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == ["last.ckpt"]

    reference = run(config, tmp_path / "uninterrupted")
    assert runs.read_summary(folder).config_hash == reference.config_hash
    assert (folder / runs.METRICS_CSV).read_bytes() == (tmp_path / "uninterrupted" / runs.METRICS_CSV).read_bytes()


def test_a_kill_while_a_checkpoint_is_written_or_a_corrupt_one(tiny_data, tmp_path):
    """Killed inside the second checkpoint write: the first checkpoint is intact and the rerun ends
    correct. The same folder with that checkpoint truncated: one line naming it and the way out."""
    config = ["budget=smoke", "trainer.max_epochs=3", *tiny_data]
    folder = tmp_path / "run"
    # last.ckpt is serialised, written to a temporary file beside it, then renamed into place
    # (AtomicCheckpointIO): killed once the second checkpoint is serialised.
    killed_at("torch:save", 2, "after", *config, f"hydra.run.dir={folder}")
    assert checkpoint_epoch(folder / LAST) == 0  # the second save never landed; the first is intact
    corrupt = tmp_path / "corrupt"
    shutil.copytree(folder, corrupt)
    last = corrupt / LAST
    last.write_bytes(last.read_bytes()[:1000])
    with pytest.raises(runs.RunFolderError) as error:
        run(config, corrupt)
    assert str(error.value).startswith(f"{last}: unreadable checkpoint (")
    assert str(error.value).endswith(f"delete {last} to train this run from scratch, or pass force=true")
    assert "\n" not in str(error.value)

    # Damaged weight bytes inside an intact archive: torch.load would read them without a word.
    damaged = tmp_path / "damaged"
    shutil.copytree(folder, damaged)
    record = flip_tensor_bytes(damaged / LAST)
    with pytest.raises(runs.RunFolderError, match=rf"last.ckpt: corrupt checkpoint \({record} fails its CRC check\)"):
        run(config, damaged)
    assert runs.read_summary(damaged) == runs.read_summary(folder)  # refused before writing anything

    assert run(config, folder).status == "complete"
    assert run([*config, "force=true"], corrupt).status == "complete"  # trained from scratch
    assert (folder / runs.METRICS_CSV).read_bytes() == (corrupt / runs.METRICS_CSV).read_bytes()


@pytest.mark.skipif(not Path("/dev/shm").is_dir(), reason="no tmpfs at /dev/shm")
@pytest.mark.parametrize(("target", "when"), [
    ("torch:save", "after"),  # the second checkpoint serialised, its file not yet written
    # Where a writer that goes through $TMPDIR copies into the old file across filesystems: it was
    # truncated there (Lightning's own writer); a writer that renames in place never gets here.
    ("shutil:_fastcopy_sendfile", "before"),
])
def test_a_kill_during_a_checkpoint_save_on_another_filesystem_keeps_the_previous_one(tiny_data, tmp_path, target, when):
    config = ["budget=smoke", "trainer.max_epochs=3", *tiny_data]
    with tempfile.TemporaryDirectory(dir="/dev/shm") as shm:
        folder = Path(shm) / "run"
        result = subprocess.run(driven(target, 2, when, "ablate", *config, f"hydra.run.dir={folder}"), cwd=REPO,
                                capture_output=True, text=True, timeout=300, env=child_env())
        assert result.returncode in (0, -signal.SIGKILL), result.stderr[-2000:]
        assert checkpoint_epoch(folder / LAST) is not None  # whole: the previous checkpoint, or the run's last
        assert run(config, folder) is None or runs.read_summary(folder).status == "complete"
        run(config, tmp_path / "reference")
        assert (folder / runs.METRICS_CSV).read_bytes() == (tmp_path / "reference" / runs.METRICS_CSV).read_bytes()


@pytest.mark.parametrize(("target", "count", "when"), [
    ("ablate.pipeline.scoring:write_normals", 1, "before"),  # predicted, nothing written
    ("ablate.data.pcpnet:write_table", 7, "after"),  # some normals files written
    ("ablate.runs.folder:RunFolder.write_metrics", 1, "after"),  # metrics.csv written, summary not yet complete
])
def test_prediction_killed_at_any_point_reruns_to_the_same_result(tiny_data, tmp_path, target, count, when):
    config = ["+experiment=jet", "neighbors=18", "budget=smoke", *tiny_data]
    folder = tmp_path / "run"
    killed_at(target, count, when, *config, f"hydra.run.dir={folder}")
    assert runs.read_summary(folder).status == "running"
    assert not runs.is_complete(folder, runs.read_summary(folder).config_hash)
    assert run(config, folder).status == "complete"
    run(config, tmp_path / "reference")
    for name in (runs.METRICS_CSV, "normals/sphere_analytic.normals"):
        assert (folder / name).read_bytes() == (tmp_path / "reference" / name).read_bytes()


def test_a_benchmark_build_killed_mid_way_resumes_to_the_same_bytes(tmp_path):
    params = ["data=procedural", "data.n_points=1500", "data.n_eval=40", "data.progress=false"]
    folder = tmp_path / "killed"
    # The 8th file written: the third cloud's .xyz and .normals are there, its .pidx is not.
    killed_at("ablate.data.pcpnet:write_table", 8, "after", "build", *params, f"data.root={folder}")
    assert not (folder / MARKER).exists() and (folder / "box_noise_white_5.00e-02.normals").exists()
    assert not (folder / "box_noise_white_5.00e-02.pidx").exists()
    assert build_procedural(*params[1:3], f"data.root={folder}") == folder
    build_procedural(*params[1:3], f"data.root={tmp_path / 'clean'}")
    files = sorted(p.name for p in folder.iterdir())
    assert files == sorted(p.name for p in (tmp_path / "clean").iterdir())
    assert all((folder / n).read_bytes() == (tmp_path / "clean" / n).read_bytes() for n in files if n != MARKER)


def test_a_sweep_killed_after_its_first_run_finishes_on_the_rerun(tiny_data, tmp_path):
    sweep = tmp_path / "runs"
    args = ["-m", "+experiment=jet", "neighbors=18,24,30", "budget=smoke", *tiny_data, f"hydra.sweep.dir={sweep}"]
    killed_at("ablate.pipeline.train:run_experiment", 2, "before", *args)
    done = {p.parent: p.parent.joinpath(runs.METRICS_CSV).stat().st_mtime_ns for p in sweep.rglob(runs.SUMMARY)}
    assert len(done) == 1
    again = subprocess.run(command(*args), cwd=REPO, capture_output=True, text=True, timeout=300, env=child_env())
    assert again.returncode == 0, again.stderr[-2000:]
    summaries = {p.parent: runs.read_summary(p.parent) for p in sweep.rglob(runs.SUMMARY)}
    assert len(summaries) == 3 and all(s.status == "complete" for s in summaries.values())
    (first, mtime), = done.items()
    assert first.joinpath(runs.METRICS_CSV).stat().st_mtime_ns == mtime  # skipped, not run again


def test_a_truncated_result_is_evaluated_again_on_the_rerun(small_data, tmp_path):
    config = ["+experiment=pca", "budget=smoke", *small_data]
    summary = run(config, tmp_path)
    metrics = tmp_path / runs.METRICS_CSV
    good = metrics.read_bytes()
    metrics.write_bytes(good[:300])
    assert run(config, tmp_path).config_hash == summary.config_hash  # not skipped: evaluated again
    assert metrics.read_bytes() == good
    assert run(config, tmp_path) is None  # complete again: skipped
