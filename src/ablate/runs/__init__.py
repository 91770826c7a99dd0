"""The run record: a run's identity, its folder (lock, claim, integrity), its ``summary.json``
schema, its lifecycle, provenance, checkpoints and the catalogue of run folders.

Names are imported lazily, so that reading run folders (the report, ``ablate runs``) does not
load torch (checkpoints do).
"""

from importlib import import_module

_EXPORTS = {
    **dict.fromkeys(("SUMMARY", "METRICS_CSV", "NORMALS_DIR", "ERROR", "LOCK", "OWNER", "RESOLVED_CONFIG",
                     "LAUNCH_DIR", "SCHEMA_VERSION", "SPLITS", "SPLIT_LABELS", "METRICS", "SHAPE_COLUMNS",
                     "Summary", "read_summary", "load_summary", "write_summary"), "schema"),
    **dict.fromkeys(("RunFolder", "RunFolderError", "is_complete", "read_metrics", "check_metrics",
                     "metrics_bytes", "RunState", "read_state", "inconsistency"), "folder"),
    **dict.fromkeys(("now", "git_state", "git_commit", "versions", "machine"), "provenance"),
    **dict.fromkeys(("RunLifecycle",), "lifecycle"),
    **dict.fromkeys(("runs_frame", "select"), "catalogue"),
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
