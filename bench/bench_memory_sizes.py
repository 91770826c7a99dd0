"""The bytes behind the memory checks (ablate.core.memory): a drawn training patch
(pipeline/checks.py, BYTES_PER_DRAWN_PATCH) and a point of a benchmark build
(data/benchmark.py, BUILD_BYTES_PER_POINT).

    python bench/bench_memory_sizes.py [--patches 20000000] [--points 300000 1500000]

Each measurement runs in a fresh process and prints the growth of its peak resident memory
(``ru_maxrss``) divided by the count: an epoch's draw of patches (both datamodule.draws) and its shuffle, as
PatchDataModule makes them; and a procedural build of one training and one test shape.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

DRAW = """
import resource, numpy as np
from ablate.data.datamodule import PatchDataModule
count, clouds, size = {count}, 8, 100_000
module = PatchDataModule.__new__(PatchDataModule)
module.cloud = lambda name: type("C", (), {{"points": np.empty((size, 3))}})
module.draws, module.train_names, module.seed, module.patches_per_shape = "{draws}", list(range(clouds)), 0, count // clouds
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
pairs = module._train_pairs(0)
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) * 1024 / len(pairs))
"""

BUILD = """
import resource, sys, tempfile
sys.path.insert(0, "tests")
import ablate.data.benchmark
from support import build_procedural
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
build_procedural(f"data.root={{tempfile.mkdtemp()}}", "data.n_points={points}", "data.n_eval=50", "data.train=[box]",
                 "data.test=[torus]", "data.analytic=[]", "data.validation=[]")
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) * 1024 / {points})
"""


def measured(code: str) -> float:
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--patches", type=int, default=20_000_000)
    parser.add_argument("--points", type=int, nargs="+", default=[300_000, 1_500_000])
    args = parser.parse_args()
    for draws in ("per_shape", "pooled"):  # datamodule.draws
        print(f"drawn patch ({draws}): {measured(DRAW.format(count=args.patches, draws=draws)):.1f} bytes each "
              f"({args.patches:,} patches)")
    for points in args.points:
        print(f"benchmark build: {measured(BUILD.format(points=points)):.0f} bytes a point ({points:,} points a cloud)")


if __name__ == "__main__":
    main()
