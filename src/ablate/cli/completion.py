"""Tab completion for every subcommand, through Hydra's: ``eval "$(ablate -sc install=bash)"``
installs a shell function that runs ``ablate -sc query=SHELL`` with the command line in COMP_LINE.

Hydra completes the overrides of one app, from a line that starts with the program. So the line's
subcommand is taken out of it and that subcommand answers: a Hydra app with the keys of its own
config (each app reads all of conf/, whose other groups are training's), an argparse one with its
options when an option is being typed (otherwise nothing, and the shell completes file names: the
run folders and files these take). The word after ``ablate`` also completes to a subcommand.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import re
import sys

from ablate.cli import SUBCOMMANDS
from ablate.core.config import CONF_DIR


def shell_completion(args: list[str]) -> int:
    """``ablate ... -sc query=SHELL``: print the completions of COMP_LINE; any other ``-sc``
    (install=SHELL, uninstall=SHELL, none: Hydra's page about it) is training's app, whose
    program name (``ablate``) is the one the installed shell function completes."""
    shell = next((arg.split("=", 1)[1] for arg in args if arg.startswith("query=")), None)
    if shell is not None:
        print(complete(os.environ.get("COMP_LINE", ""), shell))
        return 0
    from ablate.cli import train

    sys.argv = ["ablate", *(args[1:] if args[0] in SUBCOMMANDS else args)]
    return train.main(sys.argv[1:])


def complete(line: str, shell: str) -> str:
    """The completions of the command line ``line`` (``ablate predict in``), as Hydra's completion
    for ``shell`` prints them."""
    words = line.split()
    typing_subcommand = len(words) < 2 or (len(words) == 2 and not line.endswith(" ") and words[1].isidentifier())
    name = "train"
    if not typing_subcommand and words[1] in SUBCOMMANDS:
        name = words[1]
        line = re.sub(r"^(\s*\S+\s+)\S+\s?", r"\1", line)  # `ablate predict in` -> `ablate in`
    module = importlib.import_module(f"ablate.cli.{SUBCOMMANDS[name][0]}")
    found = _hydra(module, name, line, shell) if hasattr(module, "task") else _options(module.parser(), line)
    if typing_subcommand:
        found = [*SUBCOMMANDS, *found]
    return ("\n" if shell == "fish" else " ").join(found)


def _hydra(module, name: str, line: str, shell: str) -> list[str]:
    """What the Hydra app of subcommand ``name`` offers for ``line``: for training every group and
    key; for the others only their config's keys (and Hydra's own)."""
    own = None if name == "train" else {"hydra", *_config_keys(module.CONFIG)}
    os.environ["COMP_LINE"] = line
    sys.argv = [f"ablate {name}", "-sc", f"query={shell}"]
    answer = io.StringIO()
    with contextlib.redirect_stdout(answer):
        module.task()
    found = answer.getvalue().split()
    if own is None:
        return found
    # `+group=`, `~key`, `key.sub=`, `group/option`: the key is what comes before `=`, `.` or `/`.
    return [word for word in found if re.split(r"[=./]", word.lstrip("+~"), maxsplit=1)[0] in own]


def _config_keys(config_name: str) -> set[str]:
    """The top-level keys of conf/CONFIG_NAME.yaml composed."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return set(compose(config_name))


def _options(parser, line: str) -> list[str]:
    """An argparse subcommand's options when the word being typed starts with ``-``, else none."""
    word = "" if line.endswith(" ") else (line.split() or [""])[-1]
    if not word.startswith("-"):
        return []
    return [flag for action in parser._actions for flag in action.option_strings]  # argparse lists them nowhere public
