"""A run says how it is doing: one log line for the benchmark build and per epoch off a terminal
(progress bars on one), none of Lightning's banner, and its numbers per split at the end."""

from __future__ import annotations

import fcntl
import logging
import os
import pty
import re
import struct
import subprocess
import sys
import termios

import pandas as pd

from ablate import runs
from ablate.core.console import duration, progress
from ablate.core.splits import SPLIT_LABELS
from support import REPO

# A benchmark too small to build slowly, in a fresh folder each time: its build is part of the run.
TINY = ["data.n_points=3000", "data.n_eval=50", "data.train=[box,torus]", "data.test=[octahedron]",
        "data.analytic=[sphere_analytic]", "data.validation=[octahedron]"]
EPOCH = re.compile(r"\] - epoch (\d+)/2: train loss [0-9.e+-]+, validation RMSE [0-9.]+°, [0-9.]+ s(, about [0-9.]+ s left)?$")
LIGHTNING_NOISE = ("GPU available", "TPU available", "Modules in train mode", "Total Flops", "FLOPs", "💡")


def smoke(run_dir, data_root, **popen) -> subprocess.Popen:
    """`python -m ablate budget=smoke` on a fresh tiny benchmark, started."""
    command = [sys.executable, "-m", "ablate", "budget=smoke", f"data.root={data_root}", *TINY, f"hydra.run.dir={run_dir}"]
    return subprocess.Popen(command, cwd=REPO, env={**os.environ, "HYDRA_FULL_ERROR": "0"}, **popen)


def test_off_a_terminal_each_epoch_is_one_line_and_the_end_a_table(tmp_path):
    process = smoke(tmp_path / "run", tmp_path / "data", stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    console, _ = process.communicate(timeout=600)
    assert process.returncode == 0, console
    log = (tmp_path / "run" / "run.log").read_text()
    for text in (console, log):
        assert "\r" not in text  # no progress bar redrawn into the log
        assert not [noise for noise in LIGHTNING_NOISE if noise in text]
        lines = text.splitlines()
        # The build, then the training: a line each, once.
        assert sum(f"building the benchmark in {tmp_path / 'data'}: 18 clouds" in line for line in lines) == 2  # start, end
        assert sum("training epochs 1-2, " in line for line in lines) == 1
        assert [int(m.group(1)) for m in map(EPOCH.search, lines) if m] == [1, 2]
    summary = runs.read_summary(tmp_path / "run")
    shapes = pd.read_csv(tmp_path / "run" / runs.METRICS_CSV, dtype={"split": str}, keep_default_na=False).groupby("split").size()
    table = console[console.index("Average RMSE"):]
    # Every split by its readable name, with its shapes and the summary's numbers; then where to look further.
    for split, values in summary.splits.items():
        assert re.search(rf"^{re.escape(SPLIT_LABELS[split])} +{shapes[split]} +{values['rmse']:.2f} +"
                         rf"{values['pgp5_percent']:.2f} +{values['pgp10_percent']:.2f}$", table, re.MULTILINE), split
    assert re.search(rf"^Average +{shapes.sum()} +{summary.average['rmse']:.2f} ", table, re.MULTILINE)
    assert f"ablate runs show {tmp_path / 'run'}" in table and f"tensorboard --logdir {tmp_path / 'run'}" in table


def test_on_a_terminal_the_bars_stay_and_the_lines_sit_above_them(tmp_path):
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 160, 0, 0))  # a width tqdm can draw in
    process = smoke(tmp_path / "run", tmp_path / "data", stdout=child, stderr=child)
    os.close(child)
    chunks = []
    while True:
        try:
            chunk = os.read(main, 65536)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(main)
    assert process.wait(timeout=600) == 0
    screen = b"".join(chunks).decode("utf-8", "replace")
    assert "Epoch 1: 100%" in screen  # Lightning's bar, drawn on the terminal
    assert not [noise for noise in LIGHTNING_NOISE if noise in screen]
    # Each epoch's line once, on a line of its own: written above the bar, not into it. What
    # shows of a line is what follows its last carriage return (the terminal ends lines in \r\n).
    lines = [line.rstrip("\r").rsplit("\r", 1)[-1] for line in screen.split("\n")]
    assert [int(m.group(1)) for m in map(EPOCH.search, lines) if m and m.string.startswith("[")] == [1, 2]


def test_progress_off_a_terminal_says_how_far_and_how_long(caplog):
    with caplog.at_level(logging.INFO, logger="ablate"):
        assert list(progress(["a", "b", "c"], "building X", "cloud", every=0)) == ["a", "b", "c"]
        assert list(progress(["a"], "quiet", "cloud", show=False)) == ["a"]
    messages = [record.getMessage() for record in caplog.records]
    assert messages[0] == "building X: 3 clouds"
    assert [m.split(",")[0] for m in messages[1:3]] == ["building X: 1/3 clouds", "building X: 2/3 clouds"]
    assert all(re.search(r", about [0-9.]+ s left$", m) for m in messages[1:3])
    assert re.fullmatch(r"building X: 3 clouds in [0-9.]+ s", messages[3]) and len(messages) == 4


def test_durations_read_as_a_person_says_them():
    assert [duration(s) for s in (8.24, 59.94, 185, 3599.6, 7380)] == ["8.2 s", "59.9 s", "3 min 05 s", "1 h 00 min", "2 h 03 min"]
