"""How long the ``ablate`` command takes to start, as a user meets it (issue 23): each command a
fresh process, timed end to end (wall clock, from the start of the process to its exit).

Run from the repository root on a quiet machine:

    python bench/bench_startup.py [--cloud FILE] [--repeats 5] [--against OTHER_CHECKOUT]

Times ``ablate --help``, ``ablate predict --help`` and ``ablate predict method=jet input=CLOUD
output=TMP.normals`` (18 neighbours, order 2) on the 100,000-point armadillo, and prints the best
and the median of --repeats runs of each; for predict also the share spent before its
computation (Python, imports, composing the config), from the seconds the command itself reports.
Targets (issue 23, a quiet 2-core machine): ``ablate --help`` under 2 s, the predict under 3 s.
Last, torch's import alone in a fresh process, the part of every start-up that depends on the
machine's state more than on ablate.

The cloud: --cloud, else ../shared/data/pcpnet/armadillo100k.xyz (PCPNet's), else the mesh
benchmark's armadillo.xyz under .cache/benchmarks/meshes, else 100,000 points sampled from
../shared/data/meshes/armadillo.off with the benchmark's own sampling (ablate.data.recipe).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CANDIDATES = (Path("../shared/data/pcpnet/armadillo100k.xyz"), Path(".cache/benchmarks/meshes/armadillo.xyz"))
MESH = Path("../shared/data/meshes/armadillo.off")
COMPUTED = re.compile(r"\(([0-9.]+) s\)\s*$")  # the predict line's own seconds: "... -> OUT (6.9 s)"


def armadillo(given: Path | None, folder: Path) -> Path:
    """The 100k armadillo cloud: given, found, or sampled from its mesh into ``folder``."""
    if given is not None:
        return given
    for path in CANDIDATES:
        if path.is_file():
            return path
    import numpy as np

    from ablate.data.meshes import read_mesh
    from ablate.data.recipe import sample_mesh

    vertices, faces = read_mesh(MESH)
    points, _ = sample_mesh(vertices, faces, 100_000, np.random.default_rng(3627473))
    path = folder / "armadillo100k.xyz"
    np.savetxt(path, points, fmt="%.6f")
    return path


def cpu_seconds() -> float:
    """User + system CPU seconds of the finished child processes so far."""
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def run(args: list[str], checkout: Path | None = None) -> tuple[float, float, str]:
    """Wall-clock and CPU seconds of ``python -m ablate ARGS`` end to end, and its output; exits
    if it fails. With ``checkout``, that checkout's ablate runs, from its root."""
    env = None if checkout is None else {**os.environ, "PYTHONPATH": str(checkout.resolve() / "src")}
    start, cpu = time.perf_counter(), cpu_seconds()
    done = subprocess.run([sys.executable, "-m", "ablate", *args], capture_output=True, text=True, check=False,
                          env=env, cwd=checkout)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"ablate {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return seconds, cpu_seconds() - cpu, done.stdout + done.stderr


def report(name: str, runs: list[tuple[float, float, str]], target: float) -> None:
    """The best and median wall clock against ``target``, and the median CPU time (on a busy
    machine the wall clock grows with the load; the CPU time much less)."""
    times = [seconds for seconds, _, _ in runs]
    best, median = min(times), statistics.median(times)
    verdict = "meets" if median < target else "misses"
    print(f"{name}: best {best:.2f} s, median {median:.2f} s ({verdict} the {target:g} s target); "
          f"CPU median {statistics.median(cpu for _, cpu, _ in runs):.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cloud", type=Path, default=None, help="the cloud to predict (default: the 100k armadillo)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--against", type=Path, default=None,
                        help="another checkout (e.g. `git worktree add /tmp/before HEAD~1`): its predict and this "
                             "one's alternate, and the paired difference is printed")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cloud = armadillo(args.cloud, Path(tmp)).resolve()  # absolute: --against runs from its own root
        print(f"{sys.executable}; cloud {cloud}")
        run(["predict", "--help"])  # untimed: the files into the page cache, as for a user's second command
        report("ablate --help", [run(["--help"]) for _ in range(args.repeats)], 2)
        report("ablate predict --help", [run(["predict", "--help"]) for _ in range(args.repeats)], 2)
        command = ["predict", "method=jet", "neighbors=18", "jet_order=2", f"input={cloud}", f"output={tmp}/normals.normals"]
        if args.against is not None:
            compare(command, args.against, args.repeats)
        timed = [run(command) for _ in range(args.repeats)]
        report(f"ablate {' '.join(command[:4])} (100k points)", timed, 3)
        computed = [float(COMPUTED.search(output).group(1)) for _, _, output in timed]
        before = [seconds - inside for (seconds, _, _), inside in zip(timed, computed)]
        print(f"  of which reading the cloud, the normals and writing them: median {statistics.median(computed):.2f} s; "
              f"start-up before it (Python, imports, config): median {statistics.median(before):.2f} s")
        torch_alone = [torch_import_seconds() for _ in range(args.repeats)]
        print(f"  for scale, torch's import alone in a fresh process: best {min(torch_alone):.2f} s, "
              f"median {statistics.median(torch_alone):.2f} s (it varies with the machine's state; ablate cannot shorten it)")


def compare(command: list[str], checkout: Path, repeats: int) -> None:
    """The predict of ``checkout`` and this one's, alternated ``repeats`` times so that both meet
    the machine's same moments: each one's median and the median of the paired differences."""
    pairs = [(run(command, checkout)[0], run(command)[0]) for _ in range(repeats)]
    other, this = zip(*pairs)
    print(f"predict of {checkout}: median {statistics.median(other):.2f} s; this checkout's, alternated with it: "
          f"median {statistics.median(this):.2f} s; paired difference (that - this): median "
          f"{statistics.median(a - b for a, b in pairs):+.2f} s, mean {statistics.mean(a - b for a, b in pairs):+.2f} s")


def torch_import_seconds() -> float:
    """Seconds ``import torch`` takes in a fresh interpreter, timed inside it."""
    code = "import time; t = time.perf_counter(); import torch; print(time.perf_counter() - t)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(done.stdout)


if __name__ == "__main__":
    main()
