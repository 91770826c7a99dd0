"""One run on several devices: trainer.strategy=ddp on two CPU processes (gloo), as Lightning
starts them (it runs the command line again for rank 1)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ablate import runs
from ablate.runs.checkpoints import LAST
from support import REPO, command, commands, run
from killing import checkpoint_epoch, child_env, driven

pytestmark = pytest.mark.slow

DDP = ["+trainer.strategy=ddp", "trainer.devices=2", "trainer.accelerator=cpu"]


def config(data: list[str]) -> list[str]:
    # 40 evaluation points in batches of 16: three batches per shape, the last one short.
    return ["budget=smoke", "trainer.max_epochs=3", "datamodule.patches_per_shape=16", "datamodule.eval_points=40", *data]


@pytest.fixture(scope="module")
def ddp_run(small_data, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ddp") / "run"
    result = command("ablate", *config(small_data), *DDP, f"hydra.run.dir={folder}")
    assert result.returncode == 0, result.stderr[-3000:]
    return folder


@pytest.fixture(scope="module")
def one_process_runs(small_data, tmp_path_factory) -> dict[int, Path]:
    """The same config in one process (in this one, as a sweep's jobs run), seeds 0 to 2."""
    root = tmp_path_factory.mktemp("one-process")
    for seed in range(3):
        run([*config(small_data), f"seed={seed}"], root / str(seed))
    return {seed: root / str(seed) for seed in range(3)}


def test_every_point_is_evaluated_once_and_only_rank_0_writes_the_folder(ddp_run, one_process_runs):
    summary = runs.read_summary(ddp_run)
    assert summary.status == "complete" and summary.settings["trainer.devices"] == 2
    assert summary.machine["torch_threads"] >= 1
    metrics = runs.read_metrics(ddp_run, summary)
    single = one_process_runs[0]
    reference = runs.read_metrics(single, runs.read_summary(single))
    assert metrics[["split", "shape", "n_points"]].equals(reference[["split", "shape", "n_points"]])
    for name in reference["shape"]:
        normals = np.loadtxt(ddp_run / runs.NORMALS_DIR / f"{name}.normals")
        pidx = np.loadtxt(ddp_run / runs.NORMALS_DIR / f"{name}.pidx", dtype=int)
        assert len(normals) == len(pidx) == 40 and len(set(pidx.tolist())) == 40
    # Results, checkpoints and TensorBoard are rank 0's; rank 1 leaves at most its Hydra log, which
    # is opened at its first line (conf/config.yaml: delay), so only if it logged one.
    # (the in-process single run has no command line: no Hydra log and no .hydra/)
    one_process = {p.name for p in single.iterdir()} | {"run.log", ".hydra"}
    assert {p.name for p in ddp_run.iterdir()} - one_process <= {"train_ddp_process_1.log"}
    assert one_process <= {p.name for p in ddp_run.iterdir()}
    rank_1_log = ddp_run / "train_ddp_process_1.log"
    assert not rank_1_log.exists() or "Average RMSE" not in rank_1_log.read_text()
    writers = {p.name.split(".")[-2] for p in (ddp_run / "tensorboard").rglob("events.out.tfevents.*")}
    assert len(writers) == 1  # one process (pid) wrote TensorBoard's event files


def test_its_metrics_lie_within_the_seed_spread_of_one_process(ddp_run, one_process_runs):
    """Two processes train on halves of each epoch's batches (twice the batch, half the steps)."""
    ddp = runs.read_summary(ddp_run).average["rmse"]
    seeds = [runs.read_summary(folder).average["rmse"] for folder in one_process_runs.values()]
    spread = max(seeds) - min(seeds)
    assert min(seeds) - spread <= ddp <= max(seeds) + spread, (ddp, seeds)


def test_killed_rank_0_resumes_to_the_uninterrupted_result(ddp_run, small_data, tmp_path):
    """Rank 0 SIGKILLed right after its second checkpoint (epoch 1 of 0-2); the same command
    resumes both processes from it and ends with the uninterrupted run's metrics."""
    folder = tmp_path / "killed"
    args = [*config(small_data), *DDP, f"hydra.run.dir={folder}"]
    killed = subprocess.run(driven("ablate.runs.checkpoints:AtomicCheckpointIO.save_checkpoint", 2, "after", "ablate", *args),
                            cwd=REPO, capture_output=True, text=True, timeout=300, env=child_env())
    assert killed.returncode == -9, killed.stderr[-3000:]
    assert checkpoint_epoch(folder / LAST) == 1 and runs.read_summary(folder).status == "running"
    again = command("ablate", *args)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "resuming" in (folder / "run.log").read_text()
    assert (folder / runs.METRICS_CSV).read_bytes() == (ddp_run / runs.METRICS_CSV).read_bytes()
    assert json.loads((folder / runs.SUMMARY).read_text())["config_hash"] == runs.read_summary(ddp_run).config_hash


def test_more_processes_than_batches_is_refused_in_one_line(small_data, tmp_path):
    result = command("ablate", "budget=smoke", *DDP[:1], "trainer.devices=3", "trainer.accelerator=cpu", *small_data,
                     f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        "error: trainer.devices=3: the 2 validation batches per epoch do not give each of 3 processes one; "
        "use fewer devices or a smaller datamodule.batch_size")


def test_a_multi_device_run_in_a_local_sweep_is_refused(tmp_path):
    every_spelling = ("2", "'2'", "[0,1]")  # an int, a string, a list: every way of asking for several
    results = commands("ablate", [["-m", "budget=smoke", *DDP[:1], f"trainer.devices={devices}", "trainer.accelerator=cpu",
                                   "seed=0,1", f"hydra.sweep.dir={tmp_path / str(i)}"]
                                  for i, devices in enumerate(every_spelling)])
    for result in results:
        assert result.returncode == 2
        assert result.stderr.strip().splitlines()[-1].startswith("error: trainer.devices=")
        assert result.stderr.strip().splitlines()[-1].endswith(
            " in a sweep (-m): run a multi-device run on its own (without -m), or sweep through the SLURM launcher "
            "(hydra/launcher=slurm), where SLURM starts one task per device")
    assert not list(tmp_path.rglob("summary.json"))


WATCHED = """
import contextlib, logging, subprocess, sys, time
from lightning.pytorch.strategies.launchers import subprocess_script
from ablate.pipeline.distributed import patient_rank_observer
logging.basicConfig(level=logging.INFO, format="%(message)s")
grace, busy, patient = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "patient"
rank1 = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])  # a process of the run that dies
with patient_rank_observer(grace) if patient else contextlib.nullcontext():  # around the fit, as in a run
    subprocess_script._launch_process_observer([rank1])  # what Lightning's launcher calls
    time.sleep(busy)  # this process outside any collective call (a slow step, a checkpoint being written)
    logging.error("the fit failed by itself")  # as gloo's closed connection makes it
time.sleep(7)  # the fit's error printed, the process not yet gone: the watcher's next poll says nothing more
print("the last line", file=sys.stderr)
raise SystemExit(2)
"""


@pytest.mark.parametrize("patient, grace, busy, code", [
    (False, 30, 8, -9),  # Lightning's own: killed at its next poll (5 s), before the fit could fail by itself
    (True, 30, 8, 2),    # ablate's: the fit fails by itself within the grace and says why
    (True, 30, 2, 2),    # the fit fails before the watcher's first poll: the watcher then says nothing
    (True, 1, 60, -9),   # still busy after the grace: killed, with a line that says why
])
def test_a_dead_process_of_a_ddp_run_lets_this_one_fail_by_itself(patient, grace, busy, code):
    done = subprocess.run([sys.executable, "-c", WATCHED, str(grace), str(busy), "patient" if patient else "own"],
                          capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == code, done.stderr[-2000:]
    killed_line = "another process of this run ended (process 1 (pid"
    assert (killed_line in done.stderr) == (patient and code == -9), done.stderr[-2000:]
    if code == 2:  # the fit's error is its last words: the watcher speaks before it (its 5 s poll) or not at all
        lines = done.stderr.strip().splitlines()
        assert lines[-2:] == ["the fit failed by itself", "the last line"], done.stderr[-2000:]
        assert any("terminated with code 3" in line for line in lines) == (busy > 5), done.stderr[-2000:]
