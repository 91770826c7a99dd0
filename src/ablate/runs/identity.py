"""A run's identity: the resolved settings its computation reads, and their short hash.

Two configs with the same identity give the same result, so they share one run folder; two
configs that differ in anything a run reads get different hashes, so they never share one.
What is left out: labels (``name``, ``budget.name``/``description``), the top-level aliases
(``k``, ``neighbors``, ``points_per_patch``, ``jet_order``, ``update_neighbors``), which reach a
run only through the component settings they are interpolated into (so ``k=50`` on the baseline,
which selects nothing, changes nothing), how a run is shown or driven (progress bars, worker
counts, where patches are made, checkpoint intervals, ``force``), and keys nobody reads
(``+foo=1``).

Settings added after runs were recorded (:data:`ADDED_LATER`): a new key in a section that enters
the identity (``datamodule.drop_last``, ``weighting.init``) would change every identity, the
recorded runs' included, although a run that leaves it at its default computes what it computed
before the key existed. So each such key is listed with the value that reproduces the behaviour
from before it, and the identity leaves the key out while it has that value: it enters only
when set otherwise (and then changes the identity and the folder). ``compile`` is one of them: it
enters only when on. A key added later goes into ADDED_LATER with that value, in the same change
that adds it; a value once recorded there is never changed (the runs made without the key
depend on it).

Three kinds of run have identities, all made here: a run of ``python -m ablate`` (from its
composed config, :func:`identity_inputs`), an evaluation of a trained run on another benchmark
(:func:`evaluation_inputs`) and another method's results scored by ``ablate evaluate``
(:func:`external_inputs`).

The hash is computed from the composed config alone, before anything is built: Hydra's run
folder name calls it through the ``run_id`` resolver, and the runner records it (with its
inputs) in ``summary.json`` and in every checkpoint.

Reports select runs by what the runner records next to the hash: the config group choices
(:func:`selected_choices`) and the identity inputs flattened to dotted keys
(:func:`flat_settings`), so that a table column finds its runs from its overrides alone.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ablate.core.config import COMPONENT_GROUPS, ConfigError, boolean

HASH_LENGTH = 10
# Read by a learned run only: classic estimators are deterministic and are not trained.
TRAINING = ("loss", "optimizer", "scheduler", "trainer")
# Keys inside the sections above that change how a run is shown or driven, not its result.
NOT_READ = {
    "data": ("progress",),
    "datamodule": ("num_workers", "device"),
    "trainer": ("log_every_n_steps", "enable_progress_bar", "enable_model_summary", "check_val_every_n_epoch"),
}
# datamodule keys that only the training reads.
TRAINING_ONLY = {"datamodule": ("patches_per_shape", "batch_size", "seed", "val_patches_per_shape", "draws",
                                "drop_last")}
# Settings added after runs were recorded (module docstring): dotted key -> the value that gives
# the behaviour from before the key existed; the identity leaves the key out at that value.
ADDED_LATER: dict[str, Any] = {
    "compile": False,                 # torch.compile the backbone (off: eager, as before)
    "datamodule.drop_last": True,     # the last partial training batch of an epoch dropped
    "datamodule.ball": None,          # patches of the r nearest neighbours, not PCPNet's balls
    "weighting.init": "split",        # the weight head's first layer initialised as two layers
    "backbone.scales": [],            # no cascade of nearest sub-patches (AdaFit's multi-scale encoder)
    "loss.offset": 0.0,               # no penalty on the update's offsets
}


def _same_value(value: Any, before: Any) -> bool:
    """Whether ``value`` is ADDED_LATER's ``before``: equal, and a bool only where it is one
    (``1`` is not ``true``: it is refused by the checks, never silently the same run)."""
    return isinstance(value, bool) == isinstance(before, bool) and value == before


def _leave_out_added_later(inputs: dict[str, Any]) -> dict[str, Any]:
    """``inputs`` without the ADDED_LATER keys that have their earlier value (in place)."""
    for dotted, before in ADDED_LATER.items():
        *path, key = dotted.split(".")
        node: Any = inputs
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and key in node and _same_value(node[key], before):
            del node[key]
    return inputs


def data_inputs(data: DictConfig) -> dict[str, Any]:
    """The benchmark settings a run reads (its data config without what only shows progress)."""
    try:
        value = OmegaConf.to_container(data, resolve=True)
    except OmegaConfBaseException as err:
        raise ConfigError(f"data: {str(err).splitlines()[0]}") from None
    return {k: v for k, v in value.items() if k not in NOT_READ["data"]}


def identity_inputs(cfg: DictConfig) -> dict[str, Any]:
    """The resolved settings that determine a run's result (plain, JSON-ready).

    Learned runs (``learned: true``): data, the five components, loss, optimizer, scheduler,
    trainer, datamodule and seed. Classic runs: data, the components (the backbone only as
    its target: there is no network, so its width is ignored) and the evaluation settings of
    the datamodule. A key of ADDED_LATER that has its earlier value is left out.
    """
    learned = boolean(cfg, "learned", true=" (a trained network)", false=" (a classic fit)")
    sections = ("data", *COMPONENT_GROUPS, "datamodule", *(TRAINING if learned else ()))
    inputs: dict[str, Any] = {"learned": learned}
    for section in sections:
        node = cfg.get(section)
        if not OmegaConf.is_config(node):
            raise ConfigError(f"{section}={node!r}: expected a config group (a run's identity reads it)")
        try:
            value = OmegaConf.to_container(node, resolve=True)
        except OmegaConfBaseException as err:
            raise ConfigError(f"{section}: {str(err).splitlines()[0]}") from None
        drop = set(NOT_READ.get(section, ()))
        if not learned:
            drop |= set(TRAINING_ONLY.get(section, ()))
        if isinstance(value, dict):
            value = {k: v for k, v in value.items() if k not in drop}
        inputs[section] = value
    if not learned:
        inputs["backbone"] = {"_target_": inputs["backbone"].get("_target_")}
    else:
        inputs["seed"] = cfg.seed
        # Compiled kernels round differently: a setting of the run (ADDED_LATER: recorded when on).
        inputs["compile"] = boolean(cfg, "compile", default=False, true=" (torch.compile the backbone)")
    return _leave_out_added_later(inputs)


def evaluation_inputs(source: dict[str, Any], data: dict[str, Any], eval_points: int | None,
                      checkpoint_sha256: str | None, precision: str = "32") -> dict[str, Any]:
    """The identity of a trained run (its identity inputs ``source``) evaluated on the benchmark
    ``data`` (:func:`data_inputs`) at ``eval_points``: the source's settings, so that a table on
    that benchmark selects it like a run, with the checkpoint it evaluated. ``precision``, that of
    the networks (model/precision.py), came later: it enters only when not the float32 of before."""
    inputs = {**source, "data": data, "datamodule": {**source["datamodule"], "eval_points": eval_points},
              "evaluated_checkpoint": checkpoint_sha256 or None}
    return inputs if precision == "32" else {**inputs, "evaluated_precision": precision}


# What a table cannot know of another method's results: their bytes.
EXTERNAL_DIGEST = "normals_sha256"


def external_inputs(label: str, normals_sha256: str, data: dict[str, Any], eval_points: int | None) -> dict[str, Any]:
    """The identity of another method's results (labelled ``label``) scored on ``data``: other
    files in the same folder are another evaluation."""
    return {"learned": False, "external": label, EXTERNAL_DIGEST: normals_sha256, "data": data,
            "datamodule": {"eval_points": eval_points}}


# Groups a report does not select by: it fixes the benchmark and the budget itself, an
# experiment or table name is a label (two experiments may state the same run), and loggers
# and callbacks only watch a run.
UNSELECTED_GROUPS = ("data", "budget", "experiment", "table", "logger", "callbacks", "hparams_search")


def selected_choices(choices: dict[str, str | None]) -> dict[str, str | None]:
    """The group choices (Hydra's ``runtime.choices``) a run is selected by in a table."""
    return {group: option for group, option in choices.items()
            if not group.startswith("hydra") and group not in UNSELECTED_GROUPS}


def flat_settings(inputs: dict[str, Any]) -> dict[str, Any]:
    """Identity inputs as dotted keys (``selection.k``, ``optimizer.lr``), without the benchmark
    (reported by name and builder), the seed (a table's rows per seed) and the targets (the
    group choices name them)."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                if key not in ("_target_", "_partial_"):
                    walk(f"{prefix}.{key}" if prefix else str(key), value)
        else:
            flat[prefix] = node

    walk("", {k: v for k, v in inputs.items() if k not in ("data", "seed")})
    return flat


# Where a benchmark lies and whether it shows progress do not change it.
_BENCHMARK_PLACE = ("root", "mesh_dir", "progress")


def benchmark_id(inputs: dict[str, Any]) -> str:
    """A short hash of the benchmark a run was tested on (its data settings, without paths):
    runs of one data name built with other points, shapes or seeds never share a table."""
    data = {k: v for k, v in (inputs.get("data") or {}).items() if k not in _BENCHMARK_PLACE}
    return identity_hash({"data": data})


def identity_hash(inputs: dict[str, Any]) -> str:
    """Short, stable hash of identity inputs."""
    blob = json.dumps(inputs, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:HASH_LENGTH]


def run_id(cfg: DictConfig) -> str:
    """The identity hash of a composed config (what the ``run_id`` resolver returns)."""
    return identity_hash(identity_inputs(cfg))
