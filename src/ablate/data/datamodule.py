"""Lightning DataModule of patches from a PCPNet-format benchmark folder.

Every batch is a dict:
  "points"   (B, r, 3) float32  patch in its local frame (see ablate.data.patches)
  "normal"   (B, 3)    float32  ground-truth normal of the query point in the local frame
                                 (gt_world @ rotation)
  "point_normals" (B, r, 3) float32  ground-truth normals of the patch points, same frame
  "rotation" (B, 3, 3) float32  local -> world is ``@ rotation.T`` (ablate.geometry.frames.to_world)
  "shape"    (B,)      int64    index into the loader's names: train_names, val_names or test_names
  "index"    (B,)      int64    index of the query point in its cloud

A loader's sampler yields whole batches as (B, 2) arrays of (shape, point) pairs and the dataset
extracts them with one vectorised call per cloud, so KD-trees are built once per cloud.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import lightning
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from ablate.core.config import ConfigError, one_of
from ablate.data.ball import BallPatches
from ablate.data.patches import PatchExtractor, Patches, local_patches
from ablate.geometry.knn import nearest_neighbors
from ablate.core.splits import TEST_LISTS
from ablate.data.pcpnet import TRAIN_LIST, VALIDATION_LIST, PointCloud, read_shape, read_shape_list

DRAWS = ("per_shape", "pooled")  # how training patch centres are drawn (PatchDataModule)
# Tags that separate the random streams of the train and validation draws of one seed.
_TRAIN_STREAM, _VAL_STREAM = 0, 1


class _CloudStore:
    """Shapes of one benchmark folder, read on first use and kept with their KD-trees."""

    def __init__(self, root, cache_dir):
        self.root, self.cache_dir = root, cache_dir
        self.clouds: dict[str, PointCloud] = {}
        self.extractors: dict[str, PatchExtractor] = {}

    def cloud(self, name: str) -> PointCloud:
        if name not in self.clouds:
            self.clouds[name] = read_shape(self.root, name, self.cache_dir)
        return self.clouds[name]

    def extractor(self, name: str) -> PatchExtractor:
        if name not in self.extractors:
            self.extractors[name] = PatchExtractor(self.cloud(name).points)
        return self.extractors[name]


def assemble_batch(pairs: torch.Tensor, names: list[str], r: int,
                   neighbours_of: Callable[[str, torch.Tensor], tuple[torch.Tensor, torch.Tensor, torch.Tensor]],
                   normals_of: Callable[[str], torch.Tensor],
                   make: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], Patches] = local_patches,
                   ) -> dict[str, torch.Tensor]:
    """The batch dict (module docstring) of (B, 2) (shape, point) pairs, on their device:
    neighbours_of(name, query (Q,)) -> (that cloud (N, 3) float64, neighbour indices (Q, r), each
    patch's scale (Q,) float64: its k-NN radius, or a ball's), one search per cloud; the patches of
    all clouds in one computation, make(neighbourhoods (B, r, 3), idx (B, r), scale (B,)) (a
    training batch holds a few patches of each of many clouds: per cloud, the calls cost more
    than their arithmetic); normals_of(name) -> that cloud's normals (N, 3) float32."""
    b, device = len(pairs), pairs.device
    neighbourhoods = torch.empty(b, r, 3, dtype=torch.float64, device=device)
    idx = torch.empty(b, r, dtype=torch.int64, device=device)
    scale = torch.empty(b, dtype=torch.float64, device=device)
    groups = []
    for s in torch.unique(pairs[:, 0]).tolist():
        rows = torch.nonzero(pairs[:, 0] == s).squeeze(1)
        name, query = names[s], pairs[rows, 1]
        cloud, idx[rows], scale[rows] = neighbours_of(name, query)
        neighbourhoods[rows] = cloud[idx[rows]]
        groups.append((rows, name, query))
    patches = make(neighbourhoods, idx, scale)
    out = {
        "points": patches.points,
        "normal": torch.empty(b, 3, device=device),
        "point_normals": torch.empty(b, r, 3, device=device),
        "rotation": patches.rotation,
        "shape": pairs[:, 0].clone(),
        "index": pairs[:, 1].clone(),
    }
    for rows, name, query in groups:
        normals, rotation = normals_of(name), patches.rotation[rows]
        out["normal"][rows] = (normals[query].unsqueeze(1) @ rotation).squeeze(1)
        out["point_normals"][rows] = normals[idx[rows]] @ rotation
    return out


class PatchBatches(Dataset):
    """Dataset whose item for a (B, 2) array of (shape, point) pairs is a batch dict, its patches
    made here with the clouds' KD-trees: the r nearest neighbours, or with ``ball`` ball patches
    (data/ball.py), their subsets drawn by a generator seeded by ``seed`` and the pairs (the same
    batch gets the same patches, an epoch's fresh draw fresh subsets); with ``pairs_only`` (a
    loader tag), {"pairs": (B, 2), "loader": tag}, for PatchDataModule.on_after_batch_transfer
    to make them on the device."""

    def __init__(self, store: _CloudStore, names: list[str], r: int, pairs_only: str | None = None,
                 ball: BallPatches | None = None, seed: int = 0):
        self.store, self.names, self.r, self.pairs_only = store, names, r, pairs_only
        self.ball, self.seed = ball, seed

    def __getitem__(self, pairs: np.ndarray) -> dict:
        pairs = torch.from_numpy(np.asarray(pairs, dtype=np.int64))
        if self.pairs_only:
            return {"pairs": pairs, "loader": self.pairs_only}
        normals_of = lambda name: torch.from_numpy(self.store.cloud(name).normals)  # noqa: E731
        if self.ball is not None:
            rng = np.random.default_rng([self.seed, *pairs.reshape(-1).tolist()])

            def in_ball(name: str, query: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
                extractor = self.store.extractor(name)
                idx, radius = self.ball.neighbours(extractor, query.numpy(), self.r, rng)
                return (torch.from_numpy(extractor.points), torch.from_numpy(idx),
                        torch.full((len(idx),), radius, dtype=torch.float64))

            return assemble_batch(pairs, self.names, self.r, in_ball, normals_of, self.ball.patches)

        def neighbours_of(name: str, query: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
            extractor = self.store.extractor(name)
            idx, dist = extractor.neighbors(query.numpy(), self.r)
            return torch.from_numpy(extractor.points), torch.from_numpy(idx), torch.from_numpy(dist[:, -1])

        return assemble_batch(pairs, self.names, self.r, neighbours_of, normals_of)


class BatchPlan(Sampler):
    """Yields the (B, 2) pair arrays of one epoch, chosen by ``set_epoch``.

    draw(epoch) -> (P, 2) pairs in order; the plan cuts them into batches of ``batch_size``.
    Lightning calls ``loader.sampler.set_epoch(epoch)`` before every epoch (as for a
    DistributedSampler); a loop without a Trainer must do the same to get a fresh draw. (The
    epoch cannot advance on each ``iter()``: a multi-worker DataLoader calls it twice per pass.)
    drop_last: drop each batch shorter than batch_size; min_size: drop each batch shorter than
    this. shard (rank, world): under several processes (DDP) this process takes batches rank,
    rank + world, ...; with even_shards every rank gets the same number (a training step is
    collective): the last batches that do not fill a round are dropped. even_shards defaults
    to drop_last.
    """

    def __init__(self, draw, batch_size: int, per_shape_batches: bool, drop_last: bool = False,
                 shard: tuple[int, int] = (0, 1), even_shards: bool | None = None, min_size: int = 1):
        self.draw, self.batch_size, self.per_shape = draw, batch_size, per_shape_batches
        self.drop_last, self.shard, self.min_size = drop_last, shard, min_size
        self.even_shards = drop_last if even_shards is None else even_shards
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def batches(self, epoch: int) -> list[np.ndarray]:
        pairs = self.draw(epoch)
        groups = np.split(pairs, np.flatnonzero(np.diff(pairs[:, 0])) + 1) if self.per_shape else [pairs]
        batches = [g[i : i + self.batch_size] for g in groups for i in range(0, len(g), self.batch_size) if len(g)]
        rank, world = self.shard
        shortest = self.batch_size if self.drop_last else self.min_size
        batches = [b for b in batches if len(b) >= shortest]
        if self.even_shards:
            batches = batches[: len(batches) // world * world]
        return batches[rank::world]

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter(self.batches(self.epoch))

    def __len__(self) -> int:
        return len(self.batches(self.epoch))


class PatchDataModule(lightning.LightningDataModule):
    """Patches of a benchmark folder for training, validation and testing.

    root: the PCPNet-format folder; points_per_patch: r; patches_per_shape: random query points
    drawn per training cloud and epoch (seeded by (seed, epoch)); draws: "per_shape" draws
    exactly that many from every cloud, "pooled" draws as many in all (training clouds ×
    patches_per_shape) from all clouds' points together without replacement, as DeepFit's
    release does, so a cloud's share varies and grows with its size; eval_points: None = all
    ``.pidx`` points of a test shape, an int = the first ``eval_points`` entries of each shape's
    ``.pidx`` (already a random draw, the same positions for every cloud built together);
    val_patches_per_shape: a fixed seeded draw per validation cloud (the validation list, or
    the None-split test shapes if the folder has none); drop_last: True drops an epoch's last
    training batch when it is shorter than batch_size (floor(P / batch_size) batches of P
    patches), False keeps it, as DeepFit's release does (ceil; a last batch of a single patch
    is dropped even so: BatchNorm cannot train on one); cache_dir: see read_shape; device: None
    makes patches in the loaders (KD-trees, CPU, in worker processes if num_workers > 0), "auto"
    on the Trainer's device and any torch device name on that device (module docstring); ball:
    None for patches of the r nearest neighbours, or {radius, pca} for PCPNet's ball patches of
    at most r points (data/ball.py; made in the loaders only: device must be None).
    """

    def __init__(
        self,
        root,
        points_per_patch: int,
        patches_per_shape: int,
        batch_size: int,
        seed: int = 0,
        eval_points: int | None = None,
        val_patches_per_shape: int = 100,
        num_workers: int = 0,
        cache_dir=None,
        draws: str = "per_shape",
        device: str | None = None,
        drop_last: bool = True,
        ball=None,
    ):
        super().__init__()
        self.ball = BallPatches.from_config(ball)
        if self.ball is not None and device is not None:
            raise ConfigError(f"datamodule.device={device}: ball patches (datamodule.ball) are made in the loaders "
                              "only; set datamodule.device=null")
        if not isinstance(drop_last, bool):
            raise ConfigError(f"datamodule.drop_last={drop_last!r}: expected true (drop the last partial "
                              "training batch) or false (keep it)")
        self.drop_last = drop_last
        self.device = device
        self._device_clouds: dict[tuple[str, str], tuple[torch.Tensor, torch.Tensor]] = {}
        self.draws = one_of("datamodule.draws", draws, DRAWS)
        self.root = root
        self.r = points_per_patch
        self.patches_per_shape = patches_per_shape
        self.batch_size = batch_size
        self.seed = seed
        self.eval_points = eval_points
        self.val_patches_per_shape = val_patches_per_shape
        self.num_workers = num_workers
        self.store = _CloudStore(root, cache_dir)
        self.splits: dict[str, list[str]] = {}
        self.train_names: list[str] = []
        self.val_names: list[str] = []
        self.test_names: list[str] = []

    def setup(self, stage: str | None = None) -> None:
        """Read the shape lists. stage "predict" (evaluating a trained run elsewhere) needs no
        training or validation list, and takes whichever of the six test lists the folder has."""
        if self.test_names:
            return  # lists already read; clouds load lazily
        if stage == "predict":
            present = {split: f for split, f in TEST_LISTS.items() if (Path(self.root) / f).is_file()}
            if not present:
                raise ValueError(f"{self.root}: no test list ({', '.join(TEST_LISTS.values())})")
            self.splits = {split: read_shape_list(self.root, f) for split, f in present.items()}
            self.test_names = list(dict.fromkeys(n for names in self.splits.values() for n in names))
            return
        self.train_names = read_shape_list(self.root, TRAIN_LIST)
        self.splits = {split: read_shape_list(self.root, f) for split, f in TEST_LISTS.items()}
        self.test_names = list(dict.fromkeys(n for names in self.splits.values() for n in names))
        try:
            self.val_names = read_shape_list(self.root, VALIDATION_LIST)
        except ValueError:  # the validation list is optional
            self.val_names = list(self.splits["None"])

    def check_sizes(self, r_setting: str, eval_setting: str) -> None:
        """ConfigError unless every listed cloud holds r points and every test shape enough .pidx
        points; the settings' names (as a user types them) go into the message."""
        from ablate.core.config import ConfigError

        smallest = min(len(self.cloud(name).points) for name in [*self.train_names, *self.test_names])
        if self.r > smallest:
            raise ConfigError(f"{r_setting}={self.r} is larger than the smallest cloud of {self.root} ({smallest} points)")
        fewest = min(len(self.cloud(name).pidx) for name in self.test_names)
        if self.eval_points is not None and self.eval_points > fewest:
            raise ConfigError(f"{eval_setting}={self.eval_points} but a test shape of {self.root} has only {fewest} "
                              ".pidx points; lower it, or set null to evaluate every .pidx point")

    # ------------------------------------------------------------------ clouds

    def cloud(self, name: str) -> PointCloud:
        """The shape ``name`` (read once, then kept)."""
        return self.store.cloud(name)

    @property
    def test_clouds(self) -> dict[str, PointCloud]:
        """Every test cloud by name (reads those not read yet)."""
        return {n: self.cloud(n) for n in self.test_names}

    def eval_indices(self, name: str) -> np.ndarray:
        """Evaluation point indices (M,) of a test shape: its .pidx, or their first eval_points."""
        pidx = self.cloud(name).pidx
        return pidx if self.eval_points is None else pidx[: self.eval_points]

    # ------------------------------------------------------------------ draws

    def _random_pairs(self, names: list[str], per_shape: int, seed_seq: list[int]) -> np.ndarray:
        rng = np.random.default_rng(seed_seq)
        pairs = []
        for s, name in enumerate(names):
            n = len(self.cloud(name).points)
            idx = rng.choice(n, per_shape, replace=per_shape > n)
            pairs.append(np.column_stack([np.full(per_shape, s), idx]))
        return np.concatenate(pairs).astype(np.int64)

    def _pooled_pairs(self, names: list[str], per_shape: int, seed_seq: list[int]) -> np.ndarray:
        sizes = np.array([len(self.cloud(name).points) for name in names])
        total = int(sizes.sum())
        count = len(names) * per_shape
        flat = np.random.default_rng(seed_seq).choice(total, count, replace=count > total)
        shape = np.searchsorted(np.cumsum(sizes), flat, side="right")
        return np.column_stack([shape, flat - (np.cumsum(sizes) - sizes)[shape]]).astype(np.int64)

    def _train_pairs(self, epoch: int) -> np.ndarray:
        draw = self._random_pairs if self.draws == "per_shape" else self._pooled_pairs
        pairs = draw(self.train_names, self.patches_per_shape, [self.seed, _TRAIN_STREAM, epoch])
        return pairs[np.random.default_rng([self.seed, _TRAIN_STREAM, epoch, 1]).permutation(len(pairs))]

    def _val_pairs(self, epoch: int) -> np.ndarray:
        return self._random_pairs(self.val_names, self.val_patches_per_shape, [self.seed, _VAL_STREAM])

    def _test_pairs(self, names: list[str]) -> np.ndarray:
        index = {n: i for i, n in enumerate(self.test_names)}
        pairs = []
        for name in names:
            idx = self.eval_indices(name)
            pairs.append(np.column_stack([np.full(len(idx), index[name]), idx]))
        return np.concatenate(pairs).astype(np.int64)

    def _shard(self) -> tuple[int, int]:
        """(rank, world size) of this process under the attached Trainer; (0, 1) without one.
        The Trainer runs with use_distributed_sampler=False: the plans shard themselves."""
        if self.trainer is None:
            return 0, 1
        return self.trainer.global_rank, self.trainer.world_size

    def _loader(self, names: list[str], plan: BatchPlan, tag: str) -> DataLoader:
        return DataLoader(
            PatchBatches(self.store, names, self.r, pairs_only=tag if self.device else None, ball=self.ball,
                         seed=self.seed),
            sampler=plan,
            batch_size=None,  # the plan yields whole batches
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,  # keep the workers' KD-trees across epochs
        )

    # ------------------------------------------------------------------ loaders

    def train_dataloader(self) -> DataLoader:
        """A fresh shuffled draw of patches_per_shape points per training cloud every epoch
        (``loader.sampler.set_epoch(epoch)``, which Lightning calls). An incomplete last batch
        is dropped with drop_last, kept without it unless it holds a single patch (the
        transformers' BatchNorm cannot train on one); every process gets as many batches."""
        self.setup()
        plan = BatchPlan(self._train_pairs, self.batch_size, per_shape_batches=False, drop_last=self.drop_last,
                         shard=self._shard(), even_shards=True, min_size=2)
        if self.trainer is not None:
            # Lightning iterates (and prefetches) a new loader before its first set_epoch, so a run
            # resumed at epoch e would start with epoch 0's draw: start the plan where Lightning's
            # fit loop is (the value it passes to set_epoch).
            plan.set_epoch(self.trainer.fit_loop.epoch_progress.current.processed)
        return self._loader(self.train_names, plan, "train")

    def val_dataloader(self) -> DataLoader:
        """The same seeded draw of val_patches_per_shape points per validation cloud each time."""
        self.setup()
        plan = BatchPlan(self._val_pairs, self.batch_size, per_shape_batches=False, shard=self._shard())
        return self._loader(self.val_names, plan, "val")

    def test_dataloader(self) -> DataLoader:
        """Every test shape's evaluation points in order, shape by shape; a batch holds one shape.
        Under several processes each takes its share of the batches (ablate.pipeline.train gathers them)."""
        self.setup()
        pairs = self._test_pairs(self.test_names)
        plan = BatchPlan(lambda _: pairs, self.batch_size, per_shape_batches=True, shard=self._shard())
        return self._loader(self.test_names, plan, "test")

    def on_after_batch_transfer(self, batch: dict, dataloader_idx: int) -> dict:
        """With ``device`` set: the patches of the pairs the loader sent, made on the device."""
        if "pairs" not in batch:
            return batch
        pairs = batch["pairs"] if self.device == "auto" else batch["pairs"].to(self.device)
        names = {"train": self.train_names, "val": self.val_names, "test": self.test_names}[batch["loader"]]

        def neighbours_of(name: str, query: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
            cloud = self._on_device(name, pairs.device)[0]
            idx, dist = nearest_neighbors(cloud, query, self.r)
            return cloud, idx, dist[:, -1]

        return assemble_batch(pairs, names, self.r, neighbours_of, lambda name: self._on_device(name, pairs.device)[1])

    def _on_device(self, name: str, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
        """A cloud's points (N, 3) float64 and normals (N, 3) float32 on ``device``, moved once."""
        key = (name, str(device))
        if key not in self._device_clouds:
            cloud = self.cloud(name)
            self._device_clouds[key] = (torch.as_tensor(cloud.points, dtype=torch.float64, device=device),
                                        torch.as_tensor(cloud.normals, device=device))
        return self._device_clouds[key]

    def patch_points(self, name: str, query: np.ndarray) -> torch.Tensor:
        """The patches (Q, r, 3) float32 about the points query (Q,) of the cloud ``name``, in
        their local frames, made as the loaders make them (k-NN or ball)."""
        pairs = np.column_stack([np.zeros(len(query), dtype=np.int64), np.asarray(query, dtype=np.int64)])
        return PatchBatches(self.store, [name], self.r, ball=self.ball, seed=self.seed)[pairs]["points"]

    def predict_dataloader(self) -> DataLoader:
        """The test loader: a run predicts every test point (ablate.pipeline.train.predict_all)."""
        return self.test_dataloader()

    def iter_test_patches(self, names: list[str] | None = None, batch_size: int | None = None) -> Iterator[dict]:
        """Test batches without a DataLoader or Trainer: like test_dataloader, for ``names``
        (default all test shapes; "shape" still indexes test_names)."""
        self.setup()
        pairs = self._test_pairs(self.test_names if names is None else names)
        plan = BatchPlan(lambda _: pairs, batch_size or self.batch_size, per_shape_batches=True)
        dataset = PatchBatches(self.store, self.test_names, self.r, ball=self.ball, seed=self.seed)
        for batch_pairs in plan:
            yield dataset[batch_pairs]
