"""Point-cloud readers and normal writers: round trips, and one-line errors for malformed files."""

from __future__ import annotations

import re

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from ablate.data.clouds import CloudFormatError, read_cloud, write_normals

POINTS = np.random.default_rng(0).normal(size=(40, 3))


def _ply(path, points, binary: bool, faces: bool = False):
    vertex = np.array([tuple(p) for p in points], dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
    elements = [PlyElement.describe(vertex, "vertex")]
    if faces:
        face = np.array([([0, 1, 2],), ([1, 2, 3],)], dtype=[("vertex_indices", "i4", (3,))])
        elements.append(PlyElement.describe(face, "face"))
    PlyData(elements, text=not binary).write(str(path))


@pytest.mark.parametrize("kind", ["xyz", "pts", "pts-count", "ply-ascii", "ply-binary", "ply-faces", "npy", "npz"])
def test_every_reader_returns_the_points(kind, tmp_path):
    if kind == "xyz":
        path = tmp_path / "c.xyz"
        np.savetxt(path, POINTS)
    elif kind.startswith("pts"):
        path = tmp_path / "c.pts"
        body = "\n".join(" ".join(f"{v:.17g}" for v in p) + " 7 255 0 0" for p in POINTS)
        path.write_text((f"{len(POINTS)}\n" if kind == "pts-count" else "") + body + "\n")
    elif kind.startswith("ply"):
        path = tmp_path / "c.ply"
        _ply(path, POINTS, binary=kind != "ply-ascii", faces=kind == "ply-faces")
    elif kind == "npy":
        path = tmp_path / "c.npy"
        np.save(path, POINTS)
    else:
        path = tmp_path / "c.npz"
        np.savez(path, points=POINTS, colours=np.zeros((40, 3)))
    np.testing.assert_allclose(read_cloud(path), POINTS, rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".normals", ".ply", ".npy"])
def test_every_writer_round_trips(suffix, tmp_path):
    normals = POINTS / np.linalg.norm(POINTS, axis=1, keepdims=True)
    path = tmp_path / f"out{suffix}"
    write_normals(path, POINTS, normals)
    if suffix == ".normals":
        back = np.loadtxt(path)
        np.testing.assert_allclose(back, normals, atol=1e-6)
    elif suffix == ".npy":
        np.testing.assert_allclose(np.load(path), normals, atol=1e-7)
    else:
        vertex = PlyData.read(str(path))["vertex"]
        np.testing.assert_allclose(np.stack([vertex[a] for a in ("nx", "ny", "nz")], 1), normals, atol=1e-7)
        np.testing.assert_allclose(read_cloud(path), POINTS, atol=1e-6)  # and the points read back


@pytest.mark.parametrize("name, content, message", [
    ("c.xyz", "1 2 3\n4 5\n", "c.xyz line 2: expected 3 numbers, got 2"),
    ("c.xyz", "1 2 3\n4 5 x\n", "c.xyz line 2: expected 3 numbers, got '4 5 x'"),
    ("c.xyz", "", "c.xyz: empty file"),
    ("c.pts", "3\n1 2 3\n", "c.pts:1: a count line ('3') that is not the number of points (1) that follow"),
    ("c.pts", "1 2\n", "c.pts:1: expected x y z (numbers), got '1 2'"),
    ("c.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n",
     "c.ply: PLY vertices lack the properties y, z"),
    ("c.ply", "not a ply\n", "c.ply: not a readable PLY file"),
    ("c.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\n"
              "property float z\nend_header\n\x00\x00", "c.ply: not a readable PLY file"),
    ("c.npy", "garbage", "c.npy: not a readable .npy array"),
    ("c.obj", "v 1 2 3\n", "c.obj: unknown point-cloud format .obj"),
])
def test_malformed_files_are_one_line_naming_the_file(name, content, message, tmp_path):
    path = tmp_path / name
    path.write_bytes(content.encode("latin-1"))
    with pytest.raises(CloudFormatError) as err:
        read_cloud(path)
    text = str(err.value)
    assert text.startswith(str(tmp_path / message.split(":")[0].split(" line")[0])) and message in text
    assert "\n" not in text


def test_wrong_shapes_and_non_finite_points_are_refused(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros((5, 2)))
    with pytest.raises(CloudFormatError, match=r"expected an \(N, 3\) array .* got shape \(5, 2\)"):
        read_cloud(tmp_path / "flat.npy")
    bad = POINTS.copy()
    bad[7, 1] = np.nan
    np.save(tmp_path / "nan.npy", bad)
    with pytest.raises(CloudFormatError, match=r"point 7 \(0-based\) is not finite"):
        read_cloud(tmp_path / "nan.npy")
    np.savez(tmp_path / "two.npz", a=POINTS, b=POINTS)
    with pytest.raises(CloudFormatError, match=r"expected one array, or one named points"):
        read_cloud(tmp_path / "two.npz")
    with pytest.raises(CloudFormatError, match=r"cannot write \.txt"):
        write_normals(tmp_path / "out.txt", POINTS, POINTS)


def test_arrays_that_cannot_be_a_cloud_are_refused_before_they_are_read(tmp_path):
    """issue 33: a complex .npy was read with its imaginary part dropped (a Python warning); a
    header claiming (1e10, 3) was a 40-line MemoryError traceback."""
    np.save(tmp_path / "complex.npy", POINTS * (1 + 1j))
    np.save(tmp_path / "objects.npy", POINTS.astype(object), allow_pickle=True)
    np.savez(tmp_path / "complex.npz", points=POINTS * 1j)
    with open(tmp_path / "huge.npy", "wb") as f:  # 64 bytes of data under a header of 240 GB
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (10**10, 3)})
        f.write(bytes(64))
    cases = {"complex.npy": r"holds complex128 values; expected real coordinates \(float or integer\)$",
             "objects.npy": r"holds object values; expected real coordinates",
             "complex.npz": r"holds complex128 values",  # named tmp/complex.npz[points]
             "huge.npy": r"its header claims 10,000,000,000 points \(240,000,000,000 bytes\) but the file holds 64 "
                         r"bytes of them; the file is cut short or not an array of points$"}
    for name, message in cases.items():
        with pytest.raises(CloudFormatError, match=rf"^{re.escape(str(tmp_path / name))}(\[points\])?: {message}"):
            read_cloud(tmp_path / name)


def test_las_without_laspy_says_what_to_install(tmp_path):
    path = tmp_path / "c.las"
    path.write_bytes(b"LASF")
    try:
        import laspy  # noqa: F401
    except ImportError:
        with pytest.raises(CloudFormatError, match=r'needs laspy: pip install "ablate\[las\]"'):
            read_cloud(path)
    else:
        with pytest.raises(CloudFormatError, match=r"not a readable \.las file"):
            read_cloud(path)
