"""The ``ablate`` command: one entry point, its subcommands, and one error handler for all.

``ablate [key=value ...]`` trains and evaluates one run (``-m``: a sweep); ``ablate SUBCOMMAND``
runs the others. Everything global a command needs (the OpenMP wait policy, the config
resolvers) is set here, when a command starts: importing ``ablate`` as a library changes nothing.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from collections.abc import Callable

from ablate.cli import stopping
from ablate.cli.keys import check_keys

# name -> (module under ablate.cli, one line for `ablate --help`)
SUBCOMMANDS = {
    "train": ("train", "train and evaluate one run (the default: `ablate key=value ...`; -m sweeps)"),
    "predict": ("predict", "normals for a point cloud, from a trained run or a classic method"),
    "evaluate": ("evaluate", "a trained run or another method's results on any benchmark"),
    "build": ("build", "build (or check) a benchmark folder"),
    "data": ("data", "the public datasets (meshes, pcpnet): what they are, and `ablate data fetch NAME`"),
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
    stopping.install()
    from ablate.runs.resolvers import register_resolvers

    register_resolvers()


def guarded(body: Callable[[], int | None], interrupted: str = "interrupted", every_error: bool = False) -> int:
    """Run a command's body: its exit status, with every expected failure as one line on stderr.

    Bad settings, bad files and refused run folders (ValueError and its subclasses ConfigError and
    the format errors, RunFolderError, OSError) print ``error: MESSAGE`` and give 2; with
    ``every_error`` any other Exception too (a run, whose folder keeps the traceback). Ctrl-C
    prints ``interrupted`` (or what the command says it left) and gives 130; SIGTERM likewise
    143 and SIGHUP 129 (:mod:`ablate.cli.stopping`).
    """
    try:
        return body() or 0
    except KeyboardInterrupt as stop:
        print(interrupted, file=sys.stderr)
        return stop.code if isinstance(stop, stopping.Stopped) else 130
    except SystemExit as stop:
        code = signal_status(stop)
        if code is None:
            raise
        print(interrupted, file=sys.stderr)
        return code
    except Exception as err:
        if not (every_error or _expected(err)):
            raise
        text = str(err).strip() or type(err).__name__
        print(f"error: {' '.join(text.splitlines())}", file=sys.stderr)
        return 2


def signal_status(stop: SystemExit) -> int | None:
    """130 (Ctrl-C), 143 (SIGTERM) or 129 (SIGHUP) if Lightning turned that signal into ``stop``, else None.

    Lightning ends a fit or predict on Ctrl-C with SystemExit(1), raised while it handles the
    KeyboardInterrupt, and on SIGTERM with its SIGTERMException, a SystemExit that exits 0.
    """
    if isinstance(stop.__context__, KeyboardInterrupt):
        if not isinstance(stop.__context__, stopping.Stopped):
            return 130
        code = stop.__context__.code  # a SIGTERM noted by Lightning may have been a SIGHUP
        return 128 + signal.SIGHUP if code == 128 + signal.SIGTERM and stopping.hung_up() else code
    exceptions = sys.modules.get("lightning.pytorch.utilities.exceptions")  # only Lightning raises it
    if exceptions is None or not isinstance(stop, exceptions.SIGTERMException):
        return None
    return 129 if stopping.hung_up() else 143


def _expected(err: Exception) -> bool:
    """Whether ``err`` is a bad setting, file or run folder (what :func:`guarded` makes one line)."""
    # A RunFolderError can only come from a loaded ablate.runs.folder: looked up, not imported,
    # so that a command that never touches a run folder does not load pandas for this check.
    folder = sys.modules.get("ablate.runs.folder")
    if isinstance(err, BrokenPipeError):  # the reader of the output went away: main() ends quietly
        return False
    return isinstance(err, (ValueError, OSError)) or (folder is not None and isinstance(err, folder.RunFolderError))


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
    lines += ["", "Each subcommand's own page: ablate SUBCOMMAND --help (training's config groups: ablate train --help).",
              'Tab completion, subcommands included: eval "$(ablate -sc install=bash)" (zsh: install=zsh, fish: install=fish).']
    return "\n".join(lines)


def main() -> None:
    """The ``ablate`` console script (also ``python -m ablate``)."""
    args = sys.argv[1:]
    if args[:1] in (["--help"], ["-h"]):
        print(usage())
        return
    prepare_process()
    if {"-sc", "--shell-completion"} & set(args):
        from ablate.cli.completion import shell_completion

        sys.exit(shell_completion(args))
    name = args[0] if args and args[0] in SUBCOMMANDS else "train"
    if args and args[0] == name:
        args = args[1:]
    prog = "ablate" if name == "train" else f"ablate {name}"
    args = quote_non_ascii(args)
    # Lightning starts a multi-device run's other processes by running sys.argv[0] again (unless
    # under python -m): for training it stays the program that runs, not only its name.
    sys.argv = [sys.argv[0] if name == "train" else prog, *args]
    try:
        module = importlib.import_module(f"ablate.cli.{SUBCOMMANDS[name][0]}")
        config = getattr(module, "CONFIG", None)  # a Hydra command: its keys checked first
        code = guarded(lambda: check_keys(config, f"ablate {name}", args)) if config else 0
        code = code or module.main(args)
    except BrokenPipeError:  # the reader stopped reading (`ablate train --help | head`): not an error
        # Python flushes stdout again at exit: send that to /dev/null, not into the closed pipe.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 1
    except (KeyboardInterrupt, SystemExit) as stop:
        # A signal before a command's own handler (imports, Hydra's composition) or in a sweep (-m).
        if isinstance(stop, stopping.Stopped):
            code, message = stop.code, stop.message
        else:
            code, message = (130 if isinstance(stop, KeyboardInterrupt) else signal_status(stop)), "interrupted"
        if code is None:
            raise
        print(message, file=sys.stderr)
    sys.exit(code)
