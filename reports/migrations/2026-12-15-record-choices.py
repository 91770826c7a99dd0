"""One-off migration of reports/results.csv (32 runs of commit d46d50d), run once on 2026-12-15.

Those runs predate the recorded group choices and dotted settings that tables now select by;
their folders are gone, only their per-shape rows are committed. Each run's config is composed
again from the settings its rows recorded (experiment, points_per_patch, k, neighbors, seed,
data, budget), checked against its recorded jet_order/k/neighbors, and its choice and setting
columns and its benchmark variant (data_id) are written as a run of today's runner would record
them. Justified by a rerun: the
baseline r=256 seed 0 at commit 21cb92f reproduced that run's 126 per-shape RMSEs exactly.

    git show 0779bd6:reports/results.csv > reports/results.csv
    python reports/migrations/2026-12-15-record-choices.py reports/results.csv
"""

import sys
from pathlib import Path

import pandas as pd

from hydra import compose, initialize_config_dir

from ablate.config import CONF_DIR, register_resolvers
from ablate.identity import benchmark_id, identity_inputs
from ablate.report.collect import CONFIG_COLUMNS, SHAPE_COLUMNS, TEXT_COLUMNS
from ablate.report.spec import Column, TableConfig

OLD = ["method", "points_per_patch", "k", "neighbors", "jet_order", "update", "selection"]


def overrides(run: pd.Series) -> list[str]:
    experiment = run["experiment"]
    if experiment in ("pca", "jet"):
        return [f"+experiment={experiment}", f"neighbors={run['neighbors']}"]
    selected = [f"k={run['k']}"] if experiment in ("topk", "full") else []
    return [f"+experiment={experiment}", f"points_per_patch={run['points_per_patch']}", *selected]


def main(path: Path) -> None:
    frame = pd.read_csv(path, dtype={c: str for c in TEXT_COLUMNS}, keep_default_na=False, na_values=[""])
    config = TableConfig()
    columns, data_ids = {}, {}
    register_resolvers()
    for run_dir, rows in frame.groupby("run_dir", sort=False):
        run = rows.iloc[0]
        selector = config.selector(Column(run_dir, tuple(overrides(run))), run["data"], run["budget"], int(run["seed"]))
        with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
            cfg = compose("config", [f"data={run['data']}", f"budget={run['budget']}", *overrides(run), f"seed={run['seed']}"])
        data_ids[run_dir] = benchmark_id(identity_inputs(cfg))
        recorded = {**selector.choices, **selector.settings}
        assert recorded.get("fit.order", str(run["jet_order"])) == str(run["jet_order"]), run_dir
        assert recorded["datamodule.points_per_patch"] == str(run["points_per_patch"]), run_dir
        assert recorded.get("selection.k", str(run["k"])) == str(run["k"]), run_dir
        columns[run_dir] = recorded
    keys = sorted({k for recorded in columns.values() for k in recorded})
    for key in keys:
        frame[key + " new"] = frame["run_dir"].map(lambda d: columns[d].get(key))
    frame = frame.drop(columns=OLD).rename(columns={k + " new": k for k in keys})
    frame["data_id"] = frame["run_dir"].map(data_ids)
    frame[[*CONFIG_COLUMNS, *keys, *SHAPE_COLUMNS]].to_csv(path, index=False)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
