"""Fixtures for the end-to-end tests: small procedural benchmarks built once per session."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

# The tests run torch in their own processes as well as through the CLI, which sets this
# (ablate.cli.prepare_process): OpenMP workers that sleep rather than spin while waiting. With
# pytest's two workers on two cores, spinning ones steal the cores from each other (measured:
# tests/pipeline/test_train.py and test_faults.py together 266 s, 139 s with this). It must
# be set before torch loads OpenMP, so before any test module imports torch.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import pytest  # noqa: E402

from support import build_procedural  # noqa: E402

if "torch" in sys.modules:  # a pytest plugin loaded it first: this process spins, its children do not
    import warnings

    warnings.warn("torch was imported before tests/conftest.py set OMP_WAIT_POLICY=PASSIVE: the suite runs slower")


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Everything ablate caches (parsed clouds, default benchmark folders, fetched data), in this
    process and the commands it starts, under pytest's temporary folder: never ~/.cache/ablate."""
    before = os.environ.get("ABLATE_CACHE")
    os.environ["ABLATE_CACHE"] = str(tmp_path_factory.getbasetemp() / "ablate_cache")
    yield
    if before is None:
        os.environ.pop("ABLATE_CACHE", None)
    else:
        os.environ["ABLATE_CACHE"] = before


@pytest.fixture(scope="session")
def procedural_root(tmp_path_factory) -> Path:
    """The built-in default benchmark at its default size."""
    return build_procedural(f"data.root={tmp_path_factory.mktemp('procedural')}")


@pytest.fixture(scope="session")
def small_data(tmp_path_factory) -> list[str]:
    """Overrides selecting a smaller procedural benchmark (4,000 points, 100 .pidx), built once."""
    overrides = [f"data.root={tmp_path_factory.mktemp('small')}", "data.n_points=4000", "data.n_eval=100"]
    build_procedural(*overrides)
    return overrides


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> list[str]:
    """Overrides selecting a tiny procedural benchmark (2 training shapes, 1 test shape and the
    analytic sphere; 3,000 points, 50 .pidx), built once: for tests that run many processes."""
    overrides = [f"data.root={tmp_path_factory.mktemp('tiny')}", "data.n_points=3000", "data.n_eval=50",
                 "data.train=[box,torus]", "data.test=[octahedron]", "data.analytic=[sphere_analytic]",
                 "data.validation=[octahedron]"]
    build_procedural(*overrides)
    return overrides


# Nothing the suite does may land in the working tree (issue 23): outputs belong under pytest's
# temporary folders. The tree's state is taken before the first test and compared after the last,
# in the controlling process (xdist workers carry `workerinput`); a new entry fails the session.
_NOISE = ("__pycache__", ".pytest_cache", ".egg-info")


def _tree_state(root: Path) -> set[str] | None:
    import subprocess

    try:
        out = subprocess.run(["git", "status", "--porcelain", "--ignored"], cwd=root, capture_output=True,
                             text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None  # not a git checkout (an installed copy of the tests): nothing to compare
    return {line for line in out.splitlines() if not any(noise in line for noise in _NOISE)}


def pytest_sessionstart(session) -> None:
    # The Ctrl-C tests send SIGINT as a terminal does. A suite started in the background by a
    # non-interactive shell (nohup, `&` in a script) inherits SIGINT ignored, and so would every
    # command the tests start: give this process, and through it theirs, the default handler.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if not hasattr(session.config, "workerinput"):
        session.config._tree_before = _tree_state(session.config.rootpath)


def pytest_sessionfinish(session, exitstatus) -> None:
    before = getattr(session.config, "_tree_before", None)
    after = None if before is None else _tree_state(session.config.rootpath)
    if before is not None and after is not None and after - before:
        landed = ", ".join(sorted(line[3:] for line in after - before))
        session.config.get_terminal_writer().line(f"\nerror: the tests left files in the working tree: {landed}", red=True)
        session.exitstatus = 1
