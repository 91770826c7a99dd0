"""The ``runs`` fixture: a small runs/ tree with known numbers (see ``runfolders``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from runfolders import write_runs_tree


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    """A small runs/ tree (:func:`write_runs_tree`), a fresh one for each test."""
    return write_runs_tree(tmp_path)
