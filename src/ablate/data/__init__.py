"""Benchmark data: the PCPNet format, the cloud builder, patches and the Lightning DataModule.

Names are imported lazily, so that building a benchmark (``ablate build``) does not pay for importing Lightning.
"""

from importlib import import_module

_EXPORTS = {
    "PCPNetFormatError": "pcpnet",
    "PointCloud": "pcpnet",
    "TRAIN_LIST": "pcpnet",
    "VALIDATION_LIST": "pcpnet",
    "check_benchmark": "pcpnet",
    "read_shape": "pcpnet",
    "read_shape_list": "pcpnet",
    "write_shape": "pcpnet",
    "write_shape_list": "pcpnet",
    "read_mesh": "meshes",
    "MeshFormatError": "meshes",
    "BenchmarkConfigError": "benchmark",
    "build_benchmark": "benchmark",
    "ensure_benchmark": "benchmark",
    "Patches": "patches",
    "PatchExtractor": "patches",
    "BallPatches": "ball",
    "PatchDataModule": "datamodule",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
