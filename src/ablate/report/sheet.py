"""``python -m ablate.report.sheet RUN_A RUN_B [--shapes S ...] --out sheet.png``: error maps of
two (or more) runs side by side on the same test shapes and the same colour scale.

Each run's predicted normals are read from its ``normals/`` folder and scored against the
ground truth of the benchmark its summary names; the runs must share those evaluated points.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ablate import figures, runs
from ablate.data.pcpnet import PCPNetFormatError, parse_table, read_shape
from ablate.evaluation import angle_errors


def load_errors(run_dir: Path, shapes: list[str] | None) -> tuple[str, dict[str, tuple[np.ndarray, np.ndarray]], dict[str, np.ndarray]]:
    """(benchmark root, shape -> (points, evaluated indices), shape -> errors) of a run folder."""
    summary = runs.read_summary(run_dir)
    if summary is None or not summary.complete:
        raise ValueError(f"{run_dir}: not a complete run folder")
    root = summary.data.get("root")
    normals_dir = run_dir / runs.NORMALS_DIR
    names = shapes or sorted(p.stem for p in normals_dir.glob("*.normals"))[:3]
    clouds, errors = {}, {}
    for name in names:
        path = normals_dir / f"{name}.normals"
        if not path.is_file():
            raise ValueError(f"{path}: missing; the run did not evaluate {name}")
        cloud = read_shape(root, name)
        index = parse_table(path.with_suffix(".pidx"), 1, np.int64)
        clouds[name] = (cloud.points, index)
        errors[name] = angle_errors(parse_table(path, 3, np.float64), cloud.normals[index])
    return root, clouds, errors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ablate.report.sheet", description=__doc__)
    parser.add_argument("runs", type=Path, nargs="+", help="run folders (columns of the sheet)")
    parser.add_argument("--shapes", nargs="*", default=None, help="test shapes (rows; default: the first 3 of the first run)")
    parser.add_argument("--label", action="append", default=None, help="a column label per run (default: folder names)")
    parser.add_argument("--out", type=Path, default=Path("reports/error_sheet.png"))
    args = parser.parse_args(argv)
    labels = args.label or [p.name for p in args.runs]
    if len(labels) != len(args.runs):
        print("ablate.report.sheet: give one --label per run", file=sys.stderr)
        return 2
    try:
        root, clouds, first = load_errors(args.runs[0], args.shapes)
        errors = {labels[0]: first}
        for label, run_dir in zip(labels[1:], args.runs[1:]):
            other_root, other_clouds, other = load_errors(run_dir, list(clouds))
            same = all(np.array_equal(other_clouds[n][1], clouds[n][1]) for n in clouds)
            if Path(other_root).resolve() != Path(root).resolve() or not same:
                raise ValueError(f"{run_dir}: evaluated on other clouds or points than {args.runs[0]}; a sheet compares the same points")
            errors[label] = other
    except (ValueError, PCPNetFormatError, OSError) as err:
        print(f"ablate.report.sheet: {err}", file=sys.stderr)
        return 2
    figures.save(figures.error_sheet(clouds, errors), args.out)
    print(f"wrote {args.out}: {len(clouds)} shapes x {len(errors)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
