"""Public datasets, downloaded into the data cache: ``ablate data fetch meshes|pcpnet``.

What each dataset is made of lives in ``data/sources.toml``: downloads (a URL, its SHA-256 and
size where known) and the files each yields, each with its own SHA-256. A dataset lands in
``CACHE/downloads/NAME`` (CACHE: ``$ABLATE_CACHE``, else ``.cache``), where ``data=meshes`` and
``data=pcpnet`` find it when their configured folder does not exist (:func:`located`).

Nothing unchecked takes a file's name: a download grows in ``NAME/.partial/`` (a cut connection
resumes from where it stopped, by an HTTP range request), is checked against its digest, then
each file is checked against its own and written atomically; a marker listing the files is
written last. A second fetch checks the files and downloads nothing.
"""

from __future__ import annotations

import hashlib
import http.client
import io
import json
import logging
import shutil
import tarfile
import tomllib
import urllib.error
import urllib.parse
import urllib.request
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import BinaryIO

import filelock

from ablate.core.atomic import atomic_write, atomic_write_text
from ablate.core.console import CountProgress
from ablate.runs.resolvers import cache_dir

log = logging.getLogger("ablate")

SOURCES = Path(__file__).with_name("sources.toml")
MARKER = ".ablate-fetched.json"
PARTIAL = ".partial"
CHUNK = 1 << 20
TIMEOUT = 60.0  # seconds without a byte before a download counts as cut


class FetchError(OSError):
    """A download that failed or does not match its recorded digest (one line: what and what to do)."""


@dataclass(frozen=True)
class Wanted:
    """One file of a dataset: its name in the dataset's folder, its member name in the archive
    (None: the download itself), and its SHA-256."""

    name: str
    member: str | None
    sha256: str


@dataclass(frozen=True)
class Download:
    """One download of a dataset (see sources.toml). sha256 / size: None where not recorded."""

    url: str
    sha256: str | None
    size: int | None
    inside: tuple[str, ...]
    files: tuple[Wanted, ...]
    every_file: bool = False

    @property
    def filename(self) -> str:
        return PurePosixPath(self.url.split("?", 1)[0]).name


@dataclass(frozen=True)
class Dataset:
    name: str
    description: str
    terms: str
    downloads: tuple[Download, ...]


def datasets(path: Path = SOURCES) -> dict[str, Dataset]:
    """The datasets of sources.toml, by name."""
    found = {}
    for name, spec in tomllib.loads(path.read_text()).items():
        downloads = []
        for item in spec["download"]:
            url = item["url"]
            prefix = item.get("prefix", "")
            files = tuple(Wanted(file, prefix + entry.get("member", file), entry["sha256"])
                          for file, entry in item.get("files", {}).items())
            if not files and not item.get("every_file"):  # the download is the file
                files = (Wanted(PurePosixPath(url).name, None, item["sha256"]),)
            downloads.append(Download(url, item.get("sha256"), item.get("size"), tuple(item.get("inside", ())),
                                      files, bool(item.get("every_file"))))
        found[name] = Dataset(name, spec["description"], " ".join(spec["terms"].split()), tuple(downloads))
    return found


def fetched_folder(name: str) -> Path:
    """Where ``ablate data fetch NAME`` puts a dataset."""
    return Path(cache_dir()) / "downloads" / name


def located(configured: str | Path, name: str) -> Path | None:
    """The folder a data config means: ``configured`` if it exists, else the fetched copy of
    dataset ``name`` if a fetch completed, else None. The fetched files are the recorded ones, byte
    for byte, so a run reads the same data either way (and keeps its identity)."""
    configured = Path(configured)
    if configured.is_dir():
        return configured
    fetched = fetched_folder(name)
    return fetched if (fetched / MARKER).is_file() else None


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _mirrored(url: str, mirror: str | None) -> str:
    """``url``'s file under ``mirror``: a base URL, or a folder on this machine."""
    if not mirror:
        return url
    if "://" not in mirror:
        mirror = Path(mirror).resolve().as_uri()
    try:
        urllib.parse.urlsplit(mirror)
    except ValueError as err:
        raise FetchError(f"--mirror {mirror}: not a URL ({err}); give a base URL (http://host/path/) or a folder") from None
    return f"{mirror.rstrip('/')}/{PurePosixPath(url).name}"


def located_or_refused(key: str, configured: str | Path, name: str) -> Path:
    """:func:`located`, or a ValueError naming ``key`` and the fetch command."""
    folder = located(configured, name)
    if folder is None:
        raise ValueError(f"{key} {configured}: folder not found, and {name} was not fetched into "
                         f"{fetched_folder(name)}: run `ablate data fetch {name}`, or set {key}")
    return folder


def download(url: str, part: Path, sha256: str | None, size: int | None, show: bool = True) -> Path:
    """``url`` into ``part``, resuming a partial ``part`` by a range request; checked against
    ``sha256`` (a mismatch removes the part). Returns ``part``. FetchError on any failure."""
    part.parent.mkdir(parents=True, exist_ok=True)
    have = part.stat().st_size if part.is_file() else 0
    if not (size is not None and have == size):
        have = _transfer(url, part, have, size, show)
    if sha256 is not None:
        digest = sha256_of(part)
        if digest != sha256:
            part.unlink()
            raise FetchError(f"{url}: its SHA-256 is {digest}, not the recorded {sha256}; the download was removed: "
                             "run the same command to download it again (a second mismatch: the file at that address "
                             "has changed, use --mirror with a copy of the recorded file)")
    return part


def _transfer(url: str, part: Path, have: int, size: int | None, show: bool) -> int:
    """Append ``url``'s bytes from ``have`` on to ``part`` (from 0 if the server ignores the range)."""
    headers = {"User-Agent": "ablate-data-fetch"}
    if have:
        headers["Range"] = f"bytes={have}-"
    try:
        response = urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=TIMEOUT)
    except urllib.error.HTTPError as err:
        if err.code == 416 and have:  # nothing left to send: the part is whole (its digest tells)
            return have
        raise FetchError(f"{url}: the server answered HTTP {err.code} {err.reason}; check the address, "
                         "or give a copy with --mirror") from None
    except (urllib.error.URLError, OSError) as err:
        reason = getattr(err, "reason", err)
        if url.startswith("file:"):
            raise FetchError(f"{url}: cannot read it ({reason}); give --mirror a folder holding the file under "
                             "that name") from None
        raise FetchError(f"{url}: cannot connect ({reason}); check your network or give a copy with --mirror, "
                         "then run the same command") from None
    cut = False
    with response:
        if have and response.status != 206:  # no range support: start again
            have = 0
        if have:
            log.info("resuming %s at %s bytes", url, f"{have:,}")
        length = response.headers.get("Content-Length")
        total = have + int(length) if length and length.isdigit() else size
        with open(part, "ab" if have else "wb") as f, \
                CountProgress((total or 1) - have, f"download {PurePosixPath(url).name}", "byte",
                              show=show and total is not None) as bar:
            while True:
                try:
                    chunk = response.read(CHUNK)
                except (http.client.HTTPException, OSError):  # a reset, a timeout, a short body
                    cut = True
                    break
                if not chunk:
                    break
                f.write(chunk)
                bar.update(len(chunk))
    done = part.stat().st_size
    if cut or (total is not None and done < total):
        of = f" of {total:,}" if total is not None else ""
        raise FetchError(f"{url}: the connection was cut at {done:,}{of} bytes; the part is kept in {part}: "
                         "run the same command to resume")
    return done


def _ar_members(data: BinaryIO) -> dict[str, bytes]:
    """The members of a Unix ar archive (a Debian package): name -> bytes."""
    if data.read(8) != b"!<arch>\n":
        raise ValueError("not an ar archive")
    members = {}
    while header := data.read(60):
        name, size = header[:16].decode().strip().rstrip("/"), int(header[48:58].decode())
        members[name] = data.read(size)
        data.read(size % 2)  # members start at even offsets
    return members


def _members(archive: bytes | Path, name: str, wanted: list[str]) -> dict[str, bytes]:
    """The bytes of each of the ``wanted`` members of the archive ``archive``, read in one pass
    (its own name ``name`` tells its kind: .deb, .zip, else a tar, compressed or not)."""
    found: dict[str, bytes] = {}
    source = io.BytesIO(archive) if isinstance(archive, bytes) else open(archive, "rb")
    with source:
        try:
            if name.endswith((".deb", ".a")):
                found = {k: v for k, v in _ar_members(source).items() if k in wanted}
            elif name.endswith(".zip"):
                with zipfile.ZipFile(source) as z:
                    found = {k: z.read(k) for k in wanted if k in z.namelist()}
            else:
                with tarfile.open(fileobj=source, mode="r|*") as t:  # a stream: one pass over the members
                    for info in t:
                        if info.name in wanted and info.isfile():
                            found[info.name] = t.extractfile(info).read()
        except (ValueError, zipfile.BadZipFile, tarfile.TarError, EOFError, OSError) as err:
            raise FetchError(f"{name}: not a readable archive ({err})") from None
    missing = [k for k in wanted if k not in found]
    if missing:
        raise FetchError(f"{name}: has no member {missing[0]}")
    return found


def _unpack_every_file(archive: Path, folder: Path) -> None:
    """Every plain file of the zip ``archive`` into ``folder``, without the one folder that holds them
    all if there is one (pclouds.zip's ``pclouds/``); members that would land outside are skipped."""
    try:
        with zipfile.ZipFile(archive) as z:
            members = [m for m in z.infolist() if not m.is_dir()]
            parts = [PurePosixPath(m.filename).parts for m in members]
            strip = 1 if len({p[0] for p in parts}) == 1 and all(len(p) > 1 for p in parts) else 0
            for member, path in zip(members, parts):
                inner = path[strip:]
                if member.filename.startswith("/") or ".." in inner or "__MACOSX" in inner:
                    continue
                with z.open(member) as src:
                    atomic_write(folder.joinpath(*inner), lambda f: shutil.copyfileobj(src, f, CHUNK))
    except (zipfile.BadZipFile, EOFError) as err:
        raise FetchError(f"{archive}: not a readable zip archive ({err}); delete it and run the same command") from None


def _files_of(item: Download, url: str, part: Path, staging: Path) -> dict[str, Path | bytes]:
    """Each wanted file of a finished download of ``item`` from ``url`` (bytes, or a path under
    ``staging`` for an every-file archive), checked against its digest; FetchError naming the first
    that differs."""
    found: dict[str, Path | bytes] = {}
    if item.every_file:
        _unpack_every_file(part, staging)
        found = {str(p.relative_to(staging)): p for p in sorted(staging.rglob("*")) if p.is_file()}
    archive: bytes | Path = part
    name = item.filename
    for inner in item.inside:
        archive, name = _members(archive, name, [inner])[inner], inner
    members = [w.member for w in item.files if w.member is not None]
    contents = _members(archive, name, members) if members and not item.every_file else {}
    for wanted in item.files:
        if item.every_file:
            data = found.get(wanted.name)
            digest = sha256_of(data) if data is not None else "missing"
        else:
            data = part.read_bytes() if wanted.member is None else contents[wanted.member]
            found[wanted.name] = data
            digest = hashlib.sha256(data).hexdigest()
        if digest != wanted.sha256:
            raise FetchError(f"{url}: its {wanted.member or wanted.name} has SHA-256 {digest}, not the recorded "
                             f"{wanted.sha256}: not the recorded data, nothing written; remove {part} and run the "
                             "same command, or use --mirror with a copy of the recorded file")
    return found


def _intact(folder: Path, files: tuple[Wanted, ...]) -> bool:
    return all((folder / w.name).is_file() and sha256_of(folder / w.name) == w.sha256 for w in files)


def fetch(dataset: Dataset, folder: Path | None = None, mirror: str | None = None, show: bool = True) -> Path:
    """Every file of ``dataset`` in ``folder`` (default :func:`fetched_folder`), checked; returns the folder.

    mirror: a base URL holding the downloads under their own file names (a local copy, or a test's
    server); their digests are checked as those of the originals.
    """
    folder = folder or fetched_folder(dataset.name)
    if _complete(dataset, folder):  # checked before any lock or folder is made: a read-only cache can be checked
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FetchError(f"{folder}: cannot make the dataset's folder there ({err.strerror}); set ABLATE_CACHE to a "
                         "writable folder") from None
    # Two fetches at once would append to the same part: the second waits for the first (an OS
    # lock: a killed fetch leaves none behind), then finds its files there.
    lock = filelock.FileLock(folder.parent / f".{folder.name}.fetch.lock")
    waited = False
    try:
        lock.acquire(timeout=0)
    except filelock.Timeout:
        log.info("waiting for another fetch of %s into %s", dataset.name, folder)
        lock.acquire()
        waited = True
    try:
        if waited and _complete(dataset, folder):  # the fetch waited for did it
            return folder
        return _fetch(dataset, folder, mirror, show)
    finally:
        lock.release()


def _complete(dataset: Dataset, folder: Path) -> bool:
    """Whether a fetch of ``dataset`` into ``folder`` completed and each recorded file still matches (said if so)."""
    if not ((folder / MARKER).is_file() and all(_intact(folder, d.files) for d in dataset.downloads)):
        return False
    log.info("%s: the %d recorded files in %s match their SHA-256; nothing to download", dataset.name,
             sum(len(d.files) for d in dataset.downloads), folder)
    return True


def _fetch(dataset: Dataset, folder: Path, mirror: str | None, show: bool) -> Path:
    marker = folder / MARKER
    for item in dataset.downloads:
        if not item.every_file and _intact(folder, item.files):
            continue
        url = _mirrored(item.url, mirror)
        part = download(url, folder / PARTIAL / item.filename, item.sha256, item.size, show)
        staging = folder / PARTIAL / "unpacked"
        for name, data in _files_of(item, url, part, staging).items():
            if isinstance(data, Path):
                (folder / name).parent.mkdir(parents=True, exist_ok=True)
                data.replace(folder / name)
            else:
                atomic_write(folder / name, lambda f: f.write(data))
        part.unlink()
    shutil.rmtree(folder / PARTIAL, ignore_errors=True)
    files = {w.name: w.sha256 for d in dataset.downloads for w in d.files}
    atomic_write_text(marker, json.dumps({"dataset": dataset.name, "files": files}, indent=1) + "\n")
    log.info("%s: %d files checked in %s", dataset.name, len(files), folder)
    return folder
