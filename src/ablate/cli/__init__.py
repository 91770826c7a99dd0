"""The ``ablate`` command: one entry point, its subcommands, and one error handler for all.

``ablate [key=value ...]`` trains and evaluates one run (``-m``: a sweep); ``ablate SUBCOMMAND``
runs the others. Everything global a command needs (the OpenMP wait policy, the config
resolvers) is set here, when a command starts: importing ``ablate`` as a library changes nothing.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable

# name -> (module under ablate.cli, one line for `ablate --help`)
SUBCOMMANDS = {
    "train": ("train", "train and evaluate one run (the default: `ablate key=value ...`; -m sweeps)"),
    "predict": ("predict", "normals for a point cloud, from a trained run or a classic method"),
    "evaluate": ("evaluate", "a trained run or another method's results on any benchmark"),
    "build": ("build", "build (or check) a benchmark folder"),
    "report": ("report", "the tables of conf/table/ from run folders or a results.csv"),
    "runs": ("runs", "list, filter, show and compare run folders"),
    "sheet": ("sheet", "error maps of several runs side by side"),
}


def prepare_process() -> None:
    """What every command sets before it imports torch or composes a config."""
    # OpenMP workers that sleep rather than spin while waiting. On a small CPU machine with any
    # other load (a second run, a test suite) spinning workers steal the cores doing the work:
    # measured on 2 cores, a smoke run took 68 s instead of 8.5 s. Must be set before torch loads
    # OpenMP; an explicit setting by the user wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from ablate.resolvers import register_resolvers

    register_resolvers()


def guarded(body: Callable[[], int | None], interrupted: str = "interrupted", every_error: bool = False) -> int:
    """Run a command's body: its exit status, with every expected failure as one line on stderr.

    Bad settings, bad files and refused run folders (ValueError and its subclasses ConfigError and
    the format errors, RunFolderError, OSError) print ``error: MESSAGE`` and give 2; with
    ``every_error`` any other Exception too (a run, whose folder keeps the traceback). Ctrl-C
    prints ``interrupted`` (or what the command says it left) and gives 130.
    """
    from ablate.runs.folder import RunFolderError

    expected = Exception if every_error else (ValueError, RunFolderError, OSError)
    try:
        return body() or 0
    except KeyboardInterrupt:
        print(interrupted, file=sys.stderr)
        return 130
    except expected as err:
        text = str(err).strip() or type(err).__name__
        print(f"error: {' '.join(text.splitlines())}", file=sys.stderr)
        return 2


def quote_non_ascii(args: list[str]) -> list[str]:
    """``key=value`` overrides whose value holds non-ASCII letters, quoted for Hydra's override
    grammar (which reads only ASCII unquoted): ``input=données.ply`` -> ``input='données.ply'``."""
    quoted = []
    for arg in args:
        key, equals, value = arg.partition("=")
        if equals and not arg.startswith("-") and not value.isascii() and value[:1] not in ("'", '"'):
            arg = f"{key}='" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"
        quoted.append(arg)
    return quoted


def usage() -> str:
    width = max(map(len, SUBCOMMANDS))
    lines = ["usage: ablate [SUBCOMMAND] [key=value ...]", "", "subcommands:"]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in SUBCOMMANDS.items()]
    lines += ["", "Each subcommand's own page: ablate SUBCOMMAND --help (training's config groups: ablate train --help)."]
    return "\n".join(lines)


def main() -> None:
    """The ``ablate`` console script (also ``python -m ablate``)."""
    prepare_process()
    args = sys.argv[1:]
    if args[:1] in (["--help"], ["-h"]):
        print(usage())
        return
    name = args[0] if args and args[0] in SUBCOMMANDS else "train"
    if args and args[0] == name:
        args = args[1:]
    module = importlib.import_module(f"ablate.cli.{SUBCOMMANDS[name][0]}")
    prog = "ablate" if name == "train" else f"ablate {name}"
    args = quote_non_ascii(args)
    sys.argv = [prog, *args]
    sys.exit(module.main(args))
