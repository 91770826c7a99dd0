"""The ``runs`` fixture: a small runs/ tree with known numbers (tests/runfolders.py)."""

from runfolders import runs  # noqa: F401 - a fixture
