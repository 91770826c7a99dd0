import os

import pytest
from omegaconf import OmegaConf

from ablate import runs


def test_atomic_write_leaves_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    runs.atomic_write_json(target, {"status": "complete"})

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)  # used by ablate.atomic
    with pytest.raises(OSError):
        runs.atomic_write_json(target, {"status": "half"})
    assert runs.read_json(target) == {"status": "complete"}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temp file left behind


def test_config_hash_ignores_how_to_run_keys_only():
    a = OmegaConf.create({"k": 50, "seed": 0, "force": False, "seeds": [0]})
    b = OmegaConf.create({"k": 50, "seed": 0, "force": True, "seeds": [0, 1]})
    c = OmegaConf.create({"k": 30, "seed": 0, "force": False, "seeds": [0]})
    assert runs.config_hash(a) == runs.config_hash(b)
    assert runs.config_hash(a) != runs.config_hash(c)


def test_is_complete_needs_status_and_identity(tmp_path):
    assert not runs.is_complete(tmp_path, "abc")
    runs.atomic_write_json(tmp_path / runs.SUMMARY, {"status": "running", "config_hash": "abc"})
    assert not runs.is_complete(tmp_path, "abc")
    runs.atomic_write_json(tmp_path / runs.SUMMARY, {"status": "complete", "config_hash": "abc"})
    assert runs.is_complete(tmp_path, "abc")
    assert not runs.is_complete(tmp_path, "other")
    (tmp_path / runs.SUMMARY).write_text("{truncated")
    assert not runs.is_complete(tmp_path, "abc")
