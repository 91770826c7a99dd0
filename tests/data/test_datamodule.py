from __future__ import annotations

import numpy as np
import pytest
import torch

from ablate.data.datamodule import PatchDataModule
from ablate.core.splits import SPLITS


@pytest.fixture
def dm(tiny_benchmark, tmp_path):
    module = PatchDataModule(tiny_benchmark, points_per_patch=32, patches_per_shape=20, batch_size=16, seed=3, cache_dir=tmp_path)
    module.setup()
    return module


def test_setup(dm):
    assert list(dm.splits) == list(SPLITS)
    assert dm.test_names[:3] == ["octahedron", "ellipsoid", "sphere_analytic"]
    assert len(dm.test_names) == len(set(dm.test_names)) == 3 * 4 + 2 * 2
    assert dm.val_names[0] == "octahedron" and len(dm.val_names) == 4
    assert set(dm.test_clouds) == set(dm.test_names)


def test_train_batches(dm):
    loader = dm.train_dataloader()
    batches = list(loader)
    assert len(batches) == len(loader) == int(np.ceil(8 * 20 / 16))
    b = batches[0]
    assert b["points"].shape == (16, 32, 3) and b["points"].dtype == torch.float32
    assert b["normal"].shape == (16, 3) and b["rotation"].shape == (16, 3, 3)
    assert b["shape"].dtype == torch.int64 and b["index"].dtype == torch.int64
    # The normal is the query point's ground truth in the local frame.
    for i in range(4):
        cloud = dm.cloud(dm.train_names[b["shape"][i]])
        gt = torch.from_numpy(cloud.normals[b["index"][i]])
        torch.testing.assert_close(b["rotation"][i] @ b["normal"][i], gt, atol=1e-5, rtol=0)
    shapes = torch.cat([x["shape"] for x in batches])
    assert torch.bincount(shapes).tolist() == [20] * 8
    assert len(set(shapes[:16].tolist())) > 1  # shuffled across clouds


def test_point_normals_are_each_patch_points_own_ground_truth(dm):
    """point_normals: every patch point's own normal, in the frame of "normal" (the query first)."""
    b = next(iter(dm.train_dataloader()))
    assert b["point_normals"].shape == (16, 32, 3)
    torch.testing.assert_close(b["point_normals"][:, 0], b["normal"])
    for i in range(4):
        name = dm.train_names[b["shape"][i]]
        cloud, extractor = dm.cloud(name), dm.store.extractor(name)
        neighbours = extractor.extract(b["index"][i : i + 1].numpy(), 32).neighbor_idx[0]
        world = b["point_normals"][i] @ b["rotation"][i].T
        torch.testing.assert_close(world, torch.from_numpy(cloud.normals[neighbours.numpy()]), atol=1e-5, rtol=0)


def test_patches_made_on_the_device_are_the_loaders_patches(tiny_benchmark, tmp_path):
    """datamodule.device (here the CPU as the device): the loaders send the pairs only and
    on_after_batch_transfer makes the batch from them, equal to the KD-tree loader's batch."""
    kd = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path)
    on_device = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path, device="cpu")
    for module in (kd, on_device):
        module.setup()
    for make in ("train_dataloader", "val_dataloader", "test_dataloader"):
        for expected, sent in zip(getattr(kd, make)(), getattr(on_device, make)()):
            assert set(sent) == {"pairs", "loader"}
            batch = on_device.on_after_batch_transfer(sent, 0)
            assert set(batch) == set(expected)
            for key, value in expected.items():
                assert torch.equal(batch[key], value), (make, key)


def test_workers_give_the_same_batches_every_epoch(tiny_benchmark, tmp_path):
    """num_workers > 0: persistent workers keep their KD-trees and follow set_epoch."""
    dm = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path)
    workers = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path, num_workers=2)
    plain, pooled = dm.train_dataloader(), workers.train_dataloader()
    for epoch in (0, 1):
        plain.sampler.set_epoch(epoch)
        pooled.sampler.set_epoch(epoch)
        for a, b in zip(plain, pooled, strict=True):
            assert torch.equal(a["points"], b["points"]) and torch.equal(a["index"], b["index"])


def test_pooled_draws_take_the_same_count_from_all_clouds_together(tiny_benchmark, tmp_path):
    """draws=pooled (DeepFit's release): clouds × patches_per_shape centres drawn without
    replacement from all clouds' points at once, so the count per cloud varies."""
    pooled = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path, draws="pooled")
    pooled.setup()
    pairs = _draw(pooled.train_dataloader())
    assert len(pairs) == 8 * 20 // 16 * 16
    counts = torch.bincount(pairs[:, 0], minlength=8)
    assert counts.sum() == len(pairs) and len(set(counts.tolist())) > 1
    assert len({tuple(p) for p in pairs.tolist()}) == len(pairs)  # without replacement
    sizes = [len(pooled.cloud(n).points) for n in pooled.train_names]
    assert all(0 <= i < sizes[s] for s, i in pairs.tolist())
    with pytest.raises(ValueError, match="datamodule.draws='random'"):
        PatchDataModule(tiny_benchmark, 32, 20, 16, draws="random")


def _draw(loader) -> torch.Tensor:
    return torch.cat([torch.stack([b["shape"], b["index"]], 1) for b in loader])


def test_epochs_differ_and_reproduce(dm, tiny_benchmark, tmp_path):
    loader = dm.train_dataloader()
    first = _draw(loader)
    loader.sampler.set_epoch(1)  # as Lightning does at each epoch start
    second = _draw(loader)
    assert not torch.equal(first, second)
    loader.sampler.set_epoch(0)
    assert torch.equal(_draw(loader), first)
    other = PatchDataModule(tiny_benchmark, 32, 20, 16, seed=3, cache_dir=tmp_path)
    assert torch.equal(_draw(other.train_dataloader()), first)
    val = dm.val_dataloader()
    assert torch.equal(_draw(val), _draw(val))  # a fixed draw


def test_test_loader_order(dm):
    pairs = _draw(dm.test_dataloader())
    expected = [(s, i) for s, name in enumerate(dm.test_names) for i in dm.cloud(name).pidx]
    assert pairs.tolist() == [list(p) for p in expected]
    for b in dm.test_dataloader():
        assert len(set(b["shape"].tolist())) == 1  # a batch holds one shape
    subset = PatchDataModule(dm.root, 32, 20, 16, eval_points=10)
    batches = list(subset.iter_test_patches(names=["ellipsoid"]))
    index = torch.cat([b["index"] for b in batches])
    assert index.tolist() == dm.cloud("ellipsoid").pidx[:10].tolist()
    assert set(torch.cat([b["shape"] for b in batches]).tolist()) == {dm.test_names.index("ellipsoid")}


def test_incomplete_last_train_batch_is_dropped(tiny_benchmark, tmp_path):
    # 8 clouds x 5 patches = 40 = 2 x 16 + 8: BatchNorm cannot train on a short tail batch.
    module = PatchDataModule(tiny_benchmark, points_per_patch=32, patches_per_shape=5, batch_size=16, cache_dir=tmp_path)
    batches = list(module.train_dataloader())
    assert [len(b["index"]) for b in batches] == [16, 16]
    # Evaluation never drops a point.
    assert sum(len(b["index"]) for b in module.test_dataloader()) == sum(len(module.eval_indices(n)) for n in module.test_names)


@pytest.mark.parametrize("patches_per_shape, sizes", [(5, [16, 16, 8]), (6, [16, 16, 16]), (4, [16, 16])])
def test_without_drop_last_an_epoch_keeps_its_partial_last_batch(tiny_benchmark, tmp_path, patches_per_shape, sizes):
    """datamodule.drop_last=false (DeepFit's release): ceil(P / B) batches, the last one partial;
    true (the default): floor(P / B). 8 clouds x 5 = 40 patches = 2 x 16 + 8; 8 x 6 = 48 = 3 x 16."""
    p = 8 * patches_per_shape
    kept = PatchDataModule(tiny_benchmark, 32, patches_per_shape, 16, seed=3, cache_dir=tmp_path, drop_last=False)
    dropped = PatchDataModule(tiny_benchmark, 32, patches_per_shape, 16, seed=3, cache_dir=tmp_path)
    assert [len(b["index"]) for b in kept.train_dataloader()] == sizes
    assert len(kept.train_dataloader()) == -(-p // 16)
    assert [len(b["index"]) for b in dropped.train_dataloader()] == [16] * (p // 16)
    # The same patches in the same order: drop_last only cuts the tail.
    assert torch.equal(_draw(kept.train_dataloader())[: p // 16 * 16], _draw(dropped.train_dataloader()))


def test_without_drop_last_a_last_batch_of_one_patch_is_still_dropped(tiny_benchmark, tmp_path):
    """BatchNorm cannot train on one patch: 8 x 2 = 16 = 3 x 5 + 1 gives three batches of 5."""
    module = PatchDataModule(tiny_benchmark, 32, 2, 5, seed=3, cache_dir=tmp_path, drop_last=False)
    assert [len(b["index"]) for b in module.train_dataloader()] == [5, 5, 5]


def test_drop_last_must_be_a_boolean(tiny_benchmark):
    with pytest.raises(ValueError, match="datamodule.drop_last='no'"):
        PatchDataModule(tiny_benchmark, 32, 20, 16, drop_last="no")


def test_batch_plans_shard_evenly_with_or_without_drop_last():
    """Under DDP every process gets as many training batches (a step is collective)."""
    from ablate.data.datamodule import BatchPlan

    pairs = np.column_stack([np.zeros(40, dtype=np.int64), np.arange(40)])
    for drop_last, per_rank in ((True, 1), (False, 1)):  # 2 full + 1 partial batches of 16, 2 ranks
        plans = [BatchPlan(lambda _: pairs, 16, False, drop_last=drop_last, shard=(rank, 2), even_shards=True)
                 for rank in (0, 1)]
        assert [len(plan) for plan in plans] == [per_rank, per_rank]
    plans = [BatchPlan(lambda _: pairs, 12, False, drop_last=False, shard=(rank, 2), even_shards=True) for rank in (0, 1)]
    assert [[len(b) for b in plan] for plan in plans] == [[12, 12], [12, 4]]


def test_a_batch_of_several_clouds_holds_in_every_bit_each_clouds_own_patches():
    """assemble_batch makes the patches of every cloud of a batch in one computation; each row is
    what that cloud's own extraction gives (PatchExtractor.extract), to the last bit."""
    from ablate.data.datamodule import assemble_batch
    from ablate.data.patches import PatchExtractor

    rng = np.random.default_rng(5)
    clouds = {name: rng.normal(size=(n, 3)) * [1.0, 2.0, 0.1] for name, n in (("a", 900), ("b", 1500), ("c", 700))}
    normals = {name: torch.from_numpy(rng.normal(size=(len(c), 3)).astype(np.float32)) for name, c in clouds.items()}
    names, r = list(clouds), 64
    extractors = {name: PatchExtractor(c) for name, c in clouds.items()}
    shapes = rng.integers(0, 3, 50)
    pairs = torch.from_numpy(np.stack([shapes, [rng.integers(0, len(clouds[names[s]])) for s in shapes]], 1))

    def neighbours_of(name, query):
        idx, dist = extractors[name].neighbors(query.numpy(), r)
        return torch.from_numpy(extractors[name].points), torch.from_numpy(idx), torch.from_numpy(dist[:, -1])

    batch = assemble_batch(pairs, names, r, neighbours_of, normals.get)
    for row, (s, point) in enumerate(pairs.tolist()):
        own = extractors[names[s]].extract(np.array([point]), r)
        assert torch.equal(batch["points"][row], own.points[0]) and torch.equal(batch["rotation"][row], own.rotation[0])
        assert torch.equal(batch["point_normals"][row], (normals[names[s]][own.neighbor_idx[0]] @ own.rotation[0]))
        assert torch.equal(batch["normal"][row], normals[names[s]][point] @ own.rotation[0])
