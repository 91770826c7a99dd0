"""How far a patch reaches: the median distance from a query point to its r-th nearest neighbour,
as a fraction of the cloud's bounding-box diagonal, over the clean test shapes of a benchmark
folder (README, "What it shows there": the procedural default's 20,000 points against 100,000).

    python bench/patch_radius.py .cache/benchmarks/procedural .cache/benchmarks/procedural_100k
    python bench/patch_radius.py ../shared/data/pcpnet --shapes armadillo100k

Each shape's figure is the median over its first 500 evaluation (.pidx) points.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial import cKDTree

from ablate.data.pcpnet import read_shape, read_shape_list


def reach(root: str, name: str, r: int, queries: int) -> float:
    """Median distance to the r-th neighbour of the first ``queries`` .pidx points / the bounding-box diagonal."""
    cloud = read_shape(root, name)
    diagonal = np.linalg.norm(cloud.points.max(0) - cloud.points.min(0))
    distances, _ = cKDTree(cloud.points).query(cloud.points[cloud.pidx[:queries]], k=r + 1)  # the point itself first
    return float(np.median(distances[:, -1]) / diagonal)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("roots", nargs="+", help="benchmark folders (PCPNet layout)")
    parser.add_argument("--shapes", nargs="*", help="shape names (default: the folder's testset_no_noise.txt)")
    parser.add_argument("--r", type=int, default=256, help="points per patch")
    parser.add_argument("--queries", type=int, default=500, help="evaluation points per shape")
    args = parser.parse_args()
    for root in args.roots:
        names = args.shapes or read_shape_list(root, "testset_no_noise.txt")
        per_shape = [reach(root, name, args.r, args.queries) for name in names]
        print(f"{root}: {len(names)} shapes, r = {args.r}: median reach {np.median(per_shape):.4f} of the diagonal "
              f"(per shape {min(per_shape):.4f} to {max(per_shape):.4f})")


if __name__ == "__main__":
    main()
