"""``precision=bf16`` in ``ablate predict`` and ``ablate evaluate``: the networks under bfloat16
autocast, the geometry in float32 (model/precision.py); the default float32 as before."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from ablate import runs
from ablate.pipeline.evaluate import evaluate, trained_source
from ablate.core.metrics import angle_errors
from ablate.model.precision import networks_in
from ablate.pipeline.predict import learned_normals
from ablate.runs.identity import data_inputs, evaluation_inputs
from ablate.pipeline.trained import load_run
from support import REPO, commands, compose_run, run


@pytest.fixture(scope="module")
def trained(tiny_data, tmp_path_factory):
    """A complete smoke run of the full method (update + top-k) and the tiny benchmark's root. At
    k = 128 of 256 its selection is stable enough that rounding moves few normals far (at k = 20 an
    untrained cubic fit of 20 points swings by tens of degrees when one point changes)."""
    run_dir = tmp_path_factory.mktemp("run")
    run(["+experiment=full", "k=128", "budget=smoke", *tiny_data], run_dir)
    return run_dir, next(o.split("=", 1)[1] for o in tiny_data if o.startswith("data.root="))


@pytest.mark.slow
def test_bf16_predict_differs_from_float32_by_rounding_only(trained):
    run_dir, root = trained
    points = np.loadtxt(f"{root}/sphere_analytic.xyz", dtype=np.float32)  # smooth: no normal is near a tie
    trained_run = load_run(run_dir)
    fp32, bf16 = (learned_normals(points, trained_run.module, trained_run.points_per_patch, progress=False,
                                  precision=precision).normals for precision in ("32", "bf16"))
    assert not np.array_equal(bf16, fp32)  # bf16 ran, in whichever thread or process computed a chunk
    np.testing.assert_allclose(np.linalg.norm(bf16, axis=1), 1, atol=1e-5)
    angles = angle_errors(bf16, fp32)
    assert np.median(angles) < 0.5 and angles.max() < 5, (np.median(angles), angles.max())


def test_under_bf16_the_layers_run_in_bfloat16_and_the_fit_in_float32(trained):
    from ablate.data.patches import PatchExtractor

    run_dir, root = trained
    trained_run = load_run(run_dir)
    estimator = trained_run.module.estimator
    extractor = PatchExtractor(np.loadtxt(f"{root}/octahedron.xyz", dtype=np.float32))
    patches = extractor.extract(extractor.spatial_order[:32], trained_run.points_per_patch)
    seen: dict[str, set] = {"layer": set(), "fit": set()}
    estimator.backbone.local.linears[0].register_forward_hook(lambda m, args, out: seen["layer"].add(out.dtype))
    estimator.fit.register_forward_hook(lambda m, args, out: seen["fit"].update(t.dtype for t in (*args, *out)))
    for precision, layer in (("32", torch.float32), ("bf16", torch.bfloat16)):
        seen["layer"].clear(), seen["fit"].clear()
        with torch.inference_mode(), networks_in(precision):
            normal = estimator(patches.points, fitted_only=True).normal
        # The fit's points, weights and normals, and the estimator's output, stay float32.
        assert seen == {"layer": {layer}, "fit": {torch.float32}} and normal.dtype == torch.float32


def _evaluate_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("evaluate", overrides=list(overrides))


def test_bf16_evaluation_is_an_evaluation_of_its_own_and_float32_keeps_the_identity(trained, tmp_path):
    run_dir, root = trained
    common = [f"run={run_dir}", f"data.root={root}", "eval_points=16", f"runs_dir={tmp_path}"]
    trained_run = load_run(run_dir)
    cfg = _evaluate_cfg(*common)
    before = evaluation_inputs(trained_run.summary.identity, data_inputs(cfg.data), 16, trained_run.checkpoint_sha256)
    assert trained_source(cfg).identity == before  # the default: the identity of before the setting
    assert trained_source(_evaluate_cfg(*common, "precision=32")).identity == before
    bf16 = evaluate(_evaluate_cfg(*common, "precision=bf16"))
    assert bf16.status == "complete" and bf16.identity == {**before, "evaluated_precision": "bf16"}
    fp32 = evaluate(cfg)
    assert fp32.config_hash != bf16.config_hash
    (bf16_dir,), (fp32_dir,) = ([p.parent for p in tmp_path.rglob(runs.SUMMARY) if s.config_hash in str(p)]
                                for s in (bf16, fp32))
    a, b = (np.loadtxt(d / runs.NORMALS_DIR / "sphere_analytic.normals") for d in (bf16_dir, fp32_dir))
    assert not np.array_equal(a, b) and angle_errors(a, b).max() < 5


def test_a_bad_precision_is_refused_in_one_line(trained, tmp_path):
    run_dir, root = trained
    refused = commands("ablate", [
        ["predict", f"run={run_dir}", f"input={root}/octahedron.xyz", "output=x.npy", "precision=fp16"],
        ["evaluate", f"run={run_dir}", f"data.root={root}", "precision=bf16-mixed", f"runs_dir={tmp_path}"],
    ], cwd=tmp_path)
    for result, value in zip(refused, ("'fp16'", "'bf16-mixed'")):
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert result.stderr.strip() == f"error: precision={value}: expected one of 32, bf16", result.stderr


def _emulation_warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if "this CPU has no bfloat16 units" in r.getMessage()]


@pytest.mark.parametrize("native", [False, True])
def test_predict_in_bf16_warns_once_where_the_cpu_emulates_it(native, monkeypatch, caplog):
    from ablate.data.clouds import read_cloud

    monkeypatch.setattr("ablate.model.precision.native_bf16", lambda: native)
    shipped = load_run(REPO / "src" / "ablate" / "shipped" / "full-cpu")
    points = read_cloud(REPO / "src" / "ablate" / "shipped" / "staircase.ply")[:600]
    with caplog.at_level(logging.WARNING, logger="ablate"):
        for precision in ("32", "bf16"):  # several chunks, in two workers: still one line
            learned_normals(points, shipped.module, shipped.points_per_patch, chunk=100, progress=False,
                            precision=precision)
    assert [m.split(":")[0] for m in _emulation_warnings(caplog)] == ([] if native else ["precision=bf16"])


def test_evaluate_in_bf16_warns_where_the_cpu_emulates_it(trained, tmp_path, monkeypatch, caplog):
    run_dir, root = trained
    monkeypatch.setattr("ablate.model.precision.native_bf16", lambda: False)
    common = [f"run={run_dir}", f"data.root={root}", f"runs_dir={tmp_path}"]
    with caplog.at_level(logging.WARNING, logger="ablate"):
        trained_source(_evaluate_cfg(*common))
        assert _emulation_warnings(caplog) == []
        trained_source(_evaluate_cfg(*common, "precision=bf16"))
    assert [m.split(":")[0] for m in _emulation_warnings(caplog)] == ["precision=bf16"]


def test_training_in_bf16_mixed_on_the_cpu_warns_where_emulated(tiny_data, tmp_path, monkeypatch, caplog):
    from ablate.pipeline.checks import checked_run
    from ablate.pipeline.trainer import build

    monkeypatch.setattr("ablate.model.precision.native_bf16", lambda: False)
    with caplog.at_level(logging.WARNING, logger="ablate"):
        build(checked_run(compose_run(["budget=smoke", *tiny_data])[0])[0], tmp_path / "fp32", "fp32")
        assert _emulation_warnings(caplog) == []
        cfg, _ = checked_run(compose_run(["budget=smoke", "+trainer.precision=bf16-mixed", *tiny_data])[0])
        build(cfg, tmp_path / "bf16", "bf16")
    assert [m.split(":")[0] for m in _emulation_warnings(caplog)] == ["trainer.precision=bf16-mixed"]
