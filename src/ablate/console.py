"""What a command shows on the console: each log line once, and nothing that is not ours to fix."""

from __future__ import annotations

import logging
import warnings


def quiet_console() -> None:
    """Each log line once, without Lightning's advertising tips or its dependencies' deprecation notes.

    The `lightning` package gives its logger a console handler of its own, and the logger also
    propagates to Hydra's handlers (console and the run's log file): each line would show twice.
    The deprecations are in Lightning's and torch's own calls (e.g. torch's LeafSpec, called by
    Lightning's _pytree), not in anything a user can change.
    """
    lightning_log = logging.getLogger("lightning")
    for handler in list(lightning_log.handlers):
        lightning_log.removeHandler(handler)
    for handler in logging.getLogger().handlers:
        handler.addFilter(lambda record: not str(record.msg).startswith("💡 Tip"))
    for category in (DeprecationWarning, FutureWarning):
        warnings.filterwarnings("ignore", category=category, module=r"(lightning|torch|lightning_utilities)\.")
    warnings.filterwarnings("ignore", message=r".*LeafSpec.* is deprecated")
