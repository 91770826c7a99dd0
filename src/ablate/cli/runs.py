"""``ablate runs``: list run folders (filtered by KEY=VALUE), show one, or diff two.

    ablate runs [--runs DIR] [--format table|csv|json|md] [KEY=VALUE ...]
    ablate runs show RUN
    ablate runs diff A B

RUN is a run folder, as a path or relative to ``--runs`` (as the listing shows it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from ablate.cli import guarded
from ablate.core.config import ConfigError
from ablate.cli.runs_text import diff, show
from ablate.core.console import number, text_table
from ablate.core.metrics import METRICS
from ablate.runs.catalogue import CHOICE, runs_frame, select
from ablate.runs.schema import SUMMARY

# The settings most runs differ by, shown in the table when some run records them.
KEY_SETTINGS = ("selection.k", "datamodule.points_per_patch", "fit.order", "trainer.max_epochs")
USAGE = """ablate runs [--runs DIR] [--format table|csv|json|md] [KEY=VALUE ...]
       ablate runs show RUN
       ablate runs diff A B"""
EXAMPLES = """examples:
  ablate runs                                   every run folder under runs/, one line each
  ablate runs selection=topk seed=0             filtered by a group choice or a setting
  ablate runs status=failed --format csv        also json, md; --runs DIR for another folder
  ablate runs show meshes/cpu/topk/r256-k50-o3-s0-34ef6b6657
  ablate runs diff RUN_A RUN_B                  differing settings, metrics per split, consistency over shapes
"""


def table(frame: pd.DataFrame) -> str:
    """The compact listing: run, status, experiment, the choices that differ between the listed
    runs, key settings, seed, Average metrics (PGP in %), commit and finish time."""
    choices = [c for c in frame.columns if c.startswith(CHOICE) and frame[c].astype(str).nunique() > 1]
    settings = [c for c in KEY_SETTINGS if c in frame.columns]
    columns = ["run", "status", "experiment", *choices, *settings, "seed", *METRICS, "commit", "finished"]
    header = [c.removeprefix(CHOICE) if c.startswith(CHOICE) else c.rsplit(".", 1)[-1] for c in columns]
    header[-5:-2] = ["rmse", "pgp5%", "pgp10%"]

    def cell(column: str, value) -> str:
        if value is None or (isinstance(value, float) and pd.isna(value)):
            return ""
        if column in METRICS:
            return number(value)
        if column == "finished":
            return str(value)[:16].replace("T", " ")  # to the minute
        return str(value)

    rows = [[cell(c, row[c]) for c in columns] for _, row in frame.iterrows()]
    first_number = columns.index("seed")
    return text_table(header, rows, right=tuple(range(first_number, first_number + 4)))


def resolve(run: str, runs_dir: Path) -> Path:
    """The folder of RUN: as given, else under the runs folder; ConfigError if neither exists."""
    for path in (Path(run), runs_dir / run):
        if path.is_dir():
            if not (path / SUMMARY).exists():
                raise ConfigError(f"{path / SUMMARY}: missing: no run folder, or a run killed before it started; "
                                  f"list the runs with `ablate runs --runs {runs_dir}`")
            return path
    raise ConfigError(f"{run}: no such run folder (nor {runs_dir / run}); give a folder `ablate runs` lists")


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ablate runs", usage=USAGE, description=__doc__.split("\n")[0], epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"), metavar="DIR",
                        help="the folder the runs were written to (default: runs)")
    parser.add_argument("--format", choices=("table", "csv", "json", "md"), default="table")
    parser.add_argument("args", nargs="*", metavar="KEY=VALUE | show RUN | diff A B")
    return parser


def main(argv: list[str]) -> int:
    """Run ``ablate runs ARGV``; its exit status (2 and one line for a missing folder, a bad filter
    or an unreadable run, the message saying the way out)."""
    return guarded(lambda: listing(argv))


def listing(argv: list[str]) -> int:
    """``ablate runs ARGV``; ConfigError for what :func:`main` refuses."""
    command = parser()
    options = command.parse_intermixed_args(argv)
    args, runs_dir = options.args, options.runs
    if args and args[0] in ("show", "diff"):
        wanted = 1 if args[0] == "show" else 2
        if len(args) != wanted + 1:
            command.error(f"{args[0]} takes {'RUN' if wanted == 1 else 'A B'} (two run folders for diff)")
        paths = [resolve(run, runs_dir) for run in args[1:]]
        try:
            print(show(*paths) if args[0] == "show" else diff(*paths))
        except ValueError as err:  # an unreadable summary.json
            raise ConfigError(f"{err}; delete that run folder and run it again") from None
        return 0
    if not runs_dir.is_dir():
        raise ConfigError(f"--runs {runs_dir}: no such folder; give the folder the runs were written to (--runs DIR)")
    frame = runs_frame(runs_dir)
    try:
        frame = select(frame, args) if len(frame) else frame  # no runs: no keys to check filters against
    except ValueError as err:
        raise ConfigError(str(err)) from None
    if frame.empty:
        message = f"no runs matched {' '.join(args)} under {runs_dir}" if args else f"no runs under {runs_dir}"
        if options.format == "table":
            print(message)
            return 0
        print(message, file=sys.stderr)  # stdout stays parseable: an empty csv, [] or md table
    if options.format == "table":
        print(table(frame))
    elif options.format == "csv":
        print(frame.to_csv(index=False), end="")
    elif options.format == "json":
        print(frame.to_json(orient="records"))
    else:
        print(frame.to_markdown(index=False))
    return 0
