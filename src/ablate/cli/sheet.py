"""``ablate sheet RUN_A RUN_B [--shapes S ...] --out sheet.png``: error maps of several runs side by
side on the same test shapes and colour scale (ablate.report.sheet)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ablate.cli import guarded

EXAMPLE = """example:
  ablate sheet runs/meshes/cpu/baseline/RUN runs/meshes/cpu/full/RUN --label baseline --label full \\
      --shapes star bull --out /tmp/sheet.png
"""


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ablate sheet", description=__doc__, epilog=EXAMPLE,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", type=Path, nargs="+", help="run folders (columns of the sheet)")
    parser.add_argument("--shapes", nargs="*", default=None, help="test shapes (rows; default: the first 3 of the first run)")
    parser.add_argument("--label", action="append", default=None, help="a column label per run (default: folder names)")
    parser.add_argument("--out", type=Path, default=Path("reports/error_sheet.png"), help="a .png or .pdf file")
    parser.add_argument("--overwrite", action="store_true", help="replace the file at --out if there is one")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    labels = args.label or [p.name for p in args.runs]

    def body() -> None:
        import numpy as np

        from ablate.core import drawing
        from ablate.report.sheet import load_errors

        from ablate.cli.writable import unwritable
        from ablate.data.protected import protected_folder

        blocked = unwritable(args.out.parent)
        if blocked is not None:
            raise ValueError(f"--out {args.out}: {blocked} is not a folder ablate can write in; give --out a file elsewhere")
        protected = protected_folder(args.out, runs=True)
        if protected is not None:
            raise ValueError(f"--out {args.out}: {protected}; write the sheet elsewhere")
        if (args.out.exists() or args.out.is_symlink()) and not args.overwrite:
            raise ValueError(f"--out {args.out}: exists; a sheet replaces a file only when asked: give --overwrite, "
                             "or --out another file")
        if len(labels) != len(args.runs):
            raise ValueError(f"{len(labels)} --label for {len(args.runs)} runs: give one --label per run")
        root, clouds, first = load_errors(args.runs[0], args.shapes)
        errors = {labels[0]: first}
        for label, run_dir in zip(labels[1:], args.runs[1:]):
            other_root, other_clouds, other = load_errors(run_dir, list(clouds))
            same = all(np.array_equal(other_clouds[n][1], clouds[n][1]) for n in clouds)
            if Path(other_root).resolve() != Path(root).resolve() or not same:
                raise ValueError(f"{run_dir}: evaluated on other clouds or points than {args.runs[0]}; a sheet compares the same points")
            errors[label] = other
        drawing.save(drawing.error_sheet(clouds, errors), args.out)
        print(f"wrote {args.out}: {len(clouds)} shapes x {len(errors)} runs")

    return guarded(body)
