"""A multi-process (ddp) run whose other process dies: this process says so and records it.

Lightning's launcher watches the processes it started with a thread that polls every 5 s and, on
the first that ended with an error, SIGKILLs the others and this one. When its poll comes before
this process's next collective call (a slow step, a checkpoint being written, a loaded machine),
the run ends with exit 137, no message and its summary still "running". The thread below waits
``grace`` seconds first: gloo's "Connection closed by peer" at the next collective call then fails
the fit as any error does (the summary says "failed", the last line says how to resume), and only
a process still stuck after the grace (NCCL can wait for its timeout) is killed, with a line that
says why.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterator

from ablate.core.replaced import replaced

log = logging.getLogger(__name__)

GRACE_SECONDS = 30.0


def _observer_class():
    from lightning.fabric.strategies.launchers.subprocess_script import _ChildProcessObserver

    class PatientObserver(_ChildProcessObserver):
        """Lightning's observer with its termination replaced, and :meth:`close` to end it: once the
        fit is over, it neither logs nor kills (the fit's own last line stays the last line)."""

        grace = GRACE_SECONDS

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self._lock = threading.Lock()  # a check-and-log of _run and close() never interleave
            self._closed = self._failed = False

        def close(self) -> None:
            with self._lock:
                self._closed = True

        def _run(self) -> bool:
            with self._lock:
                return self._closed or super()._run()

        def _terminate_all(self) -> None:  # called by Lightning's _run, under the lock: no waiting here
            for proc in self._child_processes:
                proc.send_signal(signal.SIGKILL)  # a process that failed or stopped: the others cannot go on
            self._failed = True

        def run(self) -> None:
            super().run()  # Lightning's polling, until every process ended well or one failed
            if not self._failed:
                return
            time.sleep(self.grace)  # the fit fails by itself at its next collective call, and closes this
            with self._lock:
                if self._closed:
                    return
                dead = ", ".join(f"process {rank} (pid {proc.pid}) exit {proc.returncode}"
                                 for rank, proc in enumerate(self._child_processes, start=1) if proc.returncode)
                log.error("another process of this run ended (%s) and this one did not stop within %.0f s; it is "
                          "killed now; the same command resumes from the last checkpoint", dead, self.grace)
                logging.shutdown()
                os.kill(self._main_pid, signal.SIGKILL)

    return PatientObserver


@contextlib.contextmanager
def patient_rank_observer(grace: float = GRACE_SECONDS) -> Iterator[None]:
    """While open, processes Lightning starts for ddp are watched by :func:`_observer_class`'s
    thread (``grace`` seconds before this process is killed) instead of Lightning's own; on the
    way out the watching ends, so nothing it says can follow the fit's own last line."""
    from lightning.pytorch.strategies.launchers import subprocess_script

    observer, started = _observer_class(), []

    def launch(child_processes: list[subprocess.Popen]) -> None:
        thread = observer(main_pid=os.getpid(), child_processes=child_processes)
        thread.grace = grace
        thread.start()
        started.append(thread)

    try:
        with replaced(subprocess_script, "_launch_process_observer", launch):
            yield
    finally:
        for thread in started:
            thread.close()
