"""A researcher's own component and table, from a module and config folder outside ablate.

Exactly what the README's "Your own component" section tells a user to do: a weighting head in
their own module, registered as ``weighting=softmax`` through Hydra's search path, ablated in
their own table file, swept with ``+table=NAME`` and reported with ``--config-dir``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pandas as pd

from ablate import runs
from support import REPO

HEAD = '''
import torch
from torch import nn


class SoftmaxWeighting(nn.Module):
    """Weights from a softmax over the patch of a linear score on point and global features."""

    def __init__(self, point_dim: int, global_dim: int, temperature: float = 1.0):
        super().__init__()
        self.score = nn.Linear(point_dim + global_dim, 1)
        self.temperature = temperature

    def forward(self, point_features, global_feature):
        n = point_features.shape[1]
        both = torch.cat([point_features, global_feature.unsqueeze(1).expand(-1, n, -1)], dim=-1)
        return n * torch.softmax(self.score(both).squeeze(-1) / self.temperature, dim=-1)
'''

WEIGHTING = '''
_target_: my_heads.SoftmaxWeighting
_partial_: true
temperature: 0.5
'''

TABLE = '''
# @package _global_
table:
  title: "Mine: softmax weights against DeepFit's"
  seeds: [0, 1]
  columns:
    - {label: DeepFit, overrides: [+experiment=baseline]}
    - {label: softmax, overrides: [+experiment=baseline, weighting=softmax], baseline: DeepFit}
    - {label: DeepFit k=50, overrides: [+experiment=baseline, k=50]}  # selects nothing: the same run
    - {label: PCA, overrides: [+experiment=pca, neighbors=18]}  # classic: one run for both seeds
'''


def test_own_weighting_head_reaches_its_own_table(tiny_data, tmp_path):
    (tmp_path / "my_heads.py").write_text(textwrap.dedent(HEAD))
    conf = tmp_path / "my_conf"
    (conf / "weighting").mkdir(parents=True)
    (conf / "table").mkdir()
    (conf / "weighting" / "softmax.yaml").write_text(WEIGHTING)
    (conf / "table" / "mine.yaml").write_text(TABLE)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}", "HYDRA_FULL_ERROR": "0"}
    sweep = tmp_path / "runs"
    result = subprocess.run(
        [sys.executable, "-m", "ablate", "-m", "+table=mine", f"hydra.searchpath=[file://{conf}]", "budget=smoke",
         *tiny_data, f"hydra.sweep.dir={sweep}"],
        cwd=REPO, capture_output=True, text=True, env=env, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    summaries = [runs.read_summary(p.parent) for p in sweep.rglob(runs.SUMMARY)]
    # DeepFit x 2 seeds, softmax x 2 seeds, PCA once; "DeepFit k=50" is DeepFit's run.
    assert sorted((s.choices["weighting"], s.seed) for s in summaries) == [
        ("deepfit", 0), ("deepfit", 1), ("softmax", 0), ("softmax", 1), ("uniform", 0)]
    assert all(s.status == "complete" for s in summaries)
    assert "launched once" in result.stdout + result.stderr

    out = tmp_path / "reports"
    report = subprocess.run(
        [sys.executable, "-m", "ablate", "report", "--runs", str(sweep), "--out", str(out), "--config-dir", str(conf),
         "--table", "mine"], cwd=REPO, capture_output=True, text=True, env=env, timeout=600)
    assert report.returncode == 0, report.stderr
    cells = pd.read_csv(out / "mine.csv", keep_default_na=False, na_values=[""])
    rmse = cells[(cells["metric"] == "rmse") & (cells["source"] == "ours") & (cells["row"] == "Average")].set_index("column")
    assert rmse["n_seeds"].to_dict() == {"DeepFit": 2, "softmax": 2, "DeepFit k=50": 2, "PCA": 1}
    assert rmse["mean"].notna().all()
    # The softmax column's numbers are its own runs', not DeepFit's.
    assert rmse.loc["softmax", "mean"] != rmse.loc["DeepFit", "mean"]
    assert rmse.loc["DeepFit k=50", "mean"] == rmse.loc["DeepFit", "mean"]
    assert "softmax" in (out / "mine.md").read_text() and (out / "mine.png").is_file()
