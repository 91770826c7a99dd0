import pytest
import torch

from ablate.geometry.jet import fit_jet
from ablate.geometry.pca import pca_normals
from ablate.model.fit import JetFitter, PCAFitter
from ablate.model.selection import NoSelection, TopKSelection
from ablate.model.update import NoUpdate, PointwiseUpdate
from ablate.model.weighting import DeepFitWeighting, UniformWeighting


def test_deepfit_weighting_shape_range_and_equivariance():
    head = DeepFitWeighting(point_dim=8, global_dim=32, width=0.125)
    f, g = torch.randn(4, 20, 8), torch.randn(4, 32)
    head(f, g)  # BatchNorm statistics
    head.eval()
    w = head(f, g)
    assert w.shape == (4, 20)
    assert (w > 0.01).all() and (w < 1.01).all()
    perm = torch.randperm(20)
    torch.testing.assert_close(head(f[:, perm], g), w[:, perm])


def test_split_first_layer_equals_the_layer_on_the_concatenation():
    head = DeepFitWeighting(point_dim=8, global_dim=32, width=0.125).eval()
    f, g = torch.randn(3, 10, 8), torch.randn(3, 32)
    joint = torch.nn.Linear(40, head.point_in.out_features, bias=False)
    joint.weight.data = torch.cat([head.global_in.weight, head.point_in.weight], dim=1)
    concat = torch.cat([g.unsqueeze(1).expand(-1, 10, -1), f], dim=-1)
    torch.testing.assert_close(head.point_in(f) + head.global_in(g).unsqueeze(1), joint(concat))


def test_uniform_weighting_is_ones():
    w = UniformWeighting(point_dim=8, global_dim=32)(torch.randn(2, 7, 8), torch.randn(2, 32))
    torch.testing.assert_close(w, torch.ones(2, 7))
    assert UniformWeighting()(torch.randn(2, 7, 3)).shape == (2, 7)


def test_topk_keeps_the_largest_weights_sorted():
    w = torch.tensor([[0.1, 0.9, 0.5, 0.7], [0.4, 0.3, 0.2, 0.8]])
    assert TopKSelection(2)(w).tolist() == [[1, 3], [3, 0]]
    assert TopKSelection(10)(w).shape == (2, 4)
    assert NoSelection()(w) is None
    with pytest.raises(ValueError):
        TopKSelection(0)


def test_topk_at_test_time_only_fits_every_point_while_training():
    w = torch.tensor([[0.1, 0.9, 0.2, 0.8]])
    selection = TopKSelection(2, in_training=False)
    assert selection.train()(w) is None  # training: all points, like NoSelection
    assert selection.eval()(w).tolist() == [[1, 3]]  # validation and test: the top 2
    assert TopKSelection(2).train()(w).tolist() == [[1, 3]]  # the paper's: in both


def test_no_update_and_zero_initialised_update_leave_points_unchanged(quadric_patches):
    p, f = quadric_patches(2, 12), torch.randn(2, 12, 5)
    assert NoUpdate(feature_dim=5)(p, f) is p
    torch.testing.assert_close(PointwiseUpdate(5, m=4)(p, f), p)


@pytest.mark.parametrize("m", [3, 50])  # 50 >= N - 1 clamps to every other point
def test_pointwise_update_matches_a_per_point_loop(m, quadric_patches):
    n, c = 9, 4
    p, f = quadric_patches(2, n, seed=3), torch.randn(2, n, c)
    update = PointwiseUpdate(c, m=m)
    torch.nn.init.normal_(update.relation.weight)
    torch.nn.init.normal_(update.relation.bias)
    expected = p.clone()
    for b in range(2):
        for j in range(n):
            d = (p[b] - p[b, j]).norm(dim=-1)
            d[j] = float("inf")
            neighbours = d.argsort()[: min(m, n - 1)]
            r = update.relation(f[b, neighbours] - f[b, j])  # (m, 1)
            expected[b, j] += (r * (p[b, neighbours] - p[b, j])).mean(0)
    torch.testing.assert_close(update(p, f), expected, atol=1e-5, rtol=1e-5)


def test_jet_fitter_validates_order_and_wraps_fit_jet(quadric_patches):
    with pytest.raises(ValueError, match="jet order must be 1, 2, 3 or 4, got 5"):
        JetFitter(5)
    p, w = quadric_patches(3, 30), torch.rand(3, 30)
    normal, point_normals = JetFitter(2)(p, w)
    fit = fit_jet(p, w, 2)
    torch.testing.assert_close(normal, fit.normal.float())
    torch.testing.assert_close(point_normals, fit.point_normals.float())
    assert normal.dtype == torch.float32 and point_normals.shape == (3, 30, 3)


def test_pca_fitter_broadcasts_the_centre_normal(quadric_patches):
    p, w = quadric_patches(3, 30), torch.rand(3, 30)
    normal, point_normals = PCAFitter()(p, w)
    torch.testing.assert_close(normal, pca_normals(p, w))
    torch.testing.assert_close(point_normals, normal.unsqueeze(1).expand(3, 30, 3))


def test_paper_text_weights_are_exactly_the_sigmoid():
    """weighting=paper_text: w = sigmoid(h) (the paper's Eq.), without DeepFit's + 0.01."""
    from hydra.utils import instantiate
    from support import compose_config

    build = instantiate(compose_config(["weighting=paper_text", "backbone.width=0.125"]).weighting)
    torch.manual_seed(1)
    head = build(point_dim=8, global_dim=128)
    torch.manual_seed(1)
    deepfit = instantiate(compose_config(["backbone.width=0.125"]).weighting)(point_dim=8, global_dim=128)
    assert head.offset == 0.0 and deepfit.offset == 0.01
    f, g = torch.randn(4, 20, 8), torch.randn(4, 128)
    head(f, g)
    head.eval()
    b, n, _ = f.shape
    x = head.point_in(f) + head.global_in(g).unsqueeze(1)
    x = torch.relu(head.norm_in(x.reshape(b * n, -1)))
    logits = head.out(head.hidden(x)).reshape(b, n)
    assert torch.equal(head(f, g), torch.sigmoid(logits))
    deepfit.load_state_dict(head.state_dict())
    assert torch.equal(deepfit.eval()(f, g), 0.01 + torch.sigmoid(logits))


@pytest.mark.parametrize("width", [1.0, 0.25])
def test_joint_head_init_is_deepfits_one_layer_over_the_concatenation(width):
    """weighting.init=joint: the split first layer (W_g, W_p) starts as DeepFit's one layer over
    the Cg + Cp inputs (1088 = 1024 + 64 at width 1): bound 1/√(Cg + Cp) for every column, and
    under one seed the very values of a reference nn.Linear(Cg + Cp, out) cut after Cg columns.
    (The layer has no bias: the BatchNorm after it would cancel one.)"""
    import math

    from ablate.model.backbone import PointNetBackbone

    net = PointNetBackbone(width=width)  # the head's real input widths
    cg, cp = net.global_dim, net.point_dim
    assert (cg, cp) == ((1024, 64) if width == 1.0 else (256, 16))
    torch.manual_seed(7)
    head = DeepFitWeighting(point_dim=cp, global_dim=cg, width=width, init="joint")
    torch.manual_seed(7)
    reference = torch.nn.Linear(cg + cp, head.point_in.out_features)
    assert head.global_in.bias is None and head.point_in.bias is None
    assert torch.equal(head.global_in.weight, reference.weight[:, :cg])
    assert torch.equal(head.point_in.weight, reference.weight[:, cg:])
    bound = 1 / math.sqrt(cg + cp)
    for part in (head.global_in.weight, head.point_in.weight):  # the same distribution in every column
        assert bound * 0.99 < part.abs().max().item() <= bound
        assert part.std().item() == pytest.approx(bound / math.sqrt(3), rel=0.03)
    # The split init (the default) differs: each part has its own bound, 1/√Cg and 1/√Cp.
    split = DeepFitWeighting(point_dim=cp, global_dim=cg, width=width)
    assert split.point_in.weight.abs().max().item() > 1 / math.sqrt(cg + cp) * 2
    assert split.point_in.weight.abs().max().item() <= 1 / math.sqrt(cp)
    assert split.global_in.weight.abs().max().item() <= 1 / math.sqrt(cg)
    # Only the first layer starts otherwise: the layers after it draw the same values.
    torch.manual_seed(7)
    split = DeepFitWeighting(point_dim=cp, global_dim=cg, width=width)
    assert all(torch.equal(a, b) for a, b in zip(split.hidden.parameters(), head.hidden.parameters()))
    assert torch.equal(split.out.weight, head.out.weight)


def test_unknown_head_init_is_refused_by_key():
    with pytest.raises(ValueError, match="weighting.init='glorot'"):
        DeepFitWeighting(point_dim=8, global_dim=32, init="glorot")
