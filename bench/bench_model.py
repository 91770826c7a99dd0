"""Training and inference throughput (patches/s) of the learned estimator on this CPU, against
the machine's limit.

    python bench/bench_model.py [--threads 2] [--steps 5] [--variants-width 0.25]
    python bench/bench_model.py --profile 1   # where DeepFit's time goes at width 1

Beside patches/s each row gives the FLOPs per patch that torch's flop counter counts (the matrix
products: mm, addmm, bmm, convolutions, forward and backward; not the elementwise work, the
top-k, the max-pools or the jet's float64 solve) and the share of this machine's matrix-product
rate they reach: the FLOP/s of a 2048 x 2048 product at the same thread count, in float32 (and
bfloat16 for the bf16 rows), measured in every round beside the models, the best of all rounds.

A second table times DeepFit at one width four ways: float32, bf16-mixed (the autocast
``+trainer.precision=bf16-mixed`` uses), ``compile=true`` (the backbone under torch.compile)
and both; compilation happens in the untimed warm-up steps.

Training step: forward + DeepFitLoss + backward + Adam step (train mode).
Inference: eval-mode forward under no_grad, as evaluation and ``ablate predict`` run it
(``fitted_only``: only the top-k points go through the update). Reference (DeepFit's release on
this machine): about 35 patches/s training and 165 patches/s inference at width 1. The process
waits as the CLI's do (OMP_WAIT_POLICY=PASSIVE, ablate.cli.prepare_process): with spinning
OpenMP workers a busy machine cuts inference at 2 threads to a quarter.

Because the machine may be shared, the table also times ``DeepFitReference``, a
plain transcription of DeepFit's layers (Conv1d on (B, C, N), BatchNorm, ReLU,
max-pool, the head on the concatenation), in alternating rounds with ours, and
keeps each one's fastest step: the ratio is the figure to trust.

``--profile WIDTH`` instead runs torch.profiler over DeepFit's training and inference steps at that
width: the ops with the most self time, and for each matrix-product shape its share of the time
and its rate against the 2048 x 2048 float32 product measured in the same run; the last line says
how far the step would get if every other op took no time (the ceiling without fusing them).
torch's profiler backend prints two ``USDT: ... profiler_start/stop`` lines per profiled range.
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

from ablate.cli import prepare_process

prepare_process()  # first, as the CLI does: OpenMP's wait policy before torch loads
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from ablate.model import (
    BackboneOutput,
    DeepFitLoss,
    DeepFitWeighting,
    JetFitter,
    NoSelection,
    NormalEstimator,
    NoUpdate,
    PointNetBackbone,
    PointwiseUpdate,
    TopKSelection,
)
from ablate.model.backbone import quaternion_to_rotation
from timing import wall_times


def conv_stack(channels: list[int], last_relu: bool = True) -> nn.Sequential:
    """DeepFit's per-point layers: Conv1d(1x1) + BatchNorm1d (+ ReLU) on (B, C, N)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(channels[:-1], channels[1:])):
        layers += [nn.Conv1d(a, b, 1), nn.BatchNorm1d(b)]
        if i < len(channels) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def fc_stack(channels: list[int]) -> nn.Sequential:
    """FC + BatchNorm + ReLU layers, then a plain Linear to the output."""
    layers: list[nn.Module] = []
    for a, b in zip(channels[:-2], channels[1:-1]):
        layers += [nn.Linear(a, b), nn.BatchNorm1d(b), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(channels[-2], channels[-1]))


class DeepFitReference(nn.Module):
    """DeepFit's backbone + weight head as released (Conv1d layout, concatenated head), for timing only."""

    def __init__(self):
        super().__init__()
        self.qstn_points, self.qstn_head = conv_stack([3, 64, 128, 1024]), fc_stack([1024, 512, 256, 4])
        self.local = conv_stack([3, 64, 64])
        self.fstn_points, self.fstn_head = conv_stack([64, 64, 128, 1024]), fc_stack([1024, 512, 256, 64 * 64])
        self.encoder = conv_stack([64, 128, 1024], last_relu=False)
        self.head = nn.Sequential(conv_stack([1088, 512, 256, 128]), nn.Conv1d(128, 1, 1))
        self.point_dim, self.global_dim = 64, 1024

    def forward(self, points: torch.Tensor) -> BackboneOutput:
        x = points.transpose(1, 2)  # (B, 3, N)
        q = self.qstn_head(self.qstn_points(x).amax(dim=2)) + torch.tensor([1.0, 0, 0, 0])
        rotation = quaternion_to_rotation(q)
        x = torch.bmm(rotation.transpose(1, 2), x)  # (points @ R)ᵀ
        f = self.local(x)
        transform = self.fstn_head(self.fstn_points(f).amax(dim=2)).view(-1, 64, 64) + torch.eye(64)
        f = torch.bmm(transform.transpose(1, 2), f)
        g = self.encoder(f).amax(dim=2)
        concat = torch.cat([g.unsqueeze(2).expand(-1, -1, f.shape[2]), f], dim=1)
        self.weights = 0.01 + torch.sigmoid(self.head(concat).squeeze(1))
        return BackboneOutput(x.transpose(1, 2), rotation, f.transpose(1, 2), g, {"point": rotation, "feature": transform})


class ReferenceWeighting(nn.Module):
    """Hands on the weights the reference computed with its own (concatenated) head."""

    def __init__(self, backbone: DeepFitReference):
        super().__init__()
        self.backbone = [backbone]  # a list: not registered twice as a submodule

    def forward(self, point_features, global_feature):
        return self.backbone[0].weights


def reference_estimator(order: int) -> NormalEstimator:
    backbone = DeepFitReference()
    return NormalEstimator(backbone, ReferenceWeighting(backbone), NoSelection(), NoUpdate(), JetFitter(order))


def estimator(width: float, full: bool, order: int, k: int) -> NormalEstimator:
    """DeepFit (full=False) or the paper's method (update + top-k), both transformers on."""
    return NormalEstimator(
        backbone=PointNetBackbone(width=width),
        weighting=lambda point_dim, global_dim: DeepFitWeighting(point_dim, global_dim, width=width),
        selection=TopKSelection(k) if full else NoSelection(),
        update=(lambda feature_dim: PointwiseUpdate(feature_dim)) if full else NoUpdate(),
        fit=JetFitter(order),
    )


def patches(batch: int, r: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A batch of noisy quadric patches and their (unoriented) normals."""
    xy = torch.rand(batch, r, 2) * 2 - 1
    z = 0.3 * xy[..., :1].square() - 0.2 * xy[..., 1:].square() + 0.01 * torch.randn(batch, r, 1)
    return torch.cat([xy, z], dim=-1), torch.tensor([0.0, 0.0, 1.0]).expand(batch, 3)


def timed(step, steps: int, warmup: int) -> float:
    """Seconds of the fastest of ``steps`` calls after ``warmup`` untimed ones.

    The fastest call is the one least disturbed by other processes on a shared machine.
    """
    return min(wall_times(step, steps, warmup))


MATMUL_SIZE = 2048


def matmul_rate(dtype: torch.dtype, steps: int) -> float:
    """FLOP/s of the fastest of ``steps`` (n x n) products x Wᵀ in ``dtype`` (2 n^3 FLOPs each), in
    the form the network's layers take (``linear``: torch 2.13's CPU ``a @ b`` in bfloat16 takes a
    path 40x slower than ``linear``'s, which would understate the limit)."""
    a, b = (torch.randn(MATMUL_SIZE, MATMUL_SIZE).to(dtype) for _ in range(2))
    return 2 * MATMUL_SIZE**3 / timed(lambda: torch.nn.functional.linear(a, b), steps, 1)


def bf16_in_hardware() -> bool:
    """Whether this CPU multiplies bfloat16 itself (AVX512-BF16 or AMX; Linux's flags). Elsewhere
    torch emulates it, many times slower than float32: the bf16 rows would measure the emulation."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return True  # not Linux: measure and let the figures say
    return any(flag in flags.split() for flag in ("avx512_bf16", "amx_bf16"))


def peak_rates(args, best: dict[torch.dtype, float]) -> None:
    """Raise ``best`` (dtype -> FLOP/s) to this round's float32 (and bfloat16) product rates."""
    for dtype in (torch.float32, torch.bfloat16) if bf16_in_hardware() else (torch.float32,):
        best[dtype] = max(best.get(dtype, 0.0), matmul_rate(dtype, args.steps))


def steps(est: NormalEstimator, args, bf16: bool = False):
    """(training step, inference step) of ``est`` on one batch, under bfloat16 autocast if ``bf16``;
    each sets the module's mode it needs."""
    loss_fn = DeepFitLoss()
    optimizer = torch.optim.Adam(est.parameters(), lr=1e-3)
    points, normal = patches(args.batch, args.r)

    def train_step():
        est.train()
        optimizer.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = loss_fn(est(points), normal)["total"]
        loss.backward()
        optimizer.step()

    def infer_step():
        est.eval()
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            est(points, fitted_only=True)

    return train_step, infer_step


def bench(est: NormalEstimator, args, bf16: bool = False) -> tuple[float, float]:
    """(training, inference) patches per second, under bfloat16 autocast if ``bf16``."""
    train_step, infer_step = steps(est, args, bf16)
    return args.batch / timed(train_step, args.steps, args.warmup), args.batch / timed(infer_step, args.steps, args.warmup)


def flops(est: NormalEstimator, args) -> tuple[float, float]:
    """(training, inference) FLOPs per patch that torch's flop counter counts, on a copy of ``est``
    (a counted training step also moves the weights)."""
    counted = []
    for step in steps(copy.deepcopy(est), args):
        with FlopCounterMode(display=False) as counter:
            step()
        counted.append(counter.get_total_flops() / args.batch)
    return counted[0], counted[1]


def measure(models: dict[str, tuple[NormalEstimator, bool]], args) -> tuple[dict, dict]:
    """The best (training, inference) patches/s of each model (name -> (estimator, bf16)) over
    ``args.rounds`` alternating rounds, so that a busy moment does not hit one model only, and the
    best float32 / bfloat16 product rates (dtype -> FLOP/s), measured in the same rounds."""
    best: dict[str, tuple[float, float]] = {}
    peak: dict[torch.dtype, float] = {}
    for _ in range(args.rounds):
        peak_rates(args, peak)
        for name, (est, bf16) in models.items():
            train, infer = bench(est, args, bf16)
            old = best.get(name, (0.0, 0.0))
            best[name] = (max(old[0], train), max(old[1], infer))
    return best, peak


def table(title: str, models: dict, counted: dict[str, tuple[float, float]], args) -> dict[str, tuple[float, float]]:
    """Measure ``models`` and print their patches/s, counted GFLOP per patch (``counted``: name ->
    (training, inference) FLOPs) and the share of the product rate of their precision; the best
    patches/s by name."""
    best, peak = measure(models, args)
    bf16_rate = f"{peak[torch.bfloat16] / 1e9:.3g} GFLOP/s" if torch.bfloat16 in peak else "not measured"
    print(f"\n{title}; 2048 x 2048 product: float32 {peak[torch.float32] / 1e9:.3g} GFLOP/s, bfloat16 {bf16_rate}")
    print(f"{'':<30}{'train':>9}{'GFLOP':>7}{'peak':>6}{'infer':>9}{'GFLOP':>7}{'peak':>6}")
    for name, (_, bf16) in models.items():
        rate = peak[torch.bfloat16 if bf16 else torch.float32]
        cells = "".join(f"{speed:>9.1f}{count / 1e9:>7.3f}{speed * count / rate:>6.0%}"
                        for speed, count in zip(best[name], counted[name]))
        print(f"{name:<30}{cells}")
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--r", type=int, default=256, help="points per patch")
    parser.add_argument("--k", type=int, default=50, help="top-k of the full method")
    parser.add_argument("--order", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3, help="timed steps per round")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--widths", type=float, nargs="+", default=[1.0, 0.25])
    parser.add_argument("--variants-width", type=float, default=0.25,
                        help="width of the float32 / bf16 / compile table (0: skip it)")
    parser.add_argument("--profile", type=float, metavar="WIDTH",
                        help="profile DeepFit at this width instead of the tables")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    if args.profile:
        profile(args)
        return
    print(f"threads={args.threads} batch={args.batch} r={args.r} jet order={args.order} (patches/s; GFLOP per patch; "
          "share of the product rate)")
    models = {"DeepFit reference, width 1": (reference_estimator(args.order), False)}
    for width in args.widths:
        models[f"DeepFit, width {width:g}"] = (estimator(width, False, args.order, args.k), False)
        models[f"update+top-{args.k}, width {width:g}"] = (estimator(width, True, args.order, args.k), False)
    counted = {name: flops(est, args) for name, (est, _) in models.items()}
    best = table("float32", models, counted, args)
    if "DeepFit, width 1" in best:
        (ref_train, ref_infer), (train, infer) = best["DeepFit reference, width 1"], best["DeepFit, width 1"]
        print(f"speed-up at width 1 over the reference: train {train / ref_train:.2f}x, infer {infer / ref_infer:.2f}x")
    if args.variants_width:
        variants(args)


def variants(args) -> None:
    """DeepFit at one width: float32, bf16-mixed, compiled, compiled + bf16-mixed (the same
    counted FLOPs: the flop counter counts the plain model's)."""
    plain = estimator(args.variants_width, False, args.order, args.k)
    compiled = copy.deepcopy(plain)
    compiled.backbone.compile()
    models = {"float32": (plain, False), "bf16-mixed": (plain, True),
              "compile": (compiled, False), "compile + bf16-mixed": (compiled, True)}
    if not bf16_in_hardware():
        print("\nbf16-mixed rows skipped: this CPU has no bfloat16 hardware (AVX512-BF16, AMX), so torch "
              "emulates it, many times slower than float32")
        models = {name: model for name, model in models.items() if not model[1]}
    count = flops(plain, args)
    table(f"DeepFit, width {args.variants_width:g}", models, dict.fromkeys(models, count), args)


PRODUCTS = ("aten::mm", "aten::addmm", "aten::bmm")


def product_operands(name: str, shapes: list[list[int]]) -> list[list[int]]:
    """The two multiplied operands' shapes among a product's recorded input shapes (addmm's first
    input is the added term)."""
    return shapes[1:3] if name == "aten::addmm" else shapes[:2]


def product_flops(name: str, shapes: list[list[int]]) -> int:
    """FLOPs of one call of a matrix product from its recorded input shapes: 2 m k n, times the
    batch for bmm."""
    a, b = product_operands(name, shapes)
    return 2 * b[-1] * torch.Size(a).numel()


def profile(args) -> None:
    """Print where DeepFit's training and inference steps spend their time at width ``args.profile``
    (self CPU time per op; each matrix-product shape's share and rate), against the float32 product
    rate measured here."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as profiled

    rate = max(matmul_rate(torch.float32, args.steps) for _ in range(args.rounds))
    est = estimator(args.profile, False, args.order, args.k)
    print(f"DeepFit, width {args.profile:g}, threads={args.threads} batch={args.batch} r={args.r} jet order={args.order}; "
          f"2048 x 2048 float32 product: {rate / 1e9:.3g} GFLOP/s")
    for mode, step in zip(("training", "inference"), steps(est, args)):
        for _ in range(args.warmup):
            step()
        with profiled(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
            for _ in range(args.steps):
                step()
        ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
        total = sum(e.self_cpu_time_total for e in ops)  # microseconds, all steps
        print(f"\n{mode}: {total / 1e3 / args.steps:.1f} ms of self time per step")
        for e in ops[:8]:
            print(f"  {e.key:<36}{e.self_cpu_time_total / total:>6.1%}")
        print(f"  {'product shapes':<36}{'time':>6}{'GFLOP':>8}{'rate':>6}")
        product_time = product_work = 0.0
        shapes = [e for e in prof.key_averages(group_by_input_shape=True) if e.key in PRODUCTS and e.self_cpu_time_total]
        for e in sorted(shapes, key=lambda e: -e.self_cpu_time_total):
            work, seconds = product_flops(e.key, e.input_shapes) * e.count, e.self_cpu_time_total / 1e6
            product_time, product_work = product_time + e.self_cpu_time_total, product_work + work
            if e.self_cpu_time_total >= 0.01 * total:  # the shapes that matter; the rest in the sums
                dims = " @ ".join("x".join(map(str, s)) for s in product_operands(e.key, e.input_shapes))
                print(f"  {dims:<36}{e.self_cpu_time_total / total:>6.1%}{work / 1e9 / args.steps:>8.3f}{work / seconds / rate:>6.0%}")
        reached = product_work / (total / 1e6) / rate
        print(f"  products: {product_time / total:.0%} of the time at {product_work / (product_time / 1e6) / rate:.0%} of the "
              f"product rate; the step reaches {reached:.0%} of it, {reached * total / product_time:.0%} with every other op "
              "at no time")


if __name__ == "__main__":
    main()
