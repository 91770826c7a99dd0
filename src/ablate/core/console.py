"""What a command shows on the console: each log line once, progress that reads in a log as well as
on a terminal, a run's numbers as a text table, and nothing that is not ours to fix.

Nothing here imports torch or Lightning: ``ablate predict`` with a classic method uses it too.
"""

from __future__ import annotations

import logging
import math
import sys
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from typing import TypeVar

from ablate.core.metrics import METRICS
from ablate.core.splits import SPLIT_LABELS, SPLITS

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


class CountProgress:
    """The progress of ``total`` units of work done in steps of any size (``update(n)``), for work
    whose length is not known in advance (a prediction: a cloud of any size, a machine of any speed).

    Nothing for work done within ``delay`` seconds. Past that, on a terminal a tqdm bar with the
    rate and the time left; elsewhere (a log file, a pipe) a line at each tenth of the work done:
    ``normals: 40,000/100,000 points (40%), 2,345 points/s, about 25.6 s left``. ``show=False``:
    nothing.
    """

    def __init__(self, total: int, what: str, unit: str, show: bool = True, delay: float = 3.0):
        self.total, self.what, self.unit, self.show, self.delay = total, what, unit, show, delay
        self.done, self.tenths, self.bar = 0, 0, None
        self.start = time.monotonic()

    def __enter__(self) -> "CountProgress":
        if self.show and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc=self.what, unit=self.unit, unit_scale=True, delay=self.delay)
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()

    def update(self, n: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            return
        tenths, elapsed = self.done * 10 // max(self.total, 1), time.monotonic() - self.start
        passed, self.tenths = tenths > self.tenths, max(tenths, self.tenths)
        # No line for a tenth done within the delay, nor for the last: the command's own line says it is done.
        if not self.show or not passed or elapsed < self.delay or self.done >= self.total:
            return
        rate = self.done / elapsed
        log.info("%s: %s/%s %ss (%d%%), %s %ss/s, about %s left", self.what, f"{self.done:,}", f"{self.total:,}",
                 self.unit, 100 * self.done // self.total, f"{rate:,.0f}", self.unit,
                 duration((self.total - self.done) / rate))


TITLES = {"rmse": "RMSE (°)", "pgp5_percent": "PGP5 (%)", "pgp10_percent": "PGP10 (%)"}


def text_table(header: list[str], rows: list[list[str]], right: tuple[int, ...] = ()) -> str:
    """Rows of text as aligned columns under ``header``; columns in ``right`` right-aligned."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "  ".join(str(c).rjust(w) if i in right else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, rows)])


def missing(cell) -> bool:
    """Whether a table cell holds no value (None or NaN)."""
    return cell is None or (isinstance(cell, float) and math.isnan(cell))


def number(value) -> str:
    """A metric as shown (degrees, or PGP in percent) to 2 decimals; empty where missing."""
    return "" if missing(value) else f"{value:.2f}"


def split_order(*split_metrics: Mapping[str, object]) -> list[str]:
    """The splits that the metrics per split hold, in the paper's order (unknown ones last)."""
    found = list(dict.fromkeys(s for splits in split_metrics for s in splits))
    return [s for s in SPLITS if s in found] + [s for s in found if s not in SPLITS]


def metrics_table(splits: Mapping[str, Mapping[str, float]], average: Mapping[str, float], shapes: Mapping[str, int]) -> str:
    """RMSE / PGP5 / PGP10 of each split (readable names, the paper's order) and their Average, with
    the test shapes scored in each (shapes: split -> count)."""
    rows = [[SPLIT_LABELS.get(s, s), str(shapes.get(s, 0)), *(number(splits[s].get(m)) for m in METRICS)]
            for s in split_order(splits)]
    rows.append(["Average", str(sum(shapes.values())), *(number(average.get(m)) for m in METRICS)])
    return text_table(["split", "shapes", *(TITLES[m] for m in METRICS)], rows, right=(1, 2, 3, 4))
