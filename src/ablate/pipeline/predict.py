"""``ablate predict run=RUN_DIR input=FILE output=FILE``: a normal for every point of any cloud.

The normals of a trained run are computed exactly as its evaluation computes them (the same
patches, the same estimator, the same frame back to the cloud), in batches of ``chunk``
patches taken along the cloud's Morton order, so memory does not grow with the cloud.
``method=pca|jet neighbors=K jet_order=N`` needs no run: the classic path of Table 1.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from ablate.pipeline.checks import check_jet_points, jet_order
from ablate.core.config import ConfigError, boolean, integer
from ablate.core.console import CountProgress
from ablate.model.precision import inference_precision, networks_in, warn_where_emulated

if TYPE_CHECKING:
    from ablate.pipeline.classic import CloudNormals

log = logging.getLogger("ablate.pipeline.predict")

MAX_CHUNK = 4096  # patches per batch: about 2.5 GB each, one batch in flight per thread


def learned_normals(points: np.ndarray, module, r: int, chunk: int = 64, progress: bool = True,
                    precision: str = "32") -> CloudNormals:
    """The :class:`~ablate.pipeline.classic.CloudNormals` (float32) of ``points`` (N, 3) from a trained
    module, its networks at ``precision`` (model/precision.py: "32" or "bf16").

    The chunks go to one worker process per torch thread (forked, so the model and the KD-tree
    are shared, not copied), each running torch on one thread. The network is many small
    operations per chunk: split over the cores, each would wake threads that sleep between
    operations (about twice as slow on 2 cores), and worker threads of one process hand the
    interpreter lock to each other between operations, which a busy machine turns into a convoy
    (7x slower beside two busy processes; README, bench_predict.py --busy). A chunk's normals are
    the same in every bit whichever worker computes it.
    """
    from ablate.pipeline.classic import CloudNormals
    from ablate.data.patches import PatchExtractor

    if len(points) < r:
        raise ConfigError(f"the cloud has {len(points)} points, but the model's patches need r={r}")
    if precision == "bf16":
        warn_where_emulated("precision=bf16")
    extractor = PatchExtractor(points)
    extractor.neighbors(extractor.spatial_order[:1], r)  # builds the KD-tree once, before workers share it
    normals, spanning_no_plane = np.empty((len(points), 3), dtype=np.float32), 0
    workers = torch.get_num_threads()
    context = _fork_context() if workers > 1 else None
    global _CHUNK_WORK
    _CHUNK_WORK = (extractor, module, r, chunk, precision)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    pool = context.Pool(workers, initializer=_worker_start) if context else None
    try:
        starts = range(0, len(points), chunk)
        done = pool.imap_unordered(_predict_chunk, starts) if pool else map(_predict_chunk, starts)
        with CountProgress(len(points), "normals", "point", show=progress) as bar:
            for query, chunk_normals, chunk_degenerate in done:
                normals[query] = chunk_normals
                spanning_no_plane += chunk_degenerate
                bar.update(len(query))
    finally:
        if pool:
            pool.terminate()  # an error or Ctrl-C does not wait for the queued chunks
        torch.set_num_threads(threads)
        _CHUNK_WORK = None
    return CloudNormals(normals, spanning_no_plane)


_CHUNK_WORK = None  # (extractor, module, r, chunk, precision) while learned_normals runs; forked workers inherit it


def _fork_context():
    """multiprocessing's fork context, or None where there is none (then chunks run in this process)."""
    import multiprocessing

    return multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None


def _worker_start() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it ends the pool
    # The pool ends its workers with SIGTERM: they end silently, not as the parent does (ablate.cli.stopping).
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    if sys.platform == "linux":  # the parent killed (SIGTERM, SIGKILL): end now, not later with a broken-pipe traceback
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    torch.set_num_threads(1)


def _predict_chunk(start: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(query indices (C,), their normals (C, 3) float32 in the cloud's frame, how many of their
    neighbourhoods span no plane) of the chunk at ``start``."""
    from ablate.data.patches import neighbourhood_patches
    from ablate.geometry.frames import to_world
    from ablate.geometry.pca import degenerate

    extractor, module, r, chunk, precision = _CHUNK_WORK
    query = extractor.spatial_order[start:start + chunk]
    idx, dist = extractor.neighbors(query, r)
    neighbourhoods = torch.from_numpy(extractor.points)[idx]  # gathered once for the patches and the degeneracy count
    patches = neighbourhood_patches(neighbourhoods, torch.from_numpy(idx), torch.from_numpy(dist))
    with torch.inference_mode():
        with networks_in(precision):  # autocast is per thread: entered where the chunk runs; the frame back in float32
            out = module.estimator(patches.points, fitted_only=True)
        spanning_no_plane = int(degenerate(neighbourhoods).sum())
        return query, to_world(out.normal.float(), patches.rotation).numpy(), spanning_no_plane


def orient_normals(points: np.ndarray, normals: np.ndarray, k: int) -> np.ndarray:
    """Normals (N, 3) flipped to one consistent orientation by CGAL's ``mst_orient_normals``
    (Hoppe et al.: propagation over a minimum spanning tree of the k-NN graph); the points keep
    their order. The network's normals are unoriented: only their lines are estimated."""
    try:
        from CGAL import CGAL_Point_set_3, CGAL_Point_set_processing_3
        from CGAL.CGAL_Kernel import Point_3, Vector_3
    except ImportError:
        raise ConfigError("orient=true needs CGAL's Python bindings: pip install cgal") from None
    point_set = CGAL_Point_set_3.Point_set_3()
    point_set.add_normal_map()
    for p, n in zip(points.tolist(), normals.tolist()):
        point_set.insert(Point_3(*p), Vector_3(*n))
    CGAL_Point_set_processing_3.mst_orient_normals(point_set, k)
    if point_set.size() != len(points) or point_set.number_of_removed_points():
        raise ConfigError(f"CGAL could not orient {point_set.number_of_removed_points()} of {len(points)} points "
                          "(parts the k-NN graph does not connect); raise orient_neighbors")
    oriented = np.array([(n.x(), n.y(), n.z()) for n in point_set.normals()], dtype=np.float32)
    # Only signs change: the lines stay the estimator's.
    return np.where((oriented * normals).sum(axis=1, keepdims=True) < 0, -normals, normals)


def predict(cfg: DictConfig) -> tuple[np.ndarray, np.ndarray, str]:
    """(points, normals, what computed them) for the predict config."""
    from ablate.data.clouds import check_output, read_cloud

    for key in ("input", "output"):
        if OmegaConf.is_missing(cfg, key) or not cfg[key]:
            raise ConfigError(f"{key}=FILE is missing: ablate predict run=RUN_DIR input=CLOUD output=NORMALS_FILE")
    if cfg.run is None and cfg.method is None:
        raise ConfigError("give run=RUN_DIR (a trained run folder) or method=pca|jet (a classic estimator)")
    if cfg.run is not None and cfg.method is not None:
        raise ConfigError(f"run={cfg.run} and method={cfg.method}: give one of them")
    chunk = integer(cfg, "chunk", 1, hint=" (patches per batch)")
    if chunk > MAX_CHUNK:
        raise ConfigError(f"chunk={chunk}: at most {MAX_CHUNK} patches per batch (each holds about 0.6 MB "
                          "while it is computed); the default 64 is the fastest on a CPU")
    precision = inference_precision(cfg)
    orient_neighbors = integer(cfg, "orient_neighbors", 1) if boolean(cfg, "orient") else None
    # Before the normals are computed, not after.
    check_output(cfg.output, inputs=(Path(cfg.input),), overwrite=boolean(cfg, "overwrite"))
    points = read_cloud(cfg.input)
    # CGAL's search does not stop at the cloud's size (orient_neighbors=1e8 on 3,000 points: over 10 min).
    if orient_neighbors is not None and orient_neighbors >= len(points):
        raise ConfigError(f"orient_neighbors={orient_neighbors}: a point of this cloud has at most {len(points) - 1} "
                          f"neighbours; give orient_neighbors <= {len(points) - 1}")
    (normals, spanning_no_plane), source, size = _normals(cfg, points, chunk, precision)
    _name_degenerate(cfg.input, spanning_no_plane, len(points), size)
    if cfg.orient:
        normals = orient_normals(points, normals, orient_neighbors)
        source += ", oriented"
    return points, normals, source


def _name_degenerate(path: str, bad: int, n_points: int, size: int) -> None:
    """A warning with the count (``bad``) of points whose neighbourhood of ``size`` points spans
    no plane (their normals are arbitrary); a refusal when that is every point."""
    if bad == n_points:
        raise ConfigError(f"{path}: the neighbourhood of every point ({size} points) is coincident or collinear: "
                          "no normal exists; is this a surface scan?")
    if bad:
        log.warning("%d of %d points have a neighbourhood of %d points that is coincident or collinear: "
                    "their normals are arbitrary", bad, n_points, size)


def _normals(cfg: DictConfig, points: np.ndarray, chunk: int, precision: str) -> tuple[CloudNormals, str, int]:
    """(the normals, what computed them, the points in each neighbourhood); ``precision`` is that
    of a trained run's networks (a classic method has none)."""
    from ablate.pipeline.classic import CLASSIC_METHODS, estimate_normals

    if cfg.run is not None:
        from ablate.pipeline.trained import load_run, trusted

        trained = load_run(cfg.run, trusted(cfg))
        if OmegaConf.select(trained.cfg, "datamodule.ball") is not None:
            raise ConfigError(f"run={cfg.run} makes ball patches (datamodule.ball), and ablate predict makes k-NN "
                              "patches only; score it on a benchmark with ablate evaluate run=")
        return learned_normals(points, trained.module, trained.points_per_patch, chunk, precision=precision), (
            f"run {trained.run_dir} (identity {trained.identity})"
            + (", networks in bf16" if precision == "bf16" else "")), trained.points_per_patch
    if cfg.method not in CLASSIC_METHODS:
        raise ConfigError(f"method={cfg.method!r}: expected pca or jet")
    integer(cfg, "neighbors", 1)
    order = jet_order(cfg)
    if cfg.method == "jet":
        check_jet_points(order, cfg.neighbors + 1, "neighbors")
    if cfg.neighbors + 1 > len(points):
        raise ConfigError(f"neighbors={cfg.neighbors}: the cloud has only {len(points)} points")
    normals = estimate_normals(points, cfg.method, neighbors=cfg.neighbors, order=cfg.jet_order)
    return normals, f"{cfg.method} with {cfg.neighbors} neighbours" + (
        f", order {cfg.jet_order}" if cfg.method == "jet" else ""), cfg.neighbors + 1
