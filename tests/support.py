"""Helpers shared by the test folders (on sys.path via pytest's `pythonpath`)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf, open_dict

from ablate.runs.resolvers import register_resolvers

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"  # the read-only material beside the checkout (paper, data)


def compose_config(overrides: list[str]):
    """The composed config of `python -m ablate OVERRIDES`."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides)


def compose_with_hydra(overrides: list[str]):
    """The composed config of `python -m ablate OVERRIDES` with its `hydra` node."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=True)


def compose_run(overrides: list[str]):
    """(config, group choices) of `python -m ablate OVERRIDES`, as the runner receives them."""
    cfg = compose_with_hydra(overrides)
    choices = dict(cfg.hydra.runtime.choices)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg, choices


def run(overrides: list[str], run_dir: Path):
    """`python -m ablate OVERRIDES` into ``run_dir``, in this process: its summary, or None if skipped."""
    from ablate.pipeline.train import run_experiment

    cfg, choices = compose_run(overrides)
    return run_experiment(cfg, run_dir, choices)


def command(module: str, *args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    """`python -m MODULE ARGS` as a user runs it (Hydra's short errors), its output captured;
    MODULE may name a subcommand (``"ablate predict"``)."""
    return commands(module, [list(args)], cwd)[0]


def commands(module: str, arg_lists: list[list[str]], cwd: Path = REPO) -> list[subprocess.CompletedProcess]:
    """`python -m MODULE ARGS` for each ARGS of arg_lists, all started at once (each is mostly
    Python's and torch's start-up), as ``command`` runs one; in the order of arg_lists."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    started = [subprocess.Popen([sys.executable, "-m", *module.split(), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env, cwd=cwd) for args in arg_lists]
    done = []
    for process, args in zip(started, arg_lists):
        stdout, stderr = process.communicate(timeout=600)
        done.append(subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr))
    return done


def build_procedural(*overrides: str) -> Path:
    """Build (once) the procedural benchmark the data overrides describe; returns its root."""
    from ablate.data.benchmark import ensure_benchmark

    return ensure_benchmark(compose_config(["data.progress=false", *overrides]).data)


def predict_cfg(**values):
    """conf/predict.yaml as ``ablate predict`` composes it (a classic PCA by default), with ``values`` set."""
    base = OmegaConf.load(REPO / "conf" / "predict.yaml")
    del base["defaults"], base["hydra"]
    return OmegaConf.merge(base, {"method": "pca", **values})
