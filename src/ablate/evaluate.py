"""``ablate evaluate run=RUN_DIR data=pcpnet data.root=DIR``: a trained run on another benchmark.

No training: the source run's estimator (checked as ``ablate predict`` checks it) predicts the
test shapes of any PCPNet-layout folder (no training list needed; any of the six test lists),
and the evaluation gets a run folder of its own. Its identity is the source run's with the data
and evaluation points replaced and the checkpoint's SHA-256 added, so its summary records the
source's choices and settings: a table on the other benchmark selects it like any run, which
gives "trained on A, tested on B" columns. ``source`` in summary.json names the run, its
identity and the checkpoint digest.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
import lightning as L
from omegaconf import DictConfig, OmegaConf

from ablate.config import CONF_DIR, ConfigError, register_resolvers
from ablate.console import quiet_console

register_resolvers()
log = logging.getLogger("ablate.evaluate")


def evaluate(cfg: DictConfig) -> dict | None:
    """Evaluate ``cfg.run`` on ``cfg.data`` into its folder; its summary, or None if it was complete."""
    from ablate import runs
    from ablate.data.benchmark import ensure_benchmark
    from ablate.data.datamodule import PatchDataModule
    from ablate.evaluation import evaluate_shapes, summarize
    from ablate.experiment import benchmark_identity, gather_predictions, write_normals
    from ablate.identity import flat_settings, identity_hash
    from ablate.trained import load_run

    trained = load_run(cfg.run)
    source = runs.read_summary(trained.run_dir)
    eval_points = cfg.eval_points
    if eval_points is not None and (isinstance(eval_points, bool) or not isinstance(eval_points, int) or eval_points < 1):
        raise ConfigError(f"eval_points={eval_points!r}: expected an integer >= 1, or null (every .pidx point)")
    data = {k: v for k, v in OmegaConf.to_container(cfg.data, resolve=True).items() if k != "progress"}
    identity = {**source["identity"], "data": data,
                "datamodule": {**source["identity"]["datamodule"], "eval_points": eval_points},
                "evaluated_checkpoint": trained.checkpoint_sha256 or None}
    config_hash = identity_hash(identity)
    run_dir = Path(cfg.runs_dir) / cfg.data.name / str(source.get("budget")) / "evaluate" / f"{trained.run_dir.name}-{config_hash}"
    with runs.RunFolder(run_dir) as folder:
        if folder.claim(config_hash, force=bool(cfg.force)) == "complete":
            log.info("%s is complete (config %s); pass force=true to evaluate again", run_dir, config_hash)
            return None
        summary = {
            "status": "running", "error": None, "experiment": source.get("experiment"), "config_hash": config_hash,
            "git_commit": runs.git_commit(Path(__file__).parent), "seed": source.get("seed"), "started": runs.now(),
            "finished": None, "machine": runs.machine(), "budget": source.get("budget"),
            "data": {"name": cfg.data.name}, "choices": source.get("choices"), "identity": identity,
            "settings": flat_settings(identity),
            "source": {"run_dir": str(trained.run_dir), "config_hash": trained.identity,
                       "checkpoint_sha256": trained.checkpoint_sha256 or None, "data": source.get("data")},
        }
        folder.write_summary(summary)
        try:
            root = ensure_benchmark(cfg.data) if cfg.data.kind != "pcpnet" else Path(cfg.data.root)
            summary["data"] = benchmark_identity(cfg, root)
            datamodule = PatchDataModule(root, points_per_patch=trained.points_per_patch, patches_per_shape=1,
                                         batch_size=int(trained.cfg.datamodule.batch_size), eval_points=eval_points)
            datamodule.setup("predict")
            _check(datamodule, trained.points_per_patch, eval_points, root)
            trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_model_summary=False,
                                enable_progress_bar=sys.stderr.isatty(), accelerator="cpu", devices=1,
                                default_root_dir=str(run_dir))
            predicted = gather_predictions(trainer.predict(trained.module, dataloaders=datamodule.test_dataloader()),
                                           datamodule)
            truth = {n: datamodule.cloud(n).normals[datamodule.eval_indices(n)] for n in datamodule.test_names}
            per_shape = evaluate_shapes(predicted, truth, datamodule.splits)
            write_normals(run_dir, predicted, datamodule)
            summary["metrics"] = folder.write_metrics(per_shape)
            values = summarize(per_shape)
            summary.update(status="complete", finished=runs.now(),
                           splits={k: v for k, v in values.items() if k != "Average"}, average=values["Average"])
            folder.write_summary(summary)
        except BaseException as error:
            folder.record_failure(summary, error)
            raise
    log.info("Average RMSE %.2f deg over %s -> %s", values["Average"]["rmse"], ", ".join(datamodule.splits), run_dir)
    return summary


def _check(datamodule, r: int, eval_points: int | None, root: Path) -> None:
    smallest = min(len(datamodule.cloud(n).points) for n in datamodule.test_names)
    if r > smallest:
        raise ConfigError(f"the model's patches need r={r} points; the smallest test cloud of {root} has {smallest}")
    fewest = min(len(datamodule.cloud(n).pidx) for n in datamodule.test_names)
    if eval_points is not None and eval_points > fewest:
        raise ConfigError(f"eval_points={eval_points} but a test shape of {root} has only {fewest} .pidx points")


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from ablate.data.pcpnet import PCPNetFormatError
    from ablate.runs import RunFolderError

    quiet_console()
    try:
        evaluate(cfg)
    except (ConfigError, RunFolderError, PCPNetFormatError, ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
