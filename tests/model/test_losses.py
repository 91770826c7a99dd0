import pytest
import torch

from ablate.model.estimator import EstimatorOutput
from ablate.model.losses import DeepFitLoss, orthogonality_error


def output(normal, point_normals, weights, transforms=None, index=None):
    b, k, _ = point_normals.shape
    selected = weights if index is None else weights.gather(1, index)
    return EstimatorOutput(
        normal=normal,
        point_normals=point_normals,
        weights=weights,
        selected_weights=selected,
        selected_index=index,
        fitted_points=torch.zeros(b, k, 3),
        transforms=transforms or {},
        patch_points=torch.zeros(b, weights.shape[1], 3),
        updated_points=torch.zeros(b, weights.shape[1], 3),
    )


def unit(x):
    return x / x.norm(dim=-1, keepdim=True)


def batch(seed=0, b=4, n=6, d=5):
    """A fixed small batch: estimates, ground truth, weights, a 3x3 rotation and a dxd matrix."""
    g = torch.Generator().manual_seed(seed)
    normal, point_normals = unit(torch.randn(b, 3, generator=g)), unit(torch.randn(b, n, 3, generator=g))
    gt, own = unit(torch.randn(b, 3, generator=g)), unit(torch.randn(b, n, 3, generator=g))
    w = torch.rand(b, n, generator=g) + 0.01
    rotation, _ = torch.linalg.qr(torch.randn(b, 3, 3, generator=g))
    return normal, point_normals, gt, own, w, rotation, torch.randn(b, d, d, generator=g)


def test_present_loss_terms_match_the_papers_formulas():
    """loss=deepfit: no factor on the centre term, neighbours against the centre's normal,
    A Aᵀ − I on the feature transform only (the QSTN term's weight is 0)."""
    normal, point_normals, gt, own, w, rotation, a = batch()
    loss = DeepFitLoss(alpha1=2.0, alpha2=3.0)
    got = loss(output(normal, point_normals, w, {"point": rotation, "feature": a}), gt, own)
    center = torch.linalg.cross(gt, normal).norm(dim=-1).mean()
    sin_j = torch.linalg.cross(gt.unsqueeze(1).expand_as(point_normals), point_normals).norm(dim=-1)
    neighbors = 0.25 * (w * sin_j).mean() - 0.05 * w.log().mean()
    reg = 0.01 * (a @ a.transpose(1, 2) - torch.eye(5)).square().mean()
    torch.testing.assert_close(got["center"], center)
    torch.testing.assert_close(got["neighbors"], neighbors)
    torch.testing.assert_close(got["reg"], reg)
    torch.testing.assert_close(got["total"], center + 2 * neighbors + 3 * reg)
    assert all(v.shape == () for v in got.values())


def test_release_loss_terms_match_deepfits_compute_loss():
    """loss=deepfit_release, written the way train_n_est.py's compute_loss computes it."""
    normal, point_normals, gt, own, w, rotation, a = batch(seed=1)
    loss = DeepFitLoss(center=0.5, neighbor_target="own", transform_form="elementwise", point_transform=0.1)
    got = loss(output(normal, point_normals, w, {"point": rotation, "feature": a}), gt, own)
    mse = torch.nn.MSELoss()
    normal_loss = 0.5 * torch.norm(torch.cross(normal, gt, dim=-1), p=2, dim=1).mean()
    consistency = 0.25 * torch.mean(w * torch.norm(torch.cross(point_normals, own, dim=-1), p=2, dim=2))
    regularizer = -0.05 * torch.mean(w.log())
    trans = 0.1 * mse(rotation * rotation.permute(0, 2, 1), torch.eye(3).expand(4, 3, 3))
    trans = trans + 0.01 * mse(a * a.permute(0, 2, 1), torch.eye(5).expand(4, 5, 5))
    torch.testing.assert_close(got["total"], normal_loss + consistency + regularizer + trans)
    torch.testing.assert_close(got["neighbors"], consistency + regularizer)
    torch.testing.assert_close(got["reg"], trans)
    torch.testing.assert_close(0.5 * got["center"], normal_loss)


def test_each_release_setting_changes_only_its_term():
    normal, point_normals, gt, own, w, rotation, a = batch(seed=2)
    out = output(normal, point_normals, w, {"point": rotation, "feature": a})
    base = DeepFitLoss()(out, gt, own)
    changed = {
        "center": DeepFitLoss(center=0.5)(out, gt, own),
        "neighbor_target": DeepFitLoss(neighbor_target="own")(out, gt, own),
        "transform_form": DeepFitLoss(transform_form="elementwise")(out, gt, own),
        "point_transform": DeepFitLoss(transform_form="elementwise", point_transform=0.1)(out, gt, own),
    }
    torch.testing.assert_close(changed["center"]["total"], base["total"] - 0.5 * base["center"])
    assert changed["neighbor_target"]["neighbors"] != base["neighbors"]
    torch.testing.assert_close(changed["neighbor_target"]["reg"], base["reg"])
    torch.testing.assert_close(changed["transform_form"]["neighbors"], base["neighbors"])
    assert changed["transform_form"]["reg"] != base["reg"]
    # A rotation is orthogonal, but R ∘ Rᵀ is not the identity: the released QSTN term is not zero.
    assert changed["point_transform"]["reg"] > changed["transform_form"]["reg"]


def test_product_form_qstn_term_is_zero_and_elementwise_is_not():
    _, _, _, _, _, rotation, _ = batch(seed=3)
    assert orthogonality_error(rotation).item() == pytest.approx(0, abs=1e-12)
    assert orthogonality_error(rotation, "elementwise").item() > 1e-3


def test_own_target_reaches_the_loss_for_every_fitted_point_and_only_those():
    """With top-k, the kept points' own normals enter the consistency term, the others' do not."""
    normal, _, gt, own, w, rotation, a = batch(seed=4, n=8)
    index = torch.tensor([[0, 3, 5], [7, 1, 2], [4, 6, 0], [2, 5, 7]])
    point_normals = unit(torch.randn(4, 3, 3, generator=torch.Generator().manual_seed(9)))
    own = own.clone().requires_grad_(True)
    got = DeepFitLoss(neighbor_target="own")(output(normal, point_normals, w, index=index), gt, own)
    got["total"].backward()
    reached = own.grad.norm(dim=-1) > 0
    expected = torch.zeros(4, 8, dtype=torch.bool).scatter_(1, index, True)
    assert torch.equal(reached, expected)
    # And the target of a kept point is that point's own normal: equal normals give a zero sine.
    exact = DeepFitLoss(neighbor_target="own", log_weight=0.0)(
        output(normal, own.detach().gather(1, index.unsqueeze(-1).expand(-1, -1, 3)), w, index=index), gt, own.detach())
    assert exact["neighbors"].item() == pytest.approx(0, abs=1e-6)


def test_own_target_without_point_normals_is_refused():
    normal, point_normals, gt, _, w, _, _ = batch()
    with pytest.raises(ValueError, match="neighbor_target=own needs"):
        DeepFitLoss(neighbor_target="own")(output(normal, point_normals, w), gt)


@pytest.mark.parametrize("key, value", [("neighbor_target", "query"), ("transform_form", "matrix")])
def test_unknown_forms_are_refused_by_key(key, value):
    with pytest.raises(ValueError, match=f"loss.{key}='{value}'"):
        DeepFitLoss(**{key: value})


def test_unoriented_and_zero_when_exact():
    n = unit(torch.randn(3, 3))
    out = output(n, n.unsqueeze(1).expand(3, 4, 3), torch.ones(3, 4))
    for gt in (n, -n):
        for loss in (DeepFitLoss(), DeepFitLoss(neighbor_target="own")):
            got = loss(out, gt, gt.unsqueeze(1).expand(3, 4, 3))
            assert got["center"].item() == pytest.approx(0, abs=1e-6)
            assert got["neighbors"].item() == pytest.approx(0, abs=1e-6)  # w = 1: log w = 0


def test_orthogonality_error_vanishes_on_rotations_only():
    q, _ = torch.linalg.qr(torch.randn(2, 4, 4))
    assert orthogonality_error(q).item() == pytest.approx(0, abs=1e-6)
    assert orthogonality_error(2 * q).item() > 1


def _paper_text_loss(*overrides: str) -> DeepFitLoss:
    """loss=paper_text as conf/loss/paper_text.yaml (and ``overrides``) builds it."""
    from hydra.utils import instantiate
    from support import compose_config

    return instantiate(compose_config(["loss=paper_text", *overrides]).loss)


def test_paper_text_loss_terms_match_the_papers_formulas():
    """loss=paper_text (Sec. IV-F as printed): L_neighbors = (1/k)[−Σ log w̃ + Σ w̃ |N_gt × N_j|]
    with factors 1 and 1, L_reg = ‖I − A Aᵀ‖_F (not squared) of the feature transform,
    L = L_center + α1 L_neighbors + α2 L_reg; computed here patch by patch, point by point."""
    normal, point_normals, gt, own, w, rotation, a = batch(seed=5)
    loss = _paper_text_loss()
    assert (loss.alpha1, loss.alpha2, loss.center, loss.consistency, loss.log_weight) == (1, 1, 1, 1, 1)
    got = loss(output(normal, point_normals, w, {"point": rotation, "feature": a}), gt, own)
    b, k = w.shape
    center = neighbors = reg = 0.0
    for i in range(b):
        center += torch.linalg.vector_norm(torch.linalg.cross(gt[i], normal[i])) / b
        log_sum = sum(torch.log(w[i, j]) for j in range(k))
        sin_sum = sum(w[i, j] * torch.linalg.vector_norm(torch.linalg.cross(gt[i], point_normals[i, j])) for j in range(k))
        neighbors += (-log_sum + sin_sum) / k / b
        reg += torch.sqrt(((torch.eye(5) - a[i] @ a[i].T) ** 2).sum()) / b
    torch.testing.assert_close(got["center"], center)
    torch.testing.assert_close(got["neighbors"], neighbors)
    torch.testing.assert_close(got["reg"], reg)
    torch.testing.assert_close(got["total"], center + neighbors + reg)
    # α1 and α2 weight their terms.
    weighted = _paper_text_loss("loss.alpha1=2.0", "loss.alpha2=0.5")(
        output(normal, point_normals, w, {"point": rotation, "feature": a}), gt, own)
    torch.testing.assert_close(weighted["total"], center + 2 * neighbors + 0.5 * reg)


def test_frobenius_form_is_the_unsquared_norm_with_a_finite_gradient_at_the_identity():
    _, _, _, _, _, rotation, a = batch(seed=6)
    expected = torch.stack([torch.linalg.matrix_norm(m @ m.T - torch.eye(5)) for m in a]).mean()
    torch.testing.assert_close(orthogonality_error(a, "frobenius"), expected)
    assert orthogonality_error(rotation, "frobenius").item() == pytest.approx(0, abs=1e-6)
    # A feature transform that starts at the identity (backbone.stn_init=zero) has reg 0 and gradient 0.
    eye = torch.eye(5).expand(3, 5, 5).clone().requires_grad_(True)
    orthogonality_error(eye, "frobenius").backward()
    assert torch.equal(eye.grad, torch.zeros_like(eye))
