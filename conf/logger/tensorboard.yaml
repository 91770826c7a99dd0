# TensorBoard in the run folder's tensorboard/ (the default). The runner passes save_dir (the run
# folder) to every logger of this group; pick several with logger=[tensorboard,csv].
tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  name: tensorboard
  version: ""
  default_hp_metric: false  # the run's final metrics go to the HParams view instead
