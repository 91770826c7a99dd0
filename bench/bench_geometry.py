"""Time the pieces of the classic path on the 100k official armadillo: k-NN backends, 3x3 solvers.

    python bench/bench_geometry.py [--repeats 7]

k-NN (points and trees in Morton order, as PatchExtractor holds them; every backend uses all cores):
* every point, k = 19 (CGAL's k = 18 plus the point): pykdtree and cKDTree, and pykdtree queried
  in chunks of 16,384 instead of once;
* 5,000 random points, k = 512 (a patch): pykdtree and cKDTree.
Solvers, on the 100k k = 19 neighbourhoods (covariance included, 16,384 patches per chunk):
``pca_frame`` and ``pca_normals`` (closed form) against ``torch.linalg.eigh`` on the same covariances.
Prints the best of the repeats in milliseconds.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # as the ablate command sets it; before torch

import numpy as np
import pykdtree.kdtree as pykdtree
import torch
from scipy.spatial import cKDTree

from ablate.geometry.knn import morton_order
from ablate.data.pcpnet import read_shape
from ablate.geometry.pca import map_chunks, pca_frame, pca_normals, weighted_covariance
from timing import wall_times

ARMADILLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "pcpnet"
CHUNK = 16384


def best_ms(fn, repeats: int) -> float:
    return 1e3 * min(wall_times(fn, repeats, warmup=1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    points = read_shape(ARMADILLO, "armadillo100k").points
    cloud = points[morton_order(points)]
    small, large = pykdtree.KDTree(cloud), cKDTree(cloud)
    patch_queries = cloud[np.sort(np.random.default_rng(1).choice(len(cloud), 5000, replace=False))]
    r = args.repeats
    print(f"armadillo100k, {os.cpu_count()} CPUs, torch threads {torch.get_num_threads()}, best of {r} (ms)")
    print(f"k-NN every point, k=19: pykdtree {best_ms(lambda: small.query(cloud, k=19), r):.1f}, "
          f"cKDTree {best_ms(lambda: large.query(cloud, k=19, workers=-1), r):.1f}, "
          f"pykdtree in chunks {best_ms(lambda: [small.query(cloud[s:s + CHUNK], k=19) for s in range(0, len(cloud), CHUNK)], r):.1f}")
    print(f"k-NN 5000 points, k=512: pykdtree {best_ms(lambda: small.query(patch_queries, k=512), r):.1f}, "
          f"cKDTree {best_ms(lambda: large.query(patch_queries, k=512, workers=-1), r):.1f}")

    _, idx = small.query(cloud, k=19)
    neighborhoods = torch.from_numpy(cloud[idx.astype(np.int64)])
    covariances = map_chunks(lambda p, w: weighted_covariance(p), neighborhoods, None)
    with torch.no_grad():
        print(f"solvers, 100k patches: covariance {best_ms(lambda: map_chunks(lambda p, w: weighted_covariance(p), neighborhoods, None), r):.1f}, "
              f"pca_frame {best_ms(lambda: pca_frame(neighborhoods), r):.1f}, "
              f"pca_normals {best_ms(lambda: pca_normals(neighborhoods), r):.1f}, "
              f"eigh on the covariances {best_ms(lambda: [torch.linalg.eigh(c) for c in covariances.split(CHUNK)], r):.1f}")


if __name__ == "__main__":
    main()
