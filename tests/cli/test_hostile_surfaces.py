"""Issue 22's untried surfaces, each the real thing: predict stopped by Ctrl-C or SIGTERM and two
predicts on one output; another method's results with bad files; evaluations, reports and
benchmark builds killed or interrupted; a read-only run folder; a report while a sweep writes;
trainer, precision, compile and data-device settings that cannot work; training, sweeps (parallel
ones too) and DDP stopped by a signal. A signal is sent for real (test_faults' DRIVER: a process signals itself at
the n-th call of a function), a second process is a real one, a bad file is a real file."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from support import REPO, build_procedural, command, commands, predict_cfg, run
from killing import checkpoint_epoch, child_env, driven

from ablate import runs
from ablate.core.config import ConfigError
from ablate.core.written import MANIFEST
from ablate.cli.report import main as report_main
from ablate.data.benchmark import MARKER, BenchmarkConfigError
from ablate.data.clouds import CloudFormatError, write_normals
from ablate.data.protected import protected_folder
from ablate.pipeline.evaluate import evaluate
from ablate.pipeline.predict import predict
from ablate.report import build_report
from ablate.runs.resolvers import register_resolvers
from ablate.runs.checkpoints import LAST

SHIPPED = REPO / "src" / "ablate" / "shipped" / "full-cpu"


def signalled(target: str, count: int, when: str, *args: str, cwd: Path = REPO,
              env: dict | None = None) -> subprocess.CompletedProcess:
    """``python -m ablate ARGS`` that signals itself at the count-th call of ``target`` (``when``:
    ``before:SIGINT``, ``after:SIGTERM``, ...), its output captured."""
    return subprocess.run(driven(target, count, when, "ablate", *args), cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={**child_env(), **(env or {})})


def last_line(done: subprocess.CompletedProcess) -> str:
    return done.stderr.strip().splitlines()[-1]


def leftovers(folder: Path) -> list[str]:
    """The temporary files of unfinished atomic writes under ``folder``."""
    return sorted(p.name for p in folder.rglob(".*.tmp"))


# ----------------------------------------------------------------------------- predict


def test_predict_refuses_hostile_chunk_and_orient_values(tmp_path):
    cloud = tmp_path / "c.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(300, 3)))
    cases = {"chunk": (0, -1, "64", 1.5, True, None, 4097), "orient": ("maybe", 1, "true", None)}
    for key, values in cases.items():
        for value in values:
            with pytest.raises(ConfigError, match=rf"^{key}="):
                predict(predict_cfg(input=str(cloud), output=str(tmp_path / "n.npy"), **{key: value}))
    for value in (0, "18", 300, 10**8):  # 10**8 would keep CGAL busy for many minutes
        with pytest.raises(ConfigError, match=r"^orient_neighbors="):
            predict(predict_cfg(input=str(cloud), output=str(tmp_path / "n.npy"), orient=True, orient_neighbors=value))
    assert not (tmp_path / "n.npy").exists()
    _, normals, _ = predict(predict_cfg(input=str(cloud), output=str(tmp_path / "n.npy"), orient=True,
                                         orient_neighbors=299))  # the most neighbours there are
    assert normals.shape == (300, 3)


@pytest.mark.parametrize("sent", ["SIGINT", "SIGTERM"])
def test_predict_stopped_mid_chunks_keeps_the_old_output(tmp_path, sent):
    """Ctrl-C (or SIGTERM) while the chunk workers compute: nothing is written, the file already
    at the output is untouched, no worker is left behind to print a traceback."""
    cloud, output = tmp_path / "cloud.npy", tmp_path / "out" / "normals.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(700, 3)))
    output.parent.mkdir()
    np.save(output, np.ones((700, 3), dtype=np.float32))  # an earlier result
    earlier = output.read_bytes()
    # The second result the parent takes from its pool of (two) chunk workers: chunks are in flight.
    done = signalled("multiprocessing.pool:IMapIterator.__next__", 2, f"before:{sent}", "predict", f"run={SHIPPED}",
                     f"input={cloud}", f"output={output}", "overwrite=true", "chunk=16", env={"OMP_NUM_THREADS": "2"})
    # SIGTERM stops it as Ctrl-C does (issue 33: it ended on the spot, leaving its temporary file).
    assert done.returncode == {"SIGINT": 130, "SIGTERM": 143}[sent], done.stderr[-2000:]
    assert last_line(done) == f"interrupted: {output} was not written"
    time.sleep(0.5)  # the pool's workers end with their parent (SIGTERM, or PR_SET_PDEATHSIG), silently
    assert "Traceback" not in done.stderr
    assert output.read_bytes() == earlier
    assert sorted(p.name for p in output.parent.iterdir()) == ["normals.npy"]


def test_two_predicts_on_one_output_leave_one_whole_result(tmp_path):
    cloud = tmp_path / "cloud.npy"
    np.save(cloud, np.random.default_rng(1).normal(size=(20000, 3)))
    shared = tmp_path / "shared.normals"
    methods = [["method=pca"], ["method=jet"]]
    # overwrite=true: the one that finishes second finds the other's result there.
    both = commands("ablate predict", [[*m, f"input={cloud}", f"output={shared}", "overwrite=true"] for m in methods],
                    cwd=tmp_path)
    assert [d.returncode for d in both] == [0, 0], [d.stderr[-500:] for d in both]
    alone = [command("ablate predict", *m, f"input={cloud}", f"output={tmp_path / f'{i}.normals'}", cwd=tmp_path)
             for i, m in enumerate(methods)]
    assert all(d.returncode == 0 for d in alone)
    assert shared.read_bytes() in [(tmp_path / f"{i}.normals").read_bytes() for i in range(2)]
    assert leftovers(tmp_path) == []


# A tetrahedron: a mesh in the two formats (a .ply with faces, an .off).
TET_PLY = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
           "element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
           "3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n")
TET_OFF = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n"


def test_predict_never_replaces_a_mesh_a_cloud_or_a_run_result(tiny_data, tmp_path):
    """A .ply mesh, a file in a mesh folder, another cloud, a complete run's result file were
    replaced by normals, silently; a file predict wrote itself is replaced as before."""
    cloud = tmp_path / "c.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(300, 3)))
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tet.ply").write_text(TET_PLY)
    (tmp_path / "offs").mkdir()
    (tmp_path / "offs" / "tet.off").write_text(TET_OFF)
    np.save(tmp_path / "other.npy", np.zeros((5, 3)))  # a cloud (float64), not ablate's normals
    run_dir = tmp_path / "run"
    run(["+experiment=pca", "budget=smoke", *tiny_data], run_dir)
    result = next((run_dir / runs.NORMALS_DIR).glob("*.normals"))
    refused = {
        tmp_path / "meshes" / "tet.ply": r"exists and holds the PLY elements vertex, face \(a mesh\), not normals as "
                                         r"ablate writes them; .*: delete it or give output= another file$",
        tmp_path / "offs" / "new.npy": rf"inside the mesh folder {tmp_path / 'offs'}, whose meshes \(such as tet.off\) "
                                       r"benchmarks are built from; write the normals elsewhere$",
        tmp_path / "other.npy": r"exists and holds an array of shape \(5, 3\) float64, not normals",
        result: rf"inside the run folder {run_dir}, whose files are that run's record and results; write the normals",
    }
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for output, message in refused.items():
        with pytest.raises(CloudFormatError, match=rf"^{re.escape(str(output))}: {message}"):
            predict(predict_cfg(input=str(cloud), output=str(output)))
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    # The mesh folder of conf/data/meshes.yaml holds .off meshes: refused whether or not it is here.
    meshes = REPO / OmegaConf.load(REPO / "conf" / "data" / "meshes.yaml").mesh_dir
    if any(meshes.glob("*.off")):
        # Judged where the write lands: the folder is named resolved (no "..", no links).
        assert protected_folder(meshes / "normals.ply").startswith(f"inside the mesh folder {meshes.resolve()}")
    for suffix in (".ply", ".npy", ".normals"):  # normals: replaced only with overwrite=true (issue 33)
        output = tmp_path / f"normals{suffix}"
        for method in ("pca", "jet"):
            points, normals, _ = predict(predict_cfg(input=str(cloud), output=str(output), method=method, overwrite=True))
            write_normals(output, points, normals, overwrite=True)
        assert np.allclose(read_normals(output), normals, atol=1e-6)
        with pytest.raises(CloudFormatError, match=rf"^{re.escape(str(output))}: exists; predict replaces a file only "
                                                   r"when asked: give overwrite=true, or output= another file$"):
            predict(predict_cfg(input=str(cloud), output=str(output)))
        with pytest.raises(CloudFormatError, match="exists; predict replaces a file only when asked"):
            write_normals(output, points, normals)  # and where the write lands, for one that came meanwhile


def test_predict_replaces_a_users_file_only_when_asked(tmp_path):
    """issue 33: a user's float32 (500, 3) cloud .npy, an oriented .ply (x y z nx ny nz) and another
    tool's .normals read just as ablate's normals do, and predict replaced them (exit 0). Now an
    existing output is replaced only with overwrite=true: one line, exit 2, the file untouched."""
    cloud = tmp_path / "scan.xyz"
    np.savetxt(cloud, np.random.default_rng(0).normal(size=(500, 3)))
    points = np.random.default_rng(1).normal(size=(500, 3)).astype(np.float32)
    users = {"cloud.npy": lambda p: np.save(p, points),
             "oriented.ply": lambda p: write_normals(p, points, points),
             "other_tool.normals": lambda p: np.savetxt(p, points / np.linalg.norm(points, axis=1, keepdims=True))}
    for name, make in users.items():
        make(tmp_path / name)
        before = (tmp_path / name).read_bytes()
        done = command("ablate predict", "method=pca", f"input={cloud}", f"output={tmp_path / name}", cwd=tmp_path)
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
        assert last_line(done) == (f"error: {tmp_path / name}: exists; predict replaces a file only when asked: "
                                   "give overwrite=true, or output= another file")
        assert (tmp_path / name).read_bytes() == before
    done = command("ablate predict", "method=pca", f"input={cloud}", f"output={tmp_path / 'cloud.npy'}",
                   "overwrite=true", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert np.allclose(np.linalg.norm(np.load(tmp_path / "cloud.npy"), axis=1), 1.0, atol=1e-5)


def read_normals(path: Path) -> np.ndarray:
    """The normals (N, 3) of a file predict wrote."""
    if path.suffix == ".npy":
        return np.load(path)
    if path.suffix == ".normals":
        return np.loadtxt(path)
    from plyfile import PlyData

    vertex = PlyData.read(str(path))["vertex"]
    return np.stack([vertex[n] for n in ("nx", "ny", "nz")], axis=1)


def test_predict_from_a_run_whose_config_names_a_refused_target_is_one_line(tmp_path):
    """``run=`` builds the folder's components from its resolved_config.yaml: Hydra's refusal of
    ``os.system`` was six lines naming neither the folder nor the file, exit 1; now it is one line,
    before anything of the target is imported (only allowed or trusted targets are built)."""
    forged = tmp_path / "forged"
    shutil.copytree(SHIPPED, forged, ignore=shutil.ignore_patterns("*.ckpt"))
    config, marker = forged / runs.RESOLVED_CONFIG, tmp_path / "ran"
    cfg = OmegaConf.load(config)
    cfg.loss = {"_target_": "os.system", "_args_": [f"touch {marker}"]}
    OmegaConf.save(cfg, config)
    cloud = tmp_path / "c.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(300, 3)))
    done = command("ablate predict", f"run={forged}", f"input={cloud}", f"output={tmp_path / 'n.npy'}")
    assert done.returncode == 2, done.stderr[-2000:]
    (line,) = done.stderr.strip().splitlines()
    assert line == (f"error: {config}: loss._target_ is os.system, which is not ablate's and not trusted; nothing of "
                    "it was imported. If you trust that run folder's code, add trust=[os]")
    assert not marker.exists() and not (tmp_path / "n.npy").exists()


# ----------------------------------------------------------------------------- evaluate


def evaluate_cfg(overrides: list[str]):
    register_resolvers()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("evaluate", overrides=overrides)


def root_of(data: list[str]) -> Path:
    return Path(next(o.split("=", 1)[1] for o in data if o.startswith("data.root=")))


@pytest.fixture(scope="module")
def exact_results(tiny_data, tmp_path_factory) -> Path:
    """Another method's results in PCPNet's layout: the benchmark's own normals at its .pidx points."""
    root, folder = root_of(tiny_data), tmp_path_factory.mktemp("exact")
    names = {n for f in root.glob("testset_*.txt") for n in f.read_text().split()}
    for name in names:
        pidx = np.loadtxt(root / f"{name}.pidx", dtype=int)
        shutil.copy(root / f"{name}.pidx", folder)
        np.savetxt(folder / f"{name}.normals", np.loadtxt(root / f"{name}.normals")[pidx], fmt="%.6f")
    return folder


def external(tiny_data, folder: Path, runs_dir: Path, label="exact"):
    return evaluate_cfg([f"normals_dir={folder}", f"label={label}", "budget_name=smoke", "data=procedural",
                         *tiny_data, f"runs_dir={runs_dir}"])


NAME = "octahedron"


def _line(path: Path, number: int, text: str) -> None:
    lines = path.read_text().splitlines()
    lines[number - 1] = text
    path.write_text("\n".join(lines) + "\n")


BAD_FILES = {
    "truncated": (lambda d: (d / f"{NAME}.normals").write_bytes((d / f"{NAME}.normals").read_bytes()[:100]),
                  r"octahedron.normals line \d+: expected 3 numbers, got [12]$"),
    "empty": (lambda d: (d / f"{NAME}.normals").write_text(""), r"octahedron.normals: empty file"),
    "two columns": (lambda d: _line(d / f"{NAME}.normals", 3, "0.1 0.2"), r"octahedron.normals line 3: expected 3 numbers, got 2"),
    "NaN": (lambda d: _line(d / f"{NAME}.normals", 3, "nan 0 1"), r"octahedron.normals line 3: expected finite numbers"),
    "not UTF-8": (lambda d: (d / f"{NAME}.normals").write_bytes(b"0\xe9 0 1\n"), r"octahedron.normals: cannot read as text"),
    "zero normal": (lambda d: _line(d / f"{NAME}.normals", 3, "0 0 0"), r"octahedron.normals line 3: a zero normal"),
    "fewer normals": (lambda d: (d / f"{NAME}.normals").write_text(
        "".join((d / f"{NAME}.normals").read_text().splitlines(True)[:-1])), r"octahedron.normals: 49 normals for 50 points"),
    "index twice": (lambda d: _line(d / f"{NAME}.pidx", 2, (d / f"{NAME}.pidx").read_text().split()[0]),
                    r"octahedron.pidx line 2: index \d+ is listed twice"),
    "negative index": (lambda d: _line(d / f"{NAME}.pidx", 3, "-1"), r"octahedron.pidx line 3: expected an index in \[0, 3000\), got -1"),
    "index past the cloud": (lambda d: _line(d / f"{NAME}.pidx", 3, "3000"), r"octahedron.pidx line 3: expected an index in \[0, 3000\)"),
    "a folder": (lambda d: ((d / f"{NAME}.normals").unlink(), (d / f"{NAME}.normals").mkdir()),
                 r"octahedron.normals: cannot read \(Is a directory\)"),
    "a dangling link": (lambda d: ((d / f"{NAME}.normals").unlink(), (d / f"{NAME}.normals").symlink_to(d / "nowhere")),
                        r"octahedron.normals: cannot read \(No such file or directory\)"),
}


def test_exact_external_results_score_zero(tiny_data, exact_results, tmp_path):
    summary = evaluate(external(tiny_data, exact_results, tmp_path))
    assert summary.status == "complete" and summary.average["rmse"] < 0.01


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_files_in_a_normals_dir_are_refused_by_file_and_line(tiny_data, exact_results, tmp_path, case):
    folder = tmp_path / "results"
    shutil.copytree(exact_results, folder)
    spoil, message = BAD_FILES[case]
    spoil(folder)
    with pytest.raises(ConfigError, match=message):
        evaluate(external(tiny_data, folder, tmp_path / "runs"))


@pytest.mark.parametrize("label", ["nan", "1e3", "true", "123"])
def test_a_label_that_reads_as_a_number_is_refused_with_the_quoting(tiny_data, exact_results, tmp_path, label):
    """Hydra reads label=nan as a float: it was pasted into a path as one (a TypeError traceback)."""
    with pytest.raises(ConfigError, match=r"^label=.*: expected a name, not a number or a bool; quote it"):
        evaluate(external(tiny_data, exact_results, tmp_path, label=label))


@pytest.mark.slow
def test_an_evaluation_killed_or_interrupted_while_it_writes_reruns_to_the_same_result(tiny_data, exact_results, tmp_path):
    args = [f"normals_dir={exact_results}", "label=exact", "budget_name=smoke", "data=procedural", *tiny_data]
    reference = evaluate(external(tiny_data, exact_results, tmp_path / "reference"))
    for when, code in (("before:SIGINT", 130), ("after:SIGTERM", 143), ("after:SIGKILL", -signal.SIGKILL)):
        runs_dir = tmp_path / when.replace(":", "-")
        # At the 5th temporary file of an atomic write (NAME.normals of the third shape): before it
        # is made, or once it is made and not yet written. SIGTERM stops it as Ctrl-C does.
        done = signalled("tempfile:mkstemp", 5, when, "evaluate", *args, f"runs_dir={runs_dir}")
        (folder,) = [p.parent for p in runs_dir.rglob(runs.SUMMARY)]
        assert done.returncode == code, done.stderr[-2000:]
        if code == -signal.SIGKILL:
            assert runs.read_summary(folder).status == "running"
            assert leftovers(folder) != []  # killed inside the write
        else:
            assert last_line(done) == "interrupted" and runs.read_summary(folder).status == "interrupted"
        again = command("ablate evaluate", *args, f"runs_dir={runs_dir}")
        assert again.returncode == 0, again.stderr[-2000:]
        assert runs.read_summary(folder).status == "complete" and leftovers(folder) == []
        assert runs.read_summary(folder).config_hash == reference.config_hash
        assert (folder / runs.METRICS_CSV).read_bytes() == next(
            (tmp_path / "reference").rglob(runs.METRICS_CSV)).read_bytes()


# ----------------------------------------------------------------------------- run folders, reports, builds


def read_only(folder: Path, *args: str) -> list[str]:
    """The command line of ``python -m ablate ARGS`` with ``folder`` mounted read-only for it alone
    (a private mount namespace), or with its write permission taken away where chmod binds."""
    ablate = [sys.executable, "-m", "ablate", *args]
    if os.geteuid() != 0:
        folder.chmod(0o555)
        return ablate
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode:
        pytest.skip("root without a private mount namespace: nothing makes a folder read-only")
    mount = 'mount --bind "$0" "$0" && mount -o remount,ro,bind "$0" "$0" && exec "$@"'
    return ["unshare", "-m", "sh", "-c", mount, str(folder), *ablate]


# In a private mount namespace (a user namespace where not root): a small tmpfs at $0, the command
# ("$@") run with its run folder there; once its first checkpoint is whole, the disk is filled
# but for 64 KB, less than a checkpoint; the run folder is copied out to $0.after when it ends.
FULL_DISK = """
mount -t tmpfs -o size=32m tmpfs "$0" || exit 97
"$@" 2>"$0.stderr" &
pid=$!
while [ ! -s "$0/run/checkpoints/last.ckpt" ] && kill -0 $pid 2>/dev/null; do sleep 0.02; done
free=$(df -k --output=avail "$0" | tail -1)
dd if=/dev/zero of="$0/filler" bs=1k count=$((free - 64)) 2>/dev/null
wait $pid; code=$?
cp -a "$0/run" "$0.after"
exit $code
"""


@pytest.mark.slow
def test_a_full_disk_keeps_the_last_good_checkpoint_and_records_the_first_error(tiny_data, tmp_path):
    """issue 33: a full disk left a truncated last.ckpt under its final name and the summary
    `running`, its first error lost behind "No space ... summary.json"."""
    namespace = ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-rm"]
    if shutil.which("unshare") is None or subprocess.run([*namespace, "true"], capture_output=True).returncode:
        pytest.skip("no private mount namespace to mount a small filesystem in")
    disk = tmp_path / "disk"
    disk.mkdir()
    # Slowed steps (0.2 s): the disk fills during epoch 1, before its checkpoint.
    ablate = driven("ablate.model.lit:NormalEstimationModule.training_step", 0.2, "slow", "ablate", "budget=smoke",
                    "trainer.max_epochs=3", *tiny_data, f"hydra.run.dir={disk / 'run'}")
    done = subprocess.run([*namespace, "sh", "-c", FULL_DISK, str(disk), *ablate], cwd=REPO, capture_output=True,
                          text=True, timeout=300, env=child_env())
    if done.returncode == 97:
        pytest.skip("tmpfs cannot be mounted here")
    stderr = Path(f"{disk}.stderr").read_text()
    after = Path(f"{disk}.after")
    assert done.returncode == 2, stderr[-3000:]
    summary = runs.read_summary(after)
    assert summary.status == "failed" and "No space left on device" in summary.error, summary.error
    assert f"{disk / 'run' / LAST}" in summary.error  # the first error: the checkpoint's write
    assert checkpoint_epoch(after / LAST) == 0  # the last good one, whole
    assert leftovers(after) == []
    assert stderr.strip().splitlines()[-1].startswith("error: ") and "No space left on device" in stderr


@pytest.mark.slow
def test_a_read_only_run_folder_is_refused_in_one_line_and_still_read(tiny_data, exact_results, tmp_path):
    """Was Hydra's traceback ("Unable to configure handler 'file'", or its mkdir's) before anything of ablate ran."""
    archive = tmp_path / "archive"
    folder = archive / "run"
    config = ["+experiment=pca", "budget=smoke", *tiny_data]
    run(config, folder)
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}

    def in_read_only(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(read_only(archive, *args), cwd=REPO, capture_output=True, text=True, timeout=300, env=child_env())

    tries = {"its own folder": ([*config, f"hydra.run.dir={folder}"], f"hydra.run.dir={folder}: {folder}"),
             "a new folder in it": ([*config, "seed=1", f"hydra.run.dir={archive / 'new' / 'run'}"],
                                    f"hydra.run.dir={archive / 'new' / 'run'}: {archive}"),
             "a sweep into it": (["-m", *config, "neighbors=12,14", f"hydra.sweep.dir={archive / 'sweep'}"],
                                 f"hydra.sweep.dir={archive / 'sweep'}: {archive}")}
    for args, named in tries.values():
        done = in_read_only(*args)
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
        assert last_line(done).startswith(f"error: {named} is not a folder ablate can write in; give ")
    evaluated = in_read_only("evaluate", f"normals_dir={exact_results}", "label=exact", "budget_name=smoke",
                             "data=procedural", *tiny_data, f"runs_dir={archive}")
    assert evaluated.returncode == 2, evaluated.stderr[-2000:]
    assert last_line(evaluated).startswith("error: ") and "cannot write in this run folder (" in last_line(evaluated)
    shown = in_read_only("runs", "show", str(folder))
    assert shown.returncode == 0 and "Average" in shown.stdout, shown.stderr[-2000:]
    archive.chmod(0o755)
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in archive.iterdir()) == ["run"]


def test_runs_evaluations_and_reports_stay_out_of_benchmark_and_mesh_folders(tiny_data, exact_results, tmp_path, capsys):
    """A run (hydra.run.dir, a sweep's hydra.sweep.dir), an evaluation (runs_dir) and a report
    (--out) were written among a benchmark's files; --out an existing file was "[Errno 17] File exists"."""
    root = root_of(tiny_data)
    before = sorted(p.name for p in root.iterdir())
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "tet.off").write_text(TET_OFF)
    config = ["+experiment=pca", "budget=smoke", *tiny_data]
    tries = [([*config, f"hydra.run.dir={root}"], f"hydra.run.dir={root}: the benchmark folder {root} itself, whose "
              "files are inputs and ground truth; give hydra.run.dir a folder outside it"),
             (["-m", *config, f"hydra.sweep.dir={root / 'sweep'}"],
              f"hydra.sweep.dir={root / 'sweep'}: inside the benchmark folder {root}, whose files are inputs"),
             ([*config, f"hydra.run.dir={meshes / 'run'}"], f"hydra.run.dir={meshes / 'run'}: inside the mesh folder {meshes}")]
    for (_, line), done in zip(tries, commands("ablate", [args for args, _ in tries])):
        assert done.returncode == 2 and last_line(done).startswith(f"error: {line}"), done.stderr[-2000:]
    with pytest.raises(ConfigError, match=rf"^runs_dir={root}: the evaluation's folder {root}/procedural/smoke/external/"
                                          rf"exact-\w+ would be inside the benchmark folder {root}, .*give runs_dir a folder outside it$"):
        evaluate(external(tiny_data, exact_results, root))
    afile = tmp_path / "afile"
    afile.write_text("")
    report = ["--runs", str(tmp_path), "--data", "procedural", "--budget", "smoke", "--table", "table1", "--out"]
    for out, line in ((root, f"--out {root}: the benchmark folder {root} itself, whose files are inputs and ground truth; "
                             "give --out a folder outside it"),
                      (afile, f"--out {afile}: {afile} is not a folder ablate can write in; give --out a folder for the "
                              "report's files (made if missing)"),
                      (meshes / "report", f"--out {meshes / 'report'}: inside the mesh folder {meshes}")):
        assert report_main([*report, str(out)]) == 2
        assert capsys.readouterr().err.strip().splitlines()[-1].startswith(f"error: {line}")
    assert sorted(p.name for p in root.iterdir()) == before
    assert sorted(p.name for p in meshes.iterdir()) == ["tet.off"] and afile.read_text() == ""


@pytest.mark.slow
def test_a_report_while_a_sweep_writes_uses_finished_runs_only(tiny_data, tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "+experiment=jet", "neighbors=12,14", "budget=smoke", *tiny_data, f"hydra.sweep.dir={sweep}"]
    # Each result file written takes 1 s longer: a run spends seconds between claim and complete, longer
    # than a report takes on a loaded machine (at 0.1 s a loaded CI run never met a run being written).
    writer = subprocess.Popen(driven("ablate.data.pcpnet:write_table", 1.0, "slow", "ablate", *args), cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=child_env())
    seen = set()
    try:
        while writer.poll() is None:
            if sweep.exists():
                report = build_report(sweep, tmp_path / "report", data="procedural", budget="smoke", tables=["table1"])
                statuses = {line.split(": ")[1] for line in report.failed}
                seen |= statuses | ({"complete"} if report.runs > len(report.failed) else set())
                assert statuses <= {"running", "no summary"} and report.malformed == 0, report.failed
                assert all(runs.read_summary(sweep / d).complete for d in report.tables[0].used["run_dir"])
            time.sleep(0.2)
    finally:
        writer.kill() if writer.poll() is None else None
        stderr = writer.communicate()[1]
    assert writer.returncode == 0, stderr[-2000:]
    assert "running" in seen or "no summary" in seen  # it did meet a run being written
    final = build_report(sweep, tmp_path / "report", data="procedural", budget="smoke", tables=["table1"])
    assert final.failed == [] and final.runs == 2


@pytest.mark.slow
def test_a_report_killed_or_interrupted_leaves_whole_files(tiny_data, tmp_path):
    for n in (12, 14):
        run(["+experiment=jet", f"neighbors={n}", "budget=smoke", *tiny_data], tmp_path / "runs" / f"jet{n}")
    report = ["report", "--runs", str(tmp_path / "runs"), "--data", "procedural", "--budget", "smoke", "--table", "table1"]
    assert command("ablate", *report, "--out", str(tmp_path / "whole")).returncode == 0
    killed = signalled("ablate.core.atomic:atomic_write", 3, "after:SIGKILL", *report, "--out", str(tmp_path / "killed"))
    assert killed.returncode == -signal.SIGKILL
    # The report's manifest first (core/written.py), then two of its files.
    written = sorted(p.name for p in (tmp_path / "killed").iterdir() if p.name != MANIFEST)
    assert len(written) == 2 and "README.md" not in written and leftovers(tmp_path / "killed") == []

    def whole(text: str) -> str:  # but for the time it was made
        return re.sub(r"\d{4}-\d\d-\d\dT[\d:+]+", "TIME", text)

    for name in written:
        assert whole((tmp_path / "killed" / name).read_text()) == whole((tmp_path / "whole" / name).read_text())
    # Ctrl-C before the report's own handler: while its arguments are parsed.
    stopped = signalled("ablate.cli.report:parser", 1, "before:SIGINT", *report, "--out", str(tmp_path / "stopped"))
    assert stopped.returncode == 130 and last_line(stopped) == "interrupted" and "Traceback" not in stopped.stderr


def test_a_benchmark_build_interrupted_or_terminated_resumes_to_a_clean_build(tmp_path):
    params = ["data.n_points=1500", "data.n_eval=40"]
    clean = build_procedural(*params, f"data.root={tmp_path / 'clean'}")
    for when, code in (("before:SIGINT", 130), ("after:SIGTERM", 143)):
        folder = tmp_path / when.replace(":", "-")
        # The 8th temporary file: the third cloud's .normals, made but not yet written.
        done = signalled("tempfile:mkstemp", 8, when, "build", *params, "data.progress=false", f"data.root={folder}")
        assert done.returncode == code, done.stderr[-2000:]
        # SIGTERM stops it as Ctrl-C does (issue 33: it was killed on the spot). Signalled as mkstemp
        # returns, before the write's cleanup is armed: the rebuild removes that temporary file.
        assert last_line(done) == "interrupted"
        assert not (folder / MARKER).exists()
        assert build_procedural(*params, f"data.root={folder}") == folder
        files = sorted(p.name for p in folder.iterdir())
        assert files == sorted(p.name for p in clean.iterdir())
        assert all((folder / n).read_bytes() == (clean / n).read_bytes() for n in files if n != MARKER)


# ----------------------------------------------------------------------------- settings that cannot work


@pytest.mark.parametrize(("override", "message"), [
    # A "true" half or double precision casts the networks, not the geometry: a dtype error deep in torch.
    ("+trainer.precision=16-true", r"^trainer.precision='16-true': expected bf16-mixed or \(on a GPU\) 16-mixed"),
    ("+trainer.precision=64", r"^trainer.precision=64: expected bf16-mixed"),
    ("+trainer.precision=abc", r"^trainer.precision='abc': expected bf16-mixed"),
    # One computation under two or four identities.
    ("+trainer.precision=bf16", r"^trainer.precision='bf16': write bf16-mixed, Lightning's name for the same"),
    ("+trainer.precision=16", r"^trainer.precision=16: write 16-mixed"),
    ("+trainer.precision=32-true", r"^trainer.precision='32-true': float32 is the default; leave trainer.precision out"),
    ("+trainer.precision=null", r"^trainer.precision=None: float32 is the default"),
    pytest.param("+trainer.precision=16-mixed", r"^trainer.precision=16-mixed: float16 needs a GPU",
                 marks=pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU runs float16")),
    ("datamodule.device=meta", r"^datamodule.device=meta: patches are made on cpu or cuda"),
    ("datamodule.device=mps", r"^datamodule.device=mps: patches are made on cpu or cuda"),
    ("datamodule.device=''", r"^datamodule.device='': expected null, auto or a torch device"),
    ("trainer.devices=0", r"^trainer settings \(.*trainer.devices=0;.*\): `Trainer\(devices=0\)` value is not a valid"),
    ("trainer.accelerator=abc", r"^trainer settings \(.*trainer.accelerator='abc'.*invalid accelerator name"),
    ("+trainer.strategy=nonsense", r"^trainer.strategy='nonsense': expected ddp \(one process per device"),
    # Trained in spawned processes, then "training took no optimizer step" (false) in the one that writes the folder.
    ("+trainer.strategy=ddp_spawn trainer.devices=2 trainer.accelerator=cpu",
     r"^trainer.strategy='ddp_spawn': expected ddp \(one process per device, each started by running this command "
     r"again\) or auto \(the default\); give \+trainer.strategy=ddp or leave it out$"),
    # Waited without a word for a second node that nothing would start.
    ("+trainer.strategy=ddp +trainer.num_nodes=2 trainer.accelerator=cpu",
     r"^trainer.num_nodes=2: no other node can join this one \(MASTER_PORT is not set, and no SLURM or torchrun job "
     r"starts them\); set MASTER_ADDR .* on one machine leave trainer.num_nodes out$"),
    ("trainer.devices=1000", r"^trainer.devices=1000: the 4 training batches per epoch do not give each of 1000"),
    # Grew to 22.9 GB until the kernel killed it, the summary left `running` (issue 33).
    ("datamodule.patches_per_shape=1000000000000", r"^datamodule.patches_per_shape=1,000,000,000,000: an epoch's draw "
     r"of that many patches from each of 8 training clouds would need about 5.12e\+05 GB of memory, more than the .* GB "
     r"available; give datamodule.patches_per_shape <= [\d,]+$"),
])
def test_training_settings_that_cannot_work_are_one_line_naming_the_key(tiny_data, tmp_path, monkeypatch, override, message):
    for name in ("MASTER_PORT", "SLURM_NTASKS", "LOCAL_WORLD_SIZE"):  # no launcher of other nodes (Lightning's detection)
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(ConfigError, match=message):
        run(["budget=smoke", *tiny_data, *override.split()], tmp_path)
    if "num_nodes" in override:  # refused by the trainer once the run began: recorded, one line
        assert runs.read_summary(tmp_path).status == "failed"
    elif "strategy" in override:  # refused by the config's checks, before the folder was claimed
        assert not (tmp_path / runs.SUMMARY).exists()


def test_a_benchmark_too_large_for_memory_is_refused_before_it_is_built(tmp_path):
    """issue 33: data.n_points=1e8 built without bound (each cloud is sampled in memory)."""
    with pytest.raises(BenchmarkConfigError, match=r"^data.n_points=1,000,000,000,000: building a cloud of that many "
                                                   r"points would need about 2e\+05 GB of memory, more than the "):
        build_procedural("data.n_points=1000000000000", "data.n_eval=40", f"data.root={tmp_path / 'b'}")
    assert not (tmp_path / "b").exists()


def test_compile_accepts_only_true_or_false_on_a_classic_run_too(tiny_data, tmp_path):
    """A classic run has no network to compile, but compile=maybe is still a typo, never accepted."""
    with pytest.raises(ConfigError, match=r"^compile='maybe': expected true \(torch.compile the backbone\) or false"):
        run(["+experiment=pca", "budget=smoke", "compile=maybe", *tiny_data], tmp_path)


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_joblib_launcher") is None
                    or importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is None,
                    reason='the launcher plugins are not installed (pip install "ablate[launchers]")')
def test_launcher_settings_that_would_end_in_a_traceback_are_one_line(tiny_data, tmp_path):
    cases = [(["hydra/launcher=parallel", "hydra.launcher.n_jobs=0"], "hydra.launcher.n_jobs=0: expected 1 to 1024 runs at once"),
             (["hydra/launcher=parallel", "hydra.launcher.n_jobs=abc"], "hydra.launcher.n_jobs='abc': expected an integer"),
             (["hydra/launcher=parallel", "hydra.launcher.n_jobs=1000000"], "hydra.launcher.n_jobs=1000000: expected 1 to 1024"),
             # joblib's "all CPUs but one", which the notes do not offer; a backend joblib ignored, or threads.
             (["hydra/launcher=parallel", "hydra.launcher.n_jobs=-2"], "hydra.launcher.n_jobs=-2: expected 1 to 1024"),
             (["hydra/launcher=parallel", "hydra.launcher.backend=foo"], "hydra.launcher.backend='foo': expected null or loky"),
             (["hydra/launcher=parallel", "hydra.launcher.prefer=threads"], "hydra.launcher.prefer='threads': expected processes"),
             (["hydra/launcher=local", "hydra.launcher.timeout_min=0"], "hydra.launcher.timeout_min=0: expected an integer >= 1"),
             (["hydra/launcher=local", "hydra.launcher.mem_gb=-3"], "hydra.launcher.mem_gb=-3: expected a number"),
             # Each job's second task was the same run again, turned away by its lock in a log nobody reads.
             (["hydra/launcher=local", "hydra.launcher.tasks_per_node=2"],
              "hydra.launcher.tasks_per_node=2: that many processes of each run are only a multi-device run's")]
    if shutil.which("sbatch") is None:
        cases.append((["hydra/launcher=slurm"], "hydra/launcher=slurm: no SLURM on this machine (sbatch not found)"))
    done = commands("ablate", [["-m", "+experiment=jet", "neighbors=12,14", "budget=smoke", *tiny_data, *overrides,
                                f"hydra.sweep.dir={tmp_path / str(i)}"] for i, (overrides, _) in enumerate(cases)])
    for (overrides, message), result in zip(cases, done):
        assert result.returncode == 1 and "Traceback" not in result.stderr, (overrides, result.stderr[-2000:])
        assert any(line.startswith(message) for line in result.stderr.splitlines()), (overrides, result.stderr[-2000:])
    assert not list(tmp_path.rglob(runs.SUMMARY))


# ----------------------------------------------------------------------------- training stopped by a signal


def assert_recorded_interrupted(done: subprocess.CompletedProcess, code: int, folder: Path) -> None:
    """A training stopped by a signal: its exit status, its last line, its run recorded interrupted."""
    assert done.returncode == code, done.stderr[-2000:]
    assert last_line(done) == f"interrupted: {folder} is recorded as interrupted; run the same command to resume"
    assert runs.read_summary(folder).status == "interrupted"


def resumed_to_complete(config: list[str], folder: Path) -> str:
    """The same command again, in ``folder``: it ends complete; its run.log."""
    again = command("ablate", *config, f"hydra.run.dir={folder}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert runs.read_summary(folder).status == "complete"
    return (folder / "run.log").read_text()


@pytest.mark.slow
def test_training_stopped_by_ctrl_c_or_sigterm_says_so_and_resumes(tiny_data, tmp_path):
    """Lightning ends a fit on Ctrl-C with exit status 1 and on SIGTERM with 0, printing nothing:
    a script took a killed run for a finished one."""
    config = ["budget=smoke", "trainer.max_epochs=3", *tiny_data]
    for sent, code in (("SIGINT", 130), ("SIGTERM", 143)):
        folder = tmp_path / sent
        # Right after the first checkpoint is committed: in epoch 1 of 0-2.
        done = signalled("ablate.runs.checkpoints:AtomicCheckpointIO.save_checkpoint", 1, f"after:{sent}", *config,
                         f"hydra.run.dir={folder}")
        assert_recorded_interrupted(done, code, folder)
    assert "resuming" in resumed_to_complete(config, tmp_path / "SIGTERM")


@pytest.mark.slow
def test_sigterm_in_the_test_evaluation_stops_it_and_the_run_resumes(tiny_data, tmp_path):
    """Lightning's prediction loop never looks at the SIGTERM its handler notes: a training's test
    evaluation ran on to its end and recorded the run complete, whatever the signal."""
    config = ["budget=smoke", *tiny_data]
    folder = tmp_path / "run"
    done = signalled("ablate.model.lit:NormalEstimationModule.predict_step", 1, "after:SIGTERM", *config,
                     f"hydra.run.dir={folder}")
    assert_recorded_interrupted(done, 143, folder)
    resumed_to_complete(config, folder)


@pytest.mark.slow
def test_training_hung_up_is_recorded_interrupted_and_resumes(tiny_data, tmp_path):
    """SIGHUP (a closed terminal) ended a training silently with its summary left `running`: it is
    taken as SIGTERM, and exits 129. The resume loads the checkpoint weights only (trainer.fit)."""
    config = ["budget=smoke", "trainer.max_epochs=2", *tiny_data]
    folder = tmp_path / "hup"
    done = signalled("ablate.runs.checkpoints:AtomicCheckpointIO.save_checkpoint", 1, "after:SIGHUP", *config,
                     f"hydra.run.dir={folder}")
    assert_recorded_interrupted(done, 129, folder)
    assert "resuming" in resumed_to_complete(config, folder)


def test_a_sweep_stopped_by_sigterm_stops_and_says_so(tiny_data, tmp_path):
    sweep = tmp_path / "sweep"
    done = signalled("ablate.runs.checkpoints:AtomicCheckpointIO.save_checkpoint", 1, "after:SIGTERM", "-m", "seed=0,1",
                     "budget=smoke", *tiny_data, f"hydra.sweep.dir={sweep}")
    assert done.returncode == 143 and last_line(done) == "interrupted", done.stderr[-2000:]
    assert [runs.read_summary(p.parent).status for p in sweep.rglob(runs.SUMMARY)] == ["interrupted"]  # seed 1 never began


def sweep_workers(parent: int) -> list[int]:
    """The worker processes joblib started for the sweep process ``parent``."""
    return [int(pid) for pid in subprocess.run(["pgrep", "-P", str(parent), "-f", "popen_loky_posix"],
                                               capture_output=True, text=True).stdout.split()]


def running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_joblib_launcher") is None,
                    reason='the joblib launcher is not installed (pip install "ablate[launchers]")')
@pytest.mark.parametrize(("sent", "code"), [("SIGINT", 130), ("SIGTERM", 143), ("SIGHUP", 129), ("SIGKILL", -9)])
def test_a_parallel_sweep_stopped_by_a_signal_leaves_no_worker_and_every_run_recorded(tiny_data, tmp_path, sent, code):
    """issue 33: joblib's workers trained on after their sweep was stopped by SIGTERM or killed, and
    on Ctrl-C they were killed before they recorded their runs (left `running`). Now the sweep
    passes the signal on to its workers and waits until each has recorded its run; a worker whose
    sweep was killed stops itself. Ctrl-C at a terminal reaches the whole process group."""
    sweep = tmp_path / "sweep"
    args = ["-m", "hydra/launcher=parallel", "hydra.launcher.n_jobs=2", "seed=0,1", "budget=smoke",
            "trainer.max_epochs=40", *tiny_data, f"hydra.sweep.dir={sweep}"]
    parent = subprocess.Popen([sys.executable, "-m", "ablate", *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, env=child_env(), start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while sum("epoch 2/" in p.read_text() for p in sweep.rglob("run.log")) < 2:  # both runs in their fit
            assert parent.poll() is None and time.monotonic() < deadline, "the sweep ended before it was signalled"
            time.sleep(0.05)
        workers = sweep_workers(parent.pid)
        assert len(workers) == 2
        os.killpg(parent.pid, signal.SIGINT) if sent == "SIGINT" else os.kill(parent.pid, getattr(signal, sent))
        stderr = parent.communicate(timeout=300)[1]
    finally:
        parent.kill() if parent.poll() is None else None
    assert parent.returncode == code, stderr[-3000:]
    if sent != "SIGKILL":
        assert stderr.strip().splitlines()[-1] == (
            "interrupted: the sweep stopped its worker processes, each run begun is recorded as interrupted "
            "(or complete); run the same command to resume"), stderr[-3000:]
    deadline = time.monotonic() + 120  # a killed sweep's workers see it gone within a second, then record
    while any(running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(running(pid) for pid in workers)
    assert sorted(runs.read_summary(p.parent).status for p in sweep.rglob(runs.SUMMARY)) == ["interrupted"] * 2
    if sent == "SIGTERM":
        again = command("ablate", *args)
        assert again.returncode == 0, again.stderr[-2000:]
        folders = [p.parent for p in sweep.rglob(runs.SUMMARY)]
        assert all("resuming" in (f / "run.log").read_text() for f in folders)
        assert [runs.read_summary(f).status for f in folders] == ["complete"] * 2


@pytest.mark.slow
def test_ddp_stopped_by_ctrl_c_or_a_dead_rank_resumes_through_the_console_script(small_data, tmp_path):
    """Ctrl-C to rank 0: 130, rank 1 ended by Lightning. Rank 1 killed: rank 0 fails naming what
    happened and the way on (it was gloo's "Connection closed by peer" alone). The `ablate` console
    script then resumes it: Lightning starts rank 1 by running sys.argv[0] again, which was the
    bare name "ablate", so rank 1 never started and rank 0 was killed (exit 137)."""
    script = shutil.which("ablate")
    if script is None:
        pytest.skip("the ablate console script is not installed")
    folder = tmp_path / "ddp"
    args = ["budget=smoke", "trainer.max_epochs=4", "datamodule.patches_per_shape=16", "datamodule.eval_points=40",
            *small_data, "+trainer.strategy=ddp", "trainer.devices=2", "trainer.accelerator=cpu", f"hydra.run.dir={folder}"]
    stopped = signalled("ablate.runs.checkpoints:AtomicCheckpointIO.save_checkpoint", 1, "after:SIGINT", *args, cwd=tmp_path)
    assert stopped.returncode == 130, stopped.stderr[-3000:]
    assert runs.read_summary(folder).status == "interrupted"

    # Resumed with slow steps (0.3 s each); once epoch 1 is saved, rank 1 is killed in epoch 2.
    rank0 = subprocess.Popen(driven("ablate.model.lit:NormalEstimationModule.training_step", 0.3, "slow", "ablate", *args),
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=child_env())
    try:
        deadline = time.monotonic() + 300
        while (checkpoint_epoch(folder / LAST) or 0) < 1:
            assert rank0.poll() is None and time.monotonic() < deadline, "the run ended before rank 1 was killed"
            time.sleep(0.05)
        (rank1,) = subprocess.run(["pgrep", "-P", str(rank0.pid)], capture_output=True, text=True).stdout.split()
        os.kill(int(rank1), signal.SIGKILL)
        stderr = rank0.communicate(timeout=300)[1]
    finally:
        rank0.kill() if rank0.poll() is None else None
    assert rank0.returncode == 2, stderr[-3000:]
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("error: another process of this 2-process run stopped (") and line.endswith(
        f"its log is {folder}/train_ddp_process_N.log; the same command resumes from the last checkpoint")
    assert runs.read_summary(folder).status == "failed"

    again = subprocess.run([script, *args], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=child_env())
    assert again.returncode == 0, again.stderr[-3000:]
    assert (folder / "run.log").read_text().count("resuming") == 2  # after the Ctrl-C, after the dead rank
    assert runs.read_summary(folder).status == "complete" and (folder / "train_ddp_process_1.log").is_file()
