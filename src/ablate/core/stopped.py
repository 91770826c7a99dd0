"""The exception a stopping signal raises (SIGINT, SIGTERM, SIGHUP): a KeyboardInterrupt, so that
every cleanup and every handler of Ctrl-C runs, carrying the exit status and the last line.
cli/stopping.py installs the handlers that raise it; code below the commands raises it where a
signal is only noted (Lightning's prediction loop never looks at its SIGTERM flag)."""

from __future__ import annotations


class Stopped(KeyboardInterrupt):
    """A signal that stops the command: its exit status (128 + the signal) and its last line."""

    def __init__(self, signum: int, message: str = "interrupted") -> None:
        super().__init__(message)
        self.code, self.message = 128 + signum, message
