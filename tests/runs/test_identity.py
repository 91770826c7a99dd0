"""A run's identity (ablate/runs/identity.py): what changes a result changes the hash, nothing else does."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from ablate.runs.identity import ADDED_LATER, identity_hash, identity_inputs, run_id
from support import compose_run, compose_with_hydra


def folder(overrides: list[str]) -> str:
    """The run folder `python -m ablate OVERRIDES` would use, as Hydra resolves it."""
    return OmegaConf.select(compose_with_hydra(overrides), "hydra.run.dir")


def identity(overrides: list[str]) -> str:
    return run_id(compose_run(overrides)[0])


LEARNED = ["+experiment=topk", "k=50", "budget=smoke"]


@pytest.mark.parametrize("same", [
    ["data.progress=false"],
    ["datamodule.num_workers=2"],
    ["budget.description=edited"],
    ["neighbors=30"],  # read by classic runs only
    ["+foo=1"],
    ["checkpoint.every_n_train_steps=5"],
    ["trainer.log_every_n_steps=3", "+trainer.enable_progress_bar=false"],
    ["force=true"],
])
def test_settings_that_change_nothing_keep_the_identity(same):
    assert identity([*LEARNED, *same]) == identity(LEARNED)
    assert folder([*LEARNED, *same]) == folder(LEARNED)


def test_k_on_the_baseline_selects_nothing_and_keeps_the_identity():
    assert identity(["budget=smoke", "k=50"]) == identity(["budget=smoke"])
    assert folder(["budget=smoke", "k=50"]) == folder(["budget=smoke"])


@pytest.mark.parametrize("other", [
    ["optimizer.lr=0.5"],
    ["backbone.width=0.5"],
    ["weighting=uniform"],
    ["loss.consistency=0.5"],
    ["data.n_points=5000"],
    ["seed=1"],
    ["k=30"],
    ["trainer.max_epochs=3"],
    ["datamodule.eval_points=8"],
    ["+trainer.precision=bf16-mixed"],
    ["compile=true"],
    ["loss=deepfit_release"],
    ["fit.fallback_count=19"],
    ["datamodule.draws=pooled"],
    ["optimizer.weight_decay=1e-7"],
    ["backbone.stn_init=default"],
    ["datamodule.drop_last=false"],
    ["weighting.init=joint"],
    ["loss=paper_text"],
    ["weighting=paper_text"],
    ["loss.transform_form=frobenius"],
])
def test_settings_a_run_reads_change_the_identity_and_the_folder(other):
    assert identity([*LEARNED, *other]) != identity(LEARNED)
    assert folder([*LEARNED, *other]) != folder(LEARNED)


def test_classic_runs_do_not_depend_on_training_settings():
    pca = ["+experiment=pca", "budget=smoke"]
    for same in (["seed=1"], ["optimizer.lr=0.5"], ["backbone.width=0.5"], ["datamodule.batch_size=8"],
                 ["trainer.max_epochs=9"], ["datamodule.draws=pooled"], ["compile=true"]):
        assert identity([*pca, *same]) == identity(pca), same
    assert identity([*pca, "neighbors=30"]) != identity(pca)
    assert identity([*pca, "datamodule.eval_points=8"]) != identity(pca)


def test_the_folder_name_is_readable_then_the_hash():
    cfg, _ = compose_run(LEARNED)
    assert folder(LEARNED) == f"runs/procedural/smoke/topk/r256-k50-o3-s0-{run_id(cfg)}"
    assert folder(["+experiment=pca", "neighbors=18"]).rsplit("/", 1)[1].startswith("n18-")


def test_inputs_are_plain_and_hash_stably():
    cfg, _ = compose_run(LEARNED)
    inputs = identity_inputs(cfg)
    assert inputs["selection"] == {"_target_": "ablate.model.selection.TopKSelection", "k": 50}
    assert "progress" not in inputs["data"] and "num_workers" not in inputs["datamodule"]
    assert identity_hash(inputs) == identity_hash(OmegaConf.to_container(OmegaConf.create(inputs)))


# Settings added after runs were recorded (identity.ADDED_LATER), as a user sets each: at the
# value that reproduces the behaviour before it, and at another value.
ADDED = {
    "datamodule.drop_last": ("datamodule.drop_last={}", True, False),
    "weighting.init": ("weighting.init={}", "split", "joint"),
    "compile": ("compile={}", False, True),
    "datamodule.ball": ("datamodule.ball={}", None, {"radius": 0.05, "pca": False}),
    "backbone.scales": ("backbone.scales={}", [], [128, 64]),
    "loss.offset": ("loss.offset={}", 0.0, 0.1),
}


def _typed(value) -> str:
    """``value`` as a Hydra override writes it."""
    if value is None:
        return "null"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_typed(v)}" for k, v in value.items()) + "}"
    return str(value).lower()


def test_every_setting_added_later_is_covered_here():
    assert set(ADDED) == set(ADDED_LATER)
    assert all(ADDED_LATER[key] == before for key, (_, before, _) in ADDED.items())


@pytest.mark.parametrize("key", sorted(ADDED))
def test_a_setting_added_later_keeps_the_identity_at_its_earlier_value_only(key):
    """At the value that gives the behaviour from before the key existed, the run is the run
    recorded without the key (same identity, same folder); another value is another run."""
    override, before, other = ADDED[key]
    as_set = override.format(_typed(before))
    assert identity([*LEARNED, as_set]) == identity(LEARNED)
    assert folder([*LEARNED, as_set]) == folder(LEARNED)
    changed = override.format(_typed(other))
    assert identity([*LEARNED, changed]) != identity(LEARNED)
    assert folder([*LEARNED, changed]) != folder(LEARNED)
    assert key.rsplit(".", 1)[-1] not in _section(identity_inputs(compose_run(LEARNED)[0]), key)
    assert _section(identity_inputs(compose_run([*LEARNED, changed])[0]), key)[key.rsplit(".", 1)[-1]] == other


def _section(inputs: dict, key: str) -> dict:
    """The identity inputs' mapping that holds the dotted ``key``."""
    for part in key.split(".")[:-1]:
        inputs = inputs[part]
    return inputs


def test_drop_last_is_a_training_setting():
    pca = ["+experiment=pca", "budget=smoke"]
    assert identity([*pca, "datamodule.drop_last=false"]) == identity(pca)


def test_the_papers_k_is_the_committed_k_at_256_and_100_at_512():
    """experiment full and topk default k to the paper's choice for r (resolvers.paper_k): at
    r = 256 that is the k = 50 their committed runs were made with, so those keep their identity."""
    for experiment in ("+experiment=topk", "+experiment=full"):
        assert identity([experiment, "budget=smoke"]) == identity([experiment, "budget=smoke", "k=50"])
        r512 = [experiment, "budget=smoke", "points_per_patch=512"]
        assert identity(r512) == identity([*r512, "k=100"]) != identity([*r512, "k=50"])
        assert compose_run(r512)[0].selection.k == 100
