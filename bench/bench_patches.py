"""Time patch extraction: 5,000 queries, r = 256, on a 100k-point cloud, both data paths.

    python bench/bench_patches.py [--queries 5000] [--r 256] [--repeats 5] [--device cpu]

The loaders' path (datamodule.device=null): KD-trees on the CPU. The device path
(datamodule.device=auto): exact distances + top-k on ``--device`` (here the CPU unless told).
Uses the official armadillo (../shared/data/pcpnet/armadillo100k.xyz) if present, else a
synthetic cloud of 100,000 points on a sphere. Prints the best of the repeats, as patches/s.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from ablate.data.patches import PatchExtractor, make_patches
from ablate.geometry.knn import nearest_neighbors
from ablate.data.pcpnet import read_shape
from timing import wall_times

ARMADILLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "pcpnet"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=5000)
    parser.add_argument("--r", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu", help="device of the device path (cpu, cuda)")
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
    kd = min(wall_times(lambda: extractor.extract(query, args.r), args.repeats))
    cloud = torch.as_tensor(points, dtype=torch.float64, device=args.device)
    queries = torch.as_tensor(query, device=args.device)

    sync = torch.cuda.synchronize if cloud.is_cuda else None
    device = min(wall_times(lambda: make_patches(cloud, *nearest_neighbors(cloud, queries, args.r)), args.repeats,
                            sync=sync))
    print(f"{source}: {len(points)} points, {args.queries} patches of r={args.r} "
          f"({os.cpu_count()} CPUs, torch threads {torch.get_num_threads()}), best of {args.repeats}:")
    print(f"  loaders, KD-trees (datamodule.device=null): {args.queries / kd:9.0f} patches/s "
          f"(spatial sort and KD-tree {build:.3f} s once per cloud)")
    print(f"  device path on {args.device} (datamodule.device=auto): {args.queries / device:9.0f} patches/s")


if __name__ == "__main__":
    main()
