"""Run folders: atomic writes, completeness, one writer at a time."""

import hashlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from ablate import runs
from ablate.core.atomic import atomic_write_text


def test_atomic_write_leaves_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    atomic_write_text(target, "complete")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)  # used by ablate.core.atomic
    with pytest.raises(OSError):
        atomic_write_text(target, "half")
    assert target.read_text() == "complete"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temp file left behind


def test_written_files_honour_the_umask(tmp_path):
    # A fresh interpreter; the umask is set after the import: the writer reads it when it writes.
    code = ("import os, pathlib; from ablate.core.atomic import atomic_write_text; os.umask({mask});"
            f"atomic_write_text(pathlib.Path({str(tmp_path)!r}) / 'f{{mask}}', 'x'); assert os.umask(0) == {{mask}}")
    for mask, mode in ((0o022, 0o644), (0o077, 0o600)):
        subprocess.run([sys.executable, "-c", code.format(mask=mask)], check=True)
        assert (tmp_path / f"f{mask}").stat().st_mode & 0o777 == mode


def complete_run(run_dir, identity="abc"):
    per_shape = pd.DataFrame({"split": ["None", "None", "0.006"], "shape": ["a", "b", "a_n"],
                              "rmse": [1.0, 2.0, 3.0], "pgp5_percent": [100.0, 50.0, 20.0], "pgp10_percent": [100.0, 100.0, 50.0],
                              "n_points": [10, 10, 10]})
    folder = runs.RunFolder(run_dir)
    run_dir.mkdir(exist_ok=True)
    metrics = folder.write_metrics(per_shape)
    folder.write_summary(runs.Summary(status="complete", config_hash=identity, identity={}, settings={}, metrics=metrics))


def test_is_complete_needs_status_identity_and_the_metrics_as_written(tmp_path):
    assert not runs.is_complete(tmp_path, "abc")
    runs.write_summary(tmp_path, runs.Summary(status="running", config_hash="abc", identity={}, settings={}))
    assert not runs.is_complete(tmp_path, "abc")
    complete_run(tmp_path)
    assert runs.is_complete(tmp_path, "abc")
    assert not runs.is_complete(tmp_path, "other")
    metrics = tmp_path / runs.METRICS_CSV
    data = metrics.read_bytes()
    metrics.write_bytes(data[: len(data) - 12])  # truncated: still parses, one row short
    assert not runs.is_complete(tmp_path, "abc")
    with pytest.raises(runs.RunFolderError, match=r"metrics.csv: not the file the run wrote"):
        runs.read_metrics(tmp_path, runs.read_summary(tmp_path))
    metrics.write_bytes(data)
    (tmp_path / runs.SUMMARY).write_text("{truncated")
    assert not runs.is_complete(tmp_path, "abc")


def test_bad_metric_values_name_the_line():
    frame = pd.DataFrame({"split": ["None", "None"], "shape": ["a", "b"], "rmse": ["1.5", "abc"],
                          "pgp5_percent": [100, 100], "pgp10_percent": [100, 100], "n_points": [3, 3]})
    with pytest.raises(runs.RunFolderError, match=r"^m.csv line 3: rmse='abc' is not a valid number$"):
        runs.check_metrics(frame, "m.csv")
    frame["rmse"] = ["1.5", "2"]
    frame["n_points"] = [3, 0]
    with pytest.raises(runs.RunFolderError, match=r"line 3: n_points='0' is not"):
        runs.check_metrics(frame, "m.csv")


def test_a_second_process_is_refused_and_a_dead_ones_lock_does_not_block(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from ablate.runs import RunFolder\n"
         f"with RunFolder({str(tmp_path)!r}):\n    print('locked', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(runs.RunFolderError, match=rf"^{tmp_path} is in use by pid {holder.pid} on "):
            with runs.RunFolder(tmp_path):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with runs.RunFolder(tmp_path) as folder:  # the kernel dropped the dead process's lock
        assert f"pid {os.getpid()} " in (tmp_path / runs.OWNER).read_text()
        assert folder.claim("abc", force=False) == "new"


def test_claim_refuses_another_config_and_an_unreadable_summary(tmp_path):
    complete_run(tmp_path, "abc")
    with runs.RunFolder(tmp_path) as folder:
        assert folder.claim("abc", force=False) == "complete"
        for force in (False, True):
            with pytest.raises(runs.RunFolderError, match="holds another configuration's run"):
                folder.claim("xyz", force=force)
        # A newer ablate's run (issue 33: the message advised deleting it): upgrade, or another folder.
        newer = {**json.loads((tmp_path / runs.SUMMARY).read_text()), "schema": runs.SCHEMA_VERSION + 1}
        atomic_write_text(tmp_path / runs.SUMMARY, json.dumps(newer))
        for force in (False, True):
            with pytest.raises(runs.RunFolderError) as refused:
                folder.claim("abc", force=force)
            assert str(refused.value) == (f"{tmp_path / runs.SUMMARY}: schema {runs.SCHEMA_VERSION + 1}: this ablate reads "
                                          f"1 to {runs.SCHEMA_VERSION}; upgrade "
                                          "ablate to read it, or give this run another folder (hydra.run.dir=...)")
        atomic_write_text(tmp_path / runs.SUMMARY, "{")
        with pytest.raises(runs.RunFolderError, match=r"summary.json: unreadable"):
            folder.claim("abc", force=False)
    assert (tmp_path / runs.METRICS_CSV).exists()  # nothing was removed by the refusals


@pytest.mark.parametrize("error, status", [(KeyboardInterrupt(), "interrupted"), (SystemExit(1), "interrupted"),
                                           (ValueError("bad"), "failed")])
def test_ctrl_c_is_recorded_as_interrupted_not_failed(tmp_path, error, status):
    with runs.RunFolder(tmp_path) as folder:
        folder.record_failure(runs.Summary(status="running", config_hash="abc", identity={}, settings={}), error)
    summary = runs.read_summary(tmp_path)
    assert summary.status == status
    assert (tmp_path / runs.ERROR).exists() == (status == "failed")
    with runs.RunFolder(tmp_path) as folder:
        assert folder.claim("abc", force=False) == "resume"  # the same command picks it up again


def test_importing_ablate_changes_nothing_global():
    """A library user's import of every module leaves the environment, the resolvers, the umask and
    torch's thread count as they were."""
    code = """
import os, importlib, pkgutil, torch
import lightning.pytorch, torch._inductor.config  # their own import-time settings are theirs
from omegaconf import OmegaConf
env, mask, threads = dict(os.environ), os.umask(0o027), torch.get_num_threads()
import ablate
for info in pkgutil.walk_packages(ablate.__path__, "ablate."):
    if not info.name.endswith("__main__"):
        importlib.import_module(info.name)
assert dict(os.environ) == env, set(os.environ.items()) ^ set(env.items())
assert not any(OmegaConf.has_resolver(name) for name in ("plus", "times", "run_id"))
assert os.umask(0) == 0o027 and torch.get_num_threads() == threads
"""
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_summary_of_schema_1_reads_and_an_unknown_schema_is_refused(tmp_path):
    """Summaries written before the schema had a version (the shipped model's, before PGP was
    named for its unit) read as version 1, their provenance unknown but their commit's; a newer
    schema is refused by name."""
    data = json.loads((Path(runs.__file__).parents[1] / "shipped" / "full-cpu" / runs.SUMMARY).read_text())
    (tmp_path / runs.SUMMARY).write_text(json.dumps({k: v for k, v in data.items() if k != "schema"}))
    unversioned = runs.load_summary(tmp_path)
    assert unversioned.schema == 1 and unversioned.provenance is None and unversioned.dirty is False
    assert unversioned.complete
    (tmp_path / runs.SUMMARY).write_text(json.dumps({**data, "schema": 99}))
    with pytest.raises(ValueError, match=r"summary.json: schema 99: this ablate reads 1 to 3; upgrade ablate"):
        runs.load_summary(tmp_path)
    (tmp_path / runs.SUMMARY).write_text(json.dumps({k: v for k, v in data.items() if k != "identity"}))
    with pytest.raises(ValueError, match=r"summary.json: identity = None: expected dict"):
        runs.load_summary(tmp_path)


def test_the_machine_record_names_the_cpu_model():
    """Runs repeat in every bit only on their own kind of CPU, so the record says which it was."""
    from ablate.runs.provenance import machine

    cpuinfo = Path("/proc/cpuinfo")
    names = [line.split(":", 1)[1].strip() for line in (cpuinfo.read_text() if cpuinfo.exists() else "").splitlines()
             if line.startswith("model name")]
    if not names:
        pytest.skip("no model name in /proc/cpuinfo: it comes from platform.processor() here")
    record = machine()
    assert record["cpu"] == names[0] and record["cpus"] == os.cpu_count()


def test_provenance_names_a_dirty_tree_by_the_digest_of_its_diff(tmp_path):
    """A clean tree records its commit; an edited one '+dirty', dirty=True and the SHA-256 of
    `git diff HEAD`, which a reviewer holding the diff can check; the package versions beside."""
    import hashlib

    from ablate.runs.provenance import provenance

    def git(*args: str) -> str:
        return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=tmp_path,
                              check=True, capture_output=True, text=True).stdout

    git("init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", "code.py")
    git("commit", "-qm", "one")
    head = git("rev-parse", "HEAD").strip()
    commit, record = provenance(tmp_path)
    assert commit == head and record["dirty"] is False and record["diff_sha256"] is None
    assert set(record["versions"]) == {"python", "torch", "lightning", "hydra-core", "omegaconf", "numpy"}
    assert all(record["versions"].values())
    (tmp_path / "code.py").write_text("x = 2\n")
    commit, record = provenance(tmp_path)
    assert commit == f"{head}+dirty" and record["dirty"] is True
    assert record["diff_sha256"] == hashlib.sha256(git("diff", "HEAD", "--binary").encode()).hexdigest()


def test_a_run_written_with_pgp_as_a_fraction_reads_in_percent(tmp_path):
    """Runs and results.csv files written before PGP was named for its unit (schema 2: pgp5 and pgp10
    as fractions, to 6 decimals) read as today's: pgp5_percent and pgp10_percent, in percent, exactly
    the decimals the file holds; the run stays complete and its table cells are those it had."""
    from ablate.runs.catalogue import collect_runs, read_table
    from ablate.runs.identity import identity_hash

    run_dir = tmp_path / "runs" / "old"
    run_dir.mkdir(parents=True)
    data = b"split,shape,rmse,pgp5,pgp10,n_points\nNone,a,1.500000,0.568000,0.912000,250\nNone,b,2.500000,0.432000,1.000000,250\n"
    (run_dir / runs.METRICS_CSV).write_bytes(data)
    fractions = {"rmse": 2.0, "pgp5": 0.5, "pgp10": 0.956}
    summary = {"schema": 2, "status": "complete", "config_hash": identity_hash({}), "identity": {}, "settings": {},
               "metrics": {"sha256": hashlib.sha256(data).hexdigest(), "rows": 2, "shapes_per_split": {"None": 2},
                           "n_points": 500},
               "splits": {"None": fractions}, "average": fractions, "validation": {"rmse": 3.0, "pgp10": 0.25}}
    (run_dir / runs.SUMMARY).write_text(json.dumps(summary))
    state = runs.read_state(run_dir)
    assert state.status == "complete", state.error
    assert state.summary.schema == 2  # the version that wrote it, still said
    assert state.summary.average == {"rmse": 2.0, "pgp5_percent": 50.0, "pgp10_percent": 95.6}
    assert state.summary.validation == {"rmse": 3.0, "pgp10_percent": 25.0}
    assert state.metrics["pgp5_percent"].tolist() == [56.8, 43.2]  # not 56.79999999999999
    assert state.metrics["pgp10_percent"].tolist() == [91.2, 100.0]
    assert "pgp5" not in state.metrics.columns

    results = collect_runs(tmp_path / "runs")
    legacy = results.rename(columns={"pgp5_percent": "pgp5", "pgp10_percent": "pgp10"})
    legacy[["pgp5", "pgp10"]] /= 100
    legacy.to_csv(tmp_path / "results.csv", index=False)
    back = read_table(tmp_path / "results.csv")
    assert back["pgp5_percent"].tolist() == [56.8, 43.2] and "pgp5" not in back.columns
