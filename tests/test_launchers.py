"""A table sweep gives the same numbers under every Hydra launcher: basic, joblib, submitit_local."""

from __future__ import annotations

import importlib.util

import pytest

from ablate import runs
from support import command

TABLE = '''# @package _global_
defaults:
  - override /hydra/sweeper: table
table:
  title: two
  seeds: [0]
  columns:
    - {label: base, overrides: [+experiment=baseline]}
    - {label: full, overrides: [+experiment=full, k=20]}
'''


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_joblib_launcher") is None
                    or importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is None,
                    reason='the launcher plugins are not installed (pip install "ablate[launchers]")')
def test_launchers_give_the_basic_launchers_results(tiny_data, tmp_path):
    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "two.yaml").write_text(TABLE)
    metrics = {}
    for launcher in ("basic", "parallel", "local"):
        sweep = tmp_path / launcher
        result = command("ablate", "-m", "+table=two", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "budget=smoke",
                         *tiny_data, f"hydra/launcher={launcher}", f"hydra.sweep.dir={sweep}")
        assert result.returncode == 0, result.stderr[-2000:]
        metrics[launcher] = {p.parent.relative_to(sweep): p.read_bytes() for p in sweep.rglob(runs.METRICS)}
        assert len(metrics[launcher]) == 2
    # joblib's workers start with OMP_NUM_THREADS = 1; each run sets its own thread count (`threads`).
    assert metrics["parallel"] == metrics["basic"] and metrics["local"] == metrics["basic"]
