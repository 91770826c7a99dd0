"""conf/hparams_search/: an Optuna search whose trials are ordinary runs, minimising what each returns."""

from __future__ import annotations

import pytest
import yaml

from ablate import runs
from support import command


def test_a_two_trial_search_keeps_the_run_with_the_lowest_validation_rmse(tiny_data, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")  # the dev extra installs it
    done = command("ablate", "-m", "hparams_search=topk_optuna", "hydra.sweeper.n_trials=2",
                   "budget=smoke", *tiny_data, f"hydra.sweep.dir={tmp_path}")
    assert done.returncode == 0, done.stderr
    trials = [runs.read_summary(path.parent) for path in tmp_path.glob("procedural/smoke/topk/*/summary.json")]
    assert len(trials) == 2 and all(t.status == "complete" for t in trials)
    # Each trial drew its own learning rate and k (the search's sampler, seeded).
    assert len({(t.settings["optimizer.lr"], t.settings["selection.k"]) for t in trials}) == 2
    # The search sees the validation shapes only: each trial's objective is its validation RMSE,
    # recorded in its summary beside (and unlike) its test Average.
    assert all(t.validation["rmse"] != t.average["rmse"] for t in trials)
    best = min(trials, key=lambda t: t.validation["rmse"])
    result = yaml.safe_load((tmp_path / "optimization_results.yaml").read_text())
    assert result["best_value"] == pytest.approx(best.validation["rmse"])
    assert result["best_params"] == {"optimizer.lr": pytest.approx(best.settings["optimizer.lr"]),
                                     "k": best.settings["selection.k"]}
