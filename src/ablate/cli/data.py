"""``ablate data``: the public datasets ablate can download, and ``ablate data fetch NAME``.

    ablate data                          each dataset: what it is, its terms, where it goes, whether it is there
    ablate data fetch meshes|pcpnet [--mirror URL]
"""

from __future__ import annotations

import argparse
import logging
import sys

from ablate.cli import guarded
from ablate.data.fetch import MARKER, datasets, fetch, fetched_folder

EXAMPLES = """examples:
  ablate data                    what can be fetched, and what is already there
  ablate data fetch meshes       the 27 meshes of data=meshes (about 30 MB), checked file by file
  ablate data fetch pcpnet       the official PCPNet clouds (pclouds.zip) for data=pcpnet
  ablate data fetch meshes --mirror http://host/copies/   the same files from a copy under their own names

The data go to $ABLATE_CACHE/downloads/NAME (default .cache/downloads/NAME), where data=meshes and
data=pcpnet find them when data.mesh_dir / data.root (../shared/data/...) does not exist. A cut
download resumes when run again; a second fetch checks the files and downloads nothing.
"""


def parser() -> argparse.ArgumentParser:
    parse = argparse.ArgumentParser(prog="ablate data", description="the public datasets ablate can download (meshes, pcpnet), each file checked by its SHA-256",
                                    epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parse.add_subparsers(dest="action")
    get = sub.add_parser("fetch", help="download a dataset into the data cache, each file checked by its SHA-256")
    get.add_argument("name", choices=sorted(datasets()), help="the dataset")
    get.add_argument("--mirror", metavar="URL", help="a base URL, or a folder, holding the downloads under their own file names")
    return parse


def listing() -> str:
    lines = []
    for name, dataset in datasets().items():
        folder = fetched_folder(name)
        state = "fetched" if (folder / MARKER).is_file() else "not fetched"
        lines += [f"{name}: {dataset.description}", f"  {state}: {folder}", f"  terms: {dataset.terms}", ""]
    return "\n".join(lines + ["fetch one: ablate data fetch NAME"])


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log = logging.getLogger("ablate")
    log.addHandler(handler)
    log.setLevel(logging.INFO)

    def body() -> None:
        if args.action is None:
            print(listing())
            return
        dataset = datasets()[args.name]
        print(f"terms of use: {dataset.terms}", file=sys.stderr)
        folder = fetch(dataset, mirror=args.mirror)
        print(f"{args.name}: {folder.resolve()} (data={args.name} reads it when its configured folder does not exist)")

    return guarded(body, interrupted="interrupted: run the same command to resume the download")
