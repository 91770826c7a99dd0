"""Stopping on a signal: SIGTERM and SIGHUP end a command as Ctrl-C does, and a parallel sweep
stops its workers, and waits for them, before it stops.

Python's default SIGTERM ends a process on the spot: a benchmark build, a prediction or an
evaluation stopped that way left its run ``running`` and a temporary file behind. Here SIGTERM
raises :class:`Stopped` (core/stopped.py), a KeyboardInterrupt, so that every cleanup and every
handler of Ctrl-C runs; inside a fit Lightning's own handler, which calls this one after its own,
stops the fit at its next batch instead, and inside a prediction the module stops it at its next
batch (model/lit.py), as Lightning's prediction loop does not.

joblib (``hydra/launcher=parallel``) stops a sweep on a signal by killing its worker processes
before they record their runs, or, on SIGTERM, not at all: they trained on without their sweep.
Here the sweep's process passes SIGINT, SIGTERM and SIGHUP on to its workers as SIGTERM and waits
until each has recorded its run and ended; a worker whose sweep is gone (SIGKILL) stops itself
the same way, so no worker outlives its sweep.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path

from ablate.core.stopped import Stopped

SWEEP_PID = "ABLATE_SWEEP_PID"  # a sweep's process id, set for the worker processes it starts
WORKER_STOP_S = 120  # how long a sweep waits for its workers to record their runs before it kills them
RESUME = "run the same command to resume"


_hung_up = False  # once SIGHUP came: the SIGTERM it becomes exits 129, not 143


def hung_up() -> bool:
    return _hung_up


def install() -> None:
    """The handlers of every command: SIGTERM stops it as Ctrl-C does, SIGHUP as SIGTERM does."""
    signal.signal(signal.SIGTERM, _terminated)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, _hang_up)


def _terminated(signum, frame) -> None:
    if signal.getsignal(signal.SIGTERM) is not _terminated:
        return  # called by Lightning's handler after its own: the fit stops at its next batch
    raise Stopped(signal.SIGHUP if _hung_up else signal.SIGTERM)


def _hang_up(signum, frame) -> None:
    """SIGHUP (the terminal closed) is taken as SIGTERM, by whichever handler SIGTERM has now."""
    global _hung_up
    _hung_up = True
    handler = signal.getsignal(signal.SIGTERM)
    if callable(handler):
        handler(signal.SIGTERM, frame)


# ----------------------------------------------------------------------------- a sweep's process


def stop_workers_with_the_sweep() -> None:
    """In a sweep's process (``-m``), before its launcher starts any worker."""
    os.environ[SWEEP_PID] = str(os.getpid())
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, _sweep_signalled)


_sweep_stopping = False


def _sweep_signalled(signum, frame) -> None:
    global _hung_up, _sweep_stopping
    if _sweep_stopping:
        return  # already waiting for the workers
    if signum == signal.SIGHUP:
        _hung_up = True
    workers = _workers()
    if not workers and not _started_workers():  # the basic launcher: the runs are in this process, stopped as a single run is
        if signum == signal.SIGINT:
            raise Stopped(signal.SIGINT)
        if signal.getsignal(signal.SIGTERM) is not _sweep_signalled:
            handler = signal.getsignal(signal.SIGTERM)
            if callable(handler) and signum == signal.SIGHUP:
                handler(signal.SIGTERM, frame)  # Lightning's: a fit under way stops at its next batch
            return
        raise Stopped(signal.SIGHUP if _hung_up else signal.SIGTERM)
    _sweep_stopping = True
    for pid in workers:
        _send(pid, signal.SIGTERM)
    deadline = time.monotonic() + WORKER_STOP_S
    while (alive := [pid for pid in workers if _alive(pid)]) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in alive:
        _send(pid, signal.SIGKILL)
    ended = len(workers) - len(alive)
    message = f"interrupted: the sweep stopped its worker processes, each run begun is recorded as interrupted (or complete); {RESUME}"
    if alive:
        message = (f"interrupted: {ended} of the sweep's {len(workers)} worker processes stopped in {WORKER_STOP_S} s "
                   f"and were killed; their runs resume from their last checkpoint; {RESUME}")
    raise Stopped(signal.SIGHUP if _hung_up else signum, message)


def _started_workers() -> bool:
    """Whether this process started joblib's worker processes (loky's executor), which may all
    have ended by now: Ctrl-C at a terminal reaches them too, and they can be done first."""
    reusable = sys.modules.get("joblib.externals.loky.reusable_executor")
    return getattr(reusable, "_executor", None) is not None


def _workers() -> list[int]:
    """The worker processes joblib's loky backend started for this process (Linux: /proc)."""
    me, found = str(os.getpid()), []
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            ppid = (entry / "stat").read_text().rsplit(")", 1)[1].split()[1]
            if ppid == me and b"popen_loky_posix" in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
        except (OSError, IndexError):
            continue  # it ended while we looked
    return found


def _alive(pid: int) -> bool:
    """Whether ``pid`` still runs (a zombie, ended but not yet waited for, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def _send(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


# ----------------------------------------------------------------------------- a sweep's worker

_worker_of: int | None = None  # the sweep process this worker serves, once it became one
_running = False  # whether a run is under way in this worker
_worker_stopping = False


def become_sweep_worker() -> bool:
    """Whether this process is a worker of a parallel sweep; if so, from the first call on, a
    signal stops its run (one signal: Ctrl-C at a terminal reaches the workers too, and the sweep
    passes it on as SIGTERM) and a watcher stops it when its sweep's process is gone."""
    global _worker_of
    if _worker_of is None:
        if os.environ.get(SWEEP_PID) != str(os.getppid()):
            return False
        _worker_of = os.getppid()
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(signum, _worker_signalled)
        threading.Thread(target=_watch_sweep, name="ablate-sweep-watch", daemon=True).start()
    if _worker_stopping:
        end_worker(signal.SIGTERM)  # a run queued after the stop began: not begun
    return True


def run_in_worker(run):
    """``run()`` as the worker's one run under way; a stop ends the worker once it is recorded."""
    global _running
    _running = True
    try:
        return run()
    except (KeyboardInterrupt, SystemExit):
        if _worker_stopping:
            end_worker(signal.SIGTERM)
        raise
    finally:
        _running = False


def _worker_signalled(signum, frame) -> None:
    global _worker_stopping
    first, _worker_stopping = not _worker_stopping, True
    if not _running:
        end_worker(signum)  # between runs: nothing to record
    if not first:
        return  # the run is being recorded: a second signal must not cut that short
    if signum != signal.SIGINT and signal.getsignal(signal.SIGTERM) is not _worker_signalled:
        return  # called by Lightning's SIGTERM handler after its own: the fit stops at its next batch
    raise Stopped(signum)


def _watch_sweep() -> None:
    while os.getppid() == _worker_of:
        time.sleep(1.0)
    os.kill(os.getpid(), signal.SIGTERM)  # the sweep is gone (SIGKILL): stop as it would have told us


def end_worker(signum: int) -> None:
    """End this worker now, its logs flushed: joblib must not give it another run."""
    logging.shutdown()
    os._exit(128 + signum)
