"""The run record: a run's identity, its folder (lock, claim, integrity), its ``summary.json``
schema, its lifecycle, checkpoints, the trained-run loader, atomic writes, and the queries over
run folders (``ablate runs``).

Names are imported lazily, so that reading run folders (the report, ``ablate runs``) does not
load torch, and so that ``ablate.data`` can use the atomic writers without a circular import.
"""

from importlib import import_module

_EXPORTS = {
    **dict.fromkeys(("SUMMARY", "METRICS_CSV", "NORMALS_DIR", "ERROR", "LOCK", "OWNER", "RESOLVED_CONFIG",
                     "LAUNCH_DIR", "SCHEMA_VERSION", "SPLITS", "SPLIT_LABELS", "METRICS", "SHAPE_COLUMNS",
                     "Summary", "read_summary", "load_summary", "write_summary"), "schema"),
    **dict.fromkeys(("RunFolder", "RunFolderError", "is_complete", "read_metrics", "check_metrics",
                     "metrics_bytes", "RunState", "read_state", "inconsistency"), "folder"),
    **dict.fromkeys(("now", "git_state", "git_commit", "versions", "machine"), "provenance"),
    **dict.fromkeys(("atomic_write", "atomic_write_bytes", "atomic_write_text"), "atomic"),
    **dict.fromkeys(("RunLifecycle",), "lifecycle"),
    **dict.fromkeys(("runs_frame", "select", "show", "diff"), "query"),
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
