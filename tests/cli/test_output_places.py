"""Where outputs may land (issue 33): every place judged after ``..`` and links are resolved, before
any folder is made; ``force`` and ``build`` touch only what ablate made. Each case once lost data."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from ablate import runs
from ablate.cli.report import main as report_main
from ablate.cli.sheet import main as sheet_main
from ablate.data.benchmark import BenchmarkConfigError
from ablate.core.config import ConfigError
from ablate.core.written import MANIFEST
from ablate.data.clouds import CloudFormatError
from ablate.pipeline.predict import predict
from ablate.runs.folder import RunFolderError
from ablate.runs.schema import JOB_LOG
from killing import killed_at
from support import build_procedural, command, predict_cfg, run


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def places(tmp_path_factory, small_data):
    """A cloud, the small benchmark and a complete classic run, with their bytes."""
    root = Path(next(o.split("=", 1)[1] for o in small_data if o.startswith("data.root=")))
    scratch = tmp_path_factory.mktemp("places")
    cloud = scratch / "inp.npy"
    np.save(cloud, np.random.default_rng(0).normal(size=(300, 3)))
    run_dir = scratch / "run"
    assert run(["+experiment=pca", "neighbors=8", "budget=smoke", *small_data], run_dir).status == "complete"
    return {"cloud": cloud, "bench": root, "run": run_dir, "scratch": scratch, "data": small_data,
            "kept": {name: _tree(path) if path.is_dir() else path.read_bytes()
                     for name, path in (("cloud", cloud), ("bench", root), ("run", run_dir))}}


def _unchanged(places) -> None:
    for name, kept in places["kept"].items():
        path = places[name]
        assert (_tree(path) if path.is_dir() else path.read_bytes()) == kept, f"{name} changed"


def _through_missing(target: Path, base: Path) -> str:
    """``target`` named from ``base`` through two folders that do not exist: ``base/nx1/nx2/../../...``."""
    return str(base / "nx1" / "nx2" / ".." / ".." / os.path.relpath(target, base))


def test_predict_judges_its_output_after_dotdot_through_missing_folders(places, tmp_path):
    cloud, missing = places["cloud"], places["scratch"] / "absent"
    cases = [
        (str(missing / ".." / cloud.name), r"is the input cloud"),
        (_through_missing(places["run"] / "normals" / "sphere_analytic.normals", tmp_path), r"inside the run folder"),
        (_through_missing(next(places["bench"].glob("*.normals")), tmp_path), r"inside the benchmark folder"),
    ]
    for output, refusal in cases:
        with pytest.raises(CloudFormatError, match=refusal):
            predict(predict_cfg(input=str(cloud), output=output))
    assert not missing.exists() and not (tmp_path / "nx1").exists()  # nothing made on the way
    _unchanged(places)


def test_a_run_folder_through_dotdot_into_a_benchmark_is_refused_even_with_force(places, tmp_path):
    result = command("ablate", "+experiment=pca", "neighbors=8", "budget=smoke", *places["data"], "force=true",
                     f"hydra.run.dir={_through_missing(places['bench'], tmp_path)}")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "the benchmark folder" in result.stderr.strip().splitlines()[-1]
    _unchanged(places)


def test_report_and_sheet_refuse_a_benchmark_or_a_run_folder_however_named(places, tmp_path, capsys):
    for out in (_through_missing(places["bench"], tmp_path), str(places["run"]), str(places["run"] / "report")):
        assert report_main(["--runs", str(places["run"].parent), "--out", out]) == 2
        assert "--out" in capsys.readouterr().err
    for out in (places["bench"] / "sheet.png", places["run"] / "sheet.png",
                Path(_through_missing(places["bench"], tmp_path)) / "sheet.png"):
        assert sheet_main([str(places["run"]), "--out", str(out)]) == 2
        assert "--out" in capsys.readouterr().err
    _unchanged(places)


def test_report_and_sheet_replace_only_what_ablate_wrote(places, tmp_path, capsys):
    """issue 33: `ablate report` wrote over a hand-written README.md and table5.md, `ablate sheet
    --out holiday.png` over an unrelated PNG. A report replaces only the files its manifest lists
    unchanged; anything else is kept and the report refused, nothing written, unless --overwrite."""
    out = tmp_path / "reports"
    out.mkdir()
    (out / "README.md").write_text("# my project\n")
    (out / "table5.md").write_text("my own table 5\n")
    report = ["--runs", str(places["run"].parent), "--out", str(out), "--table", "table1"]
    assert report_main(report) == 2
    assert capsys.readouterr().err.strip() == (
        f"error: {out / 'README.md'}: was not written by ablate, or was edited since; it is kept and nothing was "
        "written: move it away, give --out a new folder, or --overwrite to replace it")
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "table5.md"]
    (out / "README.md").unlink()
    assert report_main(report) == 0  # table5.md is not one of this report's files: kept
    assert (out / "table5.md").read_text() == "my own table 5\n"
    assert report_main([*report[:-1], "table5"]) == 2 and "table5.md: was not written by ablate" in capsys.readouterr().err
    def files(folder):  # but for the time each was built (in the provenance; the manifest's digests)
        return {name: re.sub(rb"\d{4}-\d\d-\d\dT[\d:+]+", b"TIME", data) for name, data in _tree(folder).items()
                if name != MANIFEST}

    built = files(out)
    assert report_main(report) == 0 and files(out) == built  # its own files, unchanged: replaced
    (out / "table1.md").write_text((out / "table1.md").read_text() + "a note of mine\n")
    assert report_main(report) == 2 and "table1.md: was not written by ablate, or was edited since" in capsys.readouterr().err
    assert report_main([*report, "--overwrite"]) == 0 and files(out) == built
    # Killed between two of its files: the next report, without --overwrite, finishes the same report.
    (out / "table1.md").write_text("stale")
    assert report_main([*report, "--overwrite"]) == 0
    killed_at("ablate.core.written:atomic_write_bytes", 3, "before", "report", *report)
    assert report_main(report) == 0 and files(out) == built

    holiday = tmp_path / "holiday.png"
    holiday.write_bytes(b"\x89PNG a photograph")
    assert sheet_main([str(places["run"]), "--out", str(holiday)]) == 2
    assert capsys.readouterr().err.strip() == (f"error: --out {holiday}: exists; a sheet replaces a file only when "
                                                "asked: give --overwrite, or --out another file")
    assert holiday.read_bytes() == b"\x89PNG a photograph"
    assert sheet_main([str(places["run"]), "--out", str(holiday), "--overwrite"]) == 0
    assert holiday.read_bytes().startswith(b"\x89PNG\r\n") and len(holiday.read_bytes()) > 1000


def test_a_run_log_that_is_a_link_is_never_written_through(places, tmp_path):
    """issue 33: run.log a link to a file outside plus force=true appended the whole log there, and
    Hydra created the target of a dangling run.log link before ablate refused it. The log is now
    opened at its first line, once the folder is judged (conf/config.yaml: delay)."""
    config = ["+experiment=pca", "neighbors=8", "budget=smoke", *places["data"]]
    outside = tmp_path / "outside.txt"
    outside.write_text("mine\n")
    copy = tmp_path / "run"
    shutil.copytree(places["run"], copy)
    (copy / JOB_LOG).unlink(missing_ok=True)
    os.symlink(outside, copy / JOB_LOG)
    done = command("ablate", *config, "force=true", f"hydra.run.dir={copy}")
    assert done.returncode == 0, done.stderr[-2000:]
    assert outside.read_text() == "mine\n"
    assert not (copy / JOB_LOG).is_symlink() and "force=true: running" in (copy / JOB_LOG).read_text()
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    os.symlink(tmp_path / "made.txt", fresh / JOB_LOG)
    done = command("ablate", *config, f"hydra.run.dir={fresh}")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert done.stderr.strip().splitlines()[-1].startswith(f"error: {fresh / JOB_LOG}: a symbolic link (to ")
    assert not (tmp_path / "made.txt").exists()


def test_a_setting_out_of_range_is_refused_on_a_complete_run_too(places, tmp_path):
    """issue 33: checkpoint.every_n_train_steps=-3 was accepted on a complete run (skipped unchecked)
    and refused on a new one: the config is checked before its folder is claimed, whatever is there."""
    copy = tmp_path / "run"
    shutil.copytree(places["run"], copy)
    before = _tree(copy)
    result = command("ablate", "+experiment=pca", "neighbors=8", "budget=smoke", *places["data"],
                     "checkpoint.every_n_train_steps=-3", f"hydra.run.dir={copy}")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == (
        "error: checkpoint.every_n_train_steps=-3: expected an integer >= 1 or null (checkpoints at epoch ends only)")
    assert _tree(copy) == before


def test_force_empties_only_a_run_folder_of_this_config(places, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("three years of work")
    config = ["+experiment=pca", "neighbors=8", "budget=smoke", *places["data"]]
    for force in ("force=false", "force=true"):
        with pytest.raises(RunFolderError, match=r"holds thesis.tex, which no run of ablate wrote"):
            run([*config, force], mine)
        assert (mine / "thesis.tex").read_text() == "three years of work"
    # A run folder of this config is redone from an empty folder; one of another config is refused.
    copy = tmp_path / "run"
    shutil.copytree(places["run"], copy)
    identity = runs.read_summary(copy).config_hash
    with pytest.raises(RunFolderError, match="holds another configuration's run"):
        run(["+experiment=pca", "neighbors=9", "budget=smoke", *places["data"], "force=true"], copy)
    assert run([*config, "force=true"], copy).config_hash == identity


def test_a_build_goes_only_into_an_empty_folder_or_one_ablate_built(tmp_path):
    folder = tmp_path / "photos"
    folder.mkdir()
    (folder / "holiday.xyz").write_text("1 2 3\n")
    with pytest.raises(BenchmarkConfigError, match=r"holds holiday.xyz and no build of ablate"):
        build_procedural(f"data.root={folder}", "data.n_points=500", "data.n_eval=10")
    assert sorted(p.name for p in folder.iterdir()) == ["holiday.xyz"]


def test_names_that_name_folders_are_plain_names(places, tmp_path):
    # runs/<data.name>/<budget.name>/<name>/...: name=../../.. put the run folder outside runs/.
    result = command("ablate", "+experiment=pca", "neighbors=8", "budget=smoke", *places["data"], "name=../../../escaped",
                     cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("error: name='../../../escaped': expected a plain name")
    assert list(tmp_path.iterdir()) == [] and not (tmp_path.parents[2] / "escaped").exists()
    with pytest.raises(ConfigError, match=r"^budget.name='a/b': expected a plain name"):
        run(["+experiment=pca", "neighbors=8", "budget=smoke", *places["data"], "budget.name=a/b"], tmp_path / "run")
    # An evaluation's folder is named by the source run's recorded budget: an edited one is refused.
    edited = tmp_path / "edited"
    shutil.copytree(places["run"], edited)
    summary = json.loads((edited / runs.SUMMARY).read_text())
    summary["budget"] = "../../../../elsewhere"
    (edited / runs.SUMMARY).write_text(json.dumps(summary))
    from ablate.pipeline.evaluate import trained_source

    with pytest.raises(ConfigError, match="is no plain name"):
        trained_source(OmegaConf.create({"run": str(edited), "data": {}, "eval_points": None, "precision": "32"}))


@pytest.mark.parametrize("target", ["pandas.read_pickle", "builtins.open", "pathlib.Path.touch", "torch.save",
                                    "ablate.core.atomic.atomic_write_text"])
def test_a_run_folder_builds_only_allowed_or_trusted_targets(places, tmp_path, target):
    """A blocklist let pandas.read_pickle, builtins.open and Path.touch run from an edited config."""
    from ablate.pipeline.trained import load_run

    folder = tmp_path / "run"
    shutil.copytree(places["run"], folder)
    config = OmegaConf.load(folder / runs.RESOLVED_CONFIG)
    config.weighting._target_ = target
    OmegaConf.save(config, folder / runs.RESOLVED_CONFIG)
    module = target.rsplit(".", 1)[0]
    with pytest.raises(RunFolderError, match=rf"weighting._target_ is {target}, which is not ablate's and not "
                                             rf"trusted; nothing of it was imported. .* add trust=\[{module}\]$"):
        load_run(folder)
    with pytest.raises(Exception) as built:  # trusted: it is called, and it is no weighting
        load_run(folder, trust=(module,))
    assert "not trusted" not in str(built.value)
    assert load_run(places["run"]).module is not None  # as its run wrote it
