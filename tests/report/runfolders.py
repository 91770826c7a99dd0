"""Synthetic run folders for the report tests, written as the runner's contract says.

Every split holds two shapes whose RMSE sits symmetrically around the run's level, so the
split mean is exactly the level while per-shape values still differ (the Wilcoxon test needs
non-tied differences).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ablate.runs.identity import flat_settings, identity_hash, identity_inputs
from ablate.report.collect import SPLITS
from ablate.runs import RunFolder
from support import compose_run

SHAPES = ("a", "b")


def write_run(root: Path, rel: str, overrides: list[str], seed: int, level: float,
              pgp: float = 0.5, status: str = "complete", error: str | None = None,
              data: str = "meshes", budget: str = "cpu", spread: float = 0.1,
              splits: tuple[str, ...] = SPLITS, git_commit: str | None = "c0ffee") -> Path:
    """Write one run folder of `python -m ablate OVERRIDES data=DATA budget=BUDGET seed=SEED`,
    recording its choices and settings as the runner does; every split's mean RMSE is
    ``level``, every PGP is ``pgp``; ``git_commit`` as the runner records it (None: outside git,
    "...+dirty": uncommitted changes)."""
    run = root / rel
    run.mkdir(parents=True)
    cfg, choices = compose_run([f"data={'meshes' if data == 'other' else data}", f"budget={budget}",
                                *overrides, f"seed={seed}"])
    inputs = identity_inputs(cfg)
    summary = {
        "status": status, "error": error, "experiment": cfg.name,
        "config_hash": identity_hash(inputs), "identity": inputs, "git_commit": git_commit, "seed": seed,
        "started": "2025-01-01T00:00:00", "finished": "2025-01-01T01:00:00", "machine": {},
        "budget": budget, "data": {"name": data, "root": "/data", "builder_version": "1",
                                   "seed": 0},
        "choices": {k: v for k, v in choices.items() if not k.startswith("hydra")},
        "settings": flat_settings(inputs), "splits": {}, "average": {},
    }
    if status == "complete":
        rows = [{"split": split, "shape": f"{shape}_{split}",
                 "rmse": level + sign * spread * (i + 1), "pgp5": pgp, "pgp10": pgp,
                 "n_points": 100}
                for i, split in enumerate(splits)
                for shape, sign in zip(SHAPES, (1, -1))]
        summary["metrics"] = RunFolder(run).write_metrics(pd.DataFrame(rows))
    (run / "summary.json").write_text(json.dumps(summary))
    return run
