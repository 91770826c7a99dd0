# Lightning's CSV logger: csv/metrics.csv and csv/hparams.yaml in the run folder.
csv:
  _target_: lightning.pytorch.loggers.CSVLogger
  name: csv
  version: ""
