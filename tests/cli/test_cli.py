"""The command line as a user meets it: errors, a sweep with a failing job, the report."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest
import torch

from ablate import runs
from support import REPO, commands


def ablate(*args: str, module: str = "ablate") -> subprocess.CompletedProcess:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, "-m", *module.split(), *args], cwd=REPO, capture_output=True, text=True, env=env, timeout=600)


def test_unknown_experiment_lists_the_known_ones():
    result = ablate("+experiment=nope")
    assert result.returncode != 0
    assert "Could not find 'experiment/nope'" in result.stderr
    assert "full" in result.stderr and "topk" in result.stderr


def test_bad_jet_order_is_one_line_and_exit_2(tmp_path):
    result = ablate("+experiment=jet", "jet_order=7", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == "error: jet_order=7: the jet order must be 1, 2, 3 or 4"
    assert "Traceback" not in result.stderr
    assert not (tmp_path / runs.SUMMARY).exists()  # refused before the run folder was claimed


def test_a_setting_the_run_identity_cannot_read_is_one_line(tmp_path):
    result = ablate("learned=maybe", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == (
        "error: learned='maybe': expected true (a trained network) or false (a classic fit)")


def test_log_lines_show_once_without_lightnings_banner(small_data, tmp_path):
    result = ablate("+experiment=pca", "budget=smoke", *small_data, f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr
    log, console = (tmp_path / "run.log").read_text(), result.stdout + result.stderr
    for text in (log, console):
        assert text.count(f"Average RMSE {runs.read_summary(tmp_path).average['rmse']:.2f} deg -> {tmp_path}") == 1
        assert not [noise for noise in ("GPU available", "TPU available", "💡") if noise in text]


HELP_PAGES = {  # the command -> what its page must show (its settings, an example), what it must not
    "--help": (["predict", "evaluate", "build", "report", "runs", "sheet", "-sc install=bash"], ["input:", "backbone:"]),
    "train --help": (["backbone:", "datamodule:", "experiment:", "Examples:"], ["orient_neighbors", "normals_dir"]),
    "predict --help": (["input: ???", "chunk: 64", "orient_neighbors: 18  # ", "ablate predict method=jet"],
                       ["backbone", "budget", "datamodule", "normals_dir", "defaults:"]),
    "evaluate --help": (["normals_dir: null", "runs_dir: runs", "data=pcpnet", "ablate evaluate run="],
                        ["chunk", "backbone", "datamodule", "defaults:"]),
    "build --help": (["n_points:", "data.mesh_dir=", "ablate build data=meshes"], ["input:", "backbone", "normals_dir"]),
    "report --help": (["--from-csv", "--table", "ablate report --runs"], ["input:", "backbone"]),
    "runs --help": (["--format", "ablate runs show", "KEY=VALUE"], ["input:", "backbone"]),
    "sheet --help": (["--shapes", "--label", "ablate sheet runs/"], ["input:", "backbone"]),
}


def test_each_help_page_holds_its_own_settings_and_an_example():
    pages = commands("ablate", [command.split() for command in HELP_PAGES])
    for (command, (present, absent)), page in zip(HELP_PAGES.items(), pages):
        assert page.returncode == 0 and not page.stderr, (command, page.stderr)
        assert [text for text in present if text not in page.stdout] == [], command
        assert [text for text in absent if text in page.stdout] == [], command


def completions(*lines: str) -> list[list[str]]:
    """What `ablate -sc query=bash` offers for each command line, as Hydra's bash completion asks."""
    started = [subprocess.Popen([sys.executable, "-m", "ablate", "-sc", "query=bash"], cwd=REPO, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env={**os.environ, "COMP_LINE": line, "COMP_POINT": str(len(line))}) for line in lines]
    answers = [process.communicate(timeout=600) for process in started]
    assert [err for _, err in answers if err] == []
    return [out.split() for out, _ in answers]


def test_completion_after_a_subcommand_offers_its_own_keys():
    predict, method, evaluate, data, first, runs_options, train = completions(
        "ablate predict ", "ablate predict method=jet ch", "ablate evaluate ", "ablate evaluate data=", "ablate pr",
        "ablate runs --f", "ablate train budget=")
    assert {"input=", "output=", "run=", "method=", "chunk=", "orient="} <= set(predict)
    assert not [word for word in predict if word.startswith(("backbone", "budget", "datamodule", "normals_dir"))]
    assert "chunk=" in method
    assert {"normals_dir=", "runs_dir=", "data=", "data."} <= set(evaluate) and "chunk=" not in evaluate
    assert {"data=meshes", "data=pcpnet", "data=procedural"} <= set(data)
    assert {"predict", "evaluate", "runs"} <= set(first)
    assert "--format" in runs_options and "--runs" in runs_options
    assert {"budget=cpu", "budget=smoke"} <= set(train)


def test_help_and_classic_predict_import_no_more_than_they_need(tmp_path):
    cloud = tmp_path / "sphere.xyz"
    angles = torch.rand(400, 2, generator=torch.Generator().manual_seed(0)) * torch.tensor([3.14159, 6.28318])
    points = torch.stack([angles[:, 0].sin() * angles[:, 1].cos(), angles[:, 0].sin() * angles[:, 1].sin(),
                          angles[:, 0].cos()], dim=1)
    cloud.write_text("\n".join(" ".join(f"{x:.6f}" for x in row) for row in points.tolist()))
    # Lightning (and what only training and reports read) made unimportable: a classic predict runs.
    blocked = "import sys; sys.modules.update(dict.fromkeys(['lightning', 'torchmetrics', 'pandas', 'matplotlib'])); "
    predict = subprocess.run([sys.executable, "-c", blocked + "from ablate.cli import main; main()", "predict",
                              "method=pca", f"input={cloud}", f"output={tmp_path / 'normals.npy'}"],
                             cwd=REPO, capture_output=True, text=True, timeout=600)
    assert predict.returncode == 0, predict.stderr
    assert (tmp_path / "normals.npy").is_file()
    listing = subprocess.run([sys.executable, "-c", "import sys; from ablate.cli import main; sys.argv = ['ablate', '--help']; "
                              "main(); print(sorted({'torch', 'hydra', 'lightning'} & set(sys.modules)))"],
                             cwd=REPO, capture_output=True, text=True, timeout=600)
    assert listing.stdout.splitlines()[-1] == "[]", listing.stderr


def test_data_folder_without_split_lists(tmp_path):
    empty = tmp_path / "pcpnet"
    empty.mkdir()
    result = ablate("+experiment=pca", "data=pcpnet", f"data.root={empty}", f"hydra.run.dir={tmp_path / 'run'}")
    assert result.returncode == 2
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and str(empty) in last and "trainingset_whitenoise.txt" in last
    assert "Traceback" not in result.stderr


@pytest.mark.slow
def test_sweep_survives_a_failing_job_and_the_report_lists_it(small_data, tmp_path):
    sweep = tmp_path / "runs"
    # The second job fails once it reads the data (5001 points per patch, clouds of 4000).
    result = ablate("-m", "+experiment=jet", "jet_order=2", "neighbors=18,5000", "budget=smoke", *small_data,
                    f"hydra.sweep.dir={sweep}")
    # Every job ran; the exit status says that one did not finish, and a line says which.
    assert result.returncode == 1, result.stderr
    # Folder names: the readable part, then the identity hash.
    statuses = {p.parent: runs.read_summary(p.parent).status for p in sweep.rglob(runs.SUMMARY)}
    assert {folder.name.rsplit("-", 1)[0]: status for folder, status in statuses.items()} == {"n18-o2": "complete", "n5000-o2": "failed"}
    failed = next(folder for folder, status in statuses.items() if status == "failed")
    # The line names the failed run's folder, not the working directory.
    assert f"1 of 2 runs of the sweep did not finish ({failed}); " in result.stderr

    report = ablate("--runs", str(sweep), "--out", str(tmp_path / "reports"), "--table", "table1", module="ablate report")
    assert report.returncode == 0, report.stderr
    readme = (tmp_path / "reports" / "README.md").read_text()
    assert "n5000-o2" in readme and "larger than the smallest cloud" in readme


@pytest.mark.slow
def test_smoke_table_sweep_fills_every_cell_of_its_report(small_data, tmp_path):
    sweep = tmp_path / "runs"
    result = ablate("-m", "+table=table3", "table.seeds=[0]", "budget=smoke", *small_data, f"hydra.sweep.dir={sweep}")
    assert result.returncode == 0, result.stderr
    assert len(list(sweep.rglob(runs.SUMMARY))) == 8

    out = tmp_path / "reports"
    report = ablate("--runs", str(sweep), "--out", str(out), "--table", "table3", module="ablate report")
    assert report.returncode == 0, report.stderr
    cells = pd.read_csv(out / "table3.csv", keep_default_na=False, na_values=[""])
    ours = cells[cells["source"] == "ours"]
    # 8 columns x 7 rows (six splits and Average) x 3 metrics, every one with a value.
    assert len(ours) == 8 * 7 * 3 and ours["mean"].notna().all()

    # A second sweep finds every run complete and trains nothing.
    again = ablate("-m", "+table=table3", "table.seeds=[0]", "budget=smoke", *small_data, f"hydra.sweep.dir={sweep}")
    assert again.returncode == 0
    assert again.stdout.count("is complete") + again.stderr.count("is complete") == 8


def test_a_table_column_that_cannot_compose_is_named_by_the_sweep_and_the_report(tmp_path):
    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "typo.yaml").write_text(
        "# @package _global_\n"
        "table:\n  title: typo\n  seeds: [0]\n  columns:\n    - {label: mine, overrides: [+experiment=baselin]}\n")
    sweep = ablate("-m", "+table=typo", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", f"hydra.sweep.dir={tmp_path / 'runs'}")
    assert sweep.returncode == 1 and "Traceback" not in sweep.stderr
    assert sweep.stderr.splitlines()[0] == "table column 'mine' (+experiment=baselin): In 'config': Could not find 'experiment/baselin'"
    assert not (tmp_path / "runs").exists()  # refused before any job
    clash = ablate("-m", "+table=table1", "k=10", f"hydra.sweep.dir={tmp_path / 'runs'}")
    assert clash.stderr.splitlines()[0] == "k is set by the table's column 'Ours 256'; remove it from the command line"
    (tmp_path / "empty").mkdir()
    report = ablate("--runs", str(tmp_path / "empty"), "--out", str(tmp_path / "out"), "--config-dir", str(tmp_path / "conf"),
                    "--table", "typo", module="ablate report")
    assert report.returncode == 2
    assert report.stderr.strip() == ("error: table/typo.yaml: column 'mine': overrides data=procedural budget=cpu "
                                     "+experiment=baselin: In 'config': Could not find 'experiment/baselin'")


def test_a_table_sweep_with_a_failed_run_says_so_and_exits_1(small_data, tmp_path):
    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "half.yaml").write_text(
        "# @package _global_\ntable:\n  title: half\n  seeds: [0]\n"
        "  columns:\n    - {label: ok, overrides: [+experiment=pca, neighbors=18]}\n"
        "    - {label: bad, overrides: [+experiment=jet, neighbors=18, datamodule.eval_points=500]}\n")
    sweep = tmp_path / "runs"
    result = ablate("-m", "+table=half", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "budget=smoke", *small_data,
                    f"hydra.sweep.dir={sweep}")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "1 of 2 runs of the table did not finish" in result.stderr
    statuses = sorted(runs.read_summary(p.parent).status for p in sweep.rglob(runs.SUMMARY))
    assert statuses == ["complete", "failed"]  # the other run is not lost
