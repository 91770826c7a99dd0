import copy

import pytest
import torch

import ablate.model.backbone as backbone
from ablate.model.backbone import PointNetBackbone, PooledLayer, _peak, no_backbone, quaternion_to_rotation


def test_shapes_and_dims_scale_with_width(quadric_patches):
    net = PointNetBackbone(width=0.25)
    assert (net.point_dim, net.global_dim) == (16, 256)
    out = net(quadric_patches(4, 32))
    assert out.points.shape == (4, 32, 3)
    assert out.rotation.shape == (4, 3, 3)
    assert out.point_features.shape == (4, 32, 16)
    assert out.global_feature.shape == (4, 256)
    assert out.transforms["feature"].shape == (4, 16, 16)
    assert out.transforms["point"] is out.rotation


def test_without_transforms_rotation_is_identity(quadric_patches):
    net = PointNetBackbone(width=0.125, point_transform=False, feature_transform=False)
    patch = quadric_patches(3, 16)
    out = net(patch)
    assert out.transforms == {}
    torch.testing.assert_close(out.rotation, torch.eye(3).expand(3, 3, 3))
    torch.testing.assert_close(out.points, patch)


def test_transforms_start_at_identity(quadric_patches):
    net = PointNetBackbone(width=0.125)
    out = net(quadric_patches(3, 16))
    torch.testing.assert_close(out.rotation, torch.eye(3).expand(3, 3, 3))
    torch.testing.assert_close(out.transforms["feature"], torch.eye(8).expand(3, 8, 8))


def test_default_stn_init_does_not_start_at_identity(quadric_patches):
    """stn_init=default (DeepFit's release) keeps PyTorch's init of the output layers."""
    torch.manual_seed(0)
    net = PointNetBackbone(width=0.125, stn_init="default")
    out = net(quadric_patches(3, 16))
    assert not torch.allclose(out.transforms["feature"], torch.eye(8).expand(3, 8, 8), atol=1e-2)
    assert not torch.allclose(out.rotation, torch.eye(3).expand(3, 3, 3), atol=1e-3)
    with pytest.raises(ValueError, match="backbone.stn_init='ones'"):
        PointNetBackbone(width=0.125, stn_init="ones")


def test_qstn_output_is_a_rotation(quadric_patches):
    net = PointNetBackbone(width=0.125)
    torch.nn.init.normal_(net.qstn.net.out.weight)  # leave the identity start
    torch.nn.init.normal_(net.qstn.net.out.bias)
    r = net(quadric_patches(5, 16)).rotation
    assert not torch.allclose(r, torch.eye(3).expand_as(r), atol=1e-2)
    torch.testing.assert_close(r @ r.transpose(1, 2), torch.eye(3).expand_as(r), atol=1e-5, rtol=0)
    torch.testing.assert_close(torch.linalg.det(r), torch.ones(5), atol=1e-5, rtol=0)


def test_quaternion_to_rotation_quarter_turn_about_z():
    half = torch.tensor(torch.pi / 4)
    q = torch.stack([half.cos(), torch.tensor(0.0), torch.tensor(0.0), half.sin()]).unsqueeze(0) * 3  # any norm
    expected = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    torch.testing.assert_close(quaternion_to_rotation(q)[0], expected, atol=1e-6, rtol=0)


def test_permutation_invariance_and_equivariance(quadric_patches):
    net = PointNetBackbone(width=0.125)
    torch.nn.init.normal_(net.qstn.net.out.weight, std=0.1)
    net(quadric_patches(8, 32, seed=1))  # populate BatchNorm running statistics
    net.eval()
    patch = quadric_patches(2, 32, seed=2)
    perm = torch.randperm(32)
    a, b = net(patch), net(patch[:, perm])
    torch.testing.assert_close(b.global_feature, a.global_feature, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(b.rotation, a.rotation, atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(b.point_features, a.point_features[:, perm], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(b.points, a.points[:, perm])


@pytest.mark.parametrize("width", [1.0, 0.25])
def test_no_backbone_is_none(width):
    assert no_backbone(width) is None


@pytest.mark.parametrize("activation", [True, False])
def test_pooled_layer_equals_linear_batchnorm_relu_max(activation):
    layer = PooledLayer(6, 10, activation)
    torch.nn.init.normal_(layer.norm.weight)  # negative scales take the min branch
    torch.nn.init.normal_(layer.norm.bias)
    reference = copy.deepcopy(layer)

    def plain(x):
        z = reference.norm(reference.linear(x.reshape(-1, 6))).view(4, 9, 10)
        return (torch.relu(z) if activation else z).amax(dim=1)

    x = torch.randn(4, 9, 6, requires_grad=True)
    x_ref = x.detach().clone().requires_grad_()
    torch.testing.assert_close(layer(x), plain(x_ref))  # training mode: batch statistics
    grad = torch.randn(4, 10)
    layer(x).backward(grad)
    plain(x_ref).backward(grad)
    torch.testing.assert_close(x.grad, x_ref.grad)
    torch.testing.assert_close(layer.linear.weight.grad, reference.linear.weight.grad)
    torch.testing.assert_close(layer.norm.weight.grad, reference.norm.weight.grad)
    torch.testing.assert_close(layer.norm.running_var, reference.norm.running_var)
    torch.testing.assert_close(layer.norm.running_mean, reference.norm.running_mean)
    layer.eval(), reference.eval()
    torch.testing.assert_close(layer(x), plain(x))  # eval mode: running statistics
    with torch.no_grad():  # the forward-only path
        torch.testing.assert_close(layer(x), plain(x))


@pytest.mark.parametrize("b, n, c_in, c_out", [(12, 256, 32, 256), (5, 300, 128, 1024), (3, 7, 6, 10)])
def test_forward_only_peak_is_made_in_blocks(b, n, c_in, c_out, monkeypatch):
    """Without gradients the max-pooled product is made two patches at a time. At the network's
    shapes (r >= 256 points, widths 0.25 and 1) every bit is that of the one product of the
    training path; a tiny product may round a row differently with the rows beside it."""
    x, weight = torch.randn(b, n, c_in), torch.randn(c_out, c_in)
    whole = torch.nn.functional.linear(x, weight).amax(dim=1)
    monkeypatch.setattr(backbone, "PEAK_BLOCK_BYTES", n * c_out * 4 * 2)
    with torch.no_grad():
        blocked = _peak(x, weight)
    if n >= 256:
        assert torch.equal(blocked, whole)
    torch.testing.assert_close(blocked, whole)
    assert torch.equal(_peak(x, weight.requires_grad_()).detach(), whole)  # the path with gradients
