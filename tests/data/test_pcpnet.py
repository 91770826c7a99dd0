from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from ablate.core.splits import TEST_LISTS
from ablate.data.pcpnet import (
    TRAIN_LIST,
    PCPNetFormatError,
    PointCloud,
    check_benchmark,
    parse_table,
    read_shape,
    read_shape_list,
    write_shape,
    write_shape_list,
)
from support import SHARED

OFFICIAL = SHARED / "data" / "pcpnet"


def small_cloud(name="blob", n=40, curv=True) -> PointCloud:
    rng = np.random.default_rng(0)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return PointCloud(
        name,
        rng.normal(size=(n, 3)).astype(np.float32),
        normals.astype(np.float32),
        rng.choice(n, 10, replace=False).astype(np.int64),
        rng.normal(size=(n, 2)).astype(np.float32) if curv else None,
    )


def test_round_trip(tmp_path):
    cloud = small_cloud()
    write_shape(tmp_path, cloud)
    back = read_shape(tmp_path, "blob", cache_dir=tmp_path / "cache")
    np.testing.assert_allclose(back.points, cloud.points, atol=1e-6)
    np.testing.assert_allclose(back.normals, cloud.normals, atol=1e-6)
    np.testing.assert_allclose(back.curv, cloud.curv, atol=1e-6)
    np.testing.assert_array_equal(back.pidx, cloud.pidx)
    assert back.points.dtype == np.float32 and back.pidx.dtype == np.int64
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temporaries


def test_cache_follows_file_changes(tmp_path):
    write_shape(tmp_path, small_cloud(curv=False))
    cache = tmp_path / "cache"
    assert read_shape(tmp_path, "blob", cache).curv is None
    changed = small_cloud(n=50, curv=False)
    write_shape(tmp_path, changed)
    np.testing.assert_allclose(read_shape(tmp_path, "blob", cache).points, changed.points, atol=1e-6)
    assert len(list(cache.rglob("blob.*.npz"))) == 1


@pytest.mark.skipif(not OFFICIAL.is_dir(), reason="official armadillo not available")
def test_official_armadillo(tmp_path):
    cache = tmp_path / "cache"
    cloud = read_shape(OFFICIAL, "armadillo100k", cache_dir=cache)
    assert cloud.points.shape == (100_000, 3) and cloud.normals.shape == (100_000, 3)
    assert cloud.pidx.shape == (5000,) and cloud.pidx.min() >= 0 and cloud.pidx.max() < 100_000
    assert cloud.pidx[0] == 32021  # first line of the file: 0-based, in file order
    assert cloud.curv.shape == (100_000, 2)
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1, atol=1e-4)
    t0 = time.perf_counter()
    again = read_shape(OFFICIAL, "armadillo100k", cache_dir=cache)
    assert time.perf_counter() - t0 < 1.0
    np.testing.assert_array_equal(again.points, cloud.points)


def _write(path: Path, text: str) -> None:
    path.write_text(text)


@pytest.mark.parametrize(
    "ext, text, expected",
    [
        ("xyz", "0 0 0\n1 1\n", "line 2"),
        ("xyz", "0 0 0\n1 nan 1\n", "line 2"),
        ("xyz", "0 0 0\n1 1 1\n2 2 inf\n", "line 3"),
        ("xyz", "0 0 0\n1 x 1\n", "line 2"),
        ("normals", "0 0 1\n", "expected 2 normals"),
        ("pidx", "0\n5\n", "line 2"),
        ("pidx", "0\n1.5\n", "line 2"),
        ("curv", "0 0\n0 0\n0 0\n", "expected 2 rows"),
        ("normals", "0 0 1\n0 0 0\n", "line 2: a zero normal"),
        ("pidx", "1\n\n1\n", "line 3: index 1 is listed twice"),
    ],
)
def test_malformed(tmp_path, ext, text, expected):
    _write(tmp_path / "s.xyz", "0 0 0\n1 1 1\n")
    _write(tmp_path / "s.normals", "0 0 1\n0 0 1\n")
    _write(tmp_path / "s.pidx", "0\n1\n")
    _write(tmp_path / f"s.{ext}", text)
    with pytest.raises(PCPNetFormatError) as err:
        read_shape(tmp_path, "s", cache_dir=tmp_path / "cache")
    assert f"s.{ext}" in str(err.value) and expected in str(err.value)


def test_missing_file(tmp_path):
    _write(tmp_path / "s.xyz", "0 0 0\n")
    with pytest.raises(PCPNetFormatError, match=r"s\.normals: file not found"):
        read_shape(tmp_path, "s", cache_dir=tmp_path / "cache")
    with pytest.raises(PCPNetFormatError, match=r"nothing\.xyz: file not found"):
        read_shape(tmp_path, "nothing", cache_dir=tmp_path / "cache")


def test_cache_is_keyed_by_content_not_size_and_mtime(tmp_path):
    write_shape(tmp_path, small_cloud(curv=False))
    cache = tmp_path / "cache"
    first = read_shape(tmp_path, "blob", cache)
    xyz = tmp_path / "blob.xyz"
    stat = xyz.stat()
    text = xyz.read_text()
    edited = text.replace(text[:1], "9" if text[0] != "9" else "8", 1)  # same length
    xyz.write_text(edited)
    os.utime(xyz, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert xyz.stat().st_size == stat.st_size and xyz.stat().st_mtime_ns == stat.st_mtime_ns
    again = read_shape(tmp_path, "blob", cache)
    assert again.points[0, 0] != first.points[0, 0]
    assert again.points[0, 0] == pytest.approx(float(edited.split()[0]))


@pytest.mark.parametrize("name", ["../../other/sphere", "/etc/passwd", "a/b", "..", "a\\b"])
def test_shape_names_must_be_plain(tmp_path, name):
    (tmp_path / "list.txt").write_text(f"ok\n{name}\n")
    with pytest.raises(PCPNetFormatError, match=r"list.txt line 2: .* is not a plain shape name"):
        read_shape_list(tmp_path, "list.txt")
    with pytest.raises(PCPNetFormatError, match="not a plain shape name"):
        read_shape(tmp_path, name, cache_dir=tmp_path / "cache")


def test_a_name_listed_twice_is_refused(tmp_path):
    (tmp_path / "list.txt").write_text("x\ny\n\nx\n")
    with pytest.raises(PCPNetFormatError, match=r"list.txt line 4: x is listed twice \(first on line 1\)"):
        read_shape_list(tmp_path, "list.txt")


def test_shape_lists(tmp_path):
    write_shape_list(tmp_path, "a.txt", ["x", "y"])
    (tmp_path / "b.txt").write_text("x\n\n  y \n\n")
    assert read_shape_list(tmp_path, "a.txt") == read_shape_list(tmp_path, "b.txt") == ["x", "y"]
    (tmp_path / "empty.txt").write_text("\n \n")
    with pytest.raises(PCPNetFormatError, match="empty.txt"):
        read_shape_list(tmp_path, "empty.txt")
    with pytest.raises(PCPNetFormatError, match="missing.txt"):
        read_shape_list(tmp_path, "missing.txt")


def test_check_benchmark(tmp_path, tiny_benchmark):
    with pytest.raises(PCPNetFormatError, match="not found"):
        check_benchmark(tmp_path / "nope")
    copy = tmp_path / "copy"
    shutil.copytree(tiny_benchmark, copy)
    check_benchmark(copy)
    (copy / TEST_LISTS["Stripes"]).unlink()
    (copy / TRAIN_LIST).unlink()
    with pytest.raises(PCPNetFormatError) as err:
        check_benchmark(copy)
    message = str(err.value)
    assert "\n" not in message and TEST_LISTS["Stripes"] in message and TRAIN_LIST in message


@pytest.mark.parametrize("text, ncols, dtype", [
    ("1 2 3\n\n  4.5e-3\t-6 +7  \r\n8 9 1e10\n", 3, np.float64),  # blank line, tabs, signs, CRLF, exponents
    ("0\n17\n  3\n", 1, np.int64),
    ("1_000 2 3\n", 3, np.float64),  # Python's float takes the underscore, numpy's reader does not
    ("3.0\n4\n", 1, np.int64),
])
def test_numpys_reader_and_the_line_by_line_one_agree(tmp_path, monkeypatch, text, ncols, dtype):
    """Files the fast reader takes give what the line-by-line reader gives, in every bit and dtype."""
    import ablate.data.pcpnet as pcpnet

    path = tmp_path / "t.xyz"
    path.write_bytes(text.encode())
    fast = parse_table(path, ncols, dtype)
    monkeypatch.setattr(pcpnet, "_well_formed_table", lambda *args: None)
    slow = parse_table(path, ncols, dtype)
    assert fast.dtype == slow.dtype and fast.shape == slow.shape and np.array_equal(fast, slow)
