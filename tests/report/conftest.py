"""The ``runs`` fixture: a small runs/ tree with known numbers (see ``runfolders``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from runfolders import write_run


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    """A small runs/ tree.

    - Ours 256 (full r=256 k=50): seeds 0, 1 at 14 and 16 -> "15.00 ± 1.41", PGP 60 %.
    - 256 baseline: seeds 0, 1 at 17 -> "17.00 ± 0.00"; spread 0.2 so gains differ per shape.
    - r=256 top-k k=50: seed 0 only at 16.
    - PCA small: seed 0 only at 19, PGP 30 %.
    - Ours 512: a failed run; a killed run (no summary) and a malformed summary.
    """
    root = tmp_path / "runs"
    base = "meshes/cpu"
    for seed, level in ((0, 14.0), (1, 16.0)):
        write_run(root, f"{base}/full/r256-k50-s{seed}", ["+experiment=full", "k=50"], seed, level, pgp=0.6)
        write_run(root, f"{base}/baseline/r256-s{seed}", ["+experiment=baseline"], seed, 17.0, spread=0.2)
    write_run(root, f"{base}/topk/r256-k50-s0", ["+experiment=topk", "k=50"], 0, 16.0)
    write_run(root, f"{base}/pca/n18-s0", ["+experiment=pca", "neighbors=18"], 0, 19.0, pgp=0.3)
    write_run(root, f"{base}/full/r512-k100-s0", ["+experiment=full", "points_per_patch=512", "k=100"], 0, 0.0,
              status="failed", error="CUDA out of memory")
    (root / f"{base}/update/r256-s0/.hydra").mkdir(parents=True)
    broken = root / f"{base}/update/r512-s0"
    broken.mkdir(parents=True)
    (broken / "summary.json").write_text("{not json")
    return root
