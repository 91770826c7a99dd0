"""``ablate sheet RUN_A RUN_B [--shapes S ...] --out sheet.png``: error maps of
two (or more) runs side by side on the same test shapes and the same colour scale.

Each run's predicted normals are read from its ``normals/`` folder and scored against the
ground truth of the benchmark its summary names; the runs must share those evaluated points.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ablate import runs
from ablate.core.splits import TEST_LISTS
from ablate.data.pcpnet import parse_table, read_shape, read_shape_list
from ablate.core.metrics import angle_errors
from ablate.core.drawing import EvaluatedCloud, split_label


def load_errors(run_dir: Path, shapes: list[str] | None) -> tuple[str, dict[str, EvaluatedCloud], dict[str, np.ndarray]]:
    """(benchmark root, shape -> its points, evaluated indices and readable split, shape -> errors)
    of a run folder."""
    summary = runs.read_summary(run_dir)
    if summary is None or not summary.complete:
        raise ValueError(f"{run_dir}: not a complete run folder")
    root = summary.data.get("root")
    normals_dir = run_dir / runs.NORMALS_DIR
    names = shapes or sorted(p.stem for p in normals_dir.glob("*.normals"))[:3]
    splits = {split: read_shape_list(root, f) for split, f in TEST_LISTS.items() if (Path(root) / f).is_file()}
    clouds, errors = {}, {}
    for name in names:
        path = normals_dir / f"{name}.normals"
        if not path.is_file():
            raise ValueError(f"{path}: missing; the run did not evaluate {name}")
        cloud = read_shape(root, name)
        index = parse_table(path.with_suffix(".pidx"), 1, np.int64)
        clouds[name] = EvaluatedCloud(cloud.points, index, split_label(name, splits))
        errors[name] = angle_errors(parse_table(path, 3, np.float64), cloud.normals[index])
    return root, clouds, errors
