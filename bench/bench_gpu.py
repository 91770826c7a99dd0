"""What a GPU does at budget=paper settings (r = 256, batch 512, full width, both transformers):
training and inference patches/s of DeepFit and of the full method (update + top-k, k = 50),
in float32 and bf16-mixed, with peak GPU memory; and patches/s of both data paths.

    python bench/bench_gpu.py [--device cuda] [--steps 10]

Runs in a few minutes on one GPU. The networks see synthetic noisy quadric patches (their speed
does not depend on the data); the data paths a synthetic 100k-point sphere. ``--device cpu``
runs the same on the CPU (slowly: a check that the script works).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from ablate.core.config import CONF_DIR
from ablate.runs.resolvers import register_resolvers
from ablate.data.patches import PatchExtractor, make_patches
from ablate.geometry.knn import nearest_neighbors
from ablate.model.lit import NormalEstimationModule
from timing import wall_times


def module(experiment: str, device: str) -> NormalEstimationModule:
    register_resolvers()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", [f"+experiment={experiment}", "budget=paper", "k=50"])
    return NormalEstimationModule.from_config(cfg).to(device)


def quadric_patches(batch: int, r: int, device: str) -> tuple[torch.Tensor, torch.Tensor]:
    xy = torch.rand(batch, r, 2, device=device) * 2 - 1
    z = 0.3 * xy[..., :1].square() - 0.2 * xy[..., 1:].square() + 0.01 * torch.randn(batch, r, 1, device=device)
    return torch.cat([xy, z], dim=-1), torch.tensor([0.0, 0.0, 1.0], device=device).expand(batch, 3)


def seconds(step, steps: int, warmup: int, device: str) -> float:
    """Median seconds of ``steps`` calls after ``warmup`` untimed ones."""
    sync = torch.cuda.synchronize if device.startswith("cuda") else None
    return float(np.median(wall_times(step, steps, warmup, sync)))


def model_rows(args) -> None:
    print(f"{'model':<14}{'precision':<12}{'train/s':>10}{'infer/s':>10}{'peak GiB':>10}")
    points, normal = quadric_patches(args.batch, args.r, args.device)
    for experiment in ("baseline", "full"):
        lit = module(experiment, args.device)
        optimizer = torch.optim.Adam(lit.parameters(), lr=1e-3)
        for precision, dtype in (("float32", None), ("bf16-mixed", torch.bfloat16)):
            autocast = torch.autocast(args.device.split(":")[0], dtype=dtype, enabled=dtype is not None)

            def train_step():
                optimizer.zero_grad(set_to_none=True)
                with autocast:
                    loss = lit.loss(lit.estimator(points), normal)["total"]
                loss.backward()
                optimizer.step()

            def infer_step():
                with torch.no_grad(), autocast:
                    lit.estimator(points)

            if args.device.startswith("cuda"):
                torch.cuda.reset_peak_memory_stats()
            lit.train()
            train = seconds(train_step, args.steps, args.warmup, args.device)
            lit.eval()
            infer = seconds(infer_step, args.steps, args.warmup, args.device)
            peak = torch.cuda.max_memory_allocated() / 2**30 if args.device.startswith("cuda") else float("nan")
            print(f"{experiment:<14}{precision:<12}{args.batch / train:>10.0f}{args.batch / infer:>10.0f}{peak:>10.2f}")


def data_rows(args) -> None:
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(100_000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    query = rng.choice(len(sphere), args.batch, replace=False)
    extractor = PatchExtractor(sphere)
    kd = seconds(lambda: extractor.extract(query, args.r), args.steps, 1, "cpu")
    cloud = torch.as_tensor(sphere, device=args.device)
    queries = torch.as_tensor(query, device=args.device)
    device = seconds(lambda: make_patches(cloud, *nearest_neighbors(cloud, queries, args.r)), args.steps, 1, args.device)
    print(f"data path, {args.batch} patches of r={args.r} from 100k points:")
    print(f"  loaders, KD-trees on the CPU ({torch.get_num_threads()} threads, one process): {args.batch / kd:.0f} patches/s")
    print(f"  on {args.device} (datamodule.device=auto): {args.batch / device:.0f} patches/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--r", type=int, default=256)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--warmup", type=int, default=3)
    args = parser.parse_args()
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise SystemExit("error: no CUDA device here; run on a GPU machine, or pass --device cpu to check the script")
    if args.device.startswith("cuda"):
        print(f"{torch.cuda.get_device_name()}, torch {torch.__version__}, CUDA {torch.version.cuda}")
    model_rows(args)
    data_rows(args)


if __name__ == "__main__":
    main()
