"""Where a whole run's wall time goes: one ``ablate`` training run, its time split into phases.

Run from the repository root (a benchmark already built under $ABLATE_CACHE, so that no build is timed):

    ABLATE_CACHE=DIR python bench/profile_run.py [--runs-dir DIR] [OVERRIDE ...]

The overrides default to Table 3's baseline at r = 256, ``data=meshes budget=cpu +experiment=baseline``;
the run goes to the folder run/ under --runs-dir (default: a fresh temporary folder). It runs in this process
through ``ablate.cli.main``, as ``python -m ablate`` does, with a clock around the functions each
phase is made of, and prints each phase's seconds and share of the wall time, from the process's
start to the end of the command. The clocks only call what they wrap: the run computes what it
computes without them.

A phase's time excludes the phases it calls (the optimiser's step runs the forward and the
backward inside it, through Lightning's closure); inside validation, test evaluation and figures
no data, forward or fit is split off (they count to them; the figures are split off the test
evaluation, which calls them). "start-up" is the interpreter,
the imports, Hydra's config, the checks and building the module and trainer; "training loop" is
what the fit does besides its phases (Lightning's loop, logging, the checkpoints at epoch ends);
"records" is what follows the training outside the test evaluation and the figures.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

from ablate.cli import prepare_process

prepare_process()  # first, as the CLI does: OpenMP's wait policy before torch loads
import lightning.pytorch.loops.evaluation_loop as evaluation_loop  # noqa: E402
import torch  # noqa: E402

import ablate.cli  # noqa: E402
import ablate.pipeline.train as pipeline_train  # noqa: E402
import ablate.pipeline.trainer as pipeline_trainer  # noqa: E402
from ablate.data.datamodule import BatchPlan, PatchBatches, PatchDataModule, _CloudStore  # noqa: E402
from ablate.model.fit import JetFitter  # noqa: E402
from ablate.model.lit import NormalEstimationModule  # noqa: E402

DEFAULT = ["data=meshes", "budget=cpu", "+experiment=baseline"]
ORDER = ("start-up", "data and patches", "forward", "jet fit", "backward", "optimiser", "training loop",
         "validation", "test evaluation", "figures", "records")
WHOLE = {"validation", "test evaluation", "figures"}
TRAINING_PARTS = {"data and patches", "forward", "jet fit", "backward", "optimiser"}  # not split off inside WHOLE


def since_process_start() -> float:
    """Seconds since this process started (Linux: /proc/self/stat's start time against boot time)."""
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    started = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of the whole line
    return time.clock_gettime(time.CLOCK_BOOTTIME) - started


class PhaseClock:
    """Exclusive wall time per phase: a stack of open phases, each charged until it opens another."""

    def __init__(self, root: str, already: float):
        self.totals: dict[str, float] = defaultdict(float)
        self.calls: Counter = Counter()
        self.totals[root] = already
        self.stack = [[root, time.perf_counter()]]

    def enter(self, phase: str) -> None:
        now = time.perf_counter()
        top = self.stack[-1]
        self.totals[top[0]] += now - top[1]
        self.stack.append([phase, now])
        self.calls[phase] += 1

    def leave(self) -> None:
        now = time.perf_counter()
        phase, start = self.stack.pop()
        self.totals[phase] += now - start
        self.stack[-1][1] = now

    def splitting(self, phase: str) -> bool:
        return phase not in TRAINING_PARTS or not any(open_ in WHOLE for open_, _ in self.stack)

    def wrap(self, owner, name: str, phase: str, after=None) -> None:
        original = getattr(owner, name)

        @functools.wraps(original)  # inspect.signature sees the original's (the estimator reads its fit's)
        def timed(*args, **kwargs):
            if not self.splitting(phase):
                return original(*args, **kwargs)
            self.enter(phase)
            try:
                return original(*args, **kwargs)
            finally:
                self.leave()
                if after:
                    after()

        setattr(owner, name, timed)


def machine() -> str:
    names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
             if line.startswith("model name")]
    return f"{names[0] if names else platform.processor()}, {os.cpu_count()} CPUs"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs-dir", type=Path, default=None)
    parser.add_argument("overrides", nargs="*", default=DEFAULT)
    args = parser.parse_args()
    clock = PhaseClock("start-up", since_process_start())

    def after_training() -> None:  # what the root charges from now on
        clock.stack[0][0] = "records"

    clock.wrap(pipeline_trainer, "ensure_benchmark", "data and patches")
    clock.wrap(pipeline_train, "benchmark_record", "data and patches")
    for owner, name in ((PatchDataModule, "setup"), (PatchDataModule, "on_after_batch_transfer"),
                        (_CloudStore, "cloud"), (_CloudStore, "extractor"),  # reading clouds, KD-trees
                        (PatchBatches, "__getitem__"), (BatchPlan, "batches")):
        clock.wrap(owner, name, "data and patches")
    clock.wrap(NormalEstimationModule, "training_step", "forward")
    clock.wrap(JetFitter, "forward", "jet fit")  # nn.Module.__call__ looks it up on the class
    clock.wrap(NormalEstimationModule, "backward", "backward")
    clock.wrap(NormalEstimationModule, "optimizer_step", "optimiser")
    clock.wrap(NormalEstimationModule, "optimizer_zero_grad", "optimiser")
    clock.wrap(pipeline_train, "train", "training loop", after=after_training)
    clock.wrap(evaluation_loop._EvaluationLoop, "run", "validation")  # the sanity check, each epoch's, the last
    clock.wrap(pipeline_train, "last_validation", "validation")
    clock.wrap(pipeline_train, "predict_all", "test evaluation")
    clock.wrap(pipeline_train, "score_and_record", "test evaluation")
    clock.wrap(pipeline_train, "write_figures", "figures")

    runs_dir = args.runs_dir or Path(tempfile.mkdtemp(prefix="profile_run-"))
    overrides = [*args.overrides, f"hydra.run.dir={runs_dir / 'run'}"]
    load = os.getloadavg()[0]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                           text=True).stdout.strip()  # before the run, which imports the code as it is now
    sys.argv = ["ablate", *overrides]
    try:
        ablate.cli.main()
    except SystemExit as stop:
        if stop.code:
            raise
    clock.enter("end")  # charges the root up to here
    wall = sum(seconds for phase, seconds in clock.totals.items())
    print(f"\n`ABLATE_CACHE=... python bench/profile_run.py {' '.join(args.overrides)}` at {commit}"
          f"{' (with uncommitted changes)' if dirty else ''}; {machine()}; torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after; "
          f"run folder {runs_dir / 'run'}")
    print("\n| phase | seconds | share | calls |\n|---|---:|---:|---:|")
    for phase in ORDER:
        print(f"| {phase} | {clock.totals.get(phase, 0.0):.1f} | {clock.totals.get(phase, 0.0) / wall:.1%} "
              f"| {clock.calls.get(phase, '')} |")
    print(f"| **whole run** | **{wall:.1f}** | 100% | |")


if __name__ == "__main__":
    main()
