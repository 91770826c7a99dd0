"""Time patch extraction: 5,000 queries, r = 256, on a 100k-point cloud.

    python bench/bench_patches.py [--queries 5000] [--r 256] [--repeats 5]

Uses the official armadillo (../shared/data/pcpnet/armadillo100k.xyz) if present, else a
synthetic cloud of 100,000 points on a sphere. Prints the best of the repeats.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from ablate.data.patches import PatchExtractor
from ablate.data.pcpnet import read_shape

ARMADILLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "pcpnet"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=5000)
    parser.add_argument("--r", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    if (ARMADILLO / "armadillo100k.xyz").is_file():
        points, source = read_shape(ARMADILLO, "armadillo100k").points, "armadillo100k"
    else:
        rng = np.random.default_rng(0)
        points = rng.normal(size=(100_000, 3))
        points /= np.linalg.norm(points, axis=1, keepdims=True)
        source = "synthetic sphere"
    query = np.random.default_rng(1).choice(len(points), args.queries, replace=False)
    t0 = time.perf_counter()
    extractor = PatchExtractor(points)
    extractor.neighbors(query[:1], args.r)  # builds the KD-tree for this r
    build = time.perf_counter() - t0
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        extractor.extract(query, args.r)
        times.append(time.perf_counter() - t0)
    print(
        f"{source}: {len(points)} points, spatial sort and KD-tree {build:.3f} s; {args.queries} patches of r={args.r}: "
        f"best {min(times):.3f} s, median {np.median(times):.3f} s over {args.repeats} "
        f"({os.cpu_count()} CPUs, torch threads {torch.get_num_threads()})"
    )


if __name__ == "__main__":
    main()
