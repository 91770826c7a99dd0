"""PCPNet's ball patches (data/ball.py) against a brute-force radius search."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ablate.core.config import ConfigError
from ablate.data.ball import BallPatches, padding_mask
from ablate.data.datamodule import PatchDataModule
from ablate.data.patches import PatchExtractor

R = 40  # the most points of a patch


@pytest.fixture
def cloud():
    return np.random.default_rng(0).uniform(-1, 1, size=(3000, 3)) * [1.0, 2.0, 0.5]


def ball_patches(cloud, query, pca=False, seed=0, radius=0.08):
    ball, extractor = BallPatches(radius, pca), PatchExtractor(cloud)
    idx, absolute = ball.neighbours(extractor, query, R, np.random.default_rng(seed))
    idx = torch.from_numpy(idx)
    return ball.patches(torch.from_numpy(cloud)[idx], idx, torch.full((len(query),), absolute,
                                                                        dtype=torch.float64)), absolute


def brute_force_ball(cloud, q, radius):
    return set(np.flatnonzero(np.linalg.norm(cloud - cloud[q], axis=1) <= radius).tolist())


def test_a_ball_patch_holds_the_radius_search_capped_at_r_the_query_first_then_zero_padding(cloud):
    query = np.random.default_rng(1).choice(len(cloud), 30, replace=False)
    patches, radius = ball_patches(cloud, query)
    assert radius == pytest.approx(0.08 * np.linalg.norm(cloud.max(0) - cloud.min(0)))
    idx, points = patches.neighbor_idx.numpy(), patches.points.double().numpy()
    mask = padding_mask(patches.neighbor_idx).numpy()
    counts = [len(brute_force_ball(cloud, q, radius)) for q in query]
    assert min(counts) < R < max(counts)  # both cases: balls padded, balls subsampled
    for i, q in enumerate(query):
        ball = brute_force_ball(cloud, q, radius)
        rows = idx[i][mask[i]]
        assert rows[0] == q and len(rows) == len(set(rows)) == min(len(ball), R)
        assert set(rows) <= ball and (len(ball) > R or set(rows) == ball)
        assert mask[i, : len(rows)].all()  # the ball's points first, the padding after them
        assert (idx[i][~mask[i]] == q).all() and (points[i][~mask[i]] == 0).all()
    # PCPNet's scaling: the offsets from the query over the radius, in the cloud's axes (no PCA).
    np.testing.assert_allclose(points, (cloud[idx] - cloud[query][:, None]) / radius, atol=1e-6)
    assert (np.linalg.norm(points, axis=-1) <= 1 + 1e-6).all()
    np.testing.assert_allclose(patches.center.numpy(), cloud[query], atol=1e-6)
    np.testing.assert_allclose(patches.scale.numpy(), radius, rtol=1e-6)
    assert (patches.rotation == torch.eye(3)).all()


def test_a_full_ball_gives_a_uniform_random_subset_drawn_by_its_generator(cloud):
    q = int(np.argmin(np.linalg.norm(cloud, axis=1)))  # the centre of the cloud: a full ball
    radius = 0.12 * np.linalg.norm(cloud.max(0) - cloud.min(0))
    others = brute_force_ball(cloud, q, radius) - {q}
    draws = 400
    chosen = np.zeros(len(cloud))
    for seed in range(draws):
        patches, _ = ball_patches(cloud, np.array([q]), seed=seed, radius=0.12)
        chosen[patches.neighbor_idx[0, 1:].numpy()] += 1
    assert chosen[q] == 0 and set(np.flatnonzero(chosen)) == others  # every ball point can be drawn
    expected = draws * (R - 1) / len(others)  # each of the others with probability (R - 1) / (n - 1)
    assert len(others) > 3 * R and abs(chosen[list(others)].mean() - expected) < 1e-9
    spread = 5 * np.sqrt(expected)
    assert expected - spread < chosen[list(others)].min() <= chosen[list(others)].max() < expected + spread
    again, _ = ball_patches(cloud, np.array([q]), seed=3)
    first, _ = ball_patches(cloud, np.array([q]), seed=3)
    assert torch.equal(again.neighbor_idx, first.neighbor_idx)


def test_the_pca_variant_rotates_into_the_frame_of_the_ball_points_alone(cloud):
    query = np.random.default_rng(2).choice(len(cloud), 12, replace=False)
    plain, radius = ball_patches(cloud, query)
    rotated, _ = ball_patches(cloud, query, pca=True)
    assert torch.equal(plain.neighbor_idx, rotated.neighbor_idx)
    mask = padding_mask(rotated.neighbor_idx).numpy()
    assert not mask.all(axis=1).all()  # some patches are padded: their padding must not move the frame
    rotation = rotated.rotation.double().numpy()
    for i in range(len(query)):
        unit = plain.points[i].double().numpy()[mask[i]]
        values, vectors = np.linalg.eigh(np.cov(unit.T, bias=True))  # ascending
        for axis, column in ((2, 0), (0, 2)):  # largest variance first, the normal last
            assert abs(vectors[:, axis] @ rotation[i, :, column]) == pytest.approx(1, abs=1e-5)
        assert np.linalg.det(rotation[i]) == pytest.approx(1, abs=1e-6)
    np.testing.assert_allclose(rotated.points.double().numpy(),
                               plain.points.double().numpy() @ rotation, atol=1e-5)
    assert (rotated.points.numpy()[~mask] == 0).all()  # the padding stays at the query point, the origin


@pytest.mark.parametrize(("value", "message"), [
    ({"radius": 0}, r"datamodule.ball.radius=0: expected a number > 0"),
    ({"radius": 0.05, "pca": "no"}, r"datamodule.ball.pca='no': expected true"),
    ({"radius": 0.05, "size": 3}, r"datamodule.ball=.*expected null \(k-NN patches\)"),
    (0.05, r"datamodule.ball=0.05: expected null"),
])
def test_bad_ball_settings_are_one_line_naming_the_key(value, message):
    with pytest.raises(ConfigError, match=message):
        BallPatches.from_config(value)


def test_the_datamodules_ball_batches_are_the_patches_in_the_clouds_frame(tiny_benchmark):
    dm = PatchDataModule(tiny_benchmark, points_per_patch=64, patches_per_shape=8, batch_size=8, eval_points=8,
                         ball={"radius": 0.05, "pca": False})
    dm.setup()
    batch = next(iter(dm.test_dataloader()))
    cloud = dm.cloud(dm.test_names[int(batch["shape"][0])])
    radius = 0.05 * np.linalg.norm(cloud.points.max(0) - cloud.points.min(0))
    for i, q in enumerate(batch["index"].numpy()):
        rows = np.flatnonzero((batch["points"][i] != 0).any(-1).numpy())
        inside = brute_force_ball(cloud.points, q, radius)
        assert len(rows) == min(len(inside), 64) - 1  # the query point is at the origin too
        assert (batch["points"][i, rows[-1] + 1:] == 0).all()
    np.testing.assert_allclose(batch["normal"].numpy(), cloud.normals[batch["index"].numpy()], atol=1e-6)
    again = next(iter(dm.test_dataloader()))
    assert torch.equal(again["points"], batch["points"])  # the same subsets each time
    with pytest.raises(ConfigError, match=r"datamodule.device=auto: ball patches"):
        PatchDataModule(tiny_benchmark, points_per_patch=64, patches_per_shape=8, batch_size=8,
                        ball={"radius": 0.05}, device="auto")


@pytest.mark.parametrize(("overrides", "message"), [
    (["+experiment=pca", "datamodule.ball={radius:0.05,pca:false}"],
     r"datamodule.ball is set, but a classic fit takes its neighbors= nearest neighbours"),
    (["+experiment=pcpnet", "datamodule.device=auto"], r"datamodule.device=auto: ball patches"),
    (["+experiment=pcpnet", "datamodule.ball.radius=-1"], r"datamodule.ball.radius=-1: expected a number > 0"),
])
def test_a_run_with_ball_patches_it_cannot_make_is_refused_before_any_work(overrides, message):
    from ablate.pipeline.checks import validate
    from support import compose_config

    with pytest.raises(ConfigError, match=message):
        validate(compose_config([*overrides, "budget=smoke"]))
