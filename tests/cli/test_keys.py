"""Keys checked before a command runs (ablate.cli.keys): an unknown key is one line naming it and
the nearest known one, exit 2, in every command, with or without "+"; known ones pass."""

from __future__ import annotations

import pytest

from ablate.cli.keys import check_keys
from ablate.core.config import ConfigError
from support import command


@pytest.mark.parametrize(("config", "name", "args", "message"), [
    # Was Hydra's multi-line message advising +neighbours=18, which then ran with 18 neighbours.
    ("predict", "predict", ["method=jet", "neighbours=18", "input=x.xyz", "output=y.npy"],
     "neighbours=18: ablate predict has no setting neighbours; did you mean neighbors?"),
    # Was accepted: the run said the existing run "is complete".
    ("config", "train", ["+jet_ordr=2", "budget=smoke"], "+jet_ordr=2: ablate train has no setting jet_ordr; did you mean jet_order?"),
    ("config", "train", ["backbone.widht=2"], "backbone.widht=2: ablate train has no setting backbone.widht; did you mean backbone.width?"),
    ("config", "train", ["-m", "seed=0,1", "selection.kk=5", "+experiment=topk"], "selection.kk=5: ablate train has no setting selection.kk; did you mean selection.k?"),
    ("config", "train", ["+trainer.stratgy=ddp"], "+trainer.stratgy=ddp: lightning.pytorch.Trainer takes no argument 'stratgy'; did you mean trainer.strategy?"),
    ("evaluate", "evaluate", ["normals_dir=x", "lable=z"], "lable=z: ablate evaluate has no setting lable; did you mean label?"),
    ("build", "build", ["data.n_point=5"], "data.n_point=5: ablate build has no setting data.n_point; did you mean data.n_points?"),
    # A key under a section the command does not have: was Hydra's multi-line message advising +.
    ("evaluate", "evaluate", ["run=x", "datamodule.ball.radius=0.1"], "datamodule.ball.radius=0.1: ablate evaluate has no setting datamodule.ball.radius"),
    ("predict", "predict", ["input=x.xyz", "output=y.npy", "datamodule.x=1"], "datamodule.x=1: ablate predict has no setting datamodule.x"),
])
def test_an_unknown_key_names_the_nearest(config, name, args, message):
    with pytest.raises(ConfigError) as refused:
        check_keys(config, f"ablate {name}", args)
    assert str(refused.value) in (message, f"{message} (ablate {name} --help lists them)")


@pytest.mark.parametrize("args", [
    ["+experiment=full", "k=50", "seed=3"],
    ["-m", "+experiment=baseline,full", "seed=0,1"],  # a swept group: each job's keys are Hydra's to judge
    ["-m", "+table=table3", "table.seeds=[3,4]", "data=meshes"],
    ["+trainer.strategy=ddp", "trainer.devices=2", "trainer.accelerator=cpu"],
    ["hydra/launcher=parallel", "hydra.launcher.n_jobs=2", "hydra.run.dir=/tmp/x"],
    ["'logger=[tensorboard,csv]'".strip("'"), "checkpoint.every_n_train_steps=5"],
    ["--help"],
])
def test_known_keys_pass(args):
    check_keys("config", "ablate train", args)


def test_the_command_exits_2_with_one_line():
    done = command("ablate predict", "method=jet", "neighbours=18", "input=x.xyz", "output=y.npy")
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "error: neighbours=18: ablate predict has no setting neighbours; did you mean neighbors? "
        "(ablate predict --help lists them)"]
