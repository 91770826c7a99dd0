"""The checks of a composed run config, made before any work: one-line errors naming the key.
A training run makes them once, through :func:`checked_run`."""

from __future__ import annotations

from typing import Any, NamedTuple

from omegaconf import DictConfig, OmegaConf

from ablate.core.memory import refuse_beyond_memory
from ablate.core.config import FOLDER_NAMES, ConfigError, boolean, choice, integer, number, plain_name
from ablate.data.recipe import NOISE_LEVELS
from ablate.geometry.jet import ORDERS, num_coefficients
from ablate.model.backbone import STN_INITS
from ablate.model.losses import NEIGHBOR_TARGETS, NORMAL_FORMS, TRANSFORM_FORMS
from ablate.model.weighting import HEAD_INITS
from ablate.runs.identity import identity_inputs


def jet_order(cfg: DictConfig, key: str = "jet_order") -> int:
    """``cfg[key]`` as a jet order (1, 2, 3 or 4), or a ConfigError naming the key."""
    order = integer(cfg, key, hint=" (the jet order: 1, 2, 3 or 4)")
    if order not in ORDERS:
        raise ConfigError(f"{key}={order}: the jet order must be 1, 2, 3 or 4")
    return order


# The settings of ablate's own components, checked when a config uses that component (a user's
# own component with keys of the same names is left to its own checks).
# The losses': target -> (their weights, their named options and what each allows).
_LOSSES = {
    "ablate.model.losses.DeepFitLoss": (
        ("alpha1", "alpha2", "center", "consistency", "log_weight", "point_transform", "feature_transform",
         "offset"),
        {"neighbor_target": NEIGHBOR_TARGETS, "transform_form": TRANSFORM_FORMS}),
    "ablate.model.losses.NormalLoss": (
        ("center", "iterations", "point_transform", "feature_transform"),
        {"form": NORMAL_FORMS, "transform_form": TRANSFORM_FORMS}),
}


def _check_components(cfg: DictConfig) -> None:
    def uses(group: str, target: str) -> bool:
        return OmegaConf.select(cfg, f"{group}._target_") == target

    weights, options = _LOSSES.get(OmegaConf.select(cfg, "loss._target_"), ((), {}))
    for key in weights:
        if key in cfg.loss:
            number(cfg, f"loss.{key}")
    for key, allowed in options.items():
        if key in cfg.loss:
            choice(cfg, f"loss.{key}", allowed)
    if uses("backbone", "ablate.model.backbone.PointNetBackbone") and "stn_init" in cfg.backbone:
        choice(cfg, "backbone.stn_init", STN_INITS)
    if uses("weighting", "ablate.model.weighting.DeepFitWeighting"):
        if "init" in cfg.weighting:
            choice(cfg, "weighting.init", HEAD_INITS)
        if "offset" in cfg.weighting:
            number(cfg, "weighting.offset", hint=" (added to every sigmoid weight)")
    if uses("fit", "ablate.model.fit.JetFitter"):
        if "fallback_count" in cfg.fit:
            integer(cfg, "fit.fallback_count", 0, hint=" (weights above fallback_weight needed to keep them)")
        if "fallback_weight" in cfg.fit:
            number(cfg, "fit.fallback_weight")
    if "weight_decay" in (cfg.get("optimizer") or {}):
        number(cfg, "optimizer.weight_decay")
    if "draws" in cfg.datamodule:
        from ablate.data.datamodule import DRAWS  # it imports Lightning, which classic predict never needs

        choice(cfg, "datamodule.draws", DRAWS)
    if "drop_last" in cfg.datamodule:
        boolean(cfg, "datamodule.drop_last", true=" (drop the last partial training batch)", false=" (keep it)")
    if OmegaConf.select(cfg, "datamodule.ball") is not None:
        from ablate.data.ball import BallPatches

        BallPatches.from_config(OmegaConf.to_container(cfg.datamodule.ball, resolve=True)
                                if OmegaConf.is_config(cfg.datamodule.ball) else cfg.datamodule.ball)
        if OmegaConf.select(cfg, "datamodule.device") is not None:
            raise ConfigError(f"datamodule.device={cfg.datamodule.device}: ball patches (datamodule.ball) are made "
                              "in the loaders only; set datamodule.device=null")


def validate_driving(cfg: DictConfig) -> None:
    """The settings that drive a run without changing its result (not in its identity), checked
    before a complete run is skipped, so that a bad one is never accepted quietly."""
    import torch

    integer(cfg, "datamodule.num_workers", 0, hint=" (0: patches made in the main process)")
    device = OmegaConf.select(cfg, "datamodule.device")
    if device in (None, "auto"):
        return
    try:
        kind = torch.device(device).type
    except (RuntimeError, TypeError):
        raise ConfigError(f"datamodule.device={device!r}: expected null, auto or a torch device (cpu, cuda, cuda:1)") from None
    if kind not in ("cpu", "cuda"):  # where the patch code runs: meta has no kernels, others are untried
        raise ConfigError(f"datamodule.device={device}: patches are made on cpu or cuda; use null, auto, cpu or cuda[:N]")
    if kind == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"datamodule.device={device}: this machine has no CUDA device; use null or auto")
    index = torch.device(device).index
    if kind == "cuda" and index is not None and index >= torch.cuda.device_count():
        raise ConfigError(f"datamodule.device={device}: this machine has {torch.cuda.device_count()} CUDA device(s), "
                          "cuda:0 first; use null or auto")


def _check_update_neighbors(cfg: DictConfig, r: int) -> None:
    """The point update reads each point's m nearest neighbours inside its patch: 1 <= m <= r - 1
    (a larger m would be the same computation as r - 1, recorded as another run)."""
    if OmegaConf.select(cfg, "update._target_") != "ablate.model.update.PointwiseUpdate":
        return
    key = "update_neighbors" if OmegaConf.select(cfg, "update.m") == cfg.get("update_neighbors") else "update.m"
    m = integer(cfg, key, 1, hint=" (m: the in-patch neighbours each point's update reads)")
    if m > r - 1:
        raise ConfigError(f"{key}={m}: a point has only points_per_patch - 1 = {r - 1} other points in its patch; "
                          f"give m <= {r - 1}")


def _check_scales(cfg: DictConfig, r: int) -> int:
    """The points the backbone keeps of an r-point patch: r, or with ``backbone.scales`` (a cascade
    of ever smaller nearest sub-patches) its last, the scales decreasing from at most r to 1 or more."""
    if OmegaConf.select(cfg, "backbone._target_") != "ablate.model.backbone.PointNetBackbone":
        return r
    scales = OmegaConf.select(cfg, "backbone.scales") or []
    expected = f"expected [] or point counts decreasing from at most points_per_patch={r}, e.g. [350, 175] of 700"
    if not OmegaConf.is_list(scales) and not isinstance(scales, list):
        raise ConfigError(f"backbone.scales={scales!r}: {expected}")
    values = list(scales)
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in values) or \
            any(a <= b for a, b in zip(values, values[1:])) or (values and values[0] > r):
        raise ConfigError(f"backbone.scales={values}: {expected}")
    return values[-1] if values else r


def _check_graph_neighbors(cfg: DictConfig, r: int) -> None:
    """Lenssen et al.'s fit builds each patch point's k-nearest graph inside the patch (the point
    and k others, for k_train, k_test and scale_neighbors alike): k <= r - 1."""
    if OmegaConf.select(cfg, "fit._target_") != "ablate.model.lenssen.LenssenFit":
        return
    for key, least in (("k_train", 2), ("k_test", 2), ("scale_neighbors", 1)):  # a plane needs 3 points
        if key in cfg.fit:
            k = integer(cfg, f"fit.{key}", least, hint=" (the neighbours of each patch point in its graph)")
            if k > r - 1:
                raise ConfigError(f"fit.{key}={k}: a point has only points_per_patch - 1 = {r - 1} other points "
                                  f"in its patch; give points_per_patch >= {k + 1}")


def _check_jet_points(cfg: DictConfig, fitted: int, key: str) -> None:
    if OmegaConf.select(cfg, "fit._target_") == "ablate.model.fit.JetFitter":
        check_jet_points(jet_order(cfg, "fit.order"), fitted, key)


def check_jet_points(order: int, fitted: int, key: str) -> None:
    """An n-jet has (n+1)(n+2)/2 coefficients: fewer fitted points leave it underdetermined.
    ``key`` is what the user set: ``neighbors`` (fitted - 1 of them), ``k`` or ``points_per_patch``."""
    needed = num_coefficients(order)
    if fitted < needed:
        typed = fitted - 1 if key == "neighbors" else fitted
        least = needed - 1 if key == "neighbors" else needed
        raise ConfigError(f"{key}={typed}: a {order}-jet has {needed} coefficients, so it needs at least {needed} "
                          f"fitted points; give {key} >= {least} or a lower jet_order")


def _check_precision(cfg: DictConfig) -> None:
    """``trainer.precision``: the networks under autocast, bf16-mixed or (on a GPU) 16-mixed. The
    geometry keeps float32 (the jet solve float64), so a "true" half or double precision cannot
    work; and since the value enters the identity, one computation has one name: float32 is the
    default (no setting), Lightning's aliases (bf16, 16) and a CPU's 16-mixed (run as bf16) are refused."""
    import torch

    if "precision" not in cfg.trainer:
        return
    value = cfg.trainer.precision
    name = {"bf16": "bf16-mixed", "16": "16-mixed"}.get(str(value))
    if str(value) in ("None", "32", "32-true"):
        raise ConfigError(f"trainer.precision={value!r}: float32 is the default; leave trainer.precision out "
                          "(one computation, one run identity)")
    if name is not None:
        raise ConfigError(f"trainer.precision={value!r}: write {name}, Lightning's name for the same "
                          "(one computation, one run identity)")
    if value not in ("bf16-mixed", "16-mixed"):
        raise ConfigError(f"trainer.precision={value!r}: expected bf16-mixed or (on a GPU) 16-mixed, the networks "
                          "under autocast; the geometry keeps float32 (the jet solve float64)")
    if value == "16-mixed" and (OmegaConf.select(cfg, "trainer.accelerator") == "cpu" or not torch.cuda.is_available()):
        raise ConfigError("trainer.precision=16-mixed: float16 needs a GPU (a CPU runs it as bf16-mixed, under "
                          "another identity); give bf16-mixed")


# Lightning's strategies that ablate runs: one device, or one process per device started by
# running the command again (ddp). ddp_spawn and ddp_fork train in child processes whose
# trainer state never returns to the process that writes the run folder.
STRATEGIES = ("auto", "ddp")
# An epoch's draw holds each patch's (cloud, point) pair, its shuffle and their copies: 48 to 51
# bytes a patch (bench/bench_memory_sizes.py, 20 million patches); 64 leaves room for the batch plan's.
BYTES_PER_DRAWN_PATCH = 64


def _check_strategy(cfg: DictConfig) -> None:
    value = OmegaConf.select(cfg, "trainer.strategy", default="auto")
    if value not in STRATEGIES:
        raise ConfigError(f"trainer.strategy={value!r}: expected ddp (one process per device, each started by "
                          "running this command again) or auto (the default); give +trainer.strategy=ddp or "
                          "leave it out")


def validate(cfg: DictConfig) -> None:
    """Checks that need no data; data-dependent checks happen where the data is read.

    The keys a user sets are checked before the values derived from them, so an error names
    what was typed (``neighbors=-5``, not the ``points_per_patch=-4`` computed from it).
    """
    for key in FOLDER_NAMES:
        plain_name(cfg, key)
    jet_order(cfg)
    if not cfg.learned:
        integer(cfg, "neighbors", 1, hint=" (neighbours besides the query point)")
        if OmegaConf.select(cfg, "datamodule.ball") is not None:
            raise ConfigError("datamodule.ball is set, but a classic fit takes its neighbors= nearest neighbours: "
                              "set datamodule.ball=null")
    r = integer(cfg, "points_per_patch", 2, hint=" (a patch needs at least 2 points)")
    kept = _check_scales(cfg, r) if cfg.learned else r
    fitted, fitted_key = (kept, "points_per_patch") if cfg.learned else (r, "neighbors")
    if cfg.selection.get("k") is not None:
        k = integer(cfg, "k", 1, hint=f" (top-k keeps 1..points_per_patch={r} points)")
        if k > r:
            raise ConfigError(f"k={k} is larger than points_per_patch={r}: top-k keeps 1..{r} points")
        if k > kept:
            raise ConfigError(f"k={k} is larger than the {kept} points backbone.scales keeps: top-k keeps 1..{kept}")
        fitted, fitted_key = k, "k"
    _check_update_neighbors(cfg, r)
    _check_graph_neighbors(cfg, r)
    if cfg.selection.get("k") is not None and OmegaConf.select(cfg, "fit._target_") == "ablate.model.regression.RegressionFit":
        # Top-k would select points nothing reads: the run would be the run without it under another identity.
        raise ConfigError("selection keeps k points, but fit=regression regresses the normal from the global feature "
                          "and reads no point: set selection=none")
    _check_jet_points(cfg, fitted, fitted_key)
    boolean(cfg, "compile", default=False, true=" (torch.compile the backbone)")
    _check_strategy(cfg)
    every = OmegaConf.select(cfg, "checkpoint.every_n_train_steps")
    if every is not None:
        integer(cfg, "checkpoint.every_n_train_steps", 1, hint=" or null (checkpoints at epoch ends only)")
    if cfg.learned:
        if integer(cfg, "seed", 0) >= 2**32:
            raise ConfigError(f"seed={cfg.seed}: expected an integer in [0, 2**32)")
        width = OmegaConf.select(cfg, "backbone.width")
        if isinstance(width, bool) or not isinstance(width, (int, float)) or not width > 0:
            raise ConfigError(f"backbone.width={width!r}: expected a number > 0 (the scale of every hidden layer)")
        integer(cfg, "train_scale", 1, hint=" (the budget's epochs and LR milestones times this)")
        integer(cfg, "trainer.max_epochs", 1)
        integer(cfg, "datamodule.batch_size", 2, hint=" (BatchNorm needs at least 2 patches per batch)")
        patches = integer(cfg, "datamodule.patches_per_shape", 1)
        # Each training shape in its clean and noisy variants (a built benchmark's training list).
        clouds = len(OmegaConf.select(cfg, "data.train") or ()) * (1 + len(NOISE_LEVELS)) or 1
        refuse_beyond_memory("datamodule.patches_per_shape", patches, clouds * BYTES_PER_DRAWN_PATCH,
                             f"an epoch's draw of that many patches from each of {clouds} training clouds")
        _check_precision(cfg)
        _check_components(cfg)
        _check_optimizer(cfg)
    eval_points = OmegaConf.select(cfg, "datamodule.eval_points")
    if eval_points is not None:
        integer(cfg, "datamodule.eval_points", 1, hint=" or null (every .pidx point)")


def _check_optimizer(cfg: DictConfig) -> None:
    """The optimizer and scheduler built once, on a stand-in parameter, so that a bad value is
    named before any data is read."""
    import hydra
    import torch

    try:
        optimizer = hydra.utils.instantiate(cfg.optimizer)([torch.nn.Parameter(torch.zeros(1))])
        if cfg.get("scheduler") is not None:
            hydra.utils.instantiate(cfg.scheduler)(optimizer)
    except Exception as err:  # noqa: BLE001 - torch raises many kinds for bad settings
        raise ConfigError(f"optimizer/scheduler settings ({given(cfg, 'optimizer', 'scheduler')}): {reason(err)}") from None


def given(cfg: DictConfig, *groups: str) -> str:
    """``group.key=value; ...`` of the settings of ``groups`` (not their ``_target_``), for a message."""
    return "; ".join(f"{group}.{key}={value!r}" for group in groups
                     for key, value in OmegaConf.to_container(cfg.get(group) or {}, resolve=True).items()
                     if not key.startswith("_"))


def cause(err: BaseException) -> BaseException:
    """The error that says what went wrong: Hydra wraps the error of the object it builds."""
    while err.__cause__ is not None:
        err = err.__cause__
    return err


def reason(err: Exception) -> str:
    """The first line of what ``err``'s cause says."""
    first = cause(err)
    return (str(first).splitlines() or [type(first).__name__])[0]


class CheckedRun(NamedTuple):
    """A training config after every check: ``cfg`` resolved once and read-only (the values checked
    are the values the run uses), ``inputs`` its identity inputs (ablate.runs.identity)."""

    cfg: DictConfig
    inputs: dict[str, Any]


def checked_run(cfg: DictConfig) -> CheckedRun:
    """Every check of a training config, in one place, before its run folder is claimed: the identity
    inputs, the settings that drive the run without changing its result (a complete run is never
    skipped on a bad one), and the rest (:func:`validate`). Checks that need the data are made
    where the data is read."""
    inputs = identity_inputs(cfg)
    validate_driving(cfg)
    validate(cfg)
    resolved = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    OmegaConf.set_struct(resolved, True)
    OmegaConf.set_readonly(resolved, True)
    return CheckedRun(resolved, inputs)
