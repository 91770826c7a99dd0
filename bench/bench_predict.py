"""`ablate predict` on a 100k-point cloud: a trained run's model, and the classic jet.

Run from the repository root on a quiet machine:

    python bench/bench_predict.py --run RUN_DIR [--cloud ../shared/data/pcpnet/armadillo100k.xyz]
                                  [--chunk 64] [--repeats 3] [--profile 1024] [--busy 1 2] [--points N]
                                  [--save NORMALS.npy] [--against NORMALS.npy]

Times, wall clock, the whole computation of `ablate predict` after the cloud is read: KD-tree,
patches, network (or fit) and the frame back, in the CLI's thread settings, for the run's model and for
``method=jet neighbors=18 jet_order=2``; prints the best and the median of ``--repeats``.
Targets (issue 11): under 60 s for a budget=cpu model, under 15 s for the jet, on 2 cores.

``--busy 1 2`` then times the model's predict again beside 1, then 2, processes that keep a
core busy (a spinning Python loop each), and prints each slowdown against the quiet time of
the same run. Losing the cores' share explains (cores + N) / cores: 1.5x beside one on 2 cores,
2x beside two; the target (issue 24) is at most about 2.2x and 3.3x.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

from ablate.cli import prepare_process

prepare_process()  # first, as the CLI does: OpenMP's wait policy before torch loads
import numpy as np
import torch

from ablate.pipeline.classic import estimate_normals
from ablate.data.clouds import read_cloud
from ablate.pipeline.predict import learned_normals
from ablate.pipeline.trained import load_run
from timing import wall_times


def timed(fn, repeats: int) -> tuple[float, float]:
    times = wall_times(fn, repeats)
    return min(times), statistics.median(times)


@contextmanager
def busy(n: int):
    """n processes, each spinning one core, for the duration of the block."""
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True, help="a complete trained run folder")
    parser.add_argument("--cloud", type=Path, default=Path("../shared/data/pcpnet/armadillo100k.xyz"))
    parser.add_argument("--chunk", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--busy", type=int, nargs="*", default=[], metavar="N",
                        help="also time the model's predict beside N busy processes (each N given)")
    parser.add_argument("--points", type=int, default=None, help="only the cloud's first N points")
    parser.add_argument("--save", type=Path, default=None, help="write the model's normals to this .npy file")
    parser.add_argument("--against", type=Path, default=None, help="compare the model's normals with this .npy file")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="also profile the model on the first N patches and print where its time goes")
    args = parser.parse_args()
    points = read_cloud(args.cloud)[:args.points]
    trained = load_run(args.run)
    print(f"{args.cloud.name}: {len(points)} points; torch {torch.__version__}, {torch.get_num_threads()} threads")

    normals = []

    def model():
        normals[:] = [learned_normals(points, trained.module, trained.points_per_patch, args.chunk,
                                      progress=False).normals]

    best, median = timed(model, args.repeats)
    print(f"model of {args.run} (r={trained.points_per_patch}, chunk {args.chunk}): best {best:.1f} s, "
          f"median {median:.1f} s, {len(points) / best:.0f} points/s")
    if args.save:
        np.save(args.save, normals[0])
    if args.against:
        compare(normals[0], np.load(args.against))
    for n in args.busy:
        with busy(n):
            busy_best, busy_median = timed(model, args.repeats)
        print(f"  beside {n} busy process{'es' if n > 1 else ''}: best {busy_best:.1f} s, median {busy_median:.1f} s: "
              f"{busy_median / median:.2f}x the quiet median (the cores' share alone: "
              f"{(torch.get_num_threads() + n) / torch.get_num_threads():.2f}x)")
    best, median = timed(lambda: estimate_normals(points, "jet", neighbors=18, order=2), args.repeats)
    print(f"jet, 18 neighbours, order 2: best {best:.2f} s, median {median:.2f} s")
    if args.profile:
        profile(points, trained, args.profile)


def compare(normals: np.ndarray, reference: np.ndarray) -> None:
    """Print how normals (N, 3) differ from reference (N, 3): points differing in any bit, and the
    unoriented angles between them (degrees)."""
    differing = int((normals != reference).any(axis=1).sum())
    a, b = normals.astype(np.float64), reference.astype(np.float64)
    cos = np.abs((a * b).sum(1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    angle = np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))
    print(f"against the saved normals: {differing} of {len(a)} points differ; angle median "
          f"{np.median(angle):.2g}°, 99th percentile {np.percentile(angle, 99):.2g}°, largest {angle.max():.2g}°")


@torch.no_grad()
def profile(points: np.ndarray, trained, n: int) -> None:
    """The model's operators on n patches (after one untimed pass), by their own CPU time; and its
    matrix-product work (torch's flop counter), per patch and for the whole cloud (one patch a point)."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile
    from torch.utils.flop_counter import FlopCounterMode

    from ablate.data.patches import PatchExtractor

    extractor = PatchExtractor(points)
    patches = extractor.extract(extractor.spatial_order[:n], trained.points_per_patch)
    estimator = trained.module.estimator
    estimator(patches.points, fitted_only=True)
    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        estimator(patches.points, fitted_only=True)
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=8))
    with FlopCounterMode(display=False) as counter:
        estimator(patches.points, fitted_only=True)
    per_patch = counter.get_total_flops() / n
    print(f"matrix products: {per_patch / 1e6:.1f} MFLOP a patch, {per_patch * len(points) / 1e12:.2f} TFLOP "
          f"for the {len(points):,} points")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
