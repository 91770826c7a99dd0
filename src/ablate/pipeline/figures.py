"""A run's pictures: figures/NAME_errors.png and .ply per chosen test shape, a learned run's
patch of its worst point, and the same images in TensorBoard (conf/config.yaml: ``figures``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger
from omegaconf import DictConfig, OmegaConf

from ablate.core import drawing
from ablate.core.config import ConfigError
from ablate.core.metrics import angle_errors


def figure_shapes(cfg: DictConfig, datamodule) -> list[str]:
    """The test shapes that get pictures (``figures.shapes``)."""
    chosen = OmegaConf.select(cfg, "figures.shapes", default=[])
    if chosen == "first":
        return datamodule.test_names[:1]
    if chosen == "all":
        return list(datamodule.test_names)
    if not OmegaConf.is_list(chosen) and not isinstance(chosen, list):
        raise ConfigError(f"figures.shapes={chosen!r}: expected first, all, [] or a list of test shape names")
    unknown = [name for name in chosen if name not in datamodule.test_names]
    if unknown:
        raise ConfigError(f"figures.shapes: {', '.join(map(str, unknown))} not among the test shapes "
                          f"(e.g. {', '.join(datamodule.test_names[:3])})")
    return list(chosen)


def figure_title(run_dir: Path, name: str, splits: dict) -> str:
    """'EXPERIMENT/RUN_FOLDER: NAME · split': a figure seen on its own (a sheet, a slide) still names its run."""
    return f"{run_dir.parent.name}/{run_dir.name}: {drawing.shape_title(name, drawing.split_label(name, splits))}"


def write_figures(run_dir: Path, names: list[str], datamodule, predicted: dict, truth: dict, module, trainer) -> None:
    """figures/NAME_errors.png and .ply, and for a learned run NAME_patch.png (the patch of its worst
    point); TensorBoard gets the same images."""
    boards = [logger.experiment for logger in trainer.loggers if isinstance(logger, TensorBoardLogger)]
    out = run_dir / "figures"

    def emit(fig, tag: str, path: Path) -> None:
        drawing.save(fig, path)
        if boards:  # the written PNG itself: drawing the figure again for TensorBoard took as long as the PNG
            from PIL import Image

            with Image.open(path) as png:
                image = np.asarray(png.convert("RGB"))
            for board in boards:
                board.add_image(tag, image, trainer.global_step, dataformats="HWC")

    for name in names:
        cloud, index = datamodule.cloud(name), datamodule.eval_indices(name)
        errors = angle_errors(predicted[name], truth[name])
        title = figure_title(run_dir, name, datamodule.splits)
        emit(drawing.error_map(cloud.points, index, errors, title), f"errors/{name}", out / f"{name}_errors.png")
        drawing.write_error_ply(out / f"{name}_errors.ply", cloud.points[index], errors)
        if module.trainable:
            worst = index[int(np.argmax(errors))]
            module.eval()
            with torch.no_grad():
                result = module.estimator(datamodule.patch_points(name, np.array([worst])))
            selected = None if result.selected_index is None else result.selected_index[0].numpy()
            fig = drawing.patch_view(result.patch_points[0].numpy(), result.updated_points[0].numpy(),
                                     result.weights[0].numpy(), selected,
                                     f"{title}, point {worst} (its largest error, {errors.max():.1f}°)")
            emit(fig, f"patch/{name}", out / f"{name}_patch.png")
    for board in boards:
        board.flush()


