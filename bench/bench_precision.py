"""`ablate predict ... precision=bf16` against the float32 default on a 100k-point cloud.

Run from the repository root:

    python bench/bench_precision.py [--run src/ablate/shipped/full-cpu]
                                    [--cloud ../shared/data/pcpnet/armadillo100k.xyz] [--repeats 1]

Times `ablate predict`'s computation (learned_normals, in the CLI's thread settings) at both
precisions in alternating rounds, so that another process's load falls on both, and prints each
one's best and the ratio with the load average before and after; then the unoriented angle
between the two precisions' normals over every point (median, p99, max) and each one's RMSE
against the ground truth beside the cloud (NAME.normals) at its PCPNet evaluation points
(NAME.pidx, or every point without one). bf16 pays only where the CPU multiplies bfloat16 in
hardware (AVX512-BF16, AMX); elsewhere torch emulates it, much slower than float32.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ablate.cli import prepare_process

prepare_process()  # first, as the CLI does: OpenMP's wait policy before torch loads
import numpy as np
import torch

from ablate.data.clouds import read_cloud
from ablate.data.pcpnet import parse_table
from ablate.core.metrics import angle_errors, shape_metrics
from ablate.pipeline.predict import learned_normals
from ablate.pipeline.trained import load_run
from timing import wall_times

PRECISIONS = ("32", "bf16")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, default=Path("src/ablate/shipped/full-cpu"))
    parser.add_argument("--cloud", type=Path, default=Path("../shared/data/pcpnet/armadillo100k.xyz"))
    parser.add_argument("--chunk", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=1, help="timed rounds, each precision once per round")
    args = parser.parse_args()
    points = read_cloud(args.cloud)
    truth = parse_table(args.cloud.with_suffix(".normals"), 3, np.float64)
    pidx = args.cloud.with_suffix(".pidx")
    index = parse_table(pidx, 1, np.int64).ravel() if pidx.is_file() else np.arange(len(points))
    trained = load_run(args.run)
    print(f"{args.cloud.name}: {len(points)} points, {len(index)} evaluation points; run {args.run}; "
          f"torch {torch.__version__}, {torch.get_num_threads()} threads; load average {os.getloadavg()[0]:.1f}")
    normals: dict[str, np.ndarray] = {}
    times: dict[str, list[float]] = {p: [] for p in PRECISIONS}
    for _ in range(args.repeats):  # alternate, so that a busy moment does not hit one precision only
        for precision in PRECISIONS:
            def step(precision=precision):
                normals[precision] = learned_normals(points, trained.module, trained.points_per_patch, args.chunk,
                                                     progress=False, precision=precision).normals
            times[precision] += wall_times(step, 1)
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    rmse = {p: shape_metrics(angle_errors(normals[p][index], truth[index]))["rmse"] for p in PRECISIONS}
    for precision in PRECISIONS:
        print(f"precision={precision:<5} best {min(times[precision]):7.1f} s  "
              f"({len(points) / min(times[precision]):6.0f} points/s)  RMSE {rmse[precision]:.4f}°")
    print(f"bf16 / fp32 time: {min(times['bf16']) / min(times['32']):.2f}x; "
          f"RMSE bf16 - fp32: {rmse['bf16'] - rmse['32']:+.4f}°")
    angles = angle_errors(normals["bf16"], normals["32"])
    print(f"bf16 against fp32, every point: median {np.median(angles):.4f}°, p99 {np.percentile(angles, 99):.3f}°, "
          f"max {angles.max():.2f}°; bit-equal normals: {np.mean((normals['bf16'] == normals['32']).all(axis=1)):.1%}")


if __name__ == "__main__":
    main()
