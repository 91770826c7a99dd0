"""``ablate data fetch``: the real download code against a local HTTP server on 127.0.0.1.

The server serves archives the tests make, honours range requests as a web server does, and can
cut a transfer after a given number of bytes (the connection closed with the body unfinished).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import subprocess
import sys
import tarfile
import threading
import zipfile
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from ablate.data.benchmark import ensure_benchmark
from ablate.data.fetch import MARKER, PARTIAL, Dataset, Download, FetchError, Wanted, datasets, fetch, fetched_folder

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"
REPO = Path(__file__).resolve().parents[2]


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class Server:
    """Files by URL path; ``cut[path] = n``: the next transfer of path stops after n bytes."""

    def __init__(self):
        self.files: dict[str, bytes] = {}
        self.cut: dict[str, int] = {}
        self.requests: list[tuple[str, str | None]] = []  # (path, Range header)
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_GET(self):
                server.requests.append((self.path, self.headers.get("Range")))
                data = server.files.get(self.path)
                if data is None:
                    self.send_error(404)
                    return
                start = 0
                if self.headers.get("Range"):
                    start = int(self.headers["Range"].removeprefix("bytes=").rstrip("-"))
                    if start >= len(data):
                        self.send_error(416)
                        return
                    self.send_response(206)
                    self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
                else:
                    self.send_response(200)
                self.send_header("Content-Length", str(len(data) - start))
                self.end_headers()
                stop = len(data)
                if self.path in server.cut:
                    stop = start + server.cut.pop(self.path)
                self.wfile.write(data[start:stop])
                self.wfile.flush()
                self.close_connection = True

        self.http = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.base = f"http://127.0.0.1:{self.http.server_address[1]}"
        threading.Thread(target=self.http.serve_forever, daemon=True).start()

    def close(self):
        self.http.shutdown()
        self.http.server_close()


@pytest.fixture
def server():
    s = Server()
    yield s
    s.close()


def tar_gz(members: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as t:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            t.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


MESH_A = b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n" + b"# padding\n" * 5000
MESH_B = b"OFF\n3 1 0\n0 0 0\n0 1 0\n0 0 1\n3 0 1 2\n"
LOOSE = b"a file served as it is\n" * 1000


def small_dataset(server: Server, archive: bytes | None = None, recorded_archive: bytes | None = None) -> Dataset:
    """A tar.gz holding two meshes (one renamed) and a loose file, served by ``server``."""
    archive = archive if archive is not None else tar_gz({"data/meshes/a.off": MESH_A, "data/meshes/b0.off": MESH_B})
    recorded = recorded_archive if recorded_archive is not None else archive
    server.files["/pack.tar.gz"] = archive
    server.files["/loose.txt"] = LOOSE
    return Dataset("tiny", "two meshes", "test data", (
        Download(f"{server.base}/pack.tar.gz", digest(recorded), len(recorded), (),
                 (Wanted("a.off", "data/meshes/a.off", digest(MESH_A)), Wanted("b.off", "data/meshes/b0.off", digest(MESH_B)))),
        Download(f"{server.base}/loose.txt", digest(LOOSE), len(LOOSE), (), (Wanted("loose.txt", None, digest(LOOSE)),)),
    ))


def test_fetch_checks_every_file_and_a_second_run_downloads_nothing(server, tmp_path):
    folder = fetch(small_dataset(server), tmp_path / "tiny", show=False)
    assert (folder / "a.off").read_bytes() == MESH_A and (folder / "b.off").read_bytes() == MESH_B
    assert (folder / "loose.txt").read_bytes() == LOOSE
    assert json.loads((folder / MARKER).read_text())["files"]["b.off"] == digest(MESH_B)
    assert not (folder / PARTIAL).exists()
    asked = len(server.requests)
    (tmp_path / ".tiny.fetch.lock").unlink()
    fetch(small_dataset(server), tmp_path / "tiny", show=False)
    assert len(server.requests) == asked  # checked on disk, nothing downloaded
    assert not (tmp_path / ".tiny.fetch.lock").exists()  # nor anything written: a read-only cache can be checked


def test_a_cache_that_is_a_file_is_one_line(server, tmp_path):
    (tmp_path / "cache").write_text("not a folder")
    with pytest.raises(FetchError, match=r"cache/tiny: cannot make the dataset's folder there .*set ABLATE_CACHE"):
        fetch(small_dataset(server), tmp_path / "cache" / "tiny", show=False)


def test_a_cut_connection_keeps_the_part_and_the_same_call_resumes_it(server, tmp_path):
    dataset = small_dataset(server)
    size = len(server.files["/pack.tar.gz"])
    server.cut["/pack.tar.gz"] = size // 3
    with pytest.raises(FetchError, match=f"cut at {size // 3:,} of {size:,} bytes.*run the same command to resume"):
        fetch(dataset, tmp_path / "tiny", show=False)
    part = tmp_path / "tiny" / PARTIAL / "pack.tar.gz"
    assert part.stat().st_size == size // 3
    assert not (tmp_path / "tiny" / "a.off").exists() and not (tmp_path / "tiny" / MARKER).exists()
    fetch(dataset, tmp_path / "tiny", show=False)
    assert ("/pack.tar.gz", f"bytes={size // 3}-") in server.requests  # resumed, not started again
    assert (tmp_path / "tiny" / "a.off").read_bytes() == MESH_A


def test_a_download_with_another_digest_is_removed_and_nothing_written(server, tmp_path):
    recorded = tar_gz({"data/meshes/a.off": MESH_A, "data/meshes/b0.off": MESH_B})
    served = tar_gz({"data/meshes/a.off": MESH_A + b"tampered", "data/meshes/b0.off": MESH_B})
    dataset = small_dataset(server, archive=served, recorded_archive=recorded)
    with pytest.raises(FetchError, match=f"SHA-256 is {digest(served)}, not the recorded {digest(recorded)}.*removed"):
        fetch(dataset, tmp_path / "tiny", show=False)
    assert not (tmp_path / "tiny" / PARTIAL / "pack.tar.gz").exists()
    assert not (tmp_path / "tiny" / "a.off").exists() and not (tmp_path / "tiny" / MARKER).exists()


def test_a_member_with_another_digest_writes_nothing(server, tmp_path):
    served = tar_gz({"data/meshes/a.off": MESH_A, "data/meshes/b0.off": MESH_B + b"x"})
    dataset = small_dataset(server, archive=served)  # the archive's digest is that served: only the member differs
    with pytest.raises(FetchError, match="data/meshes/b0.off has SHA-256"):
        fetch(dataset, tmp_path / "tiny", show=False)
    assert not any((tmp_path / "tiny" / name).exists() for name in ("a.off", "b.off", MARKER))


def test_an_archive_unpacked_whole_loses_its_top_folder_and_nothing_escapes(server, tmp_path):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("pclouds/shape.xyz", "0 0 0\n")
        z.writestr("pclouds/testset_all.txt", "shape\n")
        z.writestr("pclouds/../../escaped.txt", "outside\n")
    server.files["/pclouds.zip"] = buffer.getvalue()
    dataset = Dataset("pc", "", "", (Download(f"{server.base}/pclouds.zip", None, None, (),
                                              (Wanted("shape.xyz", None, digest(b"0 0 0\n")),), every_file=True),))
    folder = fetch(dataset, tmp_path / "pc", show=False)
    assert (folder / "shape.xyz").read_text() == "0 0 0\n" and (folder / "testset_all.txt").is_file()
    assert sorted(p.name for p in folder.iterdir()) == [MARKER, "shape.xyz", "testset_all.txt"]
    assert not list(tmp_path.parent.rglob("escaped.txt"))


def test_the_command_says_in_one_line_when_the_download_is_not_the_recorded_one(server, tmp_path):
    """The real sources (data/sources.toml) through a mirror serving other bytes under their names."""
    server.files["/libcgal-demo_5.5.1-2_all.deb"] = b"not the package"
    done = subprocess.run([sys.executable, "-m", "ablate", "data", "fetch", "meshes", "--mirror", server.base],
                          capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "ABLATE_CACHE": str(tmp_path)})
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "SHA-256" in errors[0] and "libcgal-demo_5.5.1-2_all.deb" in errors[0]
    assert "Traceback" not in done.stderr
    assert not (fetched_folder("meshes").exists() and any(fetched_folder("meshes").glob("*.off")))


def test_a_fetched_copy_is_found_when_the_configured_folder_does_not_exist(tmp_path, monkeypatch):
    monkeypatch.setenv("ABLATE_CACHE", str(tmp_path / "cache"))
    meshes = fetched_folder("meshes")
    meshes.mkdir(parents=True)
    (meshes / "a.off").write_bytes(MESH_A.split(b"#")[0])
    (meshes / "b.off").write_bytes(MESH_B)
    data = {"kind": "meshes", "mesh_dir": str(tmp_path / "absent"), "root": str(tmp_path / "bench"), "n_points": 500,
            "n_eval": 10, "seed": 1, "train": ["a"], "test": ["b"], "analytic": [], "validation": ["b"], "progress": False}
    with pytest.raises(ValueError, match=r"data.mesh_dir .*absent: folder not found.*run `ablate data fetch meshes`"):
        ensure_benchmark(data)  # files, but no completed fetch
    (meshes / MARKER).write_text("{}")
    assert (ensure_benchmark(data) / "a.xyz").is_file()


def test_the_recorded_mesh_digests_are_those_of_the_benchmark_meshes():
    """sources.toml names every mesh of conf/data/meshes.yaml, with the digest of the copy at hand."""
    from omegaconf import OmegaConf

    split = OmegaConf.load(REPO / "conf" / "data" / "meshes.yaml")
    recorded = {w.name: w.sha256 for d in datasets()["meshes"].downloads for w in d.files}
    assert sorted(Path(n).stem for n in recorded) == sorted(split.train + split.test)
    listed = SHARED / "meshes.sha256"
    if not listed.is_file():
        pytest.skip(f"{listed} not here")
    at_hand = dict(line.split()[::-1] for line in listed.read_text().splitlines())
    assert recorded == at_hand
