"""A table sweep gives the same numbers under every Hydra launcher: basic, joblib, submitit_local."""

from __future__ import annotations

import importlib.util

import pytest

from ablate import runs
from support import command

pytestmark = pytest.mark.slow  # end-to-end: each test starts several processes

TABLE = '''# @package _global_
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
        metrics[launcher] = {p.parent.relative_to(sweep): p.read_bytes() for p in sweep.rglob(runs.METRICS_CSV)}
        assert len(metrics[launcher]) == 2
    # joblib's workers start with OMP_NUM_THREADS = 1; each run sets its own thread count (`threads`).
    assert metrics["parallel"] == metrics["basic"] and metrics["local"] == metrics["basic"]


def test_two_sweeps_on_the_same_runs_at_once_stay_correct(tiny_data, tmp_path):
    """Two sweeps over the same run folders at once: the run-folder lock lets one process work in
    each folder, the other skips or stops there; a rerun finishes what is left, and every run
    ends complete with the numbers of one uninterrupted sweep."""
    import subprocess
    import sys

    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "two.yaml").write_text(TABLE)
    args = ["-m", "ablate", "-m", "+table=two", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "budget=smoke", *tiny_data]
    alone = command("ablate", *args[2:], f"hydra.sweep.dir={tmp_path / 'alone'}")
    assert alone.returncode == 0, alone.stderr[-2000:]
    shared = tmp_path / "shared"
    both = [subprocess.Popen([sys.executable, *args, f"hydra.sweep.dir={shared}"], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True) for _ in range(2)]
    logs = [p.communicate(timeout=600)[0] for p in both]
    # A process that met the other's busy folders did not finish its table: it says so, exit 1.
    assert all(p.returncode == 0 or "did not finish" in log for p, log in zip(both, logs)), logs
    again = command("ablate", *args[2:], f"hydra.sweep.dir={shared}")
    assert again.returncode == 0, again.stderr[-2000:]
    expected = {p.parent.relative_to(tmp_path / "alone"): p.read_bytes() for p in (tmp_path / "alone").rglob(runs.METRICS_CSV)}
    got = {p.parent.relative_to(shared): p.read_bytes() for p in shared.rglob(runs.METRICS_CSV)}
    assert got == expected
    assert all(runs.read_summary(shared / d).status == "complete" for d in got)
