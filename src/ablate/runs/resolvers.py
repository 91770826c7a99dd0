"""The OmegaConf resolvers the configs in conf/ use; registered by each command when it starts
(ablate.cli.prepare_process) and by whatever composes the configs itself (the report, tests)."""

from __future__ import annotations

import os

from omegaconf import DictConfig, OmegaConf

from ablate.core.config import CONF_DIR, ConfigError
from ablate.runs.identity import run_id


def register_resolvers() -> None:
    # plus: classic baselines fit the query point and its `neighbors` (CGAL's k), so r = k + 1.
    OmegaConf.register_new_resolver("plus", lambda a, b: a + b, replace=True)
    # times: a budget's epochs and LR milestones scaled by train_scale (Table 7's 1x, 4x, 16x).
    OmegaConf.register_new_resolver("times", lambda a, b: a * b, replace=True)
    # csv: a list override such as seeds=[0,1,2] becomes the sweep values "0,1,2".
    OmegaConf.register_new_resolver("csv", lambda xs: ",".join(str(x) for x in xs), replace=True)
    # paper_k: the paper's k for a patch of r points (top-k experiments' default k).
    OmegaConf.register_new_resolver("paper_k", paper_k, replace=True)
    # run_id: the identity hash of the whole config, for the run folder's name (ablate/runs/identity.py).
    OmegaConf.register_new_resolver("run_id", _run_id, replace=True)
    # settings_of: a command's settings as its file writes them, comments included (conf/hydra/help/).
    OmegaConf.register_new_resolver("settings_of", settings_of, replace=True)
    # cache_dir: where benchmarks are built (conf/data/): $ABLATE_CACHE, else .cache.
    OmegaConf.register_new_resolver("cache_dir", cache_dir, replace=True)


def cache_dir() -> str:
    """``$ABLATE_CACHE``, or ``.cache`` when it is unset *or empty*: ``oc.env``'s default covers only
    unset, so ``ABLATE_CACHE= ablate ...`` built the benchmarks under ``/benchmarks``, at the
    filesystem's root."""
    return os.environ.get("ABLATE_CACHE") or ".cache"


def paper_k(r: int) -> int:
    """The paper's top-k for patches of r points: k = 50 at r = 256 and 100 at r = 512 (Zhou et
    al. Sec. V-D: "k=50 for 256 points sampled and k=100 for 512 points sampled"). Both keep
    the same fraction of the patch, 50/256 = 100/512, so another r keeps it too:
    round(50 r / 256), halves up, at least 1 (r = 128: 25, r = 300: 59, r = 1024: 200)."""
    if isinstance(r, bool) or not isinstance(r, int) or r < 1:
        raise ConfigError(f"points_per_patch={r!r}: expected an integer >= 1 (the paper's k is a fraction of it)")
    return max(1, (50 * r + 128) // 256)


def _run_id(*, _root_: DictConfig) -> str:
    try:
        return run_id(_root_)
    except ConfigError:
        # Raised here, Hydra would print a traceback; the runner computes the identity again and
        # reports the same error in one line.
        return "invalid"


def settings_of(name: str) -> str:
    """conf/NAME.yaml's top-level settings as written there, with their comments, for the command's
    --help page: every top-level block but ``defaults`` and ``hydra`` (and the file's first comment)."""
    kept, keep = [], False
    for line in (CONF_DIR / f"{name}.yaml").read_text().splitlines():
        if line[:1].isalpha():  # a top-level key starts a block
            keep = line.split(":", 1)[0] not in ("defaults", "hydra")
        if keep:
            kept.append(line)
    return "\n".join(kept).replace("$", "$$")  # Hydra fills the help template as a string.Template
