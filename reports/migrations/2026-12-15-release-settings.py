"""One-off migration of reports/results.csv, run once on 2026-12-15 (issue 12).

Issue 12 made each difference from DeepFit's release a setting, so the default configs gained
keys: loss.center, loss.neighbor_target, loss.transform_form, backbone.stn_init,
optimizer.weight_decay, datamodule.draws (learned runs) and fit.fallback_count,
fit.fallback_weight (jet fits, learned and classic); and loss.point_transform, which used to be
read by nothing (the QSTN rotation was never handed to the loss), is now applied and is 0.0 in
loss=deepfit. The committed runs were trained before those keys existed, with exactly the new
defaults' behaviour, so this writes those defaults into their setting columns and sets their
loss.point_transform (0.1, unused) to 0.0. config_hash stays the hash the run was made under.

Justified by a rerun: at the commit that adds the keys, the smoke baseline and the smoke full
method (procedural benchmark) give byte-identical metrics.csv and .normals files to commit
450db49, the last commit before them.

    python reports/migrations/2026-12-15-release-settings.py reports/results.csv
"""

import sys
from pathlib import Path

import pandas as pd

from ablate.report.collect import CONFIG_COLUMNS, SHAPE_COLUMNS, canonical

LEARNED = {"loss.center": 1.0, "loss.neighbor_target": "center", "loss.transform_form": "product",
           "backbone.stn_init": "zero", "optimizer.weight_decay": 0.0, "datamodule.draws": "per_shape"}
JET = {"fit.fallback_count": 18, "fit.fallback_weight": 1e-3}


def main(path: Path) -> None:
    frame = pd.read_csv(path, dtype=str, keep_default_na=False, na_values=[""])  # every column as text
    assert not set(LEARNED) & set(frame.columns) and not set(JET) & set(frame.columns), "already migrated"
    learned, jet = frame["learned"] == "true", frame["fit"] == "jet"
    assert set(frame.loc[learned, "loss.point_transform"]) == {"0.1"}
    frame.loc[learned, "loss.point_transform"] = canonical(0.0)
    for key, value in LEARNED.items():
        frame[key] = learned.map({True: canonical(value), False: None})
    for key, value in JET.items():
        frame[key] = jet.map({True: canonical(value), False: None})
    settings = sorted(set(frame.columns) - {*CONFIG_COLUMNS, *SHAPE_COLUMNS})
    frame[[*CONFIG_COLUMNS, *settings, *SHAPE_COLUMNS]].to_csv(path, index=False)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
