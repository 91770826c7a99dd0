"""What a command shows on the console: each log line once, progress that reads in a log as well as
on a terminal, a finished run's numbers, and nothing that is not ours to fix.

Nothing here imports torch or Lightning: ``ablate predict`` with a classic method uses it too.
"""

from __future__ import annotations

import logging
import shlex
import sys
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TypeVar

log = logging.getLogger("ablate")

T = TypeVar("T")

# Lightning's lines about itself rather than the run, by logger: the accelerator banner (the
# training's first line names its device instead), the checkpoint it restores (the runner's resume
# line names it), each CUDA process's visible devices, and tips advertising other packages.
LIGHTNING_NOISE = {
    "lightning.pytorch.utilities.rank_zero": ("GPU available:", "TPU available:", "HPU available:", "💡 Tip",
                                              "Restoring states from the checkpoint", "Restored all states from the checkpoint"),
    "lightning.pytorch.accelerators.cuda": ("LOCAL_RANK:",),
}


class _DropPrefixes(logging.Filter):
    """Drops the records whose message starts with one of ``prefixes``."""

    def __init__(self, prefixes: tuple[str, ...]):
        super().__init__()
        self.prefixes = prefixes

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(self.prefixes)


def quiet_console() -> None:
    """Each log line once, without Lightning's banner and tips or its dependencies' deprecation notes.

    The `lightning` package gives its logger a console handler of its own, and the logger also
    propagates to Hydra's handlers (console and the run's log file): each line would show twice.
    The banner and tips are dropped where they are logged, so they reach no handler (the run's log
    included). The deprecations are in Lightning's and torch's own calls (e.g. torch's LeafSpec,
    called by Lightning's _pytree), not in anything a user can change.
    """
    lightning_log = logging.getLogger("lightning")
    for handler in list(lightning_log.handlers):
        lightning_log.removeHandler(handler)
    for name, prefixes in LIGHTNING_NOISE.items():
        logger = logging.getLogger(name)
        if not any(isinstance(f, _DropPrefixes) for f in logger.filters):  # a sweep calls this per job
            logger.addFilter(_DropPrefixes(prefixes))
    for category in (DeprecationWarning, FutureWarning):
        warnings.filterwarnings("ignore", category=category, module=r"(lightning|torch|lightning_utilities)\.")
    warnings.filterwarnings("ignore", message=r".*LeafSpec.* is deprecated")


def duration(seconds: float) -> str:
    """``8.2 s``, ``3 min 05 s`` or ``2 h 03 min``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, secs = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {secs:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def progress(items: Sequence[T], what: str, unit: str, show: bool = True, every: float = 30.0) -> Iterator[T]:
    """``items``, with the progress of the work done on each as it is asked for the next.

    A line when the work starts and one when it ends, in every case (the run's log keeps them);
    between them a tqdm bar on a terminal, and elsewhere (a log file, a pipe, a batch job, where a
    bar is carriage-return garbage) a line every ``every`` seconds with the expected time left.
    ``show=False``: nothing.
    """
    if not show:
        yield from items
        return
    total = len(items)
    start = last = time.monotonic()
    log.info("%s: %d %ss", what, total, unit)
    if sys.stderr.isatty():
        from tqdm import tqdm

        yield from tqdm(items, desc=what, unit=unit)
    else:
        for done, item in enumerate(items, 1):
            yield item
            now = time.monotonic()
            if now - last >= every and done < total:
                last = now
                left = (now - start) / done * (total - done)
                log.info("%s: %d/%d %ss, %s, about %s left", what, done, total, unit, duration(now - start), duration(left))
    log.info("%s: %d %ss in %s", what, total, unit, duration(time.monotonic() - start))


def finished(summary, run_dir: Path, shapes: Mapping[str, int]) -> str:
    """What a completed run says last: its Average RMSE and folder, RMSE / PGP5 / PGP10 per split
    (readable names) and the commands that show more. summary: its ablate.runs.schema.Summary;
    shapes: split -> test shapes scored."""
    from ablate.runs.query import metrics_table

    run_dir = Path(run_dir)
    data, budget = summary.data.get("name"), summary.budget
    commands = [(["ablate", "runs", "show", str(run_dir)], "its settings, provenance and numbers")]
    if (run_dir / "tensorboard").is_dir():
        commands.append((["tensorboard", "--logdir", str(run_dir)], "losses, validation RMSE, figures"))
    if (run_dir / "figures").is_dir():
        commands.append((["ls", str(run_dir / "figures")], "error maps and patch views"))
    # A run folder of the usual layout, ROOT/<data>/<budget>/<experiment>/<name>: the tables of
    # the runs under ROOT that it is a column of.
    if len(run_dir.parts) > 4 and (run_dir.parents[2].name, run_dir.parents[1].name) == (data, budget):
        root = run_dir.parents[3]
        commands.append((["ablate", "report", "--runs", str(root), "--data", str(data), "--budget", str(budget),
                          "--out", str(root / "report")], "the tables (conf/table/) it is part of"))
    width = max(len(shlex.join(c)) for c, _ in commands)
    return "\n".join([f"Average RMSE {summary.average['rmse']:.2f} deg -> {run_dir}", metrics_table(summary, shapes),
                      "look further:", *(f"  {shlex.join(c):<{width}}  {what}" for c, what in commands)])
