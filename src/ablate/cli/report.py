"""``ablate report``: build the tables of conf/table/ from run folders (and/or a results.csv).

One report covers one benchmark (data name) and one budget. Without --data/--budget and with
several present, the pair with the most run folders is reported and the summary says so; run
again with --data/--budget for the others. A table of your own: --config-dir DIR (a folder
with table/NAME.yaml and any components it names, as given to the sweep's hydra.searchpath).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ablate.cli import guarded

EXAMPLES = """examples:
  ablate report --out my_report                      every table from the run folders under runs/, into my_report/
  ablate report --runs runs --data meshes --budget cpu --table table3 --out /tmp/report
  ablate report --from-csv reports/results.csv --out /tmp/report   the tables again from a report's results
  ablate report --runs runs --runs ../elsewhere/runs --out /tmp/report   runs trained in two places, as one
"""


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ablate report", description=__doc__, epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, action="append", default=None,
                        help="folder holding the run folders, searched recursively (repeatable: runs "
                             "trained in several places; default: runs, unless --from-csv is given)")
    parser.add_argument("--from-csv", type=Path, default=None,
                        help="a results.csv written by an earlier report (with --runs: both)")
    parser.add_argument("--table", action="append", default=None,
                        help="a table file's name (repeatable; default: every table)")
    parser.add_argument("--config-dir", type=Path, action="append", default=[],
                        help="a config folder added to the search path (repeatable)")
    parser.add_argument("--note", default=None, help="a line for the report's provenance")
    parser.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                        help="an override the sweep was given, applied to every column (repeatable)")
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    parser.add_argument("--data", default=None, help="benchmark name (data.name) to report")
    parser.add_argument("--budget", default=None, help="budget name to report")
    parser.add_argument("--overwrite", "--replace", action="store_true",
                        help="write over a report in --out built from runs this one lacks, and over files there "
                             "ablate did not write or that were edited since (both refused otherwise)")
    parser.add_argument("--claims", type=Path, default=None,
                        help="a claims file checked against the tables into claims.md (default: claims.yaml in --out)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Exit status: 0 all used runs intact, 1 runs left out as malformed (listed), 2 input refused."""
    import pandas as pd

    from ablate.report import build_report

    args = parser().parse_args(argv)
    runs = args.runs if args.runs is not None or args.from_csv is not None else [Path("runs")]

    def body() -> int:
        from ablate.cli.writable import unwritable
        from ablate.data.protected import protected_folder

        for source in (*(runs or ()), args.from_csv, args.claims):
            if source is not None and not source.exists():
                raise FileNotFoundError(f"{source} does not exist")
        blocked = unwritable(args.out)
        if blocked is not None:  # a file (was "[Errno 17] File exists"), a read-only folder
            raise ValueError(f"--out {args.out}: {blocked} is not a folder ablate can write in; give --out a folder "
                             "for the report's files (made if missing)")
        protected = protected_folder(args.out, runs=True)
        if protected is not None:
            raise ValueError(f"--out {args.out}: {protected}; give --out a folder outside it")
        try:
            report = build_report(runs, args.out, args.data, args.budget, args.from_csv, args.table,
                                  args.config_dir, args.override, args.note, args.claims, args.overwrite)
        except pd.errors.ParserError as exc:  # an unusable results.csv
            raise ValueError(str(exc)) from None
        print(report.summary())
        if not report.runs:
            print(f"ablate report: no run folders or results found in {', '.join(str(x) for x in (*(runs or ()), args.from_csv) if x)}; "
                  "the tables are empty (is --runs the folder the sweeps wrote to?)", file=sys.stderr)
        if report.malformed:
            print(f"ablate report: {report.malformed} run(s) left out: their results failed the integrity "
                  "checks (listed above); run them again", file=sys.stderr)
            return 1
        return 0

    return guarded(body)
