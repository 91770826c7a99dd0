"""Peak memory of a sweep (``-m``) against its number of jobs: the jobs run one after another in
one process, so a finished job's data must be freed before the next, or the peak grows with the
sweep (it did by 1 GB a job, until ablate.cli.train collected each job's reference cycles).

    python bench/bench_sweep_memory.py [--jobs 1 6] [--data meshes] [--budget smoke]

Run from the repository root (the benchmark's paths are the config's, relative to it). Each sweep
is ``python -m ablate -m data=DATA budget=BUDGET +experiment=baseline seed=0,...,N-1`` in a fresh
process, its runs in a temporary folder (``hydra.sweep.dir``); printed: its wall time and peak
resident memory (the child's ``ru_maxrss``). A benchmark not yet built is built inside the first
sweep's time.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def sweep(jobs: int, data: str, budget: str) -> tuple[float, float]:
    """(seconds, peak GB) of one sweep of ``jobs`` baseline runs (seeds 0..jobs-1)."""
    seeds = ",".join(str(seed) for seed in range(jobs))
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "ablate", "-m", f"data={data}", f"budget={budget}",
                               "+experiment=baseline", f"seed={seeds}", f"hydra.sweep.dir={folder}"],
                              capture_output=True, text=True)
        seconds = time.perf_counter() - start
    if done.returncode:
        sys.exit(f"the sweep of {jobs} jobs failed:\n{done.stderr[-2000:]}")
    # ru_maxrss: the largest child so far (KiB on Linux), so sweeps run from the smallest up.
    return seconds, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 6], help="sweep sizes, smallest first")
    parser.add_argument("--data", default="meshes")
    parser.add_argument("--budget", default="smoke")
    args = parser.parse_args()
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    for jobs in sorted(args.jobs):
        seconds, peak = sweep(jobs, args.data, args.budget)
        print(f"{jobs} job(s), data={args.data} budget={args.budget}: {seconds:.0f} s, peak {peak:.2f} GB", flush=True)


if __name__ == "__main__":
    main()
