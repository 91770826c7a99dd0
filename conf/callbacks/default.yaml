# Lightning callbacks of every learned run, by name; add one with +callbacks.NAME._target_=...
# The checkpoint callbacks are not here: resume and the identity stamp depend on them, so the
# runner always adds them (ablate/runs/checkpoints.py).
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
progress:     # a log line per epoch: loss, validation RMSE, time per epoch, time left (ablate/pipeline/progress.py)
  _target_: ablate.pipeline.progress.EpochProgress
