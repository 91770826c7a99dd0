"""reports/machines.md is what reports/analyses/machine_as_seed.py makes of the committed records;
the cpu migration fills only empty cells, by the documented days."""

from __future__ import annotations

import importlib.util

import pandas as pd
import pytest

from support import REPO


def _module(path):
    spec = importlib.util.spec_from_file_location(path.stem.replace("-", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_committed_machine_analysis_rebuilds_from_the_committed_records():
    analysis = _module(REPO / "reports" / "analyses" / "machine_as_seed.py")
    assert analysis.analyse() == (REPO / "reports" / "machines.md").read_text()


def test_the_cpu_migration_fills_empty_cells_by_day_and_keeps_recorded_ones(tmp_path):
    migration = _module(REPO / "reports" / "migrations" / "2026-12-22-cpu.py")
    rows = pd.read_csv(REPO / "reports" / "results.csv", dtype=str, keep_default_na=False)
    runs = rows.drop_duplicates("run_dir")
    picked = [runs[runs["finished"].str.startswith(day)]["run_dir"].iloc[0] for day in ("2026-12-14", "2026-12-18")]
    sample = rows[rows["run_dir"].isin(picked)].copy()
    sample["cpu"] = ""
    sample.loc[sample["run_dir"] == picked[1], "cpu"] = "Some CPU"  # recorded: kept
    path = tmp_path / "results.csv"
    sample.to_csv(path, index=False)
    assert migration.migrate(path) == 1
    migrated = pd.read_csv(path, dtype=str).drop_duplicates("run_dir").set_index("run_dir")["cpu"]
    assert migrated[picked[0]] == migration.INTEL and migrated[picked[1]] == "Some CPU"
    with pytest.raises(ValueError, match="2026-12-17"):
        migration.cpu_of("2026-12-17T10:00:00+00:00")
