"""``python -m ablate.report``: regenerate Tables 1-3 from run folders (or from results.csv).

One report covers one benchmark (data name) and one budget. Without --data/--budget and with
several present, the pair with the most run folders is reported and the summary says so; run
again with --data/--budget for the others.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from . import build_report


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m ablate.report", description=__doc__)
    parser.add_argument("--runs", type=Path, default=Path("runs"),
                        help="folder holding the run folders (searched recursively)")
    parser.add_argument("--from-csv", type=Path, default=None,
                        help="rebuild from a results.csv written by an earlier report")
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    parser.add_argument("--data", default=None, help="benchmark name (data.name) to report")
    parser.add_argument("--budget", default=None, help="budget name to report")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Exit status: 0 all used runs intact, 1 runs left out as malformed (listed), 2 input refused."""
    args = parse_args(argv)
    source = args.from_csv if args.from_csv is not None else args.runs
    if not source.exists():
        return refuse(f"{source} does not exist")
    try:
        report = build_report(args.runs, args.out, args.data, args.budget, args.from_csv)
    except (OSError, ValueError, pd.errors.ParserError) as exc:  # an unusable results.csv
        return refuse(str(exc))
    print(report.summary())
    if report.malformed:
        print(f"ablate.report: {report.malformed} run(s) left out: their results failed the integrity "
              "checks (listed above); run them again", file=sys.stderr)
        return 1
    return 0


def refuse(message: str) -> int:
    print(f"ablate.report: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
