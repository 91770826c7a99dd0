from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ablate.data.benchmark import BUILD_LOCK, BUILDER_VERSION, MARKER, PARTIAL, BenchmarkConfigError, ensure_benchmark
from ablate.core.splits import TEST_LISTS
from ablate.data.pcpnet import TRAIN_LIST, VALIDATION_LIST, check_benchmark, read_shape, read_shape_list

REPO = Path(__file__).resolve().parents[2]


def folder_bytes(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir())}


def test_lists_and_variants(tiny_benchmark):
    check_benchmark(tiny_benchmark)
    train = read_shape_list(tiny_benchmark, TRAIN_LIST)
    assert train[:4] == ["box", "box_noise_white_1.00e-02", "box_noise_white_5.00e-02", "box_noise_white_1.00e-01"]
    assert len(train) == 8
    assert read_shape_list(tiny_benchmark, TEST_LISTS["None"]) == ["octahedron", "ellipsoid", "sphere_analytic"]
    assert read_shape_list(tiny_benchmark, TEST_LISTS["0.012"])[-1] == "sphere_analytic_noise_white_1.00e-01"
    assert read_shape_list(tiny_benchmark, TEST_LISTS["Gradient"]) == ["octahedron_ddist_minmax", "ellipsoid_ddist_minmax"]
    assert read_shape_list(tiny_benchmark, TEST_LISTS["Stripes"]) == [
        "octahedron_ddist_minmax_layers",
        "ellipsoid_ddist_minmax_layers",
    ]
    assert len(read_shape_list(tiny_benchmark, VALIDATION_LIST)) == 4
    marker = json.loads((tiny_benchmark / MARKER).read_text())
    assert marker["n_points"] == 2000 and marker["seed"] == 7


def test_clouds(tiny_benchmark, tmp_path):
    clean = read_shape(tiny_benchmark, "octahedron", tmp_path)
    noisy = read_shape(tiny_benchmark, "octahedron_noise_white_1.00e-01", tmp_path)
    assert clean.points.shape == (2000, 3) and clean.pidx.shape == (50,)
    assert len(np.unique(clean.pidx)) == 50
    np.testing.assert_array_equal(clean.pidx, noisy.pidx)  # one draw for every cloud
    # A noisy cloud is the clean sample (same random state) plus noise; normals are its faces'.
    np.testing.assert_array_equal(clean.normals, noisy.normals)
    sigma = 0.1 / (4.2 * np.sqrt(3)) * 2.0  # octahedron: bounding box side 2
    assert np.std(noisy.points - clean.points) == pytest.approx(sigma, rel=0.05)
    np.testing.assert_allclose(np.abs(clean.points).sum(1), 1, atol=1e-5)  # on the octahedron


def test_deterministic_and_resume(tiny_benchmark, tiny_builder, tiny_params, tmp_path):
    again = tiny_builder(tmp_path / "again")
    assert folder_bytes(again) == folder_bytes(tiny_benchmark)
    # An interrupted build (no marker, a cloud half written) is resumed to the same bytes.
    (again / MARKER).unlink()
    (again / "torus.pidx").unlink()
    (again / "torus.xyz").write_text("garbage\n")
    params = {k: tiny_params[k] for k in ("seed", "n_points", "n_eval")}
    shapes = {k: tiny_params[k] for k in ("train", "test", "analytic", "validation")}
    (again / PARTIAL).write_text(json.dumps({"builder_version": BUILDER_VERSION, **params, "shapes": shapes, "source": ""}))
    tiny_builder(again)
    assert folder_bytes(again) == folder_bytes(tiny_benchmark)


def test_unfinished_builds_of_other_parameters_never_mix_into_a_resumed_one(tiny_params, tmp_path, monkeypatch):
    """A build stopped after two clouds, then a build of other parameters stopped after one,
    then that build finished: the folder is a clean build of the last parameters, not the first
    build's second cloud taken as done."""
    import ablate.data.benchmark as benchmark
    from ablate.data.shapes import PROCEDURAL

    shapes = {n: PROCEDURAL[n]() for n in tiny_params["train"] + tiny_params["test"]}
    make_cloud = benchmark.make_cloud

    def build(root, stop_after=None, **params):
        made = []

        def counted(*args, **kwargs):
            if len(made) == stop_after:
                raise KeyboardInterrupt  # the build is stopped here, between two clouds
            made.append(1)
            return make_cloud(*args, **kwargs)

        monkeypatch.setattr(benchmark, "make_cloud", counted)
        try:
            benchmark.build_benchmark(root, shapes, progress=False, **{**tiny_params, **params})
        except KeyboardInterrupt:
            pass

    root = tmp_path / "mixed"
    build(root, stop_after=2, n_points=2000)
    build(root, stop_after=1, n_points=1500)
    build(root, n_points=1500)
    build(tmp_path / "clean", n_points=1500)
    assert folder_bytes(root) == folder_bytes(tmp_path / "clean")


def test_builds_started_at_once_on_one_root_build_it_once(tiny_params, tmp_path):
    """Two processes (a parallel sweep's first jobs) asking for the same fresh root at once: one
    builds it, the other waits for it, both succeed, and the folder is that of one build."""
    code = ("import json, sys; from ablate.data.benchmark import ensure_benchmark; "
            "ensure_benchmark({'kind': 'procedural', 'root': sys.argv[1], 'progress': False, **json.loads(sys.argv[2])})")
    root = tmp_path / "shared"
    started = [subprocess.Popen([sys.executable, "-c", code, str(root), json.dumps(tiny_params)], stderr=subprocess.PIPE,
                                text=True) for _ in range(2)]
    errors = [process.communicate(timeout=300)[1] for process in started]
    assert [process.returncode for process in started] == [0, 0], errors
    alone = tmp_path / "alone"
    ensure_benchmark({"kind": "procedural", "root": str(alone), "progress": False, **tiny_params})
    assert folder_bytes(root) == folder_bytes(alone)
    assert (root / MARKER).is_file() and not (root / PARTIAL).exists()


def test_ensure_benchmark_errors(tmp_path, tiny_benchmark, tiny_params):
    with pytest.raises(BenchmarkConfigError, match="/nonexistent"):
        ensure_benchmark({"kind": "meshes", "root": str(tmp_path / "m"), "mesh_dir": "/nonexistent", "train": ["a"], "test": ["b"]})
    (tmp_path / "meshes").mkdir()
    with pytest.raises(BenchmarkConfigError, match="wolf"):
        ensure_benchmark({"kind": "meshes", "root": str(tmp_path / "m"), "mesh_dir": str(tmp_path / "meshes"), "train": ["wolf"], "test": ["b"]})
    with pytest.raises(BenchmarkConfigError, match="not found"):
        ensure_benchmark({"kind": "pcpnet", "root": str(tmp_path / "none")})
    for key, value in (("n_eval", 0), ("n_points", "abc"), ("seed", -1)):
        with pytest.raises(BenchmarkConfigError, match=rf"^data.{key}={value!r}: expected an integer >= "):
            ensure_benchmark({"kind": "procedural", "root": str(tmp_path / "p"), **{**tiny_params, key: value}})
    with pytest.raises(BenchmarkConfigError, match="other parameters"):
        ensure_benchmark({"kind": "procedural", "root": str(tiny_benchmark), **{**tiny_params, "n_points": 3000}})
    assert ensure_benchmark({"kind": "procedural", "root": str(tiny_benchmark), **tiny_params}) == tiny_benchmark
    assert ensure_benchmark({"kind": "pcpnet", "root": str(tiny_benchmark)}) == tiny_benchmark


def test_a_root_that_is_a_file_or_has_a_corrupt_marker_is_one_line(tiny_params, tmp_path):
    (tmp_path / "afile").write_text("x\n")
    with pytest.raises(BenchmarkConfigError, match=r"^data.root=.*afile is a file, not a folder"):
        ensure_benchmark({"kind": "procedural", "root": str(tmp_path / "afile"), **tiny_params})
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / MARKER).write_text('{"seed"\n')
    with pytest.raises(BenchmarkConfigError, match=r"ablate_benchmark.json: not a readable benchmark marker"):
        ensure_benchmark({"kind": "procedural", "root": str(tmp_path / "corrupt"), **tiny_params})


def test_a_bad_mesh_is_refused_before_any_cloud_is_written(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "good.off").write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
    (meshes / "flat.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n")
    root = tmp_path / "bench"
    with pytest.raises(BenchmarkConfigError, match=r"flat.off: every face has zero area"):
        ensure_benchmark({"kind": "meshes", "root": str(root), "mesh_dir": str(meshes), "train": ["good"],
                          "test": ["flat"], "n_points": 500, "n_eval": 10, "progress": False})
    assert [p.name for p in root.iterdir()] == [BUILD_LOCK]  # nothing but the build's lock


def run_build(*overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ablate", "build", *overrides], cwd=REPO, capture_output=True, text=True, timeout=120)


def test_build_cli(tmp_path):
    out = tmp_path / "proc"
    result = run_build("data=procedural", f"data.root={out}", "data.n_points=2000", "data.n_eval=50", "data.progress=false")
    assert result.returncode == 0, result.stderr
    check_benchmark(out)
    assert str(out) in result.stdout
    bad = run_build("data=meshes", "data.mesh_dir=/nonexistent", f"data.root={tmp_path / 'm'}")
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "/nonexistent" in lines[0] and "Traceback" not in bad.stderr
