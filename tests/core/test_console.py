"""Progress that reads in a log as well as on a terminal (ablate.core.console)."""

from __future__ import annotations

import logging
from types import SimpleNamespace

from ablate.core import console
from ablate.core.console import CountProgress


def test_count_progress_off_a_terminal_is_a_line_a_tenth_once_past_the_delay(monkeypatch, caplog):
    """issue 36: a learned predict of 100k points ran 160 s without a word. Off a terminal (pytest's
    captured stderr) a line at each tenth done, with the rate and the time left, from 3 s on."""
    clock = [0.0]
    monkeypatch.setattr(console, "time", SimpleNamespace(monotonic=lambda: clock[0]))
    caplog.set_level(logging.INFO, logger="ablate")
    with CountProgress(100_000, "normals", "point") as bar:
        for _ in range(20):  # 5% a second: the delay ends at 15%
            clock[0] += 1.0
            bar.update(5_000)
    lines = [r.getMessage() for r in caplog.records]
    assert lines[0] == "normals: 20,000/100,000 points (20%), 5,000 points/s, about 16.0 s left"
    assert [line.split("(")[1].split(")")[0] for line in lines] == [f"{p}%" for p in range(20, 100, 10)]


def test_count_progress_says_nothing_for_short_work_or_when_told(monkeypatch, caplog):
    clock = [0.0]
    monkeypatch.setattr(console, "time", SimpleNamespace(monotonic=lambda: clock[0]))
    caplog.set_level(logging.INFO, logger="ablate")
    for show, step in ((True, 0.1), (False, 1.0)):  # all done in 2 s; 20 s but show=False
        with CountProgress(1_000, "normals", "point", show=show) as bar:
            for _ in range(20):
                clock[0] += step
                bar.update(50)
    assert caplog.records == []
