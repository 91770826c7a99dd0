"""PCPNet/DeepFit PointNet backbone: quaternion STN, shared MLPs, optional feature STN.

All per-point layers are channels-last: a Linear on (B*N, C) followed by a
BatchNorm1d over the same (B*N, C) matrix. That is the same operation as
DeepFit's 1x1 Conv1d + BatchNorm1d on (B, C, N), but one GEMM per layer with
no transposes, which is faster on a CPU. A Linear followed by BatchNorm has
no bias: in training BatchNorm subtracts the batch mean, which cancels any
bias exactly, and a bias would cost a full copy of the output. The ReLU after
BatchNorm runs in place (BatchNorm's backward does not need its output).
The 1024-wide layers that end in a
max-pool are computed pool-first (see PooledLayer), which is exact and avoids
normalising and rectifying the largest tensors of the network.
With ``scales``, the encoder and both transformers aggregate features over a cascade of ever
smaller nearest sub-patches (AdaFit's Cascaded Scale Aggregation, see Cascade).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch
from torch import nn

from ablate.core.config import one_of
from ablate.model.precision import full_precision


def scaled(channels: int, width: float) -> int:
    """A hidden width scaled by ``width`` (never below 1)."""
    return max(1, round(channels * width))


class SharedMLP(nn.Module):
    """Linear + BatchNorm + ReLU layers applied to the last axis of (..., C) tensors.

    channels: [C_in, C_1, ..., C_out]. BatchNorm statistics run over every
    leading axis (patches and points).
    """

    def __init__(self, channels: Sequence[int]):
        super().__init__()
        self.linears = nn.ModuleList(nn.Linear(a, b, bias=False) for a, b in zip(channels[:-1], channels[1:]))
        self.norms = nn.ModuleList(nn.BatchNorm1d(c) for c in channels[1:])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape[:-1]
        x = x.reshape(-1, x.shape[-1])
        for linear, norm in zip(self.linears, self.norms):
            x = torch.relu_(norm(linear(x)))
        return x.reshape(*shape, x.shape[-1])


PEAK_BLOCK_BYTES = 1 << 20  # products of this size stay in a core's cache


def _peak(x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """max over points of x Wᵀ: x (B, N, C_in), weight (C_out, C_in) -> (B, C_out).

    With gradients, one product and max with indices (whose backward is a cheap scatter).
    Without, the product is made a few patches at a time and reduced at once, so the
    (B*N, C_out) product, the widest tensor of the network, never leaves the cache (4-5x
    faster on a CPU). A max is exact, and at the network's shapes the CPU's kernels give each
    row of a block the bits of the one product (tests/model/test_backbone.py); a product may
    in general round a row differently with the rows beside it, as a change of batch size does.
    """
    if torch.is_grad_enabled() and (x.requires_grad or weight.requires_grad):
        return nn.functional.linear(x, weight).max(dim=1).values
    step = max(1, PEAK_BLOCK_BYTES // (x.shape[1] * weight.shape[0] * x.element_size()))
    return torch.cat([nn.functional.linear(block, weight).amax(dim=1) for block in x.split(step)])


class PooledLayer(nn.Module):
    """max over points of [ReLU](BatchNorm(Linear(x))): (B, N, C_in) -> (B, C_out), computed pool-first.

    Exact algebra, no approximation; it only avoids work on the (B*N, C_out) tensor:
    - BatchNorm is a per-channel affine map a·z + c and ReLU is monotone, so
      max_n relu(a·z_n + c) = relu(a·max_n z_n + c) where a >= 0, and uses
      min_n z_n where a < 0 (taken as the max of the sign-flipped layer).
    - The batch statistics of z = W x follow from those of the narrow input:
      mean_z = W mean_x, var_z = diag(W cov_x Wᵀ).
    So training, running statistics and gradients are those of the plain
    Linear -> BatchNorm1d -> ReLU -> max stack, without normalising and
    rectifying the widest tensor of the network.
    """

    def __init__(self, in_dim: int, out_dim: int, activation: bool = True):
        super().__init__()
        self.linear = nn.Linear(in_dim, out_dim, bias=False)
        self.norm = nn.BatchNorm1d(out_dim)
        self.activation = activation

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        x = x.reshape(b * n, -1)
        weight, norm = self.linear.weight, self.norm
        if self.training:
            with full_precision(x):  # batch statistics in float32 under mixed precision
                xf, wf = x.float(), weight.float()
                mean_x = xf.mean(dim=0)
                centred = xf - mean_x
                cov_x = centred.T @ centred / (b * n)
                mean = wf @ mean_x
                var = ((wf @ cov_x) * wf).sum(dim=1)
            with torch.no_grad():  # the running statistics nn.BatchNorm1d keeps (unbiased variance)
                norm.running_mean.lerp_(mean, norm.momentum)
                norm.running_var.lerp_(var * (b * n / max(b * n - 1, 1)), norm.momentum)
                norm.num_batches_tracked += 1
        else:
            mean, var = norm.running_mean, norm.running_var
        scale = norm.weight * torch.rsqrt(var + norm.eps)
        sign = torch.where(norm.weight < 0, -1.0, 1.0).detach()  # the sign of scale
        extreme = sign * _peak(x.view(b, n, -1), weight * sign.unsqueeze(1))  # max_n z where scale >= 0, min_n z elsewhere
        pooled = (extreme - mean) * scale + norm.bias
        return torch.relu(pooled) if self.activation else pooled


class CascadeStage(nn.Module):
    """One stage of AdaFit's Cascaded Scale Aggregation (``VariableScaleLayer`` in its release):
    features (B, N, C) of a patch's points, nearest first -> (features (B, M, C_out) of its M = keep
    nearest points, the stage's patch feature g (B, C // 2)).
    g = MLP 2C-C//2 of max over all N points of ReLU(BN(W x)) (W: C -> 2C); each kept point's new
    feature is Linear + BN + ReLU of its own feature, g and the ``context`` (B, context_dim) (the
    previous stage's g, or nothing) concatenated.
    """

    def __init__(self, in_dim: int, out_dim: int, keep: int, context_dim: int = 0):
        super().__init__()
        self.keep = keep
        self.patch_dim = in_dim // 2
        self.pool = PooledLayer(in_dim, 2 * in_dim)
        self.summary = SharedMLP([2 * in_dim, self.patch_dim])
        self.out = SharedMLP([in_dim + self.patch_dim + context_dim, out_dim])

    def forward(self, x: torch.Tensor, context: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        patch = self.summary(self.pool(x))
        shared = [patch] if context is None else [patch, context]
        parts = [x[:, :self.keep], *(p.unsqueeze(1).expand(-1, self.keep, -1) for p in shared)]
        return self.out(torch.cat(parts, dim=-1)), patch


class Cascade(nn.Module):
    """AdaFit's Cascaded Scale Aggregation: stages keeping the keeps[0] > keeps[1] > ... nearest
    points of a patch, stage i giving widths[i] features; with ``context`` each stage after the
    first also reads the previous stage's patch feature (the release's encoder does, its
    transformers do not). A patch's points come nearest first (the query, then by distance), so
    each stage's points are a smaller patch around the same query.
    forward: (B, N, C) with N >= keeps[0] -> (B, keeps[-1], widths[-1]).
    """

    def __init__(self, in_dim: int, keeps: Sequence[int], widths: Sequence[int], context: bool):
        super().__init__()
        stages, previous = [], 0
        for keep, width in zip(keeps, widths, strict=True):
            stages.append(CascadeStage(in_dim, width, keep, previous))
            in_dim, previous = width, stages[-1].patch_dim if context else 0
        self.stages = nn.ModuleList(stages)
        self.context = context

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[1] < self.stages[0].keep:
            raise ValueError(f"a cascade keeping {self.stages[0].keep} points got patches of {x.shape[1]}: "
                             "points_per_patch must be at least backbone.scales[0]")
        patch = None
        for stage in self.stages:
            x, patch = stage(x, patch if self.context else None)
        return x


STN_INITS = ("zero", "default")


class TransformNet(nn.Module):
    """PointNet regressor of a transform: MLP C-64-128-1024 + max-pool, FC 512-256-out.

    output_init "zero" starts the output layer at zero, so the transform starts exactly at the
    identity the caller adds to it; "default" keeps PyTorch's initialisation of that layer (as
    DeepFit's release does), so each patch starts at the identity plus a random offset.
    scales: a Cascade between the 128 and the 1024 layer keeping these many nearest points, its
    stages 256 wide but the last 128 (as AdaFit's release: 256 then 128); empty: none.
    forward: (B, N, C) -> (B, out_dim).
    """

    def __init__(self, in_dim: int, out_dim: int, width: float = 1.0, output_init: str = "zero",
                 scales: Sequence[int] = ()):
        super().__init__()
        one_of("backbone.stn_init", output_init, STN_INITS)
        s = lambda c: scaled(c, width)  # noqa: E731
        self.points = SharedMLP([in_dim, s(64), s(128)])
        self.cascade = (Cascade(s(128), scales, [s(256)] * (len(scales) - 1) + [s(128)], context=False)
                        if scales else None)
        self.pool = PooledLayer(s(128), s(1024))
        self.head = SharedMLP([s(1024), s(512), s(256)])
        self.out = nn.Linear(s(256), out_dim)
        if output_init == "zero":
            nn.init.zeros_(self.out.weight)
            nn.init.zeros_(self.out.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.points(x)
        if self.cascade is not None:
            x = self.cascade(x)
        return self.out(self.head(self.pool(x)))


def quaternion_to_rotation(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (B, 3, 3) from quaternions (B, 4) = (w, x, y, z), any norm."""
    w, x, y, z = (q / q.norm(dim=-1, keepdim=True)).unbind(-1)
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ]
    return torch.stack(rows, dim=-1).reshape(*q.shape[:-1], 3, 3)


class QuaternionSTN(nn.Module):
    """Quaternion spatial transformer: patch (B, N, 3) -> rotation (B, 3, 3), the identity
    quaternion plus the regressed offset (exactly the identity at init with output_init "zero")."""

    def __init__(self, width: float = 1.0, output_init: str = "zero", scales: Sequence[int] = ()):
        super().__init__()
        self.net = TransformNet(3, 4, width, output_init, scales)
        self.register_buffer("identity", torch.tensor([1.0, 0.0, 0.0, 0.0]), persistent=False)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        return quaternion_to_rotation((self.net(points) + self.identity).float())


class FeatureSTN(nn.Module):
    """Feature transformer: point features (B, N, C) -> matrix (B, C, C), the identity plus the
    regressed offset (exactly the identity at init with output_init "zero")."""

    def __init__(self, dim: int, width: float = 1.0, output_init: str = "zero", scales: Sequence[int] = ()):
        super().__init__()
        self.dim = dim
        self.net = TransformNet(dim, dim * dim, width, output_init, scales)
        self.register_buffer("identity", torch.eye(dim), persistent=False)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.net(features).view(-1, self.dim, self.dim) + self.identity


@dataclass
class BackboneOutput:
    """What the backbone gives the rest of the estimator.

    points: (B, M, 3) the patch after the QSTN rotation (``input @ rotation``): all its N points,
        or with a cascade the M = scales[-1] nearest (the first M).
    rotation: (B, 3, 3) the QSTN rotation (identity without a point transform).
    point_features: (B, M, Cp) per-point features (after the feature transform; with a cascade,
        its last stage's).
    global_feature: (B, Cg) max-pooled patch feature.
    transforms: the learned transforms by name, for the loss's orthogonality terms: "point"
        (B, 3, 3) the QSTN rotation, "feature" (B, Cp, Cp) the feature STN's matrix, each
        present only if that transformer is.
    """

    points: torch.Tensor
    rotation: torch.Tensor
    point_features: torch.Tensor
    global_feature: torch.Tensor
    transforms: dict[str, torch.Tensor]


class PointNetBackbone(nn.Module):
    """DeepFit's PointNet encoder, every hidden width scaled by ``width``.

    QSTN -> MLP 3-64-64 (point features) -> optional 64x64 feature STN ->
    MLP 64-128-1024 (no ReLU on the last layer, as PointNet) -> max-pool.
    stn_init: how both transformers' output layers start (TransformNet's output_init).
    scales: empty, or AdaFit's multi-scale encoder (its release: 350, 175 of a 700-point patch):
    a Cascade keeping these many nearest points, 256 wide, each stage after the first reading the
    previous one's patch feature, between the 128 and the 1024 layer, and one in each transformer;
    the point features are then the cascade's (Cp = 256) at the scales[-1] nearest points, and only
    those points go on to the weights and the fit.
    forward: points (B, N, 3) -> BackboneOutput. Without a cascade the global feature is
    invariant to the order of the patch points and point features follow it; a cascade reads
    the order (nearest first).
    """

    def __init__(self, width: float = 1.0, point_transform: bool = True, feature_transform: bool = True,
                 stn_init: str = "zero", scales: Sequence[int] = ()):
        super().__init__()
        s = lambda c: scaled(c, width)  # noqa: E731
        scales = tuple(scales)
        self.global_dim = s(1024)
        self.qstn = QuaternionSTN(width, stn_init, scales) if point_transform else None
        self.local = SharedMLP([3, s(64), s(64)])
        self.fstn = FeatureSTN(s(64), width, stn_init, scales) if feature_transform else None
        self.encoder = SharedMLP([s(64), s(128)])
        self.cascade = Cascade(s(128), scales, [s(256)] * len(scales), context=True) if scales else None
        self.point_dim = s(256) if scales else s(64)
        # PointNet: no ReLU before the pool
        self.pool = PooledLayer(s(256) if scales else s(128), self.global_dim, activation=False)

    def forward(self, points: torch.Tensor) -> BackboneOutput:
        transforms: dict[str, torch.Tensor] = {}
        if self.qstn is not None:
            rotation = transforms["point"] = self.qstn(points)
            with full_precision(points):
                points = points.float() @ rotation
        else:
            rotation = torch.eye(3, dtype=points.dtype, device=points.device).expand(points.shape[0], 3, 3)
        features = self.local(points)
        if self.fstn is not None:
            transforms["feature"] = self.fstn(features)
            features = features @ transforms["feature"]
        encoded = self.encoder(features)
        if self.cascade is not None:
            encoded = features = self.cascade(encoded)
            points = points[:, :features.shape[1]]
        global_feature = self.pool(encoded)
        return BackboneOutput(points, rotation, features, global_feature, transforms)


def no_backbone(width: float = 1.0) -> None:
    """Hydra target of conf/backbone/none.yaml: classic (non-learned) estimators have no backbone.

    ``width`` is accepted and ignored so that a budget narrowing ``backbone.width``
    composes with classic experiments too.
    """
    return None
