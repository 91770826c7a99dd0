"""Classic PCA / jet normals for every point of a 100k cloud: ours vs CGAL, side by side.

Run from the repository root (needs the `cgal` package and the PCPNet armadillo):

    python bench/bench_classic.py [--cloud ../shared/data/pcpnet/armadillo100k.xyz] [--k 18]
                                  [--repeats 7] [--threads 2]

For each method (jet of order 2, PCA) it times, interleaved, ``--repeats`` runs of
* CGAL: ``jet_estimate_normals(point_set, k, degree_fitting=2)`` / ``pca_estimate_normals``
  on a Point_set_3 read once beforehand (CGAL's own kd-tree build and queries are inside the call;
  copying its normals back to Python is not timed). The PyPI build runs them in parallel: the
  printed CPU / wall ratio shows how many cores each side kept busy;
* ours: ``ablate.pipeline.classic.estimate_normals`` (KD-tree build, (k + 1)-NN neighbourhoods, the fit,
  rotation back), with ``--threads`` torch threads; the KD-tree queries use every core.
OMP_WAIT_POLICY defaults to PASSIVE (see below). It prints min and median wall times, the ratio
ours / CGAL of the minima, and the angular agreement of the two sets of normals (unoriented,
degrees).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

# Sleeping (not spinning) OpenMP workers: on a loaded 2-core machine spinning workers steal the
# core from the one doing the work and make 2-thread torch 5-10x slower. Must precede torch.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import torch
import CGAL.CGAL_Point_set_3 as cgal_ps3
import CGAL.CGAL_Point_set_processing_3 as cgal_psp3
from ablate.pipeline.classic import estimate_normals


def ours(points: np.ndarray, method: str, k: int) -> np.ndarray:
    return estimate_normals(points, method, neighbors=k, order=2).normals


def cgal(point_set, method: str, k: int) -> None:
    if method == "jet":
        cgal_psp3.jet_estimate_normals(point_set, k, degree_fitting=2)
    else:
        cgal_psp3.pca_estimate_normals(point_set, k)


def unoriented_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.abs((a * b).sum(-1))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cloud", default=str(Path(__file__).resolve().parents[2] / "shared/data/pcpnet/armadillo100k.xyz"))
    parser.add_argument("--k", type=int, default=18)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    points = np.loadtxt(args.cloud, dtype=np.float64)
    point_set = cgal_ps3.Point_set_3()
    point_set.read(args.cloud)
    print(f"{args.cloud}: {len(points)} points, k = {args.k}, {args.threads} threads, {args.repeats} repeats")
    ours(points[:1000], "jet", args.k)  # warm-up: first-call allocations, imports

    for method in ("jet", "pca"):
        t_cgal, t_ours, cpu_cgal, cpu_ours = [], [], 0.0, 0.0
        for _ in range(args.repeats):
            start, cpu = time.perf_counter(), time.process_time()
            cgal(point_set, method, args.k)
            t_cgal.append(time.perf_counter() - start)
            cpu_cgal += time.process_time() - cpu
            start, cpu = time.perf_counter(), time.process_time()
            normals = ours(points, method, args.k)
            t_ours.append(time.perf_counter() - start)
            cpu_ours += time.process_time() - cpu
        reference = np.array([(n.x(), n.y(), n.z()) for n in point_set.normals()])
        diff = unoriented_degrees(normals, reference)
        print(
            f"{method}: CGAL min {min(t_cgal):.3f} s (median {np.median(t_cgal):.3f}), "
            f"ours min {min(t_ours):.3f} s (median {np.median(t_ours):.3f}), "
            f"ours/CGAL {min(t_ours) / min(t_cgal):.2f}; CPU/wall CGAL {cpu_cgal / sum(t_cgal):.1f}, "
            f"ours {cpu_ours / sum(t_ours):.1f}; "
            f"difference median {np.median(diff):.1e} deg, max {diff.max():.1e} deg"
        )


if __name__ == "__main__":
    main()
