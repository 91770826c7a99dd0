"""``ablate predict``: the normals a trained run's evaluation computes, for any cloud file."""

from __future__ import annotations


import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from ablate import runs
from ablate.pipeline.classic import estimate_normals
from ablate.pipeline.predict import predict
from support import REPO, commands, run


@pytest.fixture(scope="module")
def trained(tiny_data, tmp_path_factory):
    """A complete smoke run of the full method on the tiny benchmark, and the benchmark's root."""
    run_dir = tmp_path_factory.mktemp("run")
    run(["+experiment=full", "k=20", "budget=smoke", *tiny_data], run_dir)
    root = next(o.split("=", 1)[1] for o in tiny_data if o.startswith("data.root="))
    return run_dir, root


def _cfg(**values):
    base = OmegaConf.load(REPO / "conf" / "predict.yaml")
    del base["defaults"], base["hydra"]
    return OmegaConf.merge(base, values)


def test_predict_gives_the_normals_of_the_runs_evaluation(trained, tmp_path):
    run_dir, root = trained
    name = "octahedron_noise_white_1.00e-02"
    cloud = f"{root}/{name}.xyz"
    points, normals, source = predict(_cfg(run=str(run_dir), input=cloud, output=str(tmp_path / "o.npy"), chunk=7))
    assert str(run_dir) in source and normals.shape == points.shape
    evaluated = np.loadtxt(run_dir / runs.NORMALS_DIR / f"{name}.normals")
    index = np.loadtxt(run_dir / runs.NORMALS_DIR / f"{name}.pidx", dtype=np.int64)
    # The same patches through the same network: equal up to float32 rounding, which depends on
    # how queries are batched (BLAS blocking), and the run's 6 written decimals.
    np.testing.assert_allclose(normals[index], evaluated, atol=2e-5)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-5)


def test_a_failing_chunk_stops_the_threads_and_gives_torch_its_threads_back(trained):
    """An error in one worker thread ends the prediction with that error, the queued chunks are
    not run, and torch's thread count is what it was (the workers run torch on one thread)."""
    from ablate.pipeline.predict import learned_normals
    from ablate.pipeline.trained import load_run

    run_dir, root = trained
    points = np.loadtxt(f"{root}/octahedron.xyz")
    trained_run = load_run(run_dir)
    module = trained_run.module
    calls, estimate = [], module.estimator.forward

    def failing(patches, fitted_only=False):
        calls.append(len(patches))
        if len(calls) == 3:
            raise RuntimeError("chunk 3 failed")
        return estimate(patches, fitted_only=fitted_only)

    threads = torch.get_num_threads()
    module.estimator.forward = failing
    with pytest.raises(RuntimeError, match="chunk 3 failed"):
        learned_normals(points, module, trained_run.points_per_patch, chunk=8, progress=False)
    assert torch.get_num_threads() == threads
    assert len(calls) < len(points) // 8 - 4  # the queued chunks were cancelled


def test_classic_method_needs_no_run(trained, tmp_path):
    _, root = trained
    cloud = f"{root}/octahedron.xyz"
    points, normals, _ = predict(_cfg(method="jet", neighbors=12, jet_order=2, input=cloud, output="x.npy"))
    np.testing.assert_array_equal(normals, estimate_normals(points, "jet", neighbors=12, order=2).normals)


def test_orient_makes_the_normals_of_a_sphere_consistent(tmp_path):
    pytest.importorskip("CGAL.CGAL_Point_set_processing_3", reason="the `cgal` package is not installed")
    rng = np.random.default_rng(0)
    points = rng.normal(size=(3000, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    np.save(tmp_path / "sphere.npy", points)
    cfg = _cfg(method="jet", neighbors=18, input=str(tmp_path / "sphere.npy"), output="x.npy")
    _, unoriented, _ = predict(cfg)
    outward = np.sign((unoriented * points).sum(axis=1))
    assert 0.1 < (outward > 0).mean() < 0.9  # the jet's signs are arbitrary
    _, oriented, source = predict(OmegaConf.merge(cfg, {"orient": True}))
    side = np.sign((oriented * points).sum(axis=1))
    assert abs(side.mean()) == 1.0 and source.endswith("oriented")  # all outward, or all inward
    np.testing.assert_allclose(np.abs(oriented), np.abs(unoriented))  # only signs changed


def test_the_shipped_model_predicts_the_shipped_cloud(tmp_path):
    shipped = REPO / "src" / "ablate" / "shipped"
    points, normals, source = predict(_cfg(run=str(shipped / "full-cpu"), input=str(shipped / "staircase.ply"),
                                           output="x.npy"))
    assert len(points) == 10_000 and np.isfinite(normals).all() and "bc6ac376fd" in source


@pytest.mark.slow
def test_cli_writes_the_output_and_refuses_bad_input_in_one_line(trained, tmp_path):
    run_dir, root = trained
    out = tmp_path / "o.ply"
    (tmp_path / "bad.xyz").write_text("1 2 3\n1 2\n")
    cases = [
        ([f"run={run_dir}", f"input={root}/octahedron.xyz", f"output={out}"], None),
        ([f"run={run_dir}", f"input={tmp_path / 'bad.xyz'}", "output=x.npy"], f"error: {tmp_path / 'bad.xyz'} line 2: expected 3 numbers, got 2"),
        ([f"run={tmp_path}", f"input={root}/octahedron.xyz", "output=x.npy"], f"error: {tmp_path}: not a run folder"),
        ([f"input={root}/octahedron.xyz", "output=x.npy"], "error: give run=RUN_DIR"),
        (["method=jet"], "error: input=FILE is missing"),
        (["method=jet", "jet_order=6", f"input={root}/octahedron.xyz", "output=x.npy"], "error: jet_order=6: the jet order must be"),
        (["method=pca", f"input={root}/octahedron.xyz", "output=x.txt"], "error: x.txt: cannot write .txt"),
        # Refused before the normals are computed:
        ([f"run={run_dir}", f"input={root}/octahedron.xyz", f"output={tmp_path / 'bad.xyz' / 'o.npy'}"],
         f"error: {tmp_path / 'bad.xyz' / 'o.npy'}: {tmp_path / 'bad.xyz'} is a file, not a folder"),
        ([f"run={run_dir}", f"input={root}/octahedron.xyz", "output=x.npy", "orient=no"],
         "error: orient='no': expected true or false"),
        ([f"run={run_dir}", f"input={root}/octahedron.xyz", "output=x.npy", "chunk=100000"],
         "error: chunk=100000: at most 4096 patches per batch"),
    ]
    done, *refused = commands("ablate predict", [args for args, _ in cases])
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 0 and "normals from run" in done.stdout + done.stderr
    for (_, message), result in zip(cases[1:], refused):
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert result.stderr.strip().startswith(message), result.stderr
